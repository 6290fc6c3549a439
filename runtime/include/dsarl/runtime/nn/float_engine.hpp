// The float32 one-step lookahead and value network that
// `dsarl codegen --precision float` kernels run, for boards with a
// single-precision FPU. The same decision as the fixed-point engines
// (fixed_lookahead.hpp), in float:
//   validate -> nearest-N humans -> constant-velocity prediction -> local maps
//   -> per action: propagate the robot, rotate() features, reward estimate
//   -> value(a) = R(a) + gamma^(dt * v_pref) * V(a) -> argmax, first max wins.
// The features and the reward are the one definition in features.hpp and
// step_rules.hpp, instantiated with float.
//
// The same structure as the hoisted fixed-point engine: the local maps' part
// of mlp1's first layer once per decision per human, the mean terms of the
// attention inputs once per action. Every dot product sums its terms in
// column order from the bias (or from the hoisted part, which is itself such
// a sum), so the result depends only on the tables and the observation,
// not on the compiler's choice of vector width (-ffp-contract=off keeps
// multiply and add separate; no -ffast-math).
//
// Portable C++17: no heap, no exceptions; float only (no double: soft-float
// on a Cortex-M4F).
#pragma once

#include <cmath>
#include <cstdint>

#include "dsarl/runtime/lookahead/features.hpp"
#include "dsarl/runtime/lookahead/fixed_lookahead.hpp"
#include "dsarl/runtime/lookahead/step_rules.hpp"
#include "dsarl/runtime/nn/float_policy.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"

