#include "dsarl/bus/fault_injector.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace dsarl::sim {

const char* to_string(FaultKind k) {
  switch (k) {
    case FaultKind::kNone: return "none";
    case FaultKind::kDrop: return "drop";
    case FaultKind::kDropFrame: return "drop-frame";
    case FaultKind::kDelay: return "delay";
    case FaultKind::kDuplicate: return "duplicate";
    case FaultKind::kReorder: return "reorder";
    case FaultKind::kCorrupt: return "corrupt";
    case FaultKind::kStale: return "stale";
    case FaultKind::kFlood: return "flood";
    case FaultKind::kBusOff: return "bus-off";
    case FaultKind::kReset: return "reset";
  }
  return "?";
}

bool parse_fault_kind(const std::string& s, FaultKind& out) {
  for (int k = 0; k <= static_cast<int>(FaultKind::kReset); ++k) {
    if (s == to_string(static_cast<FaultKind>(k))) {
      out = static_cast<FaultKind>(k);
      return true;
    }
  }
  return false;
}

FaultWindow parse_fault_window(const std::string& s) {
  const auto at = s.find('@');
  if (at == std::string::npos)
    throw std::invalid_argument("--fault " + s + ": expected KIND@STEP[+COUNT], e.g. drop@10+3");
  FaultWindow w;
  if (!parse_fault_kind(s.substr(0, at), w.kind) || w.kind == FaultKind::kNone) {
    throw std::invalid_argument(
        "--fault " + s + ": unknown kind '" + s.substr(0, at) +
        "' (drop, drop-frame, delay, duplicate, reorder, corrupt, stale, flood, bus-off, reset)");
  }
  const std::string rest = s.substr(at + 1);
  const auto plus = rest.find('+');
  try {
    std::size_t used = 0;
    w.first_step = std::stoi(rest.substr(0, plus), &used);
    if (used != rest.substr(0, plus).size() || w.first_step < 0) throw std::invalid_argument("step");
    if (plus != std::string::npos) {
      w.steps = std::stoi(rest.substr(plus + 1), &used);
      if (used != rest.substr(plus + 1).size() || w.steps < 1) throw std::invalid_argument("count");
    }
  } catch (const std::exception&) {
    throw std::invalid_argument("--fault " + s + ": STEP must be an integer >= 0 and COUNT >= 1");
  }
  return w;
}

bool fault_expects_answer(FaultKind k) { return k == FaultKind::kNone || k == FaultKind::kFlood; }

FaultInjector::FaultInjector(FaultInjectorOptions options) : options_(std::move(options)) {}

void FaultInjector::begin_episode() {
  step_ = 0;
  delayed_.clear();
  history_.clear();
}

std::vector<can::Frame> FaultInjector::encode(const can::Snapshot& s) const {
  std::vector<can::Frame> frames(can::kMaxSnapshotHumans + 4);
  const int n = can::encode_snapshot(options_.node, s, options_.fd, frames.data(), static_cast<int>(frames.size()));
  frames.resize(static_cast<std::size_t>(n < 0 ? 0 : n));
  return frames;
}

InjectedPeriod FaultInjector::next(const can::Snapshot& snap) {
  history_.push_back(snap);
  if (history_.size() > 16) history_.erase(history_.begin());
  InjectedPeriod p;
  for (const FaultWindow& w : options_.faults) {
    if (step_ >= w.first_step && step_ < w.first_step + w.steps) p.fault = w.kind;
  }
  ++step_;

  std::vector<can::Frame> out = encode(snap);
  const std::size_t first_human = options_.fd ? 1 : 3;
  switch (p.fault) {
    case FaultKind::kNone: break;
    case FaultKind::kDrop: out.clear(); break;
    case FaultKind::kDropFrame:
      if (out.size() > first_human + 1) out.erase(out.begin() + static_cast<std::ptrdiff_t>(first_human));
      break;
    case FaultKind::kDelay:
      std::swap(out, delayed_);  // this one waits; last period's delayed one (if any) goes now
      break;
    case FaultKind::kDuplicate:
      if (out.size() > first_human + 1) {  // a human track frame twice in a row
        const can::Frame copy = out[first_human];
        out.insert(out.begin() + static_cast<std::ptrdiff_t>(first_human) + 1, copy);
      }
      break;
    case FaultKind::kReorder:
      if (!options_.fd && out.size() > first_human + 2) std::swap(out[first_human], out[first_human + 1]);
      break;
    case FaultKind::kCorrupt:
      if (!out.empty()) out[0].data[0] = static_cast<std::uint8_t>(out[0].data[0] ^ 0x01U);
      break;
    case FaultKind::kStale: {
      const std::size_t back = static_cast<std::size_t>(options_.stale_age_periods);
      if (history_.size() > back) {
        can::Snapshot old = history_[history_.size() - 1 - back];
        old.sequence = snap.sequence;  // newly sequenced, correct CRC: only its age gives it away
        // Stamped as old as it is in periods: a plant stepping faster than
        // real time (lockstep over SocketCAN) still sends data that old.
        const auto age_ms = std::llround(static_cast<double>(back) * options_.period_s * 1000.0);
        old.timestamp_ms = static_cast<std::uint16_t>((snap.timestamp_ms - age_ms) & 0xFFFF);
        out = encode(old);
      }
      break;
    }
    case FaultKind::kFlood:
      for (int i = 0; i < options_.flood_frames; ++i) {
        can::Frame junk{};
        junk.id = static_cast<std::uint32_t>(0x600 + (i % 0x100));  // IDs no node uses
        junk.len = 8;
        for (int b = 0; b < 8; ++b) junk.data[b] = static_cast<std::uint8_t>(i * 31 + b);
        p.frames.push_back(junk);
      }
      break;
    case FaultKind::kBusOff: {
      can::Frame e{};
      e.id = can::kErrFlag | can::kErrBusOff;
      e.len = 8;
      p.frames.push_back(e);
      break;
    }
    case FaultKind::kReset: break;
  }
  if (p.fault != FaultKind::kDelay && !delayed_.empty()) {
    p.frames.insert(p.frames.end(), delayed_.begin(), delayed_.end());  // the late one: stale by its age
    ++p.snapshots;
    delayed_.clear();
  }
  if (!out.empty()) ++p.snapshots;
  p.frames.insert(p.frames.end(), out.begin(), out.end());
  if (p.fault == FaultKind::kReset) p.frames.push_back(can::encode_reset(options_.node));
  return p;
}

}  // namespace dsarl::sim
