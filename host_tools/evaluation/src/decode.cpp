#include "dsarl/evaluation/decode.hpp"

#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace dsarl::tools {
namespace {

using can::MessageSpec;
using can::MessageType;

std::string hex(std::uint32_t v, int digits) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%0*X", digits, static_cast<unsigned>(v));
  return b;
}

std::string raw_bytes(const can::Frame& f) {
  std::string s;
  char b[4];
  for (int i = 0; i < f.len; ++i) {
    std::snprintf(b, sizeof b, "%s%02X", i == 0 ? "" : " ", static_cast<unsigned>(f.data[i]));
    s += b;
  }
  return s.empty() ? "(no data)" : s;
}

const char* mode_name(std::int32_t mode) {
  switch (mode) {
    case 0: return "policy";
    case 1: return "safe_stop";
    case 2: return "fault";
    case 3: return "idle";
    default: return nullptr;
  }
}

const char* state_name(std::int32_t state) {
  switch (state) {
    case 0: return "boot";
    case 1: return "wait_for_goal";
    case 2: return "run";
    case 3: return "safe_stop";
    case 4: return "fault";
    default: return nullptr;
  }
}

std::string fault_names(std::uint32_t faults) {
  static const std::pair<std::uint32_t, const char*> kNames[] = {
      {can::kFaultBusOff, "bus-off"},
      {can::kFaultErrorPassive, "error-passive"},
      {can::kFaultBusError, "bus-error"},
      {can::kFaultTxFailure, "tx-failure"},
  };
  std::string s;
  for (const auto& [bit, name] : kNames) {
    if (faults & bit) s += (s.empty() ? "" : ", ") + std::string(name);
  }
  if (faults & ~0x0FU) s += (s.empty() ? "" : ", ") + std::string("unknown bits ") + hex(faults & ~0x0FU, 2);
  return s.empty() ? "none" : s;
}

// CRCs, the magic and bit sets read better in hex.
bool shown_in_hex(const char* name) {
  for (const char* n : {"ResetMagic", "ResetCrc", "CmdCrc", "FwFaults", "SnapFlags", "SnapCrc"}) {
    if (std::strcmp(name, n) == 0) return true;
  }
  return false;
}

// "Name=value unit" for every signal of `m` in the 8 bytes at `d`, with the
// enumerations and flags spelled out.
std::string signals_text(const MessageSpec& m, const std::uint8_t* d) {
  std::string s;
  for (int i = 0; i < m.signal_count; ++i) {
    const can::SignalSpec& sig = m.signals[i];
    const std::int32_t raw = can::get_signal(m, i, d);
    s += (i == 0 ? "" : " ") + std::string(sig.name) + "=";
    if (shown_in_hex(sig.name)) {
      s += hex(static_cast<std::uint32_t>(raw), (sig.length + 3) / 4);
    } else {
      s += physical_value(raw, sig.factor);
      if (sig.unit[0] != '\0') s += std::string(" ") + sig.unit;
    }
    if (std::strcmp(sig.name, "CmdMode") == 0) {
      const char* n = mode_name(raw);
      s += n ? std::string(" (") + n + ")" : " (unknown mode)";
    } else if (std::strcmp(sig.name, "FwState") == 0) {
      const char* n = state_name(raw);
      s += n ? std::string(" (") + n + ")" : " (unknown state)";
    } else if (std::strcmp(sig.name, "FwFaults") == 0) {
      s += " (" + fault_names(static_cast<std::uint32_t>(raw)) + ")";
    } else if (std::strcmp(sig.name, "CmdAction") == 0 && raw == can::kNoAction) {
      s += " (none)";
    }
  }
  return s;
}

