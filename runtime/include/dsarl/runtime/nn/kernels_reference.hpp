// The reference fixed-point kernels: one row at a time, int64 accumulation,
// the arithmetic spelled out. Every optimized kernel (nn/kernels.hpp) must
// give these integers bit for bit (tests hold them equal on generated
// vectors). All follow qmath.hpp's single rounding rule.
//
// Layout: weights row-major [out][w_stride] (torch's nn.Linear layout); a
// layer may use only the columns [col0, col0 + cols) of a wider matrix, which
// is how a concatenated input ([x_i, mean x] or [self, rest]) is split into
// parts that are computed at different times.
//
// Weight types: int16 (q16) or int8 (q8w16); activations are always int16.
#pragma once

#include <cstdint>

#include "dsarl/runtime/numeric/fixed_q16.hpp"
#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl::q {

// acc[o] += sum_k w[o * w_stride + k] * x[k], k < cols (int64, exact).
template <class W>
void dense_accumulate_ref(const std::int16_t* x, int cols, const W* w, int w_stride, int out, std::int64_t* acc) {
  for (int o = 0; o < out; ++o) {
    const W* row = w + static_cast<std::int64_t>(o) * w_stride;
    std::int64_t sum = 0;
    for (int k = 0; k < cols; ++k) sum += static_cast<std::int64_t>(row[k]) * x[k];
    acc[o] += sum;
  }
}

// y[o] = requantize(acc[o]), then ReLU if asked.
inline void requantize_ref(const std::int64_t* acc, const Multiplier* rq, int n, bool relu, std::int16_t* y) {
  for (int o = 0; o < n; ++o) {
    const std::int16_t v = requantize16(acc[o], rq[o]);
    y[o] = (relu && v < 0) ? std::int16_t{0} : v;
  }
}

// One dense layer on one row: y = act(requantize(bias + W x)).
template <class W>
void dense_ref(const std::int16_t* x, int in, const W* w, const std::int64_t* bias, const Multiplier* rq, int out,
               bool relu, std::int64_t* scratch_acc, std::int16_t* y) {
  for (int o = 0; o < out; ++o) scratch_acc[o] = bias[o];
  dense_accumulate_ref(x, in, w, in, out, scratch_acc);
  requantize_ref(scratch_acc, rq, out, relu, y);
}

// mean[k] = round_div(sum_i rows[i * stride + k], n), n >= 1. The mean has the
// scale of the rows, so it needs no requantization.
inline void mean_rows_ref(const std::int16_t* rows, int n, int width, int stride, std::int16_t* mean) {
  if (n <= 8192) {  // the sum stays below 2^28: 32-bit arithmetic, the same result
    for (int k = 0; k < width; ++k) {
      std::int32_t sum = 0;
      for (int i = 0; i < n; ++i) sum += rows[static_cast<std::int64_t>(i) * stride + k];
      mean[k] = saturate16(round_div_small(sum, n));
    }
    return;
  }
  for (int k = 0; k < width; ++k) {
    std::int64_t sum = 0;
    for (int i = 0; i < n; ++i) sum += rows[static_cast<std::int64_t>(i) * stride + k];
    mean[k] = saturate16(round_div(sum, n));
  }
}

// Softmax over n >= 1 logits (int16, real = logit * scale). `to_q16` maps a
// logit difference to Q16.16 (scale * 2^16). Output: weights in Q15
// (32768 = 1), each round_div(e_i * 2^15, sum e), where e_i = exp(l_i - max)
// in Q16.16 (so e_max = 65536 and the sum is never 0).
inline void softmax_q15_ref(const std::int16_t* logits, int n, Multiplier to_q16, std::int32_t* weights_q15) {
  std::int32_t m = logits[0];
  for (int i = 1; i < n; ++i) m = logits[i] > m ? logits[i] : m;
  std::int64_t sum = 0;
  for (int i = 0; i < n; ++i) {
    const std::int32_t x = saturate32(apply_multiplier(static_cast<std::int64_t>(logits[i]) - m, to_q16));
    const std::int32_t e = exp(Q16::from_raw(x)).raw;
    weights_q15[i] = e;
    sum += e;
  }
  // Every e <= exp(0) = 2^16 (the logits minus their maximum are <= 0 and
  // the multiplier is positive), so e * 2^15 <= 2^31; up to 2^14 logits the
  // sum is below 2^31 too, and the division runs in unsigned 32 bits with the same quotient.
  const bool small = n <= 16384;
  for (int i = 0; i < n; ++i) {
    const std::int64_t scaled = static_cast<std::int64_t>(weights_q15[i]) << 15;
    weights_q15[i] = static_cast<std::int32_t>(
        small ? round_div_unsigned(static_cast<std::uint32_t>(scaled), static_cast<std::uint32_t>(sum))
              : round_div(scaled, sum));
  }
}

// acc[k] = sum_i w_q15[i] * rows[i * stride + k] (int64), k < width.
inline void weighted_sum_ref(const std::int32_t* w_q15, const std::int16_t* rows, int n, int width, int stride,
                             std::int64_t* acc) {
  for (int k = 0; k < width; ++k) {
    std::int64_t sum = 0;
    for (int i = 0; i < n; ++i)
      sum += static_cast<std::int64_t>(w_q15[i]) * rows[static_cast<std::int64_t>(i) * stride + k];
    acc[k] = sum;
  }
}

}  // namespace dsarl::q
