// Recorded observations packed as int32 words for an image's flash:
// per observation the human count, the robot's 9 Q16.16 fields, then 5 per
// human (px, py, vx, vy, radius). Only the humans present take space.
#pragma once

#include <cstdint>
#include <initializer_list>

#include "dsarl/runtime/qpolicy.hpp"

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

// What a bundle source defines (observations_<model>.cpp).
struct ObservationBundle {
  const std::int32_t* words;
  int word_count;
  int observation_count;
};

}  // namespace dsarl_target
