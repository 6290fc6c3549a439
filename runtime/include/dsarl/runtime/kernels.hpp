// Fixed-point network kernels, flat C-style APIs (CMSIS-NN's shape).
//
// Each kernel has a plain *reference* version (one row at a time, int64
// accumulation, the arithmetic spelled out) and, where it pays, an
// *optimized* version that must give bit-identical outputs (tests hold them
// equal on generated vectors). Both follow qmath.hpp's single rounding rule.
//
// Layout: weights row-major [out][w_stride] (torch's nn.Linear layout); a
// layer may use only the columns [col0, col0 + cols) of a wider matrix, which
// is how a concatenated input ([x_i, mean x] or [self, rest]) is split into
// parts that are computed at different times.
//
// Weight types: int16 (q16) or int8 (q8w16); activations are always int16.
#pragma once

#include <cstdint>

// One optimized path per build, chosen at compile time: AVX2 on x86,
// the Armv7E-M DSP extension (Cortex-M4/M7: SMLALD/SMLAD dual 16-bit MACs),
// else portable C++. DSARL_PORTABLE_KERNELS forces the portable path (the
// host test that keeps it honest).
#if !defined(DSARL_PORTABLE_KERNELS) && defined(__AVX2__)
#define DSARL_KERNELS_AVX2 1
#include <immintrin.h>

#include <cstring>
#include <type_traits>
#elif !defined(DSARL_PORTABLE_KERNELS) && defined(__ARM_FEATURE_DSP)
#define DSARL_KERNELS_ARM_DSP 1
#include <arm_acle.h>

#include <cstring>
#endif

#include "dsarl/runtime/fixed_q16.hpp"
#include "dsarl/runtime/qmath.hpp"

namespace dsarl::q {

// ---------------------------------------------------------------- reference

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
  for (int i = 0; i < n; ++i) {
    weights_q15[i] = static_cast<std::int32_t>(round_div(static_cast<std::int64_t>(weights_q15[i]) << 15, sum));
  }
}

// acc[k] = sum_i w_q15[i] * rows[i * stride + k] (int64), k < width.
inline void weighted_sum_ref(const std::int32_t* w_q15, const std::int16_t* rows, int n, int width, int stride,
                             std::int64_t* acc) {
  for (int k = 0; k < width; ++k) {
    std::int64_t sum = 0;
    for (int i = 0; i < n; ++i) sum += static_cast<std::int64_t>(w_q15[i]) * rows[static_cast<std::int64_t>(i) * stride + k];
    acc[k] = sum;
  }
}

// ------------------------------------------------------- blocked weights

// The weight layout of the x86 output-stationary kernel (dense_rows_blocked
// below), which the codegen emits next to the row-major one for AVX2 builds:
// outputs in blocks of kBlockOutputs, each block column pair by column pair,
// one pair as 8 outputs x 2 columns (16 int16, one AVX2 vector), so that one
// vpmaddwd with a broadcast activation pair gives 8 outputs' pair sums with
// no horizontal sums. Each pair is stored twice, as the halves of the
// exactness argument of dot_rows_exact: hi = w >> 8, then lo = w & 255
// (pre-split: the kernel's loop then needs no registers to split them).
// Entries past the last output or column are 0.
inline constexpr int kBlockOutputs = 8;
inline constexpr int kBlockedPairSize = 2 * 2 * kBlockOutputs;  // int16 per column pair: hi, then lo

constexpr std::int64_t blocked_weight_count(int in, int out) {
  return static_cast<std::int64_t>((out + kBlockOutputs - 1) / kBlockOutputs) * ((in + 1) / 2) * kBlockedPairSize;
}

// Where the hi half of w[o][k] of an `in`-column layer sits in the blocked
// layout; its lo half is 2 * kBlockOutputs further.
constexpr std::int64_t blocked_weight_index(int o, int k, int in) {
  return (static_cast<std::int64_t>(o / kBlockOutputs) * ((in + 1) / 2) + k / 2) * kBlockedPairSize +
         (o % kBlockOutputs) * 2 + k % 2;
}

// Stores weight w[o][k] = v into the blocked table b (both halves).
inline void set_blocked_weight(std::int16_t* b, int o, int k, int in, std::int16_t v) {
  const std::int64_t i = blocked_weight_index(o, k, in);
  b[i] = static_cast<std::int16_t>(v >> 8);
  b[i + 2 * kBlockOutputs] = static_cast<std::int16_t>(v & 255);
}

// ---------------------------------------------------------------- optimized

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
// layers' shifts are 22 to 33. The assembly row kernel below computes
// exactly this.
template <bool kRelu, bool kShiftInRange = false>
inline std::int16_t requantize16_act(std::int64_t acc, Multiplier m) {
  if (kShiftInRange || static_cast<std::uint32_t>(m.shift - 27) <= 6u) {
    const std::int32_t hi = static_cast<std::int32_t>(acc >> 32);
    const std::uint32_t lo = static_cast<std::uint32_t>(acc);
    const std::int32_t m3 = m.mult << (33 - m.shift);
    const std::uint32_t h = static_cast<std::uint32_t>(hi < -1024 ? -1024 : (hi > 1023 ? 1023 : hi)) + (lo >> 31);
    const std::int64_t low = static_cast<std::int64_t>(static_cast<std::int32_t>(lo)) * m3;
    const std::int32_t v = static_cast<std::int32_t>(h * static_cast<std::uint32_t>(m3) +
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
// once for all four. Portable version; the AVX2 one below gives the same
// integers (each pair sum is exact in int32, see dot_pairs).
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

#if defined(DSARL_KERNELS_AVX2)
namespace avx2 {
// 16 weights as int16 lanes (int8 weights sign-extended).
inline __m256i load_weights(const std::int16_t* w) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w)); }
inline __m256i load_weights(const std::int8_t* w) {
  return _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w)));
}
inline std::int64_t sum32(__m256i v) {
  __m128i s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  s = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0x4e));
  s = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0xb1));
  return _mm_cvtsi128_si32(s);
}

// Lanes [0, n) of 16 int16 lanes from p, n even and < 16, the rest 0,
// reading nothing past p + n (rows end anywhere in the workspace).
inline __m256i load_tail(const std::int16_t* p, int n) {
  const __m256i mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(n / 2), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  return _mm256_maskload_epi32(reinterpret_cast<const int*>(p), mask);
}
// The four int32 lane sums of v[0..3], in one vector.
inline __m128i sum32x4(const __m256i* v) {
  const __m256i ab = _mm256_hadd_epi32(_mm256_hadd_epi32(v[0], v[1]), _mm256_hadd_epi32(v[2], v[3]));
  return _mm_add_epi32(_mm256_castsi256_si128(ab), _mm256_extracti128_si256(ab, 1));
}

