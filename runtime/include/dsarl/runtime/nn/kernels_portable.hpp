// The portable optimized kernels: what a build without AVX2 or the
// Armv7E-M DSP extension runs, and the pieces every ISA file shares (the
// multiply-high requantization, the pairwise dot products, the multi-row
// loop). Bit-identical with nn/kernels_reference.hpp.
#pragma once

#include <cstdint>

// The one ISA-specific line here: the final saturation of requantize16_act
// by USAT/SSAT where the DSP extension has them (same integers).
#if defined(DSARL_KERNELS_ARM_DSP)
#include <arm_acle.h>
#endif

#include "dsarl/runtime/nn/kernel_args.hpp"
#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl::q {

// act(requantize16(acc, m)), act = ReLU or none, the same integers with a
// 32 x 32 -> 64-bit multiply-high and no 64-bit shift (qmath's form
// multiplies 64 x 32 and shifts 64 bits by a variable amount, ~30
// instructions on a Cortex-M). For 27 <= shift <= 33 the multiplier
// m3 = m << (33 - s) is below 2^21 and
//   round_shift(acc * m, s) = floor((acc * m3 + 2^32) / 2^33)
//                           = (floor(acc * m3 / 2^32) + 1) >> 1.
// With acc = h * 2^32 + l, l taken as a signed word (h = the high word plus
// l's sign bit):
//   floor(acc * m3 / 2^32) = h * m3 + floor(l * m3 / 2^32),
// a signed multiply-high (SMMUL) plus a 32-bit multiply-add, exact modulo
// 2^32 while the result is below 2^31 in magnitude. The high word is first
// clamped to [-1024, 1023] (SSAT #11): accumulators with |acc| < 2^42 are
// unchanged (|result| < 2^31 - 2^16), larger ones become one of the same
// sign still beyond 1023 * 2^32 in magnitude, whose result (at least
// 1023 * 2^13 for a nonzero multiplier, 0 for the zero one) saturates
// exactly as theirs does. Other shifts take requantize16. The generated
// layers' shifts are 22 to 33. The Armv7E-M assembly row kernel
// (nn/kernels_armv7em.hpp) computes exactly this.
template <bool kRelu, bool kShiftInRange = false>
inline std::int16_t requantize16_act(std::int64_t acc, Multiplier m) {
  if (kShiftInRange || static_cast<std::uint32_t>(m.shift - 27) <= 6u) {
    const std::int32_t hi = static_cast<std::int32_t>(acc >> 32);
    const std::uint32_t lo = static_cast<std::uint32_t>(acc);
    const std::int32_t m3 = m.mult << (33 - m.shift);
    const std::uint32_t h = static_cast<std::uint32_t>(hi < -1024 ? -1024 : (hi > 1023 ? 1023 : hi)) + (lo >> 31);
    const std::int64_t low = static_cast<std::int64_t>(static_cast<std::int32_t>(lo)) * m3;
    const std::int32_t v =
        static_cast<std::int32_t>(h * static_cast<std::uint32_t>(m3) +
                                  static_cast<std::uint32_t>(static_cast<std::int32_t>(low >> 32)) + 1u) >>
        1;
#if defined(DSARL_KERNELS_ARM_DSP)
    if constexpr (kRelu) {
      return static_cast<std::int16_t>(__usat(v, 15));  // [0, 32767]
    } else {
      const std::int32_t t = __ssat(v, 16);
      return static_cast<std::int16_t>(t < kActMin ? kActMin : t);
    }
#else
    if constexpr (kRelu) {
      return static_cast<std::int16_t>(v < 0 ? 0 : (v > kActMax ? kActMax : v));
    } else {
      return static_cast<std::int16_t>(v > kActMax ? kActMax : (v < kActMin ? kActMin : v));
    }
#endif
  }
  const std::int16_t v = requantize16(acc, m);
  return (kRelu && v < 0) ? std::int16_t{0} : v;
}

// True when every multiplier's shift is in requantize16_act's fast range.
// Not inlined: once per layer call, and copies unrolled for each constant
// layer width crowd out gcc's inlining elsewhere.
__attribute__((noinline)) inline bool shifts_in_fast_range(const Multiplier* rq, int n) {
  for (int o = 0; o < n; ++o) {
    if (static_cast<std::uint32_t>(rq[o].shift - 27) > 6u) return false;
  }
  return true;
}

// Dot product of int16 activations and weights over `cols` columns,
// pairwise: each pair of products is summed in int32 before widening. That is
// exact because activations and weights are within [-32767, 32767]
// (2 * 32767^2 < 2^31), and it is the shape of a dual MAC (SMLALD, pmaddwd).
template <class W>
inline std::int64_t dot_pairs(const std::int16_t* x, const W* w, int cols) {
  std::int64_t acc = 0;
  int k = 0;
  for (; k + 1 < cols; k += 2) {
    const std::int32_t pair = static_cast<std::int32_t>(x[k]) * w[k] + static_cast<std::int32_t>(x[k + 1]) * w[k + 1];
    acc += pair;
  }
  if (k < cols) acc += static_cast<std::int32_t>(x[k]) * w[k];
  return acc;
}

// int8 weights: products are below 2^22, so a whole row fits an int32 when
// the codegen has proven sum_k |w_k| * 32767 + |bias| < 2^31 for the layer.
inline std::int64_t dot_int32(const std::int16_t* x, const std::int8_t* w, int cols) {
  std::int32_t acc = 0;
  for (int k = 0; k < cols; ++k) acc += static_cast<std::int32_t>(x[k]) * w[k];
  return acc;
}