std::string error_frame_text(const can::Frame& f) {
  static const std::pair<std::uint32_t, const char*> kClasses[] = {
      {0x001, "tx-timeout"},        {0x002, "lost-arbitration"}, {can::kErrCrtl, "controller"},
      {0x008, "protocol"},          {0x010, "transceiver"},      {0x020, "no-ack"},
      {can::kErrBusOff, "bus-off"}, {0x080, "bus-error"},        {0x100, "restarted"},
  };
  std::string s;
  for (const auto& [bit, name] : kClasses) {
    if (f.id & bit) s += (s.empty() ? "" : ", ") + std::string(name);
  }
  if ((f.id & can::kErrCrtl) && f.len >= 2) {
    static const std::pair<std::uint8_t, const char*> kCtrl[] = {
        {0x01, "rx-overflow"},
        {0x02, "tx-overflow"},
        {0x04, "rx-warning"},
        {0x08, "tx-warning"},
        {can::kErrCrtlRxPassive, "rx-passive"},
        {can::kErrCrtlTxPassive, "tx-passive"},
        {0x40, "active"},
    };
    std::string c;
    for (const auto& [bit, name] : kCtrl) {
      if (f.data[1] & bit) c += (c.empty() ? "" : ", ") + std::string(name);
    }
    if (!c.empty()) s += " (" + c + ")";
  }
  return "error frame: " + (s.empty() ? std::string("no class bits") : s) + "; data " + raw_bytes(f);
}

}  // namespace

std::string physical_value(std::int32_t raw, const char* factor) {
  // factor = mantissa / 10^decimals, written as digits with at most one '.'.
  std::int64_t mantissa = 0;
  int decimals = -1;
  int digits = 0;
  for (const char* p = factor; *p != '\0'; ++p) {
    if (*p == '.' && decimals < 0) {
      decimals = 0;
    } else if (*p >= '0' && *p <= '9' && digits < 12) {
      mantissa = mantissa * 10 + (*p - '0');
      ++digits;
      if (decimals >= 0) ++decimals;
    } else {
      throw std::invalid_argument(std::string("signal factor \"") + factor + "\": expected a plain decimal number");
    }
  }
  if (digits == 0) throw std::invalid_argument(std::string("signal factor \"") + factor + "\": no digits");
  if (decimals < 0) decimals = 0;
  const std::int64_t v = static_cast<std::int64_t>(raw) * mantissa;
  if (decimals == 0) return std::to_string(v);
  std::int64_t scale = 1;
  for (int i = 0; i < decimals; ++i) scale *= 10;
  const std::int64_t a = v < 0 ? -v : v;
  std::string frac = std::to_string(a % scale);
  frac.insert(0, static_cast<std::size_t>(decimals) - frac.size(), '0');
  return (v < 0 ? "-" : "") + std::to_string(a / scale) + "." + frac;
}

void FrameDecoder::note_record(std::uint8_t node, MessageType type, const std::uint8_t* record8) {
  NodeSnapshot& s = snapshots_[node];
  // Robot records come first, in the order motion (0), goal (1), params (2).
  const int expected = type == MessageType::kRobotMotion ? 0 : type == MessageType::kRobotGoal ? 1 : 2;
  if (type == MessageType::kHumanTrack) {
    if (s.robot_records != 3) s.out_of_order = true;
    s.humans.insert(s.humans.end(), record8, record8 + 8);
    return;
  }
  if (s.robot_records != expected) s.out_of_order = true;
  s.robot.insert(s.robot.end(), record8, record8 + 8);
  ++s.robot_records;
}

std::string FrameDecoder::check_commit(std::uint8_t node, const can::Frame& f, MessageTally& t) {
  NodeSnapshot& s = snapshots_[node];
  const can::SnapshotCommit c = can::unpack_snapshot_commit(f.data);
  const int slots = static_cast<int>(s.humans.size() / 8);
  std::string verdict;
  bool padding_ok = true;
  for (int k = c.human_count; k < slots; ++k) {
    for (int i = 0; i < 8; ++i) padding_ok = padding_ok && s.humans[8 * k + i] == 0;
  }
  // Classic: exactly one HumanTrack frame per human. FD: the last frame may
  // end in up to 7 zero slots beyond the count.
  const bool count_ok =
      slots == c.human_count || (f.fd && slots > c.human_count && slots - c.human_count < 8 && padding_ok);
  if (s.robot_records != 3 || s.out_of_order || !count_ok) {
    verdict = "snapshot INCOMPLETE: " + std::to_string(s.robot_records) + " robot records" +
              (s.out_of_order ? " (out of order)" : "") + ", " + std::to_string(slots) +
              " human records for a count of " + std::to_string(c.human_count);
    ++t.bad;
  } else {
    can::SnapshotCrc crc;
    for (int k = 0; k < 3; ++k) crc.add_record(s.robot.data() + 8 * k);
    for (int k = 0; k < c.human_count; ++k) crc.add_record(s.humans.data() + 8 * k);
    const std::uint16_t computed = crc.finish(f.data);
    verdict = "snapshot of 3 robot + " + std::to_string(c.human_count) + " human records, ";
    if (computed == c.crc) {
      verdict += "crc ok";
    } else {
      verdict += "crc BAD (the records give " + hex(computed, 4) + ")";
      ++t.bad;
    }
  }
  s = NodeSnapshot{};
  return verdict;
}