// Exact int64 dot products of kRows (1 or 4) rows with one weight row, with
// no widening in the inner loop: widening every pmaddwd result to int64
// took three shuffle-port uops and bound the kernel. An int16 weight splits
// as w = 256 * hi + lo, hi = w >> 8 in [-128, 127] and lo = w & 255 in
// [0, 255]; every product x * hi and x * lo is at most 32767 * 255 in
// magnitude, so int32 sums of up to kExactChunk = 256 columns cannot
// overflow (256 * 32767 * 255 < 2^31) and the result is 256 * sum(hi) +
// sum(lo), exactly dot_pairs's integer. int8 weights need no split
// (|x * w| <= 32767 * 128). With int16 weights the last cols % 16 columns
// go through one masked vector step (an odd last column by hand); int8
// weights have no masked load, so their last columns are summed in scalar.
constexpr int kExactChunk = 256;
template <int kRows, class W>
inline void dot_rows_exact(const std::int16_t* const* x, const W* w, int cols, std::int64_t* out) {
  static_assert(kRows == 1 || kRows == 4, "one row, or four sharing the weight row");
  constexpr bool kSplit = sizeof(W) == 2;
  const int even = kSplit ? cols & ~1 : cols & ~15;  // the columns the vector steps take
  std::int64_t total[kRows] = {};
  __m256i total4 = _mm256_setzero_si256();  // kRows == 4: the four int64 totals
  for (int c0 = 0; c0 < even; c0 += kExactChunk) {
    const int c1 = even - c0 < kExactChunk ? even : c0 + kExactChunk;
    __m256i hi[kRows], lo[kRows];
    for (int r = 0; r < kRows; ++r) hi[r] = lo[r] = _mm256_setzero_si256();
    auto step = [&](__m256i wv, auto load_x) {
      if constexpr (kSplit) {
        const __m256i wh = _mm256_srai_epi16(wv, 8);
        const __m256i wl = _mm256_and_si256(wv, _mm256_set1_epi16(0xFF));
        for (int r = 0; r < kRows; ++r) {
          const __m256i xv = load_x(r);
          hi[r] = _mm256_add_epi32(hi[r], _mm256_madd_epi16(xv, wh));
          lo[r] = _mm256_add_epi32(lo[r], _mm256_madd_epi16(xv, wl));
        }
      } else {
        for (int r = 0; r < kRows; ++r) lo[r] = _mm256_add_epi32(lo[r], _mm256_madd_epi16(load_x(r), wv));
      }
    };
    int k = c0;
    for (; k + 16 <= c1; k += 16) {
      step(load_weights(w + k), [&](int r) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x[r] + k)); });
    }
    if constexpr (kSplit) {
      if (k < c1) {
        const int n = c1 - k;
        step(load_tail(w + k, n), [&](int r) { return load_tail(x[r] + k, n); });
      }
    }
    if constexpr (kRows == 4) {
      // 256 * hi + lo, widened to int64 (the shift is the exact product:
      // two's complement, and |256 * hi| < 2^39)
      total4 = _mm256_add_epi64(total4, _mm256_cvtepi32_epi64(sum32x4(lo)));
      if constexpr (kSplit) total4 = _mm256_add_epi64(total4, _mm256_slli_epi64(_mm256_cvtepi32_epi64(sum32x4(hi)), 8));
    } else {
      total[0] += sum32(lo[0]);
      if constexpr (kSplit) total[0] += sum32(hi[0]) * 256;
    }
  }
  for (int k = even; k < cols; ++k) {
    for (int r = 0; r < kRows; ++r) total[r] += static_cast<std::int32_t>(x[r][k]) * w[k];
  }
  if constexpr (kRows == 4) {
    alignas(32) std::int64_t t[4];
    _mm256_store_si256(reinterpret_cast<__m256i*>(t), total4);
    for (int r = 0; r < 4; ++r) total[r] += t[r];
  }
  for (int r = 0; r < kRows; ++r) out[r] = total[r];
}

// One column pair of blocked_dot_rows: the pair's 8 x 2 weights at w, row
// r's activation pair (column 2j in the low half) in pair[r].
template <int kRows>
inline void blocked_pair_step(const std::int16_t* w, const std::int32_t* pair, __m256i* hi, __m256i* lo) {
  const __m256i wh = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w));
  const __m256i wl = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + 2 * kBlockOutputs));
  for (int r = 0; r < kRows; ++r) {
    const __m256i xv = _mm256_set1_epi32(pair[r]);
    hi[r] = _mm256_add_epi32(hi[r], _mm256_madd_epi16(xv, wh));
    lo[r] = _mm256_add_epi32(lo[r], _mm256_madd_epi16(xv, wl));
  }
}

// Output-stationary dot products on blocked weights (blocked_weight_index):
// acc[r] += the 8 outputs' dot products with row r over `cols` columns,
// int64, outputs 0-3 in acc[r][0] and 4-7 in acc[r][1]. x[r] and w point at
// the first column (even); an odd last column pairs its activation with 0,
// since the weight next to it may belong to a column outside the range. The
// int32 lane sums are exact by dot_rows_exact's argument (hi and lo halves,
// at most kExactChunk columns per chunk); one weight vector serves kRows rows.
template <int kRows>
inline void blocked_dot_rows(const std::int16_t* const* x, const std::int16_t* w, int cols, __m256i (*acc)[2]) {
  const int pairs = (cols + 1) / 2;
  const int full_pairs = cols / 2;
  for (int p0 = 0; p0 < pairs; p0 += kExactChunk / 2) {
    const int p1 = pairs - p0 < kExactChunk / 2 ? pairs : p0 + kExactChunk / 2;
    const int p_full = p1 < full_pairs ? p1 : full_pairs;
    __m256i hi[kRows], lo[kRows];
    for (int r = 0; r < kRows; ++r) hi[r] = lo[r] = _mm256_setzero_si256();
    std::int32_t pair[kRows];
    for (int j = p0; j < p_full; ++j) {
      for (int r = 0; r < kRows; ++r) std::memcpy(&pair[r], x[r] + 2 * j, sizeof pair[r]);
      blocked_pair_step<kRows>(w + j * kBlockedPairSize, pair, hi, lo);
    }
    if (p_full < p1) {  // the odd last column
      for (int r = 0; r < kRows; ++r) pair[r] = static_cast<std::uint16_t>(x[r][2 * p_full]);
      blocked_pair_step<kRows>(w + p_full * kBlockedPairSize, pair, hi, lo);
    }
    // 256 * hi + lo, widened to int64 (see dot_rows_exact)
    for (int r = 0; r < kRows; ++r) {
      const __m128i h[2] = {_mm256_castsi256_si128(hi[r]), _mm256_extracti128_si256(hi[r], 1)};
      const __m128i l[2] = {_mm256_castsi256_si128(lo[r]), _mm256_extracti128_si256(lo[r], 1)};
      for (int half = 0; half < 2; ++half) {
        acc[r][half] = _mm256_add_epi64(acc[r][half], _mm256_cvtepi32_epi64(l[half]));
        acc[r][half] = _mm256_add_epi64(acc[r][half], _mm256_slli_epi64(_mm256_cvtepi32_epi64(h[half]), 8));
      }
    }
  }
}