namespace dsarl::f {

// kWidth: the widest layer (and the widest e / p row), kMapSize: the local
// map size (>= 1).
template <int kMaxHumans, int kWidth, int kMapSize>
struct Workspace {
  int n = 0;
  RobotFeatureState<float> robot{};
  HumanKinematics<float> current[kMaxHumans];  // for the reward (swept at current velocity)
  HumanFeatureState<float> next[kMaxHumans];   // constant-velocity prediction
  float map[kMapSize];
  float map_acc[kMaxHumans][kWidth];  // bias + W_map . map_i
  float mean_acc[kWidth];             // bias + W_mean . mean
  float x[kMaxHumans][kJointDim];
  float buf_a[kMaxHumans][kWidth], buf_b[kMaxHumans][kWidth];
  float e[kMaxHumans][kWidth], p[kMaxHumans][kWidth];
  float mean[kWidth];
  float alpha[kMaxHumans], beta[kMaxHumans], weights[kMaxHumans];
  float head_in[kWidth + kSelfDim];
  float head_a[kWidth], head_b[kWidth];
  float rewards[q::kMaxDecisionActions];
  float values[q::kMaxDecisionActions];
  float discount = 0;
};

inline float to_float(Q16 v) { return static_cast<float>(v.raw) * (1.0f / 65536.0f); }  // exact: |raw| < 2^24

// Round to nearest, saturating: the board's wire formats.
inline Q16 to_q16(float v) {
  const float s = v * 65536.0f;
  if (s != s) return Q16::from_raw(0);
  if (s <= -2147483520.0f) return Q16::min();
  if (s >= 2147483520.0f) return Q16::max();
  return Q16::from_raw(static_cast<std::int32_t>(std::floor(s + 0.5f)));
}

inline std::int32_t to_value_q824(float v) {
  const float s = v * static_cast<float>(1 << q::kValueFracBits);
  if (!(s > -2147483520.0f)) return INT32_MIN;  // NaN reads as the lowest value
  if (s >= 2147483520.0f) return INT32_MAX;
  return static_cast<std::int32_t>(std::floor(s + 0.5f));
}

inline void action_velocity(const ActionTable& t, int index, float v_pref, float& vx, float& vy) {
  q::table_velocity(t, index, v_pref, vx, vy);
}

// y[r][o] = act(init[r][o] + sum_k W[o][col0 + k] x[r][k]), k < cols, each
// sum in column order; init_stride 0 broadcasts one starting row (the bias).
// The weights are stored transposed ([in][out]), so the innermost loop runs
// over outputs: independent sums side by side, which a compiler may put in
// vector lanes without reordering any one of them.
// y must not overlap x or init.
// kBlock outputs from o0 of one row, their sums kept in registers across k
// (several independent chains, so no add waits for the previous one).
template <int kBlock>
inline void dense_block(const float* xr, const float* wt, int out, int o0, int cols, const float* ir, bool relu,
                        float* yr) {
  float acc[kBlock];
  for (int j = 0; j < kBlock; ++j) acc[j] = ir[o0 + j];
  for (int k = 0; k < cols; ++k) {
    const float v = xr[k];
    const float* wk = wt + k * out + o0;
    for (int j = 0; j < kBlock; ++j) acc[j] += wk[j] * v;
  }
  for (int j = 0; j < kBlock; ++j) yr[o0 + j] = relu && acc[j] < 0.0f ? 0.0f : acc[j];
}

// Outputs per pass: as many sums as the core holds in registers (32 on x86's
// 16 AVX registers; 16 on a Cortex-M's 32 single-precision registers, where
// 32 spills: 197 M against 126 M instructions per decision on the M4).
// The result does not depend on it: each output's sum is the same sequence.
#if defined(__ARM_ARCH)
inline constexpr int kWideBlock = 16;
#else
inline constexpr int kWideBlock = 32;
#endif

inline void dense_rows(const float* x, int x_stride, int rows, const DenseLayer& L, int col0, int cols,
                       const float* init, int init_stride, float* y, int y_stride) {
  const int out = L.out;
  const bool relu = L.relu != 0;
  const float* wt = L.wt + col0 * out;
  for (int r = 0; r < rows; ++r) {
    const float* xr = x + r * x_stride;
    const float* ir = init + r * init_stride;
    float* yr = y + r * y_stride;
    int o = 0;
    for (; o + kWideBlock <= out; o += kWideBlock) dense_block<kWideBlock>(xr, wt, out, o, cols, ir, relu, yr);
    for (; o + 8 <= out; o += 8) dense_block<8>(xr, wt, out, o, cols, ir, relu, yr);
    for (; o < out; ++o) dense_block<1>(xr, wt, out, o, cols, ir, relu, yr);
  }
}

// Layers [first, count) of an MLP on `rows` rows (each layer from its
// bias), ping-ponging between s0 and s1; returns the last output.
inline const float* mlp_rows(const Mlp& m, int first, const float* in, int in_stride, int rows, float* s0, float* s1,
                             int stride) {
  const float* src = in;
  int src_stride = in_stride;
  for (int l = first; l < m.count; ++l) {
    float* dst = src == s0 ? s1 : s0;
    dense_rows(src, src_stride, rows, m.layers[l], 0, m.layers[l].in, m.layers[l].b, 0, dst, stride);
    src = dst;
    src_stride = stride;
  }
  return src;
}

// Softmax after subtracting the maximum (never overflows).
inline void stable_softmax(const float* s, int n, float* out) {
  float m = s[0];
  for (int i = 1; i < n; ++i) m = s[i] > m ? s[i] : m;
  float sum = 0.0f;
  for (int i = 0; i < n; ++i) {
    out[i] = std::exp(s[i] - m);
    sum += out[i];
  }
  for (int i = 0; i < n; ++i) out[i] /= sum;
}

// The attention scores of rows[0..n) (width `width`): [row_i, mean] through
// the MLP when `global`, else row_i; the mean part once.
template <int kMaxHumans, int kWidth, int kMapSize>
void attention_scores(const Mlp& m, const float (*rows)[kWidth], int n, int width, bool global,
                      Workspace<kMaxHumans, kWidth, kMapSize>& ws, float* scores) {
  const DenseLayer& L0 = m.layers[0];
  if (global) {
    for (int k = 0; k < width; ++k) ws.mean[k] = 0.0f;
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < width; ++k) ws.mean[k] += rows[i][k];
    }
    for (int k = 0; k < width; ++k) ws.mean[k] /= static_cast<float>(n);
    dense_rows(ws.mean, 0, 1, DenseLayer{L0.in, L0.out, L0.wt, L0.b, 0}, width, width, L0.b, 0, ws.mean_acc, 0);
  } else {
    for (int o = 0; o < L0.out; ++o) ws.mean_acc[o] = L0.b[o];
  }
  dense_rows(&rows[0][0], kWidth, n, L0, 0, width, ws.mean_acc, 0, &ws.buf_a[0][0], kWidth);
  const float* s = mlp_rows(m, 1, &ws.buf_a[0][0], kWidth, n, &ws.buf_b[0][0], &ws.buf_a[0][0], kWidth);
  // Each row's score is the last layer's single output.
  for (int i = 0; i < n; ++i) scores[i] = s[i * kWidth];
}