std::string FrameDecoder::decode_known(const MessageSpec& m, const can::Frame& f, MessageTally& t) {
  const std::uint8_t node = can::node_of(f.id);
  const auto type = m.type;
  std::string s = std::string(m.name) + " node " + std::to_string(node) + (f.fd ? " (FD)" : "") + ": ";
  auto malformed = [&](const std::string& why) {
    ++t.bad;
    return s + "MALFORMED: " + why + "; data " + raw_bytes(f);
  };

  if (f.fd && type == MessageType::kRobotMotion) {
    if (f.len != 24)
      return malformed(std::to_string(f.len) + " bytes, an FD RobotMotion frame holds the 3 robot records (24)");
    NodeSnapshot& snap = snapshots_[node];
    const bool unfinished = snap.robot_records > 0 || !snap.humans.empty();
    snap = NodeSnapshot{};
    const MessageType kinds[3] = {MessageType::kRobotMotion, MessageType::kRobotGoal, MessageType::kRobotParams};
    s += "robot records";
    if (unfinished) s += " (the previous snapshot had no commit)";
    for (int k = 0; k < 3; ++k) {
      const MessageSpec& r = *can::find_message(static_cast<std::uint8_t>(kinds[k]));
      note_record(node, kinds[k], f.data + 8 * k);
      s += "\n    [" + std::to_string(k) + "] " + r.name + ": " + signals_text(r, f.data + 8 * k);
    }
    return s;
  }
  if (f.fd && type == MessageType::kHumanTrack) {
    if (f.len < 8) return malformed(std::to_string(f.len) + " bytes, less than one 8-byte record");
    for (int i = f.len / 8 * 8; i < f.len; ++i) {
      if (f.data[i] != 0) return malformed("bytes after the last whole record are not zero padding");
    }
    const int records = f.len / 8;
    s += std::to_string(records) + " record slots";
    for (int k = 0; k < records; ++k) {
      const std::uint8_t* r = f.data + 8 * k;
      note_record(node, type, r);
      bool zero = true;
      for (int i = 0; i < 8; ++i) zero = zero && r[i] == 0;
      s += "\n    [" + std::to_string(k) + "] " +
           (zero ? std::string("zero (padding, if beyond the commit's count)") : signals_text(m, r));
    }
    return s;
  }
  if (f.len != m.length) {
    return malformed(std::to_string(f.len) + " bytes, expected " + std::to_string(m.length));
  }
  s += signals_text(m, f.data);
  switch (type) {
    case MessageType::kReset: {
      const std::uint8_t expected = can::frame_crc8(f.id, f.data);
      if (can::is_valid_reset(f)) {
        s += "; valid reset";
      } else {
        ++t.bad;
        s += "; INVALID reset:";
        if (static_cast<std::uint32_t>(can::get_signal(m, 0, f.data)) != can::kResetMagic)
          s += " wrong magic (expected 0x21545352)";
        if (f.data[7] != expected) s += " crc BAD (expected " + hex(expected, 2) + ")";
        if (f.data[4] != 0 || f.data[5] != 0 || f.data[6] != 0) s += " bytes 4..6 not zero";
      }
      break;
    }
    case MessageType::kVelocityCommand: {
      can::VelocityCommand c{};
      switch (can::decode_command(f, c)) {
        case can::DecodeError::kOk: s += "; crc ok"; break;
        case can::DecodeError::kBadCrc:
          ++t.bad;
          s += "; crc BAD (expected " + hex(can::frame_crc8(f.id, f.data), 2) + ")";
          break;
        case can::DecodeError::kBadField:
          ++t.bad;
          s += "; crc ok, BAD field (counter 15 is reserved, modes are 0..3)";
          break;
        default:
          ++t.bad;
          s += "; refused by decode_command";
          break;
      }
      break;
    }
    case MessageType::kFirmwareStatus: {
      can::FirmwareStatus st{};
      if (can::decode_status(f, st) != can::DecodeError::kOk) {
        ++t.bad;
        s += "; BAD state";
      }
      break;
    }
    case MessageType::kRobotMotion: {
      NodeSnapshot& snap = snapshots_[node];
      if (snap.robot_records > 0 || !snap.humans.empty()) s += "; the previous snapshot had no commit";
      snap = NodeSnapshot{};
      note_record(node, type, f.data);
      break;
    }
    case MessageType::kRobotGoal:
    case MessageType::kRobotParams:
    case MessageType::kHumanTrack: note_record(node, type, f.data); break;
    case MessageType::kSnapshotCommit: s += "; " + check_commit(node, f, t); break;
    default: break;
  }
  return s;
}

