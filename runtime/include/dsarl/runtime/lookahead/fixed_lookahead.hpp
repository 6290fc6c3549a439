// The fixed-point one-step lookahead around the value network, shared by the
// reference engine and the hoisted (generated) one:
//   validate -> nearest-N humans -> constant-velocity prediction -> local maps
//   -> per action: propagate the robot, rotate() features, reward estimate
//   -> value(a) = R(a) + gamma^(dt * v_pref) * V(a) -> argmax, first max wins.
// The features and the reward are the one definition in features.hpp and
// step_rules.hpp, instantiated with Q16.
#pragma once

#include <cstdint>

#include "dsarl/runtime/lookahead/features.hpp"
#include "dsarl/runtime/lookahead/step_rules.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"
#include "dsarl/runtime/numeric/fixed_q16.hpp"
#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl::q {

// What every engine needs about the decision, computed once.
template <int kMaxHumans, int kMapSize = kMaxInputDim - kJointDim>
struct DecisionContext {
  int n = 0;
  RobotFeatureState<Q16> robot{};
  HumanKinematics<Q16> current[kMaxHumans];  // for the reward (swept at current velocity)
  HumanFeatureState<Q16> next[kMaxHumans];   // constant-velocity prediction
  std::int16_t maps[kMaxHumans][kMapSize];   // quantized local maps of `next` (kMapSize >= 1)
  Q16 discount;
};

inline bool in_range(Q16 v, std::int32_t bound) { return v.raw >= -(bound << 16) && v.raw <= (bound << 16); }

inline bool valid_observation(const Observation& o) {
  const ObservedRobot& r = o.robot;
  if (o.human_count < 0 || o.human_count > kObservationCapacity) return false;
  if (!in_range(r.px, kMaxAbsPositionM) || !in_range(r.py, kMaxAbsPositionM) || !in_range(r.gx, kMaxAbsPositionM) ||
      !in_range(r.gy, kMaxAbsPositionM) || !in_range(r.vx, kMaxAbsVelocityMs) || !in_range(r.vy, kMaxAbsVelocityMs) ||
      !in_range(r.theta, 4)) {
    return false;
  }
  if (r.radius.raw <= 0 || !in_range(r.radius, kMaxRadiusM) || r.v_pref.raw <= 0 ||
      !in_range(r.v_pref, kMaxAbsVelocityMs)) {
    return false;
  }
  for (int i = 0; i < o.human_count; ++i) {
    const ObservedHuman& h = o.humans[i];
    if (!in_range(h.px, kMaxAbsPositionM) || !in_range(h.py, kMaxAbsPositionM) || !in_range(h.vx, kMaxAbsVelocityMs) ||
        !in_range(h.vy, kMaxAbsVelocityMs) || h.radius.raw < 0 || !in_range(h.radius, kMaxRadiusM)) {
      return false;
    }
  }
  return true;
}

// Velocity of action `index` from an engine's action table (q::ActionTable
// in Q16.16, f::ActionTable in float): action_space.hpp's order.
template <class T, class Table>
void table_velocity(const Table& t, int index, T v_pref, T& vx, T& vy) {
  if (t.include_stop) {
    if (index == 0) {
      vx = T(0);
      vy = T(0);
      return;
    }
    --index;
  }
  const int heading = index / t.speed_samples;
  const int speed = index % t.speed_samples;
  const T v = t.speed_fraction[speed] * v_pref;
  vx = v * t.heading_cos[heading];
  vy = v * t.heading_sin[heading];
}

inline void action_velocity_q16(const ActionTable& t, int index, Q16 v_pref, Q16& vx, Q16& vy) {
  table_velocity(t, index, v_pref, vx, vy);
}

// Nobody to value: the action that ends closest to the goal, first on ties
// (`far` exceeds every squared distance).
template <class T, class Table>
int action_closest_to_goal(const Table& t, T px, T py, T gx, T gy, T v_pref, T dt, T far) {
  T best_d2 = far;
  int best = 0;
  for (int a = 0; a < t.count; ++a) {
    T vx, vy;
    table_velocity(t, a, v_pref, vx, vy);
    const T ex = px + vx * dt - gx;
    const T ey = py + vy * dt - gy;
    const T d2 = ex * ex + ey * ey;
    if (d2 < best_d2) {
      best_d2 = d2;
      best = a;
    }
  }
  return best;
}

// The nearest-N rule's ranking, for every engine's number type: the indices
// of the max_humans smallest squared distances d2[0..count) (lower index on
// ties), in observation order. Returns how many (max_humans when count is
// larger).
template <class T>
int nearest_humans(const T* d2, int count, int max_humans, int* chosen) {
  int n = 0;
  for (int i = 0; i < count; ++i) {
    int closer = 0;  // humans ranked before i
    for (int j = 0; j < count; ++j) {
      if (d2[j] < d2[i] || (d2[j] == d2[i] && j < i)) ++closer;
    }
    if (closer < max_humans) chosen[n++] = i;
  }
  return n;
}