// Four lanes' m << (33 - shift), each in the low dword of its qword, from
// four Multipliers ({mult, shift}, one qword each). Fast range only.
inline __m256i fast_multipliers(const Multiplier* m) {
  const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(m));
  const __m256i count = _mm256_sub_epi32(_mm256_set1_epi64x(33), _mm256_srli_epi64(v, 32));
  return _mm256_sllv_epi32(v, count);
}

// requantize16_act<kRelu, true> on four int64 lanes, op for op in 32-bit
// lanes (the same wrapping integers); m3 from fast_multipliers. The results
// are in the low dwords.
template <bool kRelu>
inline __m256i requantize4_fast(__m256i acc, __m256i m3) {
  const __m256i hi = _mm256_srli_epi64(acc, 32);
  const __m256i clamped = _mm256_min_epi32(_mm256_max_epi32(hi, _mm256_set1_epi32(-1024)), _mm256_set1_epi32(1023));
  const __m256i h = _mm256_add_epi32(clamped, _mm256_srli_epi32(acc, 31));  // + the low word's sign bit
  const __m256i low_high = _mm256_srli_epi64(_mm256_mul_epi32(acc, m3), 32);  // floor(l * m3 / 2^32)
  const __m256i sum = _mm256_add_epi32(_mm256_add_epi32(_mm256_mul_epu32(h, m3), low_high), _mm256_set1_epi32(1));
  const __m256i v = _mm256_srai_epi32(sum, 1);
  return _mm256_max_epi32(_mm256_min_epi32(v, _mm256_set1_epi32(kActMax)), _mm256_set1_epi32(kRelu ? 0 : kActMin));
}

// The 8 int16 outputs of two requantize4_fast results (outputs 0-3, 4-7).
inline __m128i pack_outputs(__m256i a, __m256i b) {
  const __m256i low_dwords = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
  return _mm_packs_epi32(_mm256_castsi256_si128(_mm256_permutevar8x32_epi32(a, low_dwords)),
                         _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(b, low_dwords)));
}

// One output block [o0, o0 + n) of dense_rows_blocked for kRows rows: the
// starting accumulators, the dot products, requantization, the stores. A
// partial last block (n < 8) goes through local copies, since init rows,
// multipliers and outputs end at `out`.
template <int kRows, bool kRelu>
inline void blocked_rows_requantized(const std::int16_t* x, int x_stride, const std::int16_t* w, int cols,
                                     const std::int64_t* const* init_rows, const Multiplier* rq, bool fast, int o0, int n,
                                     std::int16_t* y, int y_stride) {
  const std::int16_t* xr[kRows];
  __m256i acc[kRows][2];
  for (int r = 0; r < kRows; ++r) {
    xr[r] = x + static_cast<std::int64_t>(r) * x_stride;
    const std::int64_t* init = init_rows[r] + o0;
    alignas(32) std::int64_t init_copy[kBlockOutputs] = {};
    if (n < kBlockOutputs) {
      for (int o = 0; o < n; ++o) init_copy[o] = init[o];
      init = init_copy;
    }
    acc[r][0] = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(init));
    acc[r][1] = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(init + 4));
  }
  blocked_dot_rows<kRows>(xr, w, cols, acc);
  if (fast) {
    alignas(32) Multiplier m_copy[kBlockOutputs] = {};
    const Multiplier* m = rq + o0;
    if (n < kBlockOutputs) {
      for (int o = 0; o < n; ++o) m_copy[o] = m[o];
      for (int o = n; o < kBlockOutputs; ++o) m_copy[o] = Multiplier{0, 33};
      m = m_copy;
    }
    const __m256i m3[2] = {fast_multipliers(m), fast_multipliers(m + 4)};
    for (int r = 0; r < kRows; ++r) {
      const __m128i v = pack_outputs(requantize4_fast<kRelu>(acc[r][0], m3[0]), requantize4_fast<kRelu>(acc[r][1], m3[1]));
      std::int16_t* yr = y + static_cast<std::int64_t>(r) * y_stride + o0;
      if (n == kBlockOutputs) {
        _mm_storeu_si128(reinterpret_cast<__m128i*>(yr), v);
      } else {
        alignas(16) std::int16_t out[kBlockOutputs];
        _mm_store_si128(reinterpret_cast<__m128i*>(out), v);
        for (int o = 0; o < n; ++o) yr[o] = out[o];
      }
    }
  } else {
    for (int r = 0; r < kRows; ++r) {
      alignas(32) std::int64_t a[kBlockOutputs];
      _mm256_store_si256(reinterpret_cast<__m256i*>(a), acc[r][0]);
      _mm256_store_si256(reinterpret_cast<__m256i*>(a + 4), acc[r][1]);
      std::int16_t* yr = y + static_cast<std::int64_t>(r) * y_stride + o0;
      for (int o = 0; o < n; ++o) {
        const std::int16_t v = requantize16(a[o], rq[o0 + o]);
        yr[o] = (kRelu && v < 0) ? std::int16_t{0} : v;
      }
    }
  }
}

