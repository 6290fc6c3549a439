// The reference fixed-point engine: the SARL/DSARL value network evaluated
// the straightforward way, one candidate action at a time, one human row at
// a time, every concatenated input built in full and every layer run with
// the reference kernels. No hoisting. It is the bit-exact oracle of the
// generated (hoisted) engine and the "no hoisting" baseline of the benchmark.
#pragma once

#include <cstdint>

#include "dsarl/runtime/lookahead/fixed_lookahead.hpp"
#include "dsarl/runtime/nn/kernels.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"

namespace dsarl::q {

// One layer on one row (int16 output, or Q8.24 for the value head's last).
inline void layer_ref(const DenseLayer& L, const std::int16_t* x, std::int64_t* acc, std::int16_t* y,
                      std::int32_t* y_value) {
  for (int o = 0; o < L.out; ++o) acc[o] = L.bias[o];
  if (L.w16 != nullptr) {
    dense_accumulate_ref(x, L.in, L.w16, L.in, L.out, acc);
  } else {
    dense_accumulate_ref(x, L.in, L.w8, L.in, L.out, acc);
  }
  if (L.output_value) {
    for (int o = 0; o < L.out; ++o) y_value[o] = requantize32(acc[o], L.requant[o]);
  } else {
    requantize_ref(acc, L.requant, L.out, L.relu != 0, y);
  }
}

// An MLP on one row; returns the buffer holding the int16 output (a or b),
// or writes the Q8.24 output of a value head to *value.
inline const std::int16_t* mlp_ref(const Mlp& m, const std::int16_t* x, std::int16_t* a, std::int16_t* b,
                                   std::int64_t* acc, std::int32_t* value) {
  const std::int16_t* in = x;
  for (int l = 0; l < m.count; ++l) {
    std::int16_t* out = (l % 2 == 0) ? a : b;
    layer_ref(m.layers[l], in, acc, out, value);
    in = out;
  }
  return in;
}

template <int kMaxHumans>
struct ReferenceWorkspace {
  DecisionContext<kMaxHumans> ctx;
  std::int16_t x[kMaxHumans][kMaxInputDim];
  std::int16_t e[kMaxHumans][kMaxLayerWidth];
  std::int16_t p[kMaxHumans][kMaxLayerWidth];
  std::int16_t concat[2 * kMaxLayerWidth];
  std::int16_t buf_a[kMaxLayerWidth], buf_b[kMaxLayerWidth];
  std::int16_t mean[kMaxLayerWidth];
  std::int16_t alpha[kMaxHumans], beta[kMaxHumans];
  std::int32_t weights[kMaxHumans];
  std::int64_t acc[kMaxLayerWidth];
  std::int64_t crowd_acc[kMaxLayerWidth];
  std::int64_t crowd_acc2[kMaxLayerWidth];
  Q16 rewards[kMaxDecisionActions];
  std::int32_t v[kMaxDecisionActions];  // V per action, Q8.24
};

// V of one candidate action whose n input rows are in ws.x.
template <int kMaxHumans>
std::int32_t value_reference(const Network& net, int n, ReferenceWorkspace<kMaxHumans>& ws) {
  const int ed = net.mlp1.layers[net.mlp1.count - 1].out;
  const int pd = net.mlp2.layers[net.mlp2.count - 1].out;
  std::int32_t unused = 0;
  for (int i = 0; i < n; ++i) {
    const std::int16_t* e = mlp_ref(net.mlp1, ws.x[i], ws.buf_a, ws.buf_b, ws.acc, &unused);
    for (int k = 0; k < ed; ++k) ws.e[i][k] = e[k];
    const std::int16_t* p = mlp_ref(net.mlp2, ws.e[i], ws.buf_a, ws.buf_b, ws.acc, &unused);
    for (int k = 0; k < pd; ++k) ws.p[i][k] = p[k];
  }
  // Attention scores on [e_i, mean e] (SARL's global state) or e_i.
  mean_rows_ref(&ws.e[0][0], n, ed, kMaxLayerWidth, ws.mean);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < ed; ++k) ws.concat[k] = ws.e[i][k];
    for (int k = 0; net.with_global_state && k < ed; ++k) ws.concat[ed + k] = ws.mean[k];
    ws.alpha[i] = mlp_ref(net.attention, ws.concat, ws.buf_a, ws.buf_b, ws.acc, &unused)[0];
  }
  softmax_q15_ref(ws.alpha, n, net.alpha_to_q16, ws.weights);
  weighted_sum_ref(ws.weights, &ws.p[0][0], n, pd, kMaxLayerWidth, ws.crowd_acc);
  if (net.kind == NetKind::kDsarl) {
    // The robot -> crowd pass: scores on [p_i, mean p], weights on e_i.
    mean_rows_ref(&ws.p[0][0], n, pd, kMaxLayerWidth, ws.mean);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < pd; ++k) ws.concat[k] = ws.p[i][k];
      for (int k = 0; k < pd; ++k) ws.concat[pd + k] = ws.mean[k];
      ws.beta[i] = mlp_ref(net.attention2, ws.concat, ws.buf_a, ws.buf_b, ws.acc, &unused)[0];
    }
    softmax_q15_ref(ws.beta, n, net.beta_to_q16, ws.weights);
    weighted_sum_ref(ws.weights, &ws.e[0][0], n, ed, kMaxLayerWidth, ws.crowd_acc2);
  }
  // mlp3 on [self, c] (SARL) or [self, k = (c + d) / 2] (DSARL, both halves
  // folded into the two multipliers).
  for (int k = 0; k < kSelfDim; ++k) ws.concat[k] = ws.x[0][k];
  for (int k = 0; k < pd; ++k) {
    std::int64_t crowd = apply_multiplier(ws.crowd_acc[k], net.crowd_from_p[k]);
    if (net.kind == NetKind::kDsarl) crowd += apply_multiplier(ws.crowd_acc2[k], net.crowd_from_e[k]);
    ws.concat[kSelfDim + k] = saturate16(crowd);
  }
  std::int32_t value = 0;
  mlp_ref(net.mlp3, ws.concat, ws.buf_a, ws.buf_b, ws.acc, &value);
  return value;
}

// decide() of the reference engine. `ws` is the caller's static workspace.
template <int kMaxHumans>
void decide_reference(const Policy& p, const Observation& obs, Decision& out, ReferenceWorkspace<kMaxHumans>& ws) {
  if (!begin_decision(p, obs, out, ws.ctx)) return;
  const int n = ws.ctx.n;
  const int map_size = p.net.input_dim - kJointDim;
  for (int a = 0; a < p.actions.count; ++a) {
    ws.rewards[a] = action_features(p, ws.ctx, a, &ws.x[0][0], kMaxInputDim);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < map_size; ++k) ws.x[i][kJointDim + k] = ws.ctx.maps[i][k];
    }
    ws.v[a] = value_reference(p.net, n, ws);
  }
  finish_decision(p, ws.ctx, ws.rewards, ws.v, out);
}

}  // namespace dsarl::q
