// Assembles one node's snapshot frames (can_protocol.hpp) into an
// Observation, and refuses anything that is not exactly one whole, ordered,
// CRC-correct, newer snapshot. Each refusal has a reason the firmware counts.
//
// More humans than the capacity: the nearest `Capacity` to the robot are kept
// (squared distance in bus units, exact integers; on a tie the earlier track
// stays), in snapshot order, and the truncation is counted. The CRC still
// covers every record received.
//
// Portable C++17 for the board: no heap, no exceptions, no float.
#pragma once

#include <cstdint>

#include "dsarl/runtime/can/can_protocol.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"

namespace dsarl::can {

enum class RejectReason : std::uint8_t {
  kNone = 0,
  kCrc,         // commit CRC does not match the records received
  kSequence,    // sequence not newer than the last accepted one (replay, duplicate commit)
  kIncomplete,  // commit without a whole snapshot, count mismatch, or a new snapshot before the commit
  kMalformed,   // wrong length, record out of order, too many tracks for the protocol
};

struct AssembledSnapshot {
  q::Observation observation;
  std::uint16_t sequence;
  std::uint16_t timestamp_ms;
  std::int32_t tracks_received;  // humans in the snapshot (before truncation)
};

template <int Capacity = q::kObservationCapacity>
class SnapshotAssembler {
  static_assert(Capacity >= 0 && Capacity <= q::kObservationCapacity, "capacity beyond an Observation");

 public:
  enum class Result : std::uint8_t { kPending, kAccepted, kRejected };

  explicit SnapshotAssembler(std::uint8_t node) : node_(node) {}

  // Feeds one frame addressed to this node's snapshot IDs; other frames are
  // ignored (kPending). kAccepted: snapshot() holds the new snapshot.
  // kRejected: reason() says why; the partial snapshot is discarded.
  Result on_frame(const Frame& f) {
    if ((f.id & (kEffFlag | kRtrFlag | kErrFlag)) != 0 || node_of(f.id) != node_) return Result::kPending;
    switch (static_cast<MessageType>(type_of(f.id))) {
      case MessageType::kRobotMotion: return on_robot(f);
      case MessageType::kRobotGoal: return on_robot_record(f, Stage::kHaveMotion, Stage::kHaveGoal);
      case MessageType::kRobotParams: return on_robot_record(f, Stage::kHaveGoal, Stage::kHaveRobot);
      case MessageType::kHumanTrack: return on_humans(f);
      case MessageType::kSnapshotCommit: return on_commit(f);
      default: return Result::kPending;
    }
  }

  RejectReason reason() const { return reason_; }
  const AssembledSnapshot& snapshot() const { return out_; }
  bool has_accepted() const { return have_last_; }
  std::uint16_t last_sequence() const { return last_sequence_; }
  // Humans dropped by the nearest-N rule in the last accepted snapshot.
  std::int32_t truncated_tracks() const { return truncated_; }

  // Forget the sequence history (after a firmware reset).
  void reset_history() {
    have_last_ = false;
    stage_ = Stage::kIdle;
  }

 private:
  enum class Stage : std::uint8_t { kIdle, kHaveMotion, kHaveGoal, kHaveRobot, kBroken };

  Result reject(RejectReason r) {
    stage_ = Stage::kIdle;
    reason_ = r;
    return Result::kRejected;
  }

  void start(const std::uint8_t* motion8) {
    crc_ = SnapshotCrc{};
    crc_.add_record(motion8);
    motion_ = unpack_robot_motion(motion8);
    tracks_ = 0;
    kept_ = 0;
  }

  Result on_robot(const Frame& f) {
    // A new snapshot begins; an unfinished one is lost and counted.
    const bool lost = stage_ != Stage::kIdle && stage_ != Stage::kBroken;  // a broken one was counted already
    if (f.fd) {
      if (f.len != 24) return reject(RejectReason::kMalformed);
      start(f.data);
      goal_ = unpack_robot_goal(f.data + 8);
      params_ = unpack_robot_params(f.data + 16);
      crc_.add_record(f.data + 8);
      crc_.add_record(f.data + 16);
      stage_ = Stage::kHaveRobot;
    } else {
      if (f.len != 8) return reject(RejectReason::kMalformed);
      start(f.data);
      stage_ = Stage::kHaveMotion;
    }
    if (lost) {
      reason_ = RejectReason::kIncomplete;
      return Result::kRejected;
    }
    return Result::kPending;
  }

  Result on_robot_record(const Frame& f, Stage expected, Stage next) {
    if (stage_ == Stage::kBroken) return Result::kPending;  // already refused; wait for the next snapshot
    if (stage_ != expected || f.fd || f.len != 8) return broken(RejectReason::kMalformed);
    if (next == Stage::kHaveGoal) {
      goal_ = unpack_robot_goal(f.data);
    } else {
      params_ = unpack_robot_params(f.data);
    }
    crc_.add_record(f.data);
    stage_ = next;
    return Result::kPending;
  }