// One output block of dense_rows_accumulate_blocked for kRows rows.
template <int kRows>
inline void blocked_rows_accumulated(const std::int16_t* x, int x_stride, const std::int16_t* w, int cols,
                                     const std::int64_t* bias, int o0, int n, std::int64_t* acc_out, int acc_stride) {
  const std::int16_t* xr[kRows];
  __m256i acc[kRows][2];
  alignas(32) std::int64_t bias_copy[kBlockOutputs] = {};
  for (int o = 0; o < n; ++o) bias_copy[o] = bias[o0 + o];
  for (int r = 0; r < kRows; ++r) {
    xr[r] = x + static_cast<std::int64_t>(r) * x_stride;
    acc[r][0] = _mm256_load_si256(reinterpret_cast<const __m256i*>(bias_copy));
    acc[r][1] = _mm256_load_si256(reinterpret_cast<const __m256i*>(bias_copy + 4));
  }
  blocked_dot_rows<kRows>(xr, w, cols, acc);
  for (int r = 0; r < kRows; ++r) {
    alignas(32) std::int64_t a[kBlockOutputs];
    _mm256_store_si256(reinterpret_cast<__m256i*>(a), acc[r][0]);
    _mm256_store_si256(reinterpret_cast<__m256i*>(a + 4), acc[r][1]);
    std::int64_t* ar = acc_out + static_cast<std::int64_t>(r) * acc_stride + o0;
    for (int o = 0; o < n; ++o) ar[o] = a[o];
  }
}

// Rows in groups of kRowGroup per weight vector (kRows = 4: the 8 hi/lo
// accumulators, two weight halves and a broadcast fit the 16 registers).
constexpr int kRowGroup = 4;
template <class Block>
inline void for_row_groups(int rows, Block block) {
  int r = 0;
  for (; r + kRowGroup <= rows; r += kRowGroup) block(r, std::integral_constant<int, kRowGroup>{});
  switch (rows - r) {
    case 3: block(r, std::integral_constant<int, 3>{}); break;
    case 2: block(r, std::integral_constant<int, 2>{}); break;
    case 1: block(r, std::integral_constant<int, 1>{}); break;
    default: break;
  }
}
}  // namespace avx2

#endif