// Fills `out` for an early decision and returns false, or prepares `ctx` and
// returns true when the network has to be evaluated.
template <int kMaxHumans, int kMapSize>
bool begin_decision(const Policy& p, const Observation& obs, Decision& out,
                    DecisionContext<kMaxHumans, kMapSize>& ctx) {
  out.action = -1;
  out.humans_used = 0;
  out.vx = Q16::from_raw(0);
  out.vy = Q16::from_raw(0);
  out.value_count = 0;
  if (!valid_observation(obs) || p.actions.count > kMaxDecisionActions || p.max_humans > kMaxHumans ||
      p.net.input_dim - kJointDim > kMapSize) {
    out.status = DecisionStatus::kInvalidObservation;
    return false;
  }
  const ObservedRobot& r = obs.robot;
  ctx.robot = {r.px, r.py, r.vx, r.vy, r.radius, r.gx, r.gy, r.v_pref, r.theta};
  const Q16 gdx = r.px - r.gx;
  const Q16 gdy = r.py - r.gy;
  if (sqrt(gdx * gdx + gdy * gdy) < r.radius) {  // Policy.reach_destination
    out.status = DecisionStatus::kAtGoal;
    return false;
  }
  const Q16 dt = p.time_step;
  if (obs.human_count == 0) {
    const int best = action_closest_to_goal(p.actions, r.px, r.py, r.gx, r.gy, r.v_pref, dt, Q16::from_raw(INT32_MAX));
    out.status = DecisionStatus::kNoHumans;
    out.action = static_cast<std::int16_t>(best);
    action_velocity_q16(p.actions, best, r.v_pref, out.vx, out.vy);
    return false;
  }

  // Nearest-N rule: more humans than the network is built for -> the
  // max_humans nearest (squared distance, lower index on ties), kept in their
  // observation order.
  int chosen[kObservationCapacity];
  int n = 0;
  if (obs.human_count <= p.max_humans) {
    for (int i = 0; i < obs.human_count; ++i) chosen[n++] = i;
  } else {
    Q16 d2[kObservationCapacity];
    for (int i = 0; i < obs.human_count; ++i) {
      const Q16 dx = obs.humans[i].px - r.px;
      const Q16 dy = obs.humans[i].py - r.py;
      d2[i] = dx * dx + dy * dy;
    }
    n = nearest_humans(d2, obs.human_count, p.max_humans, chosen);
  }
  ctx.n = n;
  for (int k = 0; k < n; ++k) {
    const ObservedHuman& h = obs.humans[chosen[k]];
    ctx.current[k] = {h.px, h.py, h.vx, h.vy, h.radius};
    ctx.next[k] = {h.px + h.vx * dt, h.py + h.vy * dt, h.vx, h.vy, h.radius};
  }
  out.humans_used = static_cast<std::int16_t>(n);

  // Local maps of the predicted humans: action-independent, once per decision.
  const Network& net = p.net;
  if (net.with_local_map) {
    const LocalMapGrid<Q16> grid{net.map_cell_num, net.map_channels, net.map_cell_size};
    const int size = grid.size();
    Q16 map[kMapSize];
    for (int i = 0; i < n; ++i) {
      local_map(ctx.next, n, i, grid, map);
      for (int k = 0; k < size; ++k) ctx.maps[i][k] = q16_to_input(map[k].raw, net.input_frac_bits[kJointDim + k]);
    }
  }
  ctx.discount = exp(dt * r.v_pref * p.log_gamma);
  return true;
}

// The robot after action a, the 13 features of each human as int16 network
// inputs (rows[i * stride + k], k < 13), and the reward estimate of a.
template <int kMaxHumans, int kMapSize>
Q16 action_features(const Policy& p, const DecisionContext<kMaxHumans, kMapSize>& ctx, int a, std::int16_t* rows,
                    int stride) {
  const RobotFeatureState<Q16>& r = ctx.robot;
  const Q16 dt = p.time_step;
  Q16 vx, vy;
  action_velocity_q16(p.actions, a, r.v_pref, vx, vy);
  RobotFeatureState<Q16> next = r;
  next.px = r.px + vx * dt;
  next.py = r.py + vy * dt;
  next.vx = vx;
  next.vy = vy;
  const RobotFrame<Q16> frame = robot_frame(next);
  Q16 self[kSelfDim];
  rotate_self(next, frame, self);
  std::int16_t self_q[kSelfDim];
  for (int k = 0; k < kSelfDim; ++k) self_q[k] = q16_to_input(self[k].raw, p.net.input_frac_bits[k]);
  for (int i = 0; i < ctx.n; ++i) {
    Q16 human[kHumanDim];
    rotate_human(next, frame, ctx.next[i], human);
    std::int16_t* row = rows + static_cast<std::int64_t>(i) * stride;
    for (int k = 0; k < kSelfDim; ++k) row[k] = self_q[k];
    for (int k = 0; k < kHumanDim; ++k) {
      row[kSelfDim + k] = q16_to_input(human[k].raw, p.net.input_frac_bits[kSelfDim + k]);
    }
  }
  const StepVerdict<Q16> v = evaluate_step(p.reward, r.px, r.py, r.radius, r.gx, r.gy, vx, vy, ctx.current, ctx.n, dt,
                                           false, Q16::from_raw(INT32_MAX));
  return v.reward;
}

// value(a) = R(a) + discount * V(a) in Q8.24 (V in Q8.24, R and the
// discount in Q16.16); argmax with the first maximum winning.
template <int kMaxHumans, int kMapSize>
void finish_decision(const Policy& p, const DecisionContext<kMaxHumans, kMapSize>& ctx, const Q16* rewards,
                     const std::int32_t* v, Decision& out) {
  int best = 0;
  for (int a = 0; a < p.actions.count; ++a) {
    const std::int64_t r = static_cast<std::int64_t>(rewards[a].raw) * (1 << (kValueFracBits - 16));
    out.values[a] = saturate32(r + round_shift(static_cast<std::int64_t>(ctx.discount.raw) * v[a], 16));
    if (out.values[a] > out.values[best]) best = a;  // strict: the first maximum wins
  }
  out.value_count = p.actions.count;
  out.status = DecisionStatus::kOk;
  out.action = static_cast<std::int16_t>(best);
  action_velocity_q16(p.actions, best, ctx.robot.v_pref, out.vx, out.vy);
}

}  // namespace dsarl::q