// The decision: as q::decide_hoisted, in float. Early decisions (invalid
// observation, at the goal, nobody seen) follow fixed_lookahead.hpp's rules.
template <int kMaxHumans, int kWidth, int kMapSize>
void decide(const Policy& p, const q::Observation& obs, q::Decision& out, Workspace<kMaxHumans, kWidth, kMapSize>& ws) {
  out.action = -1;
  out.humans_used = 0;
  out.vx = Q16::from_raw(0);
  out.vy = Q16::from_raw(0);
  out.value_count = 0;
  const Network& net = p.net;
  const int map_size = net.input_dim - kJointDim;
  if (!q::valid_observation(obs) || p.actions.count > q::kMaxDecisionActions || p.max_humans > kMaxHumans ||
      map_size > kMapSize) {
    out.status = q::DecisionStatus::kInvalidObservation;
    return;
  }
  const q::ObservedRobot& o = obs.robot;
  RobotFeatureState<float>& r = ws.robot;
  r = {to_float(o.px), to_float(o.py), to_float(o.vx),     to_float(o.vy),   to_float(o.radius),
       to_float(o.gx), to_float(o.gy), to_float(o.v_pref), to_float(o.theta)};
  const float gdx = r.px - r.gx;
  const float gdy = r.py - r.gy;
  if (std::sqrt(gdx * gdx + gdy * gdy) < r.radius) {  // Policy.reach_destination
    out.status = q::DecisionStatus::kAtGoal;
    return;
  }
  const float dt = p.time_step;
  if (obs.human_count == 0) {
    const int best = q::action_closest_to_goal(p.actions, r.px, r.py, r.gx, r.gy, r.v_pref, dt, INFINITY);
    float vx, vy;
    action_velocity(p.actions, best, r.v_pref, vx, vy);
    out.status = q::DecisionStatus::kNoHumans;
    out.action = static_cast<std::int16_t>(best);
    out.vx = to_q16(vx);
    out.vy = to_q16(vy);
    return;
  }

  // Nearest-N rule (fixed_lookahead.hpp): the max_humans nearest, lower
  // index on ties, kept in observation order.
  int chosen[q::kObservationCapacity];
  int n = 0;
  if (obs.human_count <= p.max_humans) {
    for (int i = 0; i < obs.human_count; ++i) chosen[n++] = i;
  } else {
    float d2[q::kObservationCapacity];
    for (int i = 0; i < obs.human_count; ++i) {
      const float dx = to_float(obs.humans[i].px) - r.px;
      const float dy = to_float(obs.humans[i].py) - r.py;
      d2[i] = dx * dx + dy * dy;
    }
    n = q::nearest_humans(d2, obs.human_count, p.max_humans, chosen);
  }
  ws.n = n;
  for (int k = 0; k < n; ++k) {
    const q::ObservedHuman& h = obs.humans[chosen[k]];
    const float px = to_float(h.px), py = to_float(h.py), vx = to_float(h.vx), vy = to_float(h.vy);
    const float radius = to_float(h.radius);
    ws.current[k] = {px, py, vx, vy, radius};
    ws.next[k] = {px + vx * dt, py + vy * dt, vx, vy, radius};
  }
  out.humans_used = static_cast<std::int16_t>(n);

  // Once per decision: bias + the local maps' columns of mlp1's first layer.
  const DenseLayer& first = net.mlp1.layers[0];
  if (net.with_local_map) {
    const LocalMapGrid<float> grid{net.map_cell_num, net.map_channels, net.map_cell_size};
    for (int i = 0; i < n; ++i) {
      local_map(ws.next, n, i, grid, ws.map);
      dense_rows(ws.map, 0, 1, DenseLayer{first.in, first.out, first.wt, first.b, 0}, kJointDim, map_size, first.b, 0,
                 ws.map_acc[i], 0);
    }
  } else {
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < first.out; ++k) ws.map_acc[i][k] = first.b[k];
    }
  }
  ws.discount = std::pow(p.gamma, dt * r.v_pref);

  const Mlp& m1 = net.mlp1;
  const Mlp& m2 = net.mlp2;
  const int ed = m1.layers[m1.count - 1].out;
  const int pd = m2.layers[m2.count - 1].out;
  for (int a = 0; a < p.actions.count; ++a) {
    float vx, vy;
    action_velocity(p.actions, a, r.v_pref, vx, vy);
    RobotFeatureState<float> next = r;
    next.px = r.px + vx * dt;
    next.py = r.py + vy * dt;
    next.vx = vx;
    next.vy = vy;
    const RobotFrame<float> frame = robot_frame(next);
    float self[kSelfDim];
    rotate_self(next, frame, self);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < kSelfDim; ++k) ws.x[i][k] = self[k];
      rotate_human(next, frame, ws.next[i], &ws.x[i][kSelfDim]);
    }
    ws.rewards[a] =
        evaluate_step(p.reward, r.px, r.py, r.radius, r.gx, r.gy, vx, vy, ws.current, n, dt, false, INFINITY).reward;

    // e = mlp1(x): layer 0 on top of the hoisted map part, the rest from their biases.
    float* h = m1.count == 1 ? &ws.e[0][0] : &ws.buf_a[0][0];
    dense_rows(&ws.x[0][0], kJointDim, n, first, 0, kJointDim, &ws.map_acc[0][0], kWidth, h, kWidth);
    if (m1.count > 1) {
      const float* e = mlp_rows(m1, 1, h, kWidth, n, &ws.buf_b[0][0], &ws.buf_a[0][0], kWidth);
      for (int i = 0; i < n; ++i) {
        for (int k = 0; k < ed; ++k) ws.e[i][k] = e[i * kWidth + k];
      }
    }
    const float* pr = mlp_rows(m2, 0, &ws.e[0][0], kWidth, n, &ws.buf_a[0][0], &ws.buf_b[0][0], kWidth);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < pd; ++k) ws.p[i][k] = pr[i * kWidth + k];
    }

    attention_scores(net.attention, ws.e, n, ed, net.with_global_state != 0, ws, ws.alpha);
    stable_softmax(ws.alpha, n, ws.weights);
    float* crowd = ws.head_in + kSelfDim;
    for (int k = 0; k < pd; ++k) crowd[k] = 0.0f;
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < pd; ++k) crowd[k] += ws.weights[i] * ws.p[i][k];
    }
    if (net.kind == q::NetKind::kDsarl) {
      attention_scores(net.attention2, ws.p, n, pd, true, ws, ws.beta);
      stable_softmax(ws.beta, n, ws.weights);
      for (int k = 0; k < pd; ++k) {
        float d = 0.0f;
        for (int i = 0; i < n; ++i) d += ws.weights[i] * ws.e[i][k];
        crowd[k] = (crowd[k] + d) / 2.0f;
      }
    }
    for (int k = 0; k < kSelfDim; ++k) ws.head_in[k] = self[k];
    ws.values[a] = *mlp_rows(net.mlp3, 0, ws.head_in, 0, 1, ws.head_a, ws.head_b, 0);
  }

  int best = 0;
  float best_value = -INFINITY;
  for (int a = 0; a < p.actions.count; ++a) {
    const float value = ws.rewards[a] + ws.discount * ws.values[a];
    out.values[a] = to_value_q824(value);
    if (value > best_value) {  // strict: the first maximum wins
      best_value = value;
      best = a;
    }
  }
  out.value_count = p.actions.count;
  out.status = q::DecisionStatus::kOk;
  out.action = static_cast<std::int16_t>(best);
  float vx, vy;
  action_velocity(p.actions, best, r.v_pref, vx, vy);
  out.vx = to_q16(vx);
  out.vy = to_q16(vy);
}

}  // namespace dsarl::f