#if defined(DSARL_KERNELS_ARM_DSP)
// Armv7E-M: SMLALD adds x_lo*w_lo + x_hi*w_hi to a 64-bit accumulator,
// exactly the int32 pair sum of dot_pairs widened (the pair is exact, see
// there); SMLAD adds it to an int32, for layers the codegen proved to fit.
namespace arm_dsp {
// Two adjacent int16 values as one word (little endian: element k low).
// Unaligned loads are allowed on M4/M7; memcpy compiles to one LDR.
inline std::int32_t load2(const std::int16_t* p) {
  std::int32_t v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
// Four weights w[0..3] as two words of int16 pairs, (w0, w1) and (w2, w3).
// int8: four int8 weights w[0..3] as two words of int16 pairs, (w0, w1) and
// (w2, w3): SXTB16 takes bytes 0 and 2, SXTB16 of the word rotated by 8
// takes bytes 1 and 3, then PKHBT/PKHTB put each pair in column order.
inline void load4(const std::int8_t* p, std::int32_t& w01, std::int32_t& w23) {
  std::uint32_t v;
  std::memcpy(&v, p, sizeof v);
  const std::uint32_t even = static_cast<std::uint32_t>(__sxtb16(static_cast<std::int32_t>(v)));  // (w0, w2)
  const std::uint32_t odd = static_cast<std::uint32_t>(__sxtb16(static_cast<std::int32_t>((v >> 8) | (v << 24))));  // (w1, w3)
  w01 = static_cast<std::int32_t>((even & 0xFFFFu) | (odd << 16));
  w23 = static_cast<std::int32_t>((even >> 16) | (odd & 0xFFFF0000u));
}
inline void load4(const std::int16_t* p, std::int32_t& w01, std::int32_t& w23) {
  w01 = load2(p);
  w23 = load2(p + 2);
}
// q16 rows that LDM cannot take (not word-aligned, e.g. the first layer's
// map columns), two activation rows against one int16 weight row, eight
// columns a pass (w != end, (end - w) % 8 == 0):
// post-indexed loads and SMLALD, 22 instructions per 16 MACs. Written out
// because gcc 12 spends 3 to 7 more per pass on adds and register moves.
inline void pass8_int16_2rows(const std::int16_t* w, const std::int16_t* end, const std::int16_t* x0,
                              const std::int16_t* x1, std::int64_t& a0, std::int64_t& a1) {
  std::int32_t wv, xv;
  asm volatile(
      "1:\n\t"
      ".rept 4\n\t"
      "ldr %[wv], [%[w]], #4\n\t"
      "ldr %[xv], [%[x0]], #4\n\t"
      "smlald %Q[a0], %R[a0], %[xv], %[wv]\n\t"
      "ldr %[xv], [%[x1]], #4\n\t"
      "smlald %Q[a1], %R[a1], %[xv], %[wv]\n\t"
      ".endr\n\t"
      "cmp %[w], %[end]\n\t"
      "bne 1b"
      : [a0] "+r"(a0), [a1] "+r"(a1), [w] "+r"(w), [x0] "+r"(x0), [x1] "+r"(x1), [wv] "=&r"(wv), [xv] "=&r"(xv)
      : [end] "r"(end)
      : "cc", "memory");
}
// One activation row against one int16 weight row with LDM: four words
// of weights and four of activations per load instruction, SMLALD into an
// exact int64, 16 columns a pass (w != end, (end - w) % 16 == 0, both
// pointers word-aligned): 14 instructions per 16 MACs.
#define DSARL_LDM_BLOCK8                          \
  "ldm %[w]!, {r4, r5, r6, r8}\n\t"               \
  "ldm %[x]!, {r9, r10, r11, r12}\n\t"            \
  "smlald %Q[a], %R[a], r9, r4\n\t"               \
  "smlald %Q[a], %R[a], r10, r5\n\t"              \
  "smlald %Q[a], %R[a], r11, r6\n\t"              \
  "smlald %Q[a], %R[a], r12, r8\n\t"
inline void pass16_ldm(const std::int16_t*& w, const std::int16_t* end, const std::int16_t*& x, std::int64_t& a) {
  const std::int16_t* wp = w;
  const std::int16_t* xp = x;
  asm volatile("1:\n\t" DSARL_LDM_BLOCK8 DSARL_LDM_BLOCK8
               "cmp %[w], %[end]\n\t"
               "bne 1b"
               : [a] "+r"(a), [w] "+r"(wp), [x] "+r"(xp)
               : [end] "r"(end)
               : "r4", "r5", "r6", "r8", "r9", "r10", "r11", "r12", "cc", "memory");
  w = wp;
  x = xp;
}
// Eight columns, once (same conditions).
inline void block8_ldm(const std::int16_t*& w, const std::int16_t*& x, std::int64_t& a) {
  const std::int16_t* wp = w;
  const std::int16_t* xp = x;
  asm volatile(DSARL_LDM_BLOCK8
               : [a] "+r"(a), [w] "+r"(wp), [x] "+r"(xp)
               :
               : "r4", "r5", "r6", "r8", "r9", "r10", "r11", "r12", "memory");
  w = wp;
  x = xp;
}
// The fully unrolled dot product as assembler text: ALO:AHI += X . W over
// 8 * n8 + 4 * t4 + 2 * t2 + t1 columns (immediate operands n8, t4, t2, t1,
// uw), both pointers walking past the row. Activations by LDM, weights by
// LDM when their rows are word-aligned (12 instructions per 16 MACs), else
// (uw: a layer of odd width) by LDR, which may be unaligned on M4/M7.
// Uses r4-r6 and r8-r12.
#define DSARL_DOT_UNROLLED(W, X, ALO, AHI)                            \
  ".rept %c[n8]\n\t"                                                  \
  ".if %c[uw]\n\t"                                                    \
  "ldm " X "!, {r9, r10, r11, r12}\n\t"                               \
  "ldr r4, [" W "], #4\n\t"                                           \
  "ldr r5, [" W "], #4\n\t"                                           \
  "ldr r6, [" W "], #4\n\t"                                           \
  "ldr r8, [" W "], #4\n\t"                                           \
  ".else\n\t"                                                         \
  "ldm " W "!, {r4, r5, r6, r8}\n\t"                                  \
  "ldm " X "!, {r9, r10, r11, r12}\n\t"                               \
  ".endif\n\t"                                                        \
  "smlald " ALO ", " AHI ", r9, r4\n\t"                               \
  "smlald " ALO ", " AHI ", r10, r5\n\t"                              \
  "smlald " ALO ", " AHI ", r11, r6\n\t"                              \
  "smlald " ALO ", " AHI ", r12, r8\n\t"                              \
  ".endr\n\t"                                                         \
  ".if %c[t4]\n\t"                                                    \
  ".if %c[uw]\n\t"                                                    \
  "ldr r4, [" W "], #4\n\t"                                           \
  "ldr r5, [" W "], #4\n\t"                                           \
  ".else\n\t"                                                         \
  "ldm " W "!, {r4, r5}\n\t"                                          \
  ".endif\n\t"                                                        \
  "ldm " X "!, {r9, r10}\n\t"                                         \
  "smlald " ALO ", " AHI ", r9, r4\n\t"                               \
  "smlald " ALO ", " AHI ", r10, r5\n\t"                              \
  ".endif\n\t"                                                        \
  ".if %c[t2]\n\t"                                                    \
  "ldr r4, [" W "], #4\n\t"                                           \
  "ldr r9, [" X "], #4\n\t"                                           \
  "smlald " ALO ", " AHI ", r9, r4\n\t"                               \
  ".endif\n\t"                                                        \
  ".if %c[t1]\n\t"                                                    \
  "ldrsh r4, [" W "]\n\t"                                             \
  "ldrsh r9, [" X "]\n\t"                                             \
  "smlalbb " ALO ", " AHI ", r9, r4\n\t"                              \
  ".endif\n\t"
#define DSARL_DOT_UNROLLED_OPERANDS(kCols, kUnalignedW)                                             \
  [n8] "i"((kCols) / 8), [t4] "i"(((kCols)&4) != 0 ? 1 : 0), [t2] "i"(((kCols)&2) != 0 ? 1 : 0), \
      [t1] "i"(((kCols)&1) != 0 ? 1 : 0), [uw] "i"((kUnalignedW) ? 1 : 0)

// a + x . w over kCols columns, fully unrolled (no loop); kUnalignedW: the
// weight rows are not word-aligned (13 columns in 17 instructions).
template <int kCols, bool kUnalignedW = false>
inline std::int64_t dot_unrolled(std::int64_t a, const std::int16_t* w, const std::int16_t* x) {
  static_assert(kUnalignedW || kCols % 2 == 0, "aligned rows of an even number of columns");
  asm volatile(DSARL_DOT_UNROLLED("%[w]", "%[x]", "%Q[a]", "%R[a]")
               : [a] "+r"(a), [w] "+r"(w), [x] "+r"(x)
               : DSARL_DOT_UNROLLED_OPERANDS(kCols, kUnalignedW)
               : "r4", "r5", "r6", "r8", "r9", "r10", "r11", "r12", "memory");
  return a;
}

// One activation row through a whole q16 layer of kCols columns, in
// assembly: for each output, the int64 start value, the unrolled dot
// product, requantize16_act's multiply-high requantization (shift in
// [27, 33] for every output), ReLU or the symmetric saturation, and the
// int16 store: 16 instructions per output besides the dot product with
// ReLU (19 without, 2 more when the weight rows are strided), where gcc's
// code around dot_unrolled took 35 to 40. Nothing in the loop body sets
// the flags but the count's SUBS. It saves and restores every register it
// uses (all but sp and pc); its own state lives in RowArgs and three words
// of stack.
struct RowArgs {
  const std::int16_t* w;      // weight row of the first output
  const std::int16_t* x;      // the activation row (word-aligned; w too unless kUnalignedW)
  const std::int64_t* init;   // start values, one per output
  const Multiplier* m;        // multipliers, one per output
  std::int16_t* y;            // outputs y[0, count)
  std::int32_t count;         // >= 1
  std::int32_t w_skip_bytes;  // from where the dot product leaves w to the next row (kSkip)
};
template <int kCols, bool kRelu, bool kSkip, bool kUnalignedW>
inline void row_requantized(const RowArgs& args) {
  // The dot product leaves both pointers this far on (an odd last column
  // is read without post-increment).
  constexpr int kWalk = 2 * (kCols & ~1);
  static_assert(kWalk <= 4095, "SUBW immediate");
  register const RowArgs* a asm("r0") = &args;
  asm volatile(
      "push {r0-r12, lr}\n\t"
      "sub sp, sp, #12\n\t"
      "ldr r4, [r0, #8]\n\t"  // [sp]: init
      "ldr r5, [r0, #20]\n\t"  // [sp, #4]: count
      "strd r4, r5, [sp]\n\t"
      "ldr r4, [r0, #24]\n\t"  // [sp, #8]: weight skip
      "str r4, [sp, #8]\n\t"
      "ldr r7, [r0, #12]\n\t"  // r7: m
      "ldr lr, [r0, #16]\n\t"  // lr: y
      "ldr r1, [r0, #4]\n\t"   // r1: x
      "ldr r0, [r0]\n\t"       // r0: w
      "1:\n\t"
      "ldrd r4, r5, [sp]\n\t"
      "ldrd r2, r3, [r4], #8\n\t"
      "subs r5, r5, #1\n\t"
      "strd r4, r5, [sp]\n\t"
      DSARL_DOT_UNROLLED("r0", "r1", "r2", "r3")
      "subw r1, r1, #%c[walk]\n\t"
      ".if %c[skip]\n\t"
      "ldr r4, [sp, #8]\n\t"
      "add r0, r0, r4\n\t"
      ".endif\n\t"
      "ldrd r4, r5, [r7], #8\n\t"  // mult, shift
      "rsb r5, r5, #33\n\t"
      "lsl r4, r4, r5\n\t"         // m3
      "ssat r5, #11, r3\n\t"       // the clamped high word
      "add r5, r5, r2, lsr #31\n\t"
      "smmul r6, r2, r4\n\t"
      "mla r6, r5, r4, r6\n\t"
      "add r6, r6, #1\n\t"
      ".if %c[relu]\n\t"
      "usat r6, #15, r6, asr #1\n\t"
      ".else\n\t"                  // [-32767, 32767]: -ssat(-ssat(v))
      "ssat r6, #16, r6, asr #1\n\t"
      "rsb r6, r6, #0\n\t"
      "ssat r6, #16, r6\n\t"
      "rsb r6, r6, #0\n\t"
      ".endif\n\t"
      "strh r6, [lr], #2\n\t"
      "bne 1b\n\t"
      "add sp, sp, #12\n\t"
      "pop {r0-r12, lr}"
      :
      : "r"(a), DSARL_DOT_UNROLLED_OPERANDS(kCols, kUnalignedW), [walk] "i"(kWalk), [skip] "i"(kSkip ? 1 : 0),
        [relu] "i"(kRelu ? 1 : 0)
      : "cc", "memory");
}
#undef DSARL_DOT_UNROLLED_OPERANDS
#undef DSARL_DOT_UNROLLED
#undef DSARL_LDM_BLOCK8

template <bool kInt32Accumulate>
struct Acc;
template <>
struct Acc<false> {
  using T = std::int64_t;
  static T mac(std::int32_t x, std::int32_t w, T a) { return __smlald(x, w, a); }
};
template <>
struct Acc<true> {
  using T = std::int32_t;
  static T mac(std::int32_t x, std::int32_t w, T a) { return __smlad(x, w, a); }
};

// Activation rows against one weight row, each weight word loaded once for
// all kRows rows: four columns per step, then a last pair and a last column.
// kRows = 4 with int32 accumulators; 2 with int64 ones (1 for a single row),
// where four rows' 64-bit accumulators would not fit the 13 registers.
template <int kRows, class W, bool kInt32Accumulate>
inline void dot_rows(const std::int16_t* const* x, const W* w, int cols, std::int64_t* out) {
  using A = Acc<kInt32Accumulate>;
  typename A::T a[kRows] = {};
  // Eight columns per loop pass, the activation pointers walking.
  const std::int16_t* p[kRows];
  for (int r = 0; r < kRows; ++r) p[r] = x[r];
  const W* wp = w;
  const W* const w_end = w + (cols & ~7);
  if constexpr (kRows == 2 && sizeof(W) == 2 && !kInt32Accumulate) {
    if (wp != w_end) pass8_int16_2rows(wp, w_end, p[0], p[1], a[0], a[1]);
  } else {
    while (wp != w_end) {
      std::int32_t w01, w23, w45, w67;
      load4(wp, w01, w23);
      load4(wp + 4, w45, w67);
      wp += 8;
      for (int r = 0; r < kRows; ++r) {
        a[r] = A::mac(load2(p[r]), w01, a[r]);
        a[r] = A::mac(load2(p[r] + 2), w23, a[r]);
        a[r] = A::mac(load2(p[r] + 4), w45, a[r]);
        a[r] = A::mac(load2(p[r] + 6), w67, a[r]);
        p[r] += 8;
      }
    }
  }
  int k = cols & ~7;
  if (k + 3 < cols) {
    std::int32_t w01, w23;
    load4(w + k, w01, w23);
    for (int r = 0; r < kRows; ++r) {
      a[r] = A::mac(load2(x[r] + k), w01, a[r]);
      a[r] = A::mac(load2(x[r] + k + 2), w23, a[r]);
    }
    k += 4;
  }
  if (k + 1 < cols) {
    const std::int32_t w01 = static_cast<std::int32_t>((static_cast<std::uint32_t>(w[k]) & 0xFFFFu) |
                                                       (static_cast<std::uint32_t>(w[k + 1]) << 16));
    for (int r = 0; r < kRows; ++r) a[r] = A::mac(load2(x[r] + k), w01, a[r]);
    k += 2;
  }
  if (k < cols) {
    for (int r = 0; r < kRows; ++r) a[r] += static_cast<std::int32_t>(x[r][k]) * w[k];
  }
  for (int r = 0; r < kRows; ++r) out[r] = a[r];
}

// a + x . w for int16 weights, exact: LDM blocks, x and w word-aligned.
// kCols > 0: that many columns (the tail branches fold away), else cols.
template <int kCols>
inline std::int64_t dot_ldm(std::int64_t a, const std::int16_t* x, const std::int16_t* w, int cols) {
  if constexpr (kCols > 0 && kCols % 2 == 0) {
    return dot_unrolled<kCols>(a, w, x);
  }
  if constexpr (kCols > 0) cols = kCols;
  if (cols >= 16) pass16_ldm(w, w + (cols & ~15), x, a);
  if ((cols & 8) != 0) block8_ldm(w, x, a);
  if ((cols & 4) != 0) {
    a = __smlald(load2(x), load2(w), a);
    a = __smlald(load2(x + 2), load2(w + 2), a);
    x += 4;
    w += 4;
  }
  if ((cols & 2) != 0) {
    a = __smlald(load2(x), load2(w), a);
    x += 2;
    w += 2;
  }
  if ((cols & 1) != 0) a += static_cast<std::int32_t>(x[0]) * w[0];
  return a;
}

// Every row x + r * x_stride and weight row w + o * w_stride word-aligned.
inline bool ldm_aligned(const std::int16_t* x, int x_stride, const std::int16_t* w, int w_stride) {
  return ((reinterpret_cast<std::uintptr_t>(x) | reinterpret_cast<std::uintptr_t>(w)) & 3u) == 0 &&
         ((x_stride | w_stride) & 1) == 0;
}

// dense_rows_opt for int16 weights and int64 accumulators, rows and weight
// rows word-aligned: one row against one weight row at a time (LDM makes the
// loads cheap, so sharing a weight row across rows no longer pays for the
// registers it takes).
// Not inlined: one call per layer, and inlined copies of each width crowd
// out gcc's inlining of the code around them.
template <bool kRelu, bool kShiftInRange, int kCols, bool kUnalignedW = false>
__attribute__((noinline)) void dense_rows_int16(const std::int16_t* x, int x_stride, int rows, const std::int16_t* w, int w_stride,
                             int cols, const std::int64_t* const* init_rows, const Multiplier* rq, int out,
                             std::int16_t* y, int y_stride) {
  if constexpr (kShiftInRange && (kCols == 13 || kCols == 61 || kCols == 100 || kCols == 106 || kCols == 150)) {
    if (out > 0) {
      constexpr int kWalk = kCols & ~1;  // columns the dot product moves w on
      RowArgs args{w, nullptr, nullptr, rq, nullptr, out, (w_stride - kWalk) * 2};
      for (int r = 0; r < rows; ++r) {
        args.x = x + r * x_stride;
        args.init = init_rows[r];
        args.y = y + r * y_stride;
        if (w_stride == kWalk) {
          row_requantized<kCols, kRelu, false, kUnalignedW>(args);
        } else {
          row_requantized<kCols, kRelu, true, kUnalignedW>(args);
        }
      }
    }
    return;
  }
  for (int r = 0; r < rows; ++r) {
    const std::int16_t* const xr = x + r * x_stride;
    const std::int64_t* init = init_rows[r];
    std::int16_t* yr = y + r * y_stride;
    std::int16_t* const y_end = yr + out;
    const std::int16_t* wo = w;
    const Multiplier* m = rq;
    for (; yr != y_end; ++yr, ++init, ++m, wo += w_stride) {
      if constexpr (kUnalignedW) {
        *yr = requantize16_act<kRelu, kShiftInRange>(dot_unrolled<kCols, true>(*init, wo, xr), *m);
      } else {
        *yr = requantize16_act<kRelu, kShiftInRange>(dot_ldm<kCols>(*init, xr, wo, cols), *m);
      }
    }
  }
}
template <bool kRelu, bool kShiftInRange>
inline void dense_rows_int16_cols(const std::int16_t* x, int x_stride, int rows, const std::int16_t* w, int w_stride,
                                  int cols, const std::int64_t* const* init_rows, const Multiplier* rq, int out,
                                  std::int16_t* y, int y_stride) {
  switch (cols) {  // the widths of the SARL/DSARL layers
    case 100:
      dense_rows_int16<kRelu, kShiftInRange, 100>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y, y_stride);
      break;
    case 106:  // the value head's first layer: self state + crowd
      dense_rows_int16<kRelu, kShiftInRange, 106>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y, y_stride);
      break;
    case 150:
      dense_rows_int16<kRelu, kShiftInRange, 150>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y, y_stride);
      break;
    default:
      dense_rows_int16<kRelu, kShiftInRange, 0>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y, y_stride);
  }
}
}  // namespace arm_dsp
#endif