// Four rows against one weight row: out[r] = x_r . w, the weight row read
// once for all four. Portable version; the ISA ones give the same integers
// (each pair sum is exact in int32, see dot_pairs).
template <class W, bool kInt32Accumulate>
inline void dot4_portable(const std::int16_t* x0, const std::int16_t* x1, const std::int16_t* x2,
                          const std::int16_t* x3, const W* w, int cols, std::int64_t* out) {
  if constexpr (kInt32Accumulate) {
    out[0] = dot_int32(x0, w, cols);
    out[1] = dot_int32(x1, w, cols);
    out[2] = dot_int32(x2, w, cols);
    out[3] = dot_int32(x3, w, cols);
  } else {
    out[0] = dot_pairs(x0, w, cols);
    out[1] = dot_pairs(x1, w, cols);
    out[2] = dot_pairs(x2, w, cols);
    out[3] = dot_pairs(x3, w, cols);
  }
}

namespace portable {
// The dot products of a build with no ISA kernels.
struct Dots {
  template <class W, bool kInt32Accumulate>
  static void dot4(const std::int16_t* const* x, const W* w, int cols, std::int64_t* out) {
    dot4_portable<W, kInt32Accumulate>(x[0], x[1], x[2], x[3], w, cols, out);
  }
  template <class W, bool kInt32Accumulate>
  static std::int64_t dot1(const std::int16_t* x, const W* w, int cols) {
    if constexpr (kInt32Accumulate) {
      return dot_int32(x, w, cols);
    } else {
      return dot_pairs(x, w, cols);
    }
  }
};
}  // namespace portable

// Several rows through one layer with Dots's dot products, four rows per
// pass over each weight row so that a weight row loaded once serves four
// rows (several humans or several candidate actions):
// y[r][o] = act(requantize(init_rows[r][o] + W[o][0..cols) . x[r])).
// Bit-identical to the reference. The multiply-high requantization where
// every shift allows it (q16 layers), else qmath's (int8-weight layers have
// smaller shifts).
// GCC 12 (arm-none-eabi, -O3) reports "iteration N invokes undefined
// behavior" for these loops in constant-propagated clones of paths that
// never run (the int8 branches of a q16 image's layer_rows); the loops are
// bounded by `rows` and `out`.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Waggressive-loop-optimizations"
#endif
template <class Dots, class W, bool kInt32Accumulate>
void dense_rows_loop(const InputRows& in, const WeightRows<W>& wr, const Requantization& q, const OutputRows& y) {
  // Locals, not the structs' fields: the ISA dot products' assembly clobbers
  // memory, which would reload every field after each one.
  const std::int16_t* const x = in.x;
  const int x_stride = in.stride, rows = in.rows;
  const W* const w = wr.w;
  const int w_stride = wr.stride, cols = wr.cols, out = wr.out;
  const std::int64_t* const* const init_rows = q.init_rows;
  const Multiplier* const rq = q.rq;
  const bool relu = q.relu;
  std::int16_t* const y_rows = y.y;
  const int y_stride = y.stride;
  const bool fast = shifts_in_fast_range(rq, out);
  auto store = [&](int r, int o, std::int64_t acc) {
    std::int16_t v;
    if (fast) {
      v = relu ? requantize16_act<true, true>(acc + init_rows[r][o], rq[o])
               : requantize16_act<false, true>(acc + init_rows[r][o], rq[o]);
    } else {
      v = requantize16(acc + init_rows[r][o], rq[o]);
      v = (relu && v < 0) ? std::int16_t{0} : v;
    }
    y_rows[static_cast<std::int64_t>(r) * y_stride + o] = v;
  };
  int r = 0;
  std::int64_t acc[4];
  for (; r + 3 < rows; r += 4) {
    const std::int16_t* x0 = x + static_cast<std::int64_t>(r) * x_stride;
    const std::int16_t* const x4[4] = {x0, x0 + x_stride, x0 + 2 * x_stride, x0 + 3 * x_stride};
    for (int o = 0; o < out; ++o) {
      Dots::template dot4<W, kInt32Accumulate>(x4, w + static_cast<std::int64_t>(o) * w_stride, cols, acc);
      store(r, o, acc[0]);
      store(r + 1, o, acc[1]);
      store(r + 2, o, acc[2]);
      store(r + 3, o, acc[3]);
    }
  }
  for (const std::int16_t* xr = x + static_cast<std::int64_t>(r) * x_stride; r < rows; ++r, xr += x_stride) {
    const W* wo = w;
    for (int o = 0; o < out; ++o, wo += w_stride) store(r, o, Dots::template dot1<W, kInt32Accumulate>(xr, wo, cols));
  }
}

// acc[r][o] = bias[o] + W[o][0..cols) . x[r], no requantization: the part of
// a split layer that is computed ahead (once per decision or per action).
template <class Dots, class W>
void dense_rows_accumulate_loop(const InputRows& in, const WeightRows<W>& wr, const std::int64_t* bias,
                                const AccumulatorRows& acc) {
  const std::int16_t* const x = in.x;  // locals: see dense_rows_loop
  const int x_stride = in.stride, rows = in.rows;
  const W* const w = wr.w;
  const int w_stride = wr.stride, cols = wr.cols, out = wr.out;
  std::int64_t* const acc_rows = acc.acc;
  const int acc_stride = acc.stride;
  for (int r = 0; r < rows; ++r) {
    const std::int16_t* xr = x + static_cast<std::int64_t>(r) * x_stride;
    for (int o = 0; o < out; ++o) {
      acc_rows[static_cast<std::int64_t>(r) * acc_stride + o] =
          bias[o] + Dots::template dot1<W, false>(xr, w + static_cast<std::int64_t>(o) * w_stride, cols);
    }
  }
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

}  // namespace dsarl::q
