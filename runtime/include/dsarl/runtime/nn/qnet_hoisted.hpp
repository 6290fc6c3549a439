// The hoisted fixed-point engine that generated code runs. Same integers as
// qnet_reference.hpp (bit-identical, tested), less work:
//  - the local maps' part of mlp1's first layer (bias included) is computed
//    once per decision per human, since the maps do not depend on the action;
//  - the mean terms of the attention inputs ([e_i, mean e], [p_i, mean p])
//    are one product per action instead of one per human;
//  - candidate actions go through the layers in blocks, so every weight row
//    loaded serves block x humans rows (four at a time in the kernel).
// Integer addition is associative, so splitting a layer's dot product into
// parts computed at different times changes nothing in the result.
//
// kHoistMaps = false is the small-RAM form for wide networks on boards: no
// per-human int64 map accumulators; each feature row carries its local map
// and mlp1's first layer runs over all its columns per action (more MACs,
// same integers). A narrow network's accumulators are small, and its
// compact workspace keeps them (kMapAccWidth: mlp1's first width).
#pragma once

#include <cstdint>

#include "dsarl/runtime/lookahead/fixed_lookahead.hpp"
#include "dsarl/runtime/nn/kernels.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"

namespace dsarl::q {

// kWidth: the widest layer, kMapSize: the local map size (>= 1),
// kBlock: candidate actions per pass, kHoistMaps: see above, kEmbedWidth:
// the wider of mlp1's and mlp2's outputs (e and p rows, their mean and the
// crowd sums; at most kWidth, which fits any network), kMapAccWidth: the
// map accumulators' width, at least mlp1's first layer's outputs.
template <int kMaxHumans, int kWidth, int kMapSize, int kBlock = 4, bool kHoistMaps = true, int kEmbedWidth = kWidth,
          int kMapAccWidth = kWidth>
struct HoistedWorkspace {
  static_assert(kEmbedWidth >= 1 && kEmbedWidth <= kWidth, "e and p rows are at most the widest layer");
  static_assert(kMapAccWidth >= 1 && kMapAccWidth <= kWidth, "map accumulators are at most the widest layer");
  static constexpr int kRows = kMaxHumans * kBlock;
  // Feature rows: the 13 action features (14: even, for the pairwise
  // kernel), or the whole network input when the maps are not hoisted.
  static constexpr int kFeatureStride = kHoistMaps ? kJointDim + 1 : (kJointDim + kMapSize + 1) / 2 * 2;
  static constexpr int kMapRows = kHoistMaps ? kMaxHumans : 1;
  static constexpr int kMapWidth = kHoistMaps ? kMapAccWidth : 1;
  DecisionContext<kMaxHumans, kMapSize> ctx;
  std::int64_t map_acc[kMapRows][kMapWidth];  // bias + W_map . map_i (hoisted form only)
  std::int64_t mean_acc[kBlock][kWidth];      // bias + W_mean . mean
  const std::int64_t* init[kRows];
  std::int16_t x[kRows][kFeatureStride];
  std::int16_t buf_a[kRows][kWidth], buf_b[kRows][kWidth];
  std::int16_t e[kRows][kEmbedWidth], p[kRows][kEmbedWidth];
  std::int16_t mean[kEmbedWidth];
  std::int16_t alpha[kRows], beta[kRows];
  std::int16_t head_in[kBlock][kWidth + kSelfDim];
  std::int16_t head_out[kBlock][kWidth];
  std::int32_t weights[kMaxHumans];
  std::int64_t crowd_acc[kEmbedWidth], crowd_acc2[kEmbedWidth];
  Q16 rewards[kMaxDecisionActions];
  std::int32_t v[kMaxDecisionActions];  // V per action, Q8.24
};

// The weight types an instantiation handles: either, chosen per layer at
// run time, or only one, when the generated code knows that all its layers
// have it; then the other type's kernels are not compiled in (a q8w16 image
// links no int16-weight kernels).
enum class WeightTypes : std::uint8_t { kAny, kInt16Only, kInt8Only };

// rows x layer with per-row starting accumulators, dispatching on the weight
// type: columns [col0, col0 + cols) of L, row r's activations for them at
// x + r * x_stride. Widths: the generated code's UnrolledWidths.
template <WeightTypes kTypes = WeightTypes::kAny, class Widths = UnrolledWidths<>>
void layer_rows(const DenseLayer& L, const std::int16_t* x, int x_stride, int rows, int col0, int cols,
                const std::int64_t* const* init, std::int16_t* y, int y_stride) {
  const InputRows in{x, x_stride, rows};
  const Requantization q{init, L.requant, L.relu != 0};
  const OutputRows out{y, y_stride};
  if constexpr (kTypes != WeightTypes::kInt8Only) {
    if (kTypes == WeightTypes::kInt16Only || L.w16 != nullptr) {
#if defined(DSARL_KERNELS_AVX2)
      if (L.w16_blocked != nullptr && col0 % 2 == 0) {
        dense_rows_blocked(in, BlockedWeights{L.w16_blocked, L.in, col0, cols, L.out}, q, out);
        return;
      }
#endif
      dense_rows_opt<std::int16_t, false, Widths>(in, WeightRows<std::int16_t>{L.w16 + col0, L.in, cols, L.out}, q,
                                                  out);
      return;
    }
  }
  if constexpr (kTypes != WeightTypes::kInt16Only) {
    const WeightRows<std::int8_t> w{L.w8 + col0, L.in, cols, L.out};
    if (L.int32_accumulate) {
      dense_rows_opt<std::int8_t, true, Widths>(in, w, q, out);
    } else {
      dense_rows_opt<std::int8_t, false, Widths>(in, w, q, out);
    }
  }
}

// bias + columns [col0, col0 + cols) of L into acc (no requantization).
template <WeightTypes kTypes = WeightTypes::kAny, class Widths = UnrolledWidths<>>
void layer_accumulate_rows(const DenseLayer& L, const std::int16_t* x, int x_stride, int rows, int col0, int cols,
                           std::int64_t* acc, int acc_stride) {
  const InputRows in{x, x_stride, rows};
  const AccumulatorRows a{acc, acc_stride};
  if constexpr (kTypes != WeightTypes::kInt8Only) {
    if (kTypes == WeightTypes::kInt16Only || L.w16 != nullptr) {
#if defined(DSARL_KERNELS_AVX2)
      if (L.w16_blocked != nullptr && col0 % 2 == 0) {
        dense_rows_accumulate_blocked(in, BlockedWeights{L.w16_blocked, L.in, col0, cols, L.out}, L.bias, a);
        return;
      }
#endif
      dense_rows_accumulate_opt<std::int16_t, Widths>(in, WeightRows<std::int16_t>{L.w16 + col0, L.in, cols, L.out},
                                                      L.bias, a);
      return;
    }
  }
  if constexpr (kTypes != WeightTypes::kInt16Only) {
    dense_rows_accumulate_opt<std::int8_t, Widths>(in, WeightRows<std::int8_t>{L.w8 + col0, L.in, cols, L.out}, L.bias,
                                                   a);
  }
}

// The dot product of one row with a one-output layer's weights.
template <WeightTypes kTypes = WeightTypes::kAny>
std::int64_t layer_dot(const DenseLayer& L, const std::int16_t* x) {
  if constexpr (kTypes == WeightTypes::kInt16Only) {
    return dot_pairs(x, L.w16, L.in);
  } else if constexpr (kTypes == WeightTypes::kInt8Only) {
    return dot_pairs(x, L.w8, L.in);
  } else {
    return L.w16 != nullptr ? dot_pairs(x, L.w16, L.in) : dot_pairs(x, L.w8, L.in);
  }
}

// Layers [first, end) of an MLP on `rows` rows. Intermediate results
// ping-pong between s0 and s1 (`in` may be s0); the last layer writes to
// `out`, which must be none of in, s0, s1.
template <WeightTypes kTypes = WeightTypes::kAny, class Widths = UnrolledWidths<>>
void mlp_rows(const Mlp& m, int first, int end, const std::int16_t* in, int in_stride, int rows,
              const std::int64_t** init, std::int16_t* s0, std::int16_t* s1, int scratch_stride, std::int16_t* out,
              int out_stride) {
  const std::int16_t* src = in;
  int src_stride = in_stride;
  for (int l = first; l < end; ++l) {
    const DenseLayer& L = m.layers[l];
    for (int r = 0; r < rows; ++r) init[r] = L.bias;
    const bool last = l == end - 1;
    std::int16_t* dst = last ? out : (src == s0 ? s1 : s0);
    const int dst_stride = last ? out_stride : scratch_stride;
    layer_rows<kTypes, Widths>(L, src, src_stride, rows, 0, L.in, init, dst, dst_stride);
    src = dst;
    src_stride = dst_stride;
  }
}

// One layer-kernel call of decide_hoisted: columns [col0, col0 + cols) of
// a layer whose weight rows are w_stride apart; accumulated: a split
// layer's part computed ahead (no requantization).
struct KernelCall {
  int cols;
  int w_stride;
  int col0;
  bool relu;
  bool accumulated;
};

// f(KernelCall) for every kernel call decide_hoisted makes on net, in either
// workspace form (kHoistMaps true or false): what the codegen turns into the
// UnrolledWidths it emits, so that this list and the calls below stay one.
template <class F>
void for_each_kernel_call(const Network& net, F&& f) {
  auto rest = [&](const Mlp& m, int from) {
    for (int l = from; l < m.count; ++l) f(KernelCall{m.layers[l].in, m.layers[l].in, 0, m.layers[l].relu != 0, false});
  };
  const DenseLayer& first = net.mlp1.layers[0];
  const bool relu0 = first.relu != 0;
  f(KernelCall{kJointDim, first.in, 0, relu0, false});  // the action columns (hoisted maps)
  f(KernelCall{first.in, first.in, 0, relu0, false});   // every column (compact workspace)
  if (first.in > kJointDim) f(KernelCall{first.in - kJointDim, first.in, kJointDim, false, true});  // the maps, ahead
  rest(net.mlp1, 1);
  rest(net.mlp2, 0);
  const int ed = net.mlp1.layers[net.mlp1.count - 1].out;
  const int pd = net.mlp2.layers[net.mlp2.count - 1].out;
  const DenseLayer& att0 = net.attention.layers[0];
  f(KernelCall{ed, att0.in, 0, att0.relu != 0, false});
  if (net.with_global_state) f(KernelCall{ed, att0.in, ed, false, true});  // the mean term, ahead
  rest(net.attention, 1);
  if (net.kind == NetKind::kDsarl) {
    const DenseLayer& bt0 = net.attention2.layers[0];
    f(KernelCall{pd, bt0.in, 0, bt0.relu != 0, false});
    f(KernelCall{pd, bt0.in, pd, false, true});
    rest(net.attention2, 1);
  }
  for (int l = 0; l + 1 < net.mlp3.count; ++l) {  // the last layer is layer_dot's
    const DenseLayer& L = net.mlp3.layers[l];
    f(KernelCall{L.in, L.in, 0, L.relu != 0, false});
  }
}

// kTypes: WeightTypes::kAny unless every layer of p has the one type named.
// Widths: the layer widths to unroll (UnrolledWidths; the codegen emits p's).
template <WeightTypes kTypes = WeightTypes::kAny, class Widths = UnrolledWidths<>, int kMaxHumans, int kWidth,
          int kMapSize, int kBlock, bool kHoistMaps, int kEmbedWidth, int kMapAccWidth>
void decide_hoisted(const Policy& p, const Observation& obs, Decision& out,
                    HoistedWorkspace<kMaxHumans, kWidth, kMapSize, kBlock, kHoistMaps, kEmbedWidth, kMapAccWidth>& ws) {
  using Ws = HoistedWorkspace<kMaxHumans, kWidth, kMapSize, kBlock, kHoistMaps, kEmbedWidth, kMapAccWidth>;
  if (kHoistMaps && p.net.mlp1.layers[0].out > Ws::kMapWidth) {  // a workspace made for another network
    out.status = DecisionStatus::kInvalidObservation;
    out.action = -1;
    out.humans_used = 0;
    out.vx = Q16::from_raw(0);
    out.vy = Q16::from_raw(0);
    out.value_count = 0;
    return;
  }
  if (!begin_decision(p, obs, out, ws.ctx)) return;
  const Network& net = p.net;
  const int n = ws.ctx.n;
  const DenseLayer& first = net.mlp1.layers[0];
  const int map_size = net.input_dim - kJointDim;
  const int ed = net.mlp1.layers[net.mlp1.count - 1].out;
  const int pd = net.mlp2.layers[net.mlp2.count - 1].out;

  if constexpr (kHoistMaps) {
    // Once per decision: bias + the local maps' columns of mlp1's first layer.
    for (int i = 0; i < n; ++i) {
      for (int o = 0; o < first.out; ++o) ws.map_acc[i][o] = first.bias[o];
    }
    if (map_size > 0) {
      layer_accumulate_rows<kTypes, Widths>(first, &ws.ctx.maps[0][0], kMapSize, n, kJointDim, map_size,
                                            &ws.map_acc[0][0], Ws::kMapWidth);
    }
  } else {
    // Once per decision: each human's map into its feature rows, after the
    // 13 columns action_features() rewrites per action.
    for (int b = 0; b < kBlock; ++b) {
      for (int i = 0; i < n; ++i) {
        for (int k = 0; k < map_size; ++k) ws.x[b * n + i][kJointDim + k] = ws.ctx.maps[i][k];
      }
    }
  }

  for (int a0 = 0; a0 < p.actions.count; a0 += kBlock) {
    const int block = (p.actions.count - a0) < kBlock ? (p.actions.count - a0) : kBlock;
    const int rows = block * n;
    for (int b = 0; b < block; ++b) {
      ws.rewards[a0 + b] = action_features(p, ws.ctx, a0 + b, &ws.x[b * n][0], Ws::kFeatureStride);
    }
    // mlp1 layer 0: the 13 action-dependent columns on top of map_acc, or
    // every column on top of the bias.
    for (int r = 0; r < rows; ++r) {
      if constexpr (kHoistMaps) {
        ws.init[r] = ws.map_acc[r % n];
      } else {
        ws.init[r] = first.bias;
      }
    }
    // A one-layer mlp1 writes e directly, at e's width.
    std::int16_t* h = net.mlp1.count == 1 ? &ws.e[0][0] : &ws.buf_a[0][0];
    const int h_stride = net.mlp1.count == 1 ? kEmbedWidth : kWidth;
    layer_rows<kTypes, Widths>(first, &ws.x[0][0], Ws::kFeatureStride, rows, 0, kHoistMaps ? kJointDim : first.in,
                               ws.init, h, h_stride);
    mlp_rows<kTypes, Widths>(net.mlp1, 1, net.mlp1.count, h, kWidth, rows, ws.init, &ws.buf_a[0][0], &ws.buf_b[0][0],
                             kWidth, &ws.e[0][0], kEmbedWidth);
    mlp_rows<kTypes, Widths>(net.mlp2, 0, net.mlp2.count, &ws.e[0][0], kEmbedWidth, rows, ws.init, &ws.buf_a[0][0],
                             &ws.buf_b[0][0], kWidth, &ws.p[0][0], kEmbedWidth);

    // Attention: [e_i, mean e] . W = W_e e_i + (bias + W_mean mean e), the
    // second part once per action.
    const DenseLayer& att0 = net.attention.layers[0];
    for (int b = 0; b < block; ++b) {
      if (net.with_global_state) {
        mean_rows_ref(&ws.e[b * n][0], n, ed, kEmbedWidth, ws.mean);
        layer_accumulate_rows<kTypes, Widths>(att0, ws.mean, kEmbedWidth, 1, ed, ed, ws.mean_acc[b], kWidth);
      } else {
        for (int o = 0; o < att0.out; ++o) ws.mean_acc[b][o] = att0.bias[o];
      }
      for (int i = 0; i < n; ++i) ws.init[b * n + i] = ws.mean_acc[b];
    }
    layer_rows<kTypes, Widths>(att0, &ws.e[0][0], kEmbedWidth, rows, 0, ed, ws.init, &ws.buf_a[0][0], kWidth);
    mlp_rows<kTypes, Widths>(net.attention, 1, net.attention.count, &ws.buf_a[0][0], kWidth, rows, ws.init,
                             &ws.buf_a[0][0], &ws.buf_b[0][0], kWidth, ws.alpha, 1);
    if (net.kind == NetKind::kDsarl) {
      const DenseLayer& bt0 = net.attention2.layers[0];
      for (int b = 0; b < block; ++b) {
        mean_rows_ref(&ws.p[b * n][0], n, pd, kEmbedWidth, ws.mean);
        layer_accumulate_rows<kTypes, Widths>(bt0, ws.mean, kEmbedWidth, 1, pd, pd, ws.mean_acc[b], kWidth);
        for (int i = 0; i < n; ++i) ws.init[b * n + i] = ws.mean_acc[b];
      }
      layer_rows<kTypes, Widths>(bt0, &ws.p[0][0], kEmbedWidth, rows, 0, pd, ws.init, &ws.buf_a[0][0], kWidth);
      mlp_rows<kTypes, Widths>(net.attention2, 1, net.attention2.count, &ws.buf_a[0][0], kWidth, rows, ws.init,
                               &ws.buf_a[0][0], &ws.buf_b[0][0], kWidth, ws.beta, 1);
    }

    // Per action: softmax, weighted sums, the value head's input.
    for (int b = 0; b < block; ++b) {
      softmax_q15_ref(&ws.alpha[b * n], n, net.alpha_to_q16, ws.weights);
      weighted_sum_ref(ws.weights, &ws.p[b * n][0], n, pd, kEmbedWidth, ws.crowd_acc);
      if (net.kind == NetKind::kDsarl) {
        softmax_q15_ref(&ws.beta[b * n], n, net.beta_to_q16, ws.weights);
        weighted_sum_ref(ws.weights, &ws.e[b * n][0], n, ed, kEmbedWidth, ws.crowd_acc2);
      }
      std::int16_t* head = ws.head_in[b];
      for (int k = 0; k < kSelfDim; ++k) head[k] = ws.x[b * n][k];
      for (int k = 0; k < pd; ++k) {
        std::int64_t crowd = apply_multiplier(ws.crowd_acc[k], net.crowd_from_p[k]);
        if (net.kind == NetKind::kDsarl) crowd += apply_multiplier(ws.crowd_acc2[k], net.crowd_from_e[k]);
        head[kSelfDim + k] = saturate16(crowd);
      }
    }
    // mlp3 over the block's rows; its last layer writes V in Q8.24.
    const DenseLayer& head_last = net.mlp3.layers[net.mlp3.count - 1];
    mlp_rows<kTypes, Widths>(net.mlp3, 0, net.mlp3.count - 1, &ws.head_in[0][0], kWidth + kSelfDim, block, ws.init,
                             &ws.buf_a[0][0], &ws.buf_b[0][0], kWidth, &ws.head_out[0][0], kWidth);
    for (int b = 0; b < block; ++b) {
      const std::int16_t* xr = ws.head_out[b];
      const std::int64_t acc = head_last.bias[0] + layer_dot<kTypes>(head_last, xr);
      ws.v[a0 + b] = requantize32(acc, head_last.requant[0]);
    }
  }
  finish_decision(p, ws.ctx, ws.rewards, ws.v, out);
}

}  // namespace dsarl::q