template <class W, bool kInt32Accumulate>
inline void dot4(const std::int16_t* x0, const std::int16_t* x1, const std::int16_t* x2, const std::int16_t* x3,
                 const W* w, int cols, std::int64_t* out) {
#if defined(DSARL_KERNELS_ARM_DSP)
  const std::int16_t* const x[4] = {x0, x1, x2, x3};
  if constexpr (kInt32Accumulate) {
    arm_dsp::dot_rows<4, W, true>(x, w, cols, out);
  } else {
    arm_dsp::dot_rows<2, W, false>(x, w, cols, out);
    arm_dsp::dot_rows<2, W, false>(x + 2, w, cols, out + 2);
  }
#elif defined(DSARL_KERNELS_AVX2)
  // One kernel for both accumulator widths: dot_rows_exact gives the exact
  // integer, which is also the int32 one wherever the codegen proved it fits.
  const std::int16_t* const x[4] = {x0, x1, x2, x3};
  avx2::dot_rows_exact<4>(x, w, cols, out);
#else
  dot4_portable<W, kInt32Accumulate>(x0, x1, x2, x3, w, cols, out);
#endif
}

// One row against one weight row, same integers as dot4.
template <class W, bool kInt32Accumulate>
inline std::int64_t dot1(const std::int16_t* x, const W* w, int cols) {
#if defined(DSARL_KERNELS_ARM_DSP)
  if constexpr (sizeof(W) == 2 && !kInt32Accumulate) {
    if (arm_dsp::ldm_aligned(x, 0, w, 0)) return arm_dsp::dot_ldm<0>(0, x, w, cols);
    std::int64_t out;
    arm_dsp::dot_rows<1, W, false>(&x, w, cols, &out);
    return out;
  } else {
    std::int64_t out;
    arm_dsp::dot_rows<1, W, kInt32Accumulate>(&x, w, cols, &out);
    return out;
  }
#elif defined(DSARL_KERNELS_AVX2)
  std::int64_t sum;
  avx2::dot_rows_exact<1>(&x, w, cols, &sum);
  return sum;
#else
  if constexpr (kInt32Accumulate) {
    return dot_int32(x, w, cols);
  } else {
    return dot_pairs(x, w, cols);
  }
#endif
}

