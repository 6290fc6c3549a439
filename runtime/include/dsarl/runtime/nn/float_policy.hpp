// The data a float32 policy is made of, as `dsarl codegen --precision float`
// emits it: const tables (flash) for boards with a single-precision FPU
// (Cortex-M4F/M7). The board's Observation and Decision are the fixed-point
// engines' (qpolicy.hpp): the CAN frames carry Q16.16, and a firmware can
// swap one kernel for the other behind the same decide() signature.
//
// Portable C++17: aggregates of floats and const pointers, no heap.
#pragma once

#include <cstdint>

#include "dsarl/runtime/lookahead/step_rules.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"

namespace dsarl::f {

// One dense layer: y = act(b + W x). The weights are stored transposed,
// wt[k * out + o] = W[o][k] (torch's nn.Linear is [out][in]), so that the
// engine's inner loop runs over outputs (float_engine.hpp, dense_rows).
struct DenseLayer {
  std::int32_t in;
  std::int32_t out;
  const float* wt;
  const float* b;
  std::uint8_t relu;
};

struct Mlp {
  const DenseLayer* layers;
  std::int32_t count;
};

// SARL / DSARL with CrowdNav's layer names, as q::Network.
struct Network {
  q::NetKind kind;
  std::uint8_t with_local_map;
  std::uint8_t with_global_state;
  std::int32_t map_cell_num;
  std::int32_t map_channels;
  float map_cell_size;
  std::int32_t input_dim;  // 13 (+ local map)
  Mlp mlp1, mlp2, attention, attention2, mlp3;
};

// action_space.hpp's table: speed i = speed_fraction[i] * v_pref, heading k
// has (heading_cos[k], heading_sin[k]).
struct ActionTable {
  std::int32_t count;
  std::uint8_t include_stop;
  std::int32_t speed_samples;
  std::int32_t rotation_samples;
  const float* speed_fraction;
  const float* heading_cos;
  const float* heading_sin;
};

struct Policy {
  Network net;
  ActionTable actions;
  float time_step;
  float gamma;
  RewardConstants<float> reward;
  std::int32_t max_humans;  // nearest first when more are seen
};

}  // namespace dsarl::f