std::string FrameDecoder::decode(const can::Frame& f) {
  if (f.id & can::kErrFlag) {
    ++tallies_["error"].frames;
    return error_frame_text(f);
  }
  if (f.id & can::kEffFlag) {
    ++tallies_["unknown"].frames;
    return "unknown 29-bit ID " + hex(f.id & 0x1FFFFFFFU, 8) + " (the protocol uses 11-bit IDs); data " + raw_bytes(f);
  }
  if (f.id & can::kRtrFlag) {
    ++tallies_["unknown"].frames;
    return "remote request for ID " + hex(f.id & can::kSffMask, 3) + " (the protocol sends none)";
  }
  const MessageSpec* m = can::find_message(can::type_of(f.id));
  if (m == nullptr) {
    ++tallies_["unknown"].frames;
    return "unknown ID " + hex(f.id & can::kSffMask, 3) + " (type " + hex(can::type_of(f.id), 2) + ", node " +
           std::to_string(can::node_of(f.id)) + "); data " + raw_bytes(f);
  }
  MessageTally& t = tallies_[m->name];
  ++t.frames;
  return decode_known(*m, f, t);
}

DecodeSummary decode_records(const std::vector<sim::CandumpRecord>& records, std::ostream& out,
                             const DecodeOptions& options) {
  DecodeSummary summary;
  FrameDecoder decoder;
  for (const sim::CandumpRecord& r : records) {
    ++summary.frames_read;
    const can::Frame& f = r.frame;
    const bool ours = (f.id & (can::kErrFlag | can::kEffFlag)) == 0;
    if (options.node >= 0 && (f.id & can::kErrFlag) == 0 && (!ours || can::node_of(f.id) != options.node)) continue;
    ++summary.frames_shown;
    char stamp[40];
    std::snprintf(stamp, sizeof stamp, "%lld.%06lld", static_cast<long long>(r.time_us / 1000000),
                  static_cast<long long>(r.time_us % 1000000));
    char id[16];
    if ((f.id & (can::kErrFlag | can::kEffFlag)) != 0) {
      std::snprintf(id, sizeof id, "%08X", static_cast<unsigned>(f.id & 0x3FFFFFFFU));
    } else {
      std::snprintf(id, sizeof id, "%03X", static_cast<unsigned>(f.id & can::kSffMask));
    }
    out << stamp << ' ' << r.interface << ' ' << id << ' ' << decoder.decode(f) << '\n';
  }
  summary.per_message = decoder.tallies();

  out << "\nsummary: " << summary.frames_read << " frames read";
  if (options.node >= 0) out << ", " << summary.frames_shown << " of node " << options.node << " or error frames";
  out << "\n";
  char row[96];
  std::snprintf(row, sizeof row, "  %-16s %8s %6s\n", "message", "frames", "bad");
  out << row;
  auto print_row = [&](const std::string& name) {
    const auto it = summary.per_message.find(name);
    const MessageTally t = it == summary.per_message.end() ? MessageTally{} : it->second;
    std::snprintf(row, sizeof row, "  %-16s %8llu %6llu\n", name.c_str(), static_cast<unsigned long long>(t.frames),
                  static_cast<unsigned long long>(t.bad));
    out << row;
  };
  for (const MessageSpec& m : can::kMessages) print_row(m.name);
  print_row("unknown");
  print_row("error");
  return summary;
}

DecodeSummary decode_log(const std::string& path, std::ostream& out, const DecodeOptions& options) {
  return decode_records(sim::read_candump_log(path), out, options);
}

}  // namespace dsarl::tools