// Several rows through one layer, four rows per pass over each weight row so
// that a weight row loaded once serves four rows (several humans or several
// candidate actions). y[r][o] = act(requantize(init_rows[r][o] + W[o][0..cols) . x[r])):
// init_rows[r] points at row r's starting accumulators (the bias, or the bias
// plus a part of the layer computed ahead). Bit-identical to the reference.
// GCC 12 (arm-none-eabi, -O3) reports "iteration N invokes undefined
// behavior" for the fallback loops below in constant-propagated clones of
// paths that never run (the int8 branches of a q16 image's layer_rows); the
// loops are bounded by `rows` and `out`.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Waggressive-loop-optimizations"
#endif
template <class W, bool kInt32Accumulate = false>
void dense_rows_opt(const std::int16_t* x, int x_stride, int rows, const W* w, int w_stride, int cols,
                    const std::int64_t* const* init_rows, const Multiplier* rq, int out, bool relu,
                    std::int16_t* y, int y_stride) {
#if defined(DSARL_KERNELS_ARM_DSP)
  if constexpr (sizeof(W) == 2 && !kInt32Accumulate) {
    if (arm_dsp::ldm_aligned(x, x_stride, w, w_stride)) {
      const bool fast = shifts_in_fast_range(rq, out);
      if (relu && fast) {
        arm_dsp::dense_rows_int16_cols<true, true>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y, y_stride);
      } else if (relu) {
        arm_dsp::dense_rows_int16_cols<true, false>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y, y_stride);
      } else if (fast) {
        arm_dsp::dense_rows_int16_cols<false, true>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y, y_stride);
      } else {
        arm_dsp::dense_rows_int16_cols<false, false>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y, y_stride);
      }
      return;
    }
    // The first layer (an odd-width weight matrix: weight rows not all
    // word-aligned, activation rows word-aligned): its 13 action-dependent
    // columns (hoisted workspace) or all 61 (compact workspace).
    if ((cols == 13 || cols == 61) && ((reinterpret_cast<std::uintptr_t>(x) & 3u) | (x_stride & 1)) == 0 && relu &&
        shifts_in_fast_range(rq, out)) {
      if (cols == 13) {
        arm_dsp::dense_rows_int16<true, true, 13, true>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y,
                                                        y_stride);
      } else {
        arm_dsp::dense_rows_int16<true, true, 61, true>(x, x_stride, rows, w, w_stride, cols, init_rows, rq, out, y,
                                                        y_stride);
      }
      return;
    }
  }