  Result on_humans(const Frame& f) {
    if (stage_ == Stage::kBroken) return Result::kPending;
    if (stage_ != Stage::kHaveRobot) return broken(RejectReason::kMalformed);
    int records = 1;
    if (f.fd) {
      // FD: 8 records to a frame, zero padding up to a valid FD length; the
      // commit's count says how many records the last frame holds.
      if (f.len < 8 || f.len > kFdMaxLen) return broken(RejectReason::kMalformed);
      records = f.len / 8;
    } else if (f.len != 8) {
      return broken(RejectReason::kMalformed);
    }
    for (int i = 8 * records; i < f.len; ++i) {
      if (f.data[i] != 0) return broken(RejectReason::kMalformed);  // partial slot must be padding
    }
    for (int r = 0; r < records; ++r) {
      if (tracks_ >= kMaxSnapshotHumans) return broken(RejectReason::kMalformed);
      for (int i = 0; i < 8; ++i) raw_tail_[tracks_][i] = f.data[8 * r + i];
      ++tracks_;
    }
    return Result::kPending;
  }

  Result broken(RejectReason r) {
    stage_ = Stage::kBroken;
    reason_ = r;
    return Result::kRejected;
  }

  Result on_commit(const Frame& f) {
    if (stage_ == Stage::kBroken) {
      stage_ = Stage::kIdle;
      return Result::kPending;  // refused when it broke; counted once
    }
    if (f.len != 8) return reject(RejectReason::kMalformed);
    if (stage_ != Stage::kHaveRobot) return reject(RejectReason::kIncomplete);
    const SnapshotCommit c = unpack_snapshot_commit(f.data);
    // FD padding: the last frame may carry up to 7 zero slots beyond the count.
    const int padding = tracks_ - c.human_count;
    const bool fd_padding_ok = f.fd && padding > 0 && padding < 8;
    if (c.human_count != tracks_ && !fd_padding_ok) return reject(RejectReason::kIncomplete);
    if (fd_padding_ok) {
      for (int t = c.human_count; t < tracks_; ++t) {
        for (int i = 0; i < 8; ++i) {
          if (raw_tail_[t][i] != 0) return reject(RejectReason::kMalformed);
        }
      }
    }
    const int count = c.human_count;
    SnapshotCrc crc = crc_;
    for (int t = 0; t < count; ++t) crc.add_record(raw_tail_[t]);
    if (crc.finish(f.data) != c.crc) return reject(RejectReason::kCrc);
    if (have_last_ && !newer(c.sequence, last_sequence_)) return reject(RejectReason::kSequence);

    // Accepted: keep the nearest Capacity tracks, in snapshot order.
    keep_nearest(count);
    out_.observation.robot = to_observed_robot(motion_, goal_, params_);
    out_.observation.human_count = kept_;
    for (int k = 0; k < kept_; ++k)
      out_.observation.humans[k] = to_observed_human(unpack_human_track(raw_tail_[kept_index_[k]]));
    out_.sequence = c.sequence;
    out_.timestamp_ms = c.timestamp_ms;
    out_.tracks_received = count;
    truncated_ = count - kept_;
    last_sequence_ = c.sequence;
    have_last_ = true;
    stage_ = Stage::kIdle;
    reason_ = RejectReason::kNone;
    return Result::kAccepted;
  }

  // Sequence arithmetic mod 2^16: newer means 1..32767 ahead.
  static constexpr bool newer(std::uint16_t s, std::uint16_t last) {
    const auto d = static_cast<std::uint16_t>(s - last);
    return d != 0 && d < 0x8000U;
  }

  std::int64_t distance2(int t) const {
    const HumanTrackRecord h = unpack_human_track(raw_tail_[t]);
    const std::int64_t dx = std::int64_t{h.px} - motion_.px;
    const std::int64_t dy = std::int64_t{h.py} - motion_.py;
    return dx * dx + dy * dy;
  }

  void keep_nearest(int count) {
    kept_ = 0;
    for (int t = 0; t < count; ++t) {
      if (kept_ < Capacity) {
        kept_index_[kept_++] = t;
        continue;
      }
      if (Capacity == 0) break;
      // Replace the farthest kept track (the latest among equals) if t is nearer.
      int far = 0;
      for (int k = 1; k < kept_; ++k) {
        if (distance2(kept_index_[k]) >= distance2(kept_index_[far])) far = k;
      }
      if (distance2(t) < distance2(kept_index_[far])) {
        for (int k = far; k + 1 < kept_; ++k) kept_index_[k] = kept_index_[k + 1];
        kept_index_[kept_ - 1] = t;  // t is the latest index: order stays ascending
      }
    }
  }

  std::uint8_t node_;
  Stage stage_ = Stage::kIdle;
  RejectReason reason_ = RejectReason::kNone;
  SnapshotCrc crc_{};
  RobotMotionRecord motion_{};
  RobotGoalRecord goal_{};
  RobotParamsRecord params_{};
  int tracks_ = 0;
  int kept_ = 0;
  int kept_index_[Capacity > 0 ? Capacity : 1] = {};
  std::uint8_t raw_tail_[kMaxSnapshotHumans][8] = {};  // every record, for the CRC and truncation
  bool have_last_ = false;
  std::uint16_t last_sequence_ = 0;
  std::int32_t truncated_ = 0;
  AssembledSnapshot out_{};
};

}  // namespace dsarl::can
