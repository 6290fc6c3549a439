// Recorded inputs packed as int32 words for an image's flash.
// Observations: per observation the human count, the robot's 9 Q16.16
// fields, then 5 per human (px, py, vx, vy, radius). Only the humans present
// take space.
// Snapshots (CAN frames as the plant sends them): per snapshot the receive
// time in ms, the frame count, then per frame its ID, (fd << 8) | len and
// its len payload bytes, four to a word (little-endian), the last word
// zero-padded.
#pragma once

#include <cstdint>
#include <initializer_list>

#include "dsarl/runtime/can/can_protocol.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"

namespace dsarl_target {

inline constexpr int kRobotWords = 9;
inline constexpr int kHumanWords = 5;

// Reads the observation at `words` into `obs`; returns the words it took,
// or 0 for a malformed count.
inline int unpack_observation(const std::int32_t* words, dsarl::q::Observation& obs) {
  const std::int32_t count = words[0];
  if (count < 0 || count > dsarl::q::kObservationCapacity) return 0;
  obs = dsarl::q::Observation{};
  const std::int32_t* w = words + 1;
  dsarl::q::ObservedRobot& r = obs.robot;
  dsarl::Q16* robot_fields[kRobotWords] = {&r.px, &r.py, &r.vx, &r.vy, &r.radius, &r.gx, &r.gy, &r.v_pref, &r.theta};
  for (dsarl::Q16* f : robot_fields) *f = dsarl::Q16::from_raw(*w++);
  obs.human_count = count;
  for (int i = 0; i < count; ++i) {
    dsarl::q::ObservedHuman& h = obs.humans[i];
    dsarl::Q16* human_fields[kHumanWords] = {&h.px, &h.py, &h.vx, &h.vy, &h.radius};
    for (dsarl::Q16* f : human_fields) *f = dsarl::Q16::from_raw(*w++);
  }
  return 1 + kRobotWords + kHumanWords * count;
}

// The inverse, for the host tool that writes a bundle: appends to `out`
// through `push(word)`.
template <class Push>
void pack_observation(const dsarl::q::Observation& obs, Push push) {
  push(obs.human_count);
  const dsarl::q::ObservedRobot& r = obs.robot;
  for (const dsarl::Q16 f : {r.px, r.py, r.vx, r.vy, r.radius, r.gx, r.gy, r.v_pref, r.theta}) push(f.raw);
  for (int i = 0; i < obs.human_count; ++i) {
    const dsarl::q::ObservedHuman& h = obs.humans[i];
    for (const dsarl::Q16 f : {h.px, h.py, h.vx, h.vy, h.radius}) push(f.raw);
  }
}

// One snapshot's frames. Capacity: the classic framing of a full Observation.
struct SnapshotFrames {
  static constexpr int kCapacity = dsarl::q::kObservationCapacity + 4;
  std::uint32_t rx_ms = 0;
  int count = 0;
  dsarl::can::Frame frames[kCapacity];
};

// Reads one frame at `words` (at most `available` words) into `f`; returns
// the words it took, or 0 if malformed.
inline int unpack_frame(const std::int32_t* words, int available, dsarl::can::Frame& f) {
  if (available < 2) return 0;
  f = dsarl::can::Frame{};
  f.id = static_cast<std::uint32_t>(words[0]);
  const std::int32_t shape = words[1];
  f.fd = (shape >> 8) != 0;
  f.len = static_cast<std::uint8_t>(shape & 0xFF);
  const int used = 2 + (f.len + 3) / 4;
  if (f.len > dsarl::can::kFdMaxLen || used > available) return 0;
  for (int b = 0; b < f.len; ++b) {
    f.data[b] = static_cast<std::uint8_t>(static_cast<std::uint32_t>(words[2 + b / 4]) >> (8 * (b % 4)));
  }
  return used;
}

// Reads the snapshot at `words` (at most `available` words) into `out`;
// returns the words it took, or 0 if malformed.
inline int unpack_snapshot(const std::int32_t* words, int available, SnapshotFrames& out) {
  if (available < 2 || words[1] < 0 || words[1] > SnapshotFrames::kCapacity) return 0;
  out.rx_ms = static_cast<std::uint32_t>(words[0]);
  out.count = words[1];
  int used = 2;
  for (int i = 0; i < out.count; ++i) {
    const int n = unpack_frame(words + used, available - used, out.frames[i]);
    if (n == 0) return 0;
    used += n;
  }
  return used;
}

// The inverse, for the host tool.
template <class Push>
void pack_snapshot(std::uint32_t rx_ms, const dsarl::can::Frame* frames, int count, Push push) {
  push(static_cast<std::int32_t>(rx_ms));
  push(count);
  for (int i = 0; i < count; ++i) {
    const dsarl::can::Frame& f = frames[i];
    push(static_cast<std::int32_t>(f.id));
    push((f.fd ? 1 << 8 : 0) | f.len);
    for (int b = 0; b < f.len; b += 4) {
      std::uint32_t w = 0;
      for (int k = 0; k < 4 && b + k < f.len; ++k) w |= static_cast<std::uint32_t>(f.data[b + k]) << (8 * k);
      push(static_cast<std::int32_t>(w));
    }
  }
}

// What a bundle source defines (observations_<model>.cpp).
struct ObservationBundle {
  const std::int32_t* words;
  int word_count;
  int observation_count;
};

}  // namespace dsarl_target
