// The robot's discrete action space: speeds x headings, holonomic (CrowdNav's
// build_action_space). One table serves training, evaluation, the float
// reference and the fixed-point kernels; its count and order are part of
// every model's metadata.
//
// Order: with the stop action, index 0 is (0, 0); then heading-major,
// speed-minor: index = stop + heading * speed_samples + speed. The DSARL paper
// uses 80 actions (5 speeds x 16 headings, no stop); CrowdNav uses 81.
#pragma once

#include <cmath>
#include <cstdint>

namespace dsarl {

inline constexpr int kMaxSpeedSamples = 16;
inline constexpr int kMaxRotationSamples = 64;
inline constexpr int kMaxActions = kMaxSpeedSamples * kMaxRotationSamples + 1;

struct ActionSpaceSpec {
  int speed_samples = 5;
  int rotation_samples = 16;
  bool include_stop = false;  // CrowdNav's extra zero action at index 0

  int count() const { return speed_samples * rotation_samples + (include_stop ? 1 : 0); }
  bool valid() const {
    return speed_samples >= 1 && speed_samples <= kMaxSpeedSamples && rotation_samples >= 1 &&
           rotation_samples <= kMaxRotationSamples;
  }
};

struct ActionVelocity {
  double vx = 0.0;
  double vy = 0.0;
};

// Speed i of n, exponentially spaced in (0, v_pref]: (e^((i+1)/n) - 1) / (e - 1) * v_pref.
inline double action_speed(int i, int n, double v_pref) {
  return (std::exp(static_cast<double>(i + 1) / n) - 1.0) / (std::exp(1.0) - 1.0) * v_pref;
}

// Heading k of m: k * 2 pi / m (numpy linspace(0, 2 pi, m, endpoint=False)).
inline double action_heading(int k, int m) { return k * (2.0 * 3.14159265358979323846 / m); }

// Velocity of action `index` (0 <= index < spec.count()).
inline ActionVelocity action_velocity(const ActionSpaceSpec& spec, int index, double v_pref) {
  if (spec.include_stop) {
    if (index == 0) return {0.0, 0.0};
    --index;
  }
  const int heading = index / spec.speed_samples;
  const int speed = index % spec.speed_samples;
  const double v = action_speed(speed, spec.speed_samples, v_pref);
  const double theta = action_heading(heading, spec.rotation_samples);
  return {v * std::cos(theta), v * std::sin(theta)};
}

// Fills out[0..count) with every action's velocity; returns the count.
inline int build_action_table(const ActionSpaceSpec& spec, double v_pref, ActionVelocity* out) {
  const int n = spec.count();
  for (int a = 0; a < n; ++a) out[a] = action_velocity(spec, a, v_pref);
  return n;
}

}  // namespace dsarl
