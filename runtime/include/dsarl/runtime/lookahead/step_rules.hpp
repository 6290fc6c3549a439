// The one definition of how a step ends and what it earns: CrowdNav's step()
// rules (crowd_sim.py) and the two reward functions. The world uses it with
// double; the lookahead (float, and Q16 fixed point with RewardConstants
// built ahead of time) estimates the reward of each candidate action with the
// same code, so they cannot drift apart.
//
// Portable C++17: no heap, no exceptions, no iostream.
#pragma once

#include <cmath>
#include <cstdint>

#include "dsarl/runtime/numeric/fixed_q16.hpp"
#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl {

enum class StepOutcome : std::uint8_t {
  kNothing = 0,    // episode goes on, reward 0
  kDanger = 1,     // episode goes on, discomfort penalty
  kTimeout = 2,    // done, reward 0
  kCollision = 3,  // done, collision penalty
  kReachGoal = 4,  // done, success reward
};

inline bool is_terminal(StepOutcome o) {
  return o == StepOutcome::kTimeout || o == StepOutcome::kCollision || o == StepOutcome::kReachGoal;
}

enum class RewardKind : std::uint8_t {
  kCrowdNav = 0,  // discomfort (dmin - d_c) * factor * dt  (CrowdNav env.config)
  kPaper = 1,     // DSARL paper eq. (2): discomfort -0.01 + dmin / 20
};

struct RewardParams {
  RewardKind kind = RewardKind::kCrowdNav;
  double success_reward = 1.0;
  double collision_penalty = -0.25;
  double discomfort_dist = 0.2;
  double discomfort_penalty_factor = 0.5;  // used by kCrowdNav only
};

// RewardParams in the number type. Built once by reward_constants<T>() on the
// host or at compile time, so that the step rules never convert a double at
// run time (for fixed point that would be soft-float on the board).
template <class T>
struct RewardConstants {
  RewardKind kind;
  T success_reward;
  T collision_penalty;
  T discomfort_dist;
  T discomfort_penalty_factor;
};

template <class T>
constexpr RewardConstants<T> reward_constants(const RewardParams& p) {
  return {p.kind, T(p.success_reward), T(p.collision_penalty), T(p.discomfort_dist), T(p.discomfort_penalty_factor)};
}

// Distance from point (x3, y3) to segment (x1, y1)-(x2, y2): CrowdNav's
// utils.point_to_segment_dist, same operation order.
template <class T>
T point_to_segment_dist(T x1, T y1, T x2, T y2, T x3, T y3) {
  using std::sqrt;
  const T px = x2 - x1;
  const T py = y2 - y1;
  if (px == T(0) && py == T(0)) {
    const T dx = x3 - x1;
    const T dy = y3 - y1;
    return sqrt(dx * dx + dy * dy);
  }
  T u = ((x3 - x1) * px + (y3 - y1) * py) / (px * px + py * py);
  if (u > T(1)) {
    u = T(1);
  } else if (u < T(0)) {
    u = T(0);
  }
  const T x = x1 + u * px;
  const T y = y1 + u * py;
  const T dx = x - x3;
  const T dy = y - y3;
  return sqrt(dx * dx + dy * dy);
}

// Q16.16: the same closest point, in exact integer arithmetic. The generic
// version rounds the dot product and len^2 to Q16 before dividing; over a
// swept segment a few cm long (len^2 near 160 raw) u is then about 1% off,
// and the closest point moved by 13 raw in test case 335 (dsarl compare),
// enough to turn the float estimate's collision into a discomfort. Here the
// dot product and len^2 are exact (Q32, int64), u is Q30, and the distance is
// one rounding of the exact sum of squares: within 1.25 raw of the exact
// distance between the Q16 points (tests/unit/fixed_q16_test.cpp).
template <>
inline Q16 point_to_segment_dist<Q16>(Q16 x1, Q16 y1, Q16 x2, Q16 y2, Q16 x3, Q16 y3) {
  // Differences saturate at +-2^29 raw (8192 m, far beyond any valid
  // observation), so that every product and sum below fits its type.
  constexpr std::int64_t kLimit = std::int64_t{1} << 29;
  const auto diff = [](Q16 a, Q16 b) {
    const std::int64_t d = std::int64_t{a.raw} - b.raw;
    return d > kLimit ? kLimit : (d < -kLimit ? -kLimit : d);
  };
  const std::int64_t px = diff(x2, x1);
  const std::int64_t py = diff(y2, y1);
  const std::int64_t wx = diff(x3, x1);
  const std::int64_t wy = diff(y3, y1);
  const std::int64_t dot = wx * px + wy * py;   // Q32, |dot| <= 2^59
  const std::int64_t len2 = px * px + py * py;  // Q32, <= 2^59
  std::int64_t dx = 0;                          // closest point minus (x3, y3), Q16 raw, |dx| <= 2^30
  std::int64_t dy = 0;
  if (len2 == 0 || dot <= 0) {  // degenerate segment, or u clamped to 0
    dx = -wx;
    dy = -wy;
  } else if (dot >= len2) {  // u clamped to 1
    dx = diff(x2, x3);
    dy = diff(y2, y3);
  } else {
    // u = dot / len2 in (0, 1) as Q30. Halving both until len2 < 2^31 keeps
    // u to about 2^-30 and lets (dot << 30) and round_div's 2a + b fit int64.
    std::int64_t num = dot;
    std::int64_t den = len2;
    while (den >= (std::int64_t{1} << 31)) {
      num >>= 1;
      den >>= 1;
    }
    const std::int64_t u30 = q::round_div(num << 30, den);  // <= 2^30
    dx = q::round_shift(u30 * px, 30) - wx;
    dy = q::round_shift(u30 * py, 30) - wy;
  }
  const std::uint64_t dist2 = static_cast<std::uint64_t>(dx * dx) + static_cast<std::uint64_t>(dy * dy);
  return Q16::from_raw(static_cast<std::int32_t>(q16_detail::isqrt_rounded(dist2)));
}

