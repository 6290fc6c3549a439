// The data a fixed-point policy is made of, as the codegen emits it: const
// tables (flash) that the engines read, plus the Observation a board
// assembles and the Decision it gets back.
//
// Portable C++17: aggregates of integers and const pointers, no heap.
#pragma once

#include <cstdint>

#include "dsarl/runtime/lookahead/step_rules.hpp"
#include "dsarl/runtime/numeric/fixed_q16.hpp"
#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl::q {

// Limits of the engines' static workspaces. The codegen refuses models
// beyond them, naming the layer.
inline constexpr int kMaxLayerWidth = 256;
inline constexpr int kMaxInputDim = 13 + 16 * 16 * 3;
inline constexpr int kMaxDecisionActions = 96;
inline constexpr int kObservationCapacity = 32;  // humans an Observation can carry

// V and the action values: int32 with kValueFracBits fractional bits (Q8.24,
// range +-128, resolution 6e-8), finer than Q16.16 because neighbouring
// actions' values can differ by less than 1e-5.
inline constexpr int kValueFracBits = 24;

// One dense layer: y = act(requantize(bias + W x)), W row-major [out][in].
// Exactly one of w16 / w8 is set. The last layer of the value head writes
// V in Q8.24 (output_value) instead of int16. Activation formats are per
// channel (folded into the next layer's weights).
struct DenseLayer {
  std::int32_t in;
  std::int32_t out;
  const std::int16_t* w16;
  const std::int8_t* w8;
  const std::int64_t* bias;   // accumulator units
  const Multiplier* requant;  // per output channel
  std::uint8_t relu;
  std::uint8_t output_value;
  std::uint8_t int32_accumulate;  // int8 weights whose accumulator bound fits int32 (proven by the codegen)
#if defined(__AVX2__)
  // w16 again, blocked and split as nn/blocked_weights.hpp's set_blocked_weight does,
  // for the x86 output-stationary kernel; null where the codegen emitted
  // none. Not in other builds: Cortex-M images keep the row-major tables only.
  const std::int16_t* w16_blocked;
#endif
};

struct Mlp {
  const DenseLayer* layers;
  std::int32_t count;
};

enum class NetKind : std::uint8_t { kSarl = 0, kDsarl = 1 };

// SARL / DSARL, CrowdNav's layer names:
//   e_i = mlp1(x_i) (ReLU at the end), p_i = mlp2(e_i),
//   alpha_i = attention([e_i, mean e]) (or attention(e_i) without the global state),
//   DSARL: beta_i = attention2([p_i, mean p]),
//   c = sum softmax(alpha)_i p_i, DSARL d = sum softmax(beta)_i e_i, k = (c + d) / 2,
//   V = mlp3([self, c or k]).
struct Network {
  NetKind kind;
  std::uint8_t with_local_map;
  std::uint8_t with_global_state;
  std::int32_t map_cell_num;
  std::int32_t map_channels;
  Q16 map_cell_size;
  std::int32_t input_dim;              // 13 (+ local map)
  const std::int8_t* input_frac_bits;  // per input feature: its int16 format (Q.frac)
  Mlp mlp1, mlp2, attention, attention2, mlp3;
  Multiplier alpha_to_q16;  // attention logit scale * 2^16
  Multiplier beta_to_q16;
  const Multiplier* crowd_from_p;  // per channel: (Q15 weight x p) accumulator -> mlp3's crowd input
  const Multiplier* crowd_from_e;  // DSARL, per channel: (Q15 weight x e) accumulator -> the same input
};

// The action table in Q16.16: speed i = speed_fraction[i] * v_pref, heading k
// has (heading_cos[k], heading_sin[k]); order as action_space.hpp.
struct ActionTable {
  std::int32_t count;
  std::uint8_t include_stop;
  std::int32_t speed_samples;
  std::int32_t rotation_samples;
  const Q16* speed_fraction;
  const Q16* heading_cos;
  const Q16* heading_sin;
};

struct Policy {
  Network net;
  ActionTable actions;
  Q16 time_step;
  Q16 log_gamma;  // ln(gamma): the discount is exp(dt * v_pref * ln gamma)
  RewardConstants<Q16> reward;
  std::int32_t max_humans;  // humans the network is evaluated on (nearest first when more are seen)
};

// ------------------------------------------------------------ observation

struct ObservedRobot {
  Q16 px, py, vx, vy, radius, gx, gy, v_pref, theta;
};

struct ObservedHuman {
  Q16 px, py, vx, vy, radius;
};

struct Observation {
  ObservedRobot robot;
  std::int32_t human_count;
  ObservedHuman humans[kObservationCapacity];
};

// Valid ranges: outside them the decision is kInvalidObservation. They keep
// every intermediate of the Q16.16 feature math in range (squared distances
// below 2^15).
inline constexpr std::int32_t kMaxAbsPositionM = 50;
inline constexpr std::int32_t kMaxAbsVelocityMs = 10;
inline constexpr std::int32_t kMaxRadiusM = 5;

enum class DecisionStatus : std::uint8_t {
  kOk = 0,                  // action chosen by the lookahead (values[] filled)
  kNoHumans = 1,            // nobody seen: the action ending closest to the goal
  kAtGoal = 2,              // within its radius of the goal: stop, action -1
  kInvalidObservation = 3,  // out-of-range field or count: no action, zero velocity
};

struct Decision {
  DecisionStatus status;
  std::int16_t action;       // index into the action table, -1 for none
  std::int16_t humans_used;  // after the nearest-N rule
  Q16 vx, vy;                // commanded velocity (zero when action is -1)
  std::int32_t value_count;
  std::int32_t values[kMaxDecisionActions];  // R + discount * V per action, Q8.24 (kOk only)
};

}  // namespace dsarl::q