#endif
  // The multiply-high requantization where every shift allows it (q16
  // layers), else qmath's (int8-weight layers have smaller shifts).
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
    y[static_cast<std::int64_t>(r) * y_stride + o] = v;
  };
  int r = 0;
  std::int64_t acc[4];
  for (; r + 3 < rows; r += 4) {
    const std::int16_t* x0 = x + static_cast<std::int64_t>(r) * x_stride;
    for (int o = 0; o < out; ++o) {
      dot4<W, kInt32Accumulate>(x0, x0 + x_stride, x0 + 2 * x_stride, x0 + 3 * x_stride,
                                w + static_cast<std::int64_t>(o) * w_stride, cols, acc);
      store(r, o, acc[0]);
      store(r + 1, o, acc[1]);
      store(r + 2, o, acc[2]);
      store(r + 3, o, acc[3]);
    }
  }
  for (const std::int16_t* xr = x + static_cast<std::int64_t>(r) * x_stride; r < rows; ++r, xr += x_stride) {
    const W* wo = w;
    for (int o = 0; o < out; ++o, wo += w_stride) store(r, o, dot1<W, kInt32Accumulate>(xr, wo, cols));
  }
}

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

// acc[r][o] = bias[o] + W[o][0..cols) . x[r], no requantization: the part of
// a split layer that is computed ahead (once per decision or per action).
template <class W>
void dense_rows_accumulate_opt(const std::int16_t* x, int x_stride, int rows, const W* w, int w_stride, int cols,
                               const std::int64_t* bias, int out, std::int64_t* acc, int acc_stride) {
#if defined(DSARL_KERNELS_ARM_DSP)
  if constexpr (sizeof(W) == 2) {
    // The attention layers' mean part (100 columns, once per action):
    // the unrolled LDM dot product.
    if (cols == 100 && arm_dsp::ldm_aligned(x, x_stride, w, w_stride)) {
      for (int r = 0; r < rows; ++r) {
        const std::int16_t* xr = x + r * x_stride;
        const W* wo = w;
        std::int64_t* a = acc + r * acc_stride;
        for (int o = 0; o < out; ++o, wo += w_stride) a[o] = arm_dsp::dot_unrolled<100>(bias[o], wo, xr);
      }
      return;
    }
  }
#endif
  for (int r = 0; r < rows; ++r) {
    const std::int16_t* xr = x + static_cast<std::int64_t>(r) * x_stride;
    for (int o = 0; o < out; ++o) {
      acc[static_cast<std::int64_t>(r) * acc_stride + o] = bias[o] + dot1<W, false>(xr, w + static_cast<std::int64_t>(o) * w_stride, cols);
    }
  }
}

#if defined(DSARL_KERNELS_AVX2)
// dense_rows_opt on blocked weights (blocked_weight_index; wb is the whole
// in-column layer's): columns [col0, col0 + cols), col0 even, x[r] holding
// those columns' activations from x + r * x_stride on. Bit-identical
// to the reference. Output blocks outside, row groups inside, so that a
// block's weights stay in L1 across the rows.
inline void dense_rows_blocked(const std::int16_t* x, int x_stride, int rows, const std::int16_t* wb, int in, int col0,
                               int cols, const std::int64_t* const* init_rows, const Multiplier* rq, int out, bool relu,
                               std::int16_t* y, int y_stride) {
  const bool fast = shifts_in_fast_range(rq, out);
  const std::int64_t block_stride = blocked_weight_count(in, kBlockOutputs);
  for (int o0 = 0; o0 < out; o0 += kBlockOutputs) {
    const int n = out - o0 < kBlockOutputs ? out - o0 : kBlockOutputs;
    const std::int16_t* w = wb + (o0 / kBlockOutputs) * block_stride + blocked_weight_index(0, col0, in);
    avx2::for_row_groups(rows, [&](int r, auto group) {
      const std::int16_t* xr = x + static_cast<std::int64_t>(r) * x_stride;
      std::int16_t* yr = y + static_cast<std::int64_t>(r) * y_stride;
      if (relu) {
        avx2::blocked_rows_requantized<decltype(group)::value, true>(xr, x_stride, w, cols, init_rows + r, rq, fast, o0,
                                                                      n, yr, y_stride);
      } else {
        avx2::blocked_rows_requantized<decltype(group)::value, false>(xr, x_stride, w, cols, init_rows + r, rq, fast, o0,
                                                                       n, yr, y_stride);
      }
    });
  }
}

// dense_rows_accumulate_opt on blocked weights, col0 even, x as in
// dense_rows_blocked.
inline void dense_rows_accumulate_blocked(const std::int16_t* x, int x_stride, int rows, const std::int16_t* wb, int in,
                                          int col0, int cols, const std::int64_t* bias, int out, std::int64_t* acc,
                                          int acc_stride) {
  const std::int64_t block_stride = blocked_weight_count(in, kBlockOutputs);
  for (int o0 = 0; o0 < out; o0 += kBlockOutputs) {
    const int n = out - o0 < kBlockOutputs ? out - o0 : kBlockOutputs;
    const std::int16_t* w = wb + (o0 / kBlockOutputs) * block_stride + blocked_weight_index(0, col0, in);
    avx2::for_row_groups(rows, [&](int r, auto group) {
      avx2::blocked_rows_accumulated<decltype(group)::value>(x + static_cast<std::int64_t>(r) * x_stride, x_stride,
                                                             w, cols, bias, o0, n,
                                                             acc + static_cast<std::int64_t>(r) * acc_stride, acc_stride);
    });
  }
}
#endif

}  // namespace dsarl::q