// Minimum boundary separation between the robot and one human over the next
// step, on the swept segment: the human moves at its *current* velocity, the
// robot at the commanded one (crowd_sim.py step(), holonomic).
template <class T>
T swept_separation(T robot_px, T robot_py, T robot_radius, T cmd_vx, T cmd_vy, T human_px, T human_py, T human_vx,
                   T human_vy, T human_radius, T dt) {
  const T px = human_px - robot_px;
  const T py = human_py - robot_py;
  const T vx = human_vx - cmd_vx;
  const T vy = human_vy - cmd_vy;
  const T ex = px + vx * dt;
  const T ey = py + vy * dt;
  return point_to_segment_dist(px, py, ex, ey, T(0), T(0)) - human_radius - robot_radius;
}

template <class T>
struct StepVerdict {
  StepOutcome outcome = StepOutcome::kNothing;
  T reward = T(0);
  // Smallest boundary separation over the humans scanned (CrowdNav stops at the
  // first collision, whose negative separation is reported); `no_humans_dmin`
  // when there is no human.
  T dmin = T(0);
};

// Discomfort reward for separation dmin < discomfort_dist.
template <class T>
T discomfort_reward(const RewardConstants<T>& c, T dmin, T dt) {
  if (c.kind == RewardKind::kPaper) {
    constexpr T kOffset = T(-0.01);  // constexpr: folded, even for fixed point
    return kOffset + dmin / T(20);
  }
  return (dmin - c.discomfort_dist) * c.discomfort_penalty_factor * dt;
}

template <class T>
T discomfort_reward(const RewardParams& p, T dmin, T dt) {
  return discomfort_reward(reward_constants<T>(p), dmin, dt);
}

// Outcome priority, exactly CrowdNav's: timeout, collision, goal, danger.
// The paper's eq. (2) lists danger before the goal; we keep CrowdNav's order
// for both reward kinds so that both kinds end episodes by the same rules and
// only the discomfort value differs (documented in docs/ARCHITECTURE.md).
template <class T>
StepOutcome classify_step(bool timed_out, bool collision, bool reaching_goal, T dmin, T discomfort_dist) {
  if (timed_out) return StepOutcome::kTimeout;
  if (collision) return StepOutcome::kCollision;
  if (reaching_goal) return StepOutcome::kReachGoal;
  if (dmin < discomfort_dist) return StepOutcome::kDanger;
  return StepOutcome::kNothing;
}

template <class T>
T reward_for(const RewardConstants<T>& c, StepOutcome o, T dmin, T dt) {
  switch (o) {
    case StepOutcome::kCollision: return c.collision_penalty;
    case StepOutcome::kReachGoal: return c.success_reward;
    case StepOutcome::kDanger: return discomfort_reward(c, dmin, dt);
    case StepOutcome::kTimeout:
    case StepOutcome::kNothing: break;
  }
  return T(0);
}

template <class T>
T reward_for(const RewardParams& p, StepOutcome o, T dmin, T dt) {
  return reward_for(reward_constants<T>(p), o, dmin, dt);
}

// Human kinematic snapshot as the step rules need it.
template <class T>
struct HumanKinematics {
  T px, py, vx, vy, radius;
};

// Evaluate one step of CrowdNav's step() without moving anything.
//  - humans: current positions and velocities (swept at current velocity)
//  - timed_out: global_time >= time_limit - 1, decided by the caller
//  - `no_humans_dmin` is what dmin reports when there is no human (CrowdNav: inf)
template <class T>
StepVerdict<T> evaluate_step(const RewardConstants<T>& c, T robot_px, T robot_py, T robot_radius, T goal_x, T goal_y,
                             T cmd_vx, T cmd_vy, const HumanKinematics<T>* humans, int human_count, T dt,
                             bool timed_out, T no_humans_dmin) {
  using std::sqrt;
  StepVerdict<T> v;
  T dmin = no_humans_dmin;
  bool collision = false;
  for (int i = 0; i < human_count; ++i) {
    const HumanKinematics<T>& h = humans[i];
    const T closest =
        swept_separation(robot_px, robot_py, robot_radius, cmd_vx, cmd_vy, h.px, h.py, h.vx, h.vy, h.radius, dt);
    if (closest < T(0)) {
      collision = true;
      dmin = closest;  // report the penetration; CrowdNav stops scanning here too
      break;
    }
    if (closest < dmin) dmin = closest;
  }
  const T ex = robot_px + cmd_vx * dt - goal_x;
  const T ey = robot_py + cmd_vy * dt - goal_y;
  const bool reaching_goal = sqrt(ex * ex + ey * ey) < robot_radius;
  v.outcome = classify_step(timed_out, collision, reaching_goal, dmin, c.discomfort_dist);
  v.reward = reward_for(c, v.outcome, dmin, dt);
  v.dmin = dmin;
  return v;
}

// The same from RewardParams (host: converts the parameters to T here).
template <class T>
StepVerdict<T> evaluate_step(const RewardParams& p, T robot_px, T robot_py, T robot_radius, T goal_x, T goal_y,
                             T cmd_vx, T cmd_vy, const HumanKinematics<T>* humans, int human_count, T dt,
                             bool timed_out, T no_humans_dmin) {
  return evaluate_step(reward_constants<T>(p), robot_px, robot_py, robot_radius, goal_x, goal_y, cmd_vx, cmd_vy, humans,
                       human_count, dt, timed_out, no_humans_dmin);
}

}  // namespace dsarl
