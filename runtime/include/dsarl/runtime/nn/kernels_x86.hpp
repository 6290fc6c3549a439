// The x86 kernels (AVX2): exact int64 dot products without widening in
// the inner loop, and the output-stationary kernels on blocked weights
// (nn/blocked_weights.hpp). Chosen by nn/kernels.hpp when the compiler
// targets AVX2 (cmake/HostCpu.cmake). AVX-512 machines run these too; a
// 512-bit version would go here, behind the same entry points.
// Bit-identical with nn/kernels_reference.hpp.
#pragma once

#include <immintrin.h>

#include <cstdint>
#include <cstring>
#include <type_traits>

#include "dsarl/runtime/nn/blocked_weights.hpp"
#include "dsarl/runtime/nn/kernel_args.hpp"
#include "dsarl/runtime/nn/kernels_portable.hpp"
#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl::q {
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
  const __m256i h = _mm256_add_epi32(clamped, _mm256_srli_epi32(acc, 31));    // + the low word's sign bit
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
                                     const std::int64_t* const* init_rows, const Multiplier* rq, bool fast, int o0,
                                     int n, std::int16_t* y, int y_stride) {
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
      const __m128i v =
          pack_outputs(requantize4_fast<kRelu>(acc[r][0], m3[0]), requantize4_fast<kRelu>(acc[r][1], m3[1]));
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

// The dot products of the generic multi-row loop. One kernel for both
// accumulator widths: dot_rows_exact gives the exact integer, which is also
// the int32 one wherever the codegen proved it fits.
struct Dots {
  template <class W, bool kInt32Accumulate>
  static void dot4(const std::int16_t* const* x, const W* w, int cols, std::int64_t* out) {
    dot_rows_exact<4>(x, w, cols, out);
  }
  template <class W, bool kInt32Accumulate>
  static std::int64_t dot1(const std::int16_t* x, const W* w, int cols) {
    std::int64_t sum;
    dot_rows_exact<1>(&x, w, cols, &sum);
    return sum;
  }
};

// Row-major weights (layers the codegen emitted no blocked table for, and
// int8 weights): the generic loop on AVX2 dot products. The widths of
// UnrolledWidths do not matter here.
template <class W, bool kInt32Accumulate, class Widths>
void dense_rows(const InputRows& in, const WeightRows<W>& wr, const Requantization& q, const OutputRows& y) {
  dense_rows_loop<Dots, W, kInt32Accumulate>(in, wr, q, y);
}
template <class W, class Widths>
void dense_rows_accumulate(const InputRows& in, const WeightRows<W>& wr, const std::int64_t* bias,
                           const AccumulatorRows& acc) {
  dense_rows_accumulate_loop<Dots, W>(in, wr, bias, acc);
}
}  // namespace avx2

// dense_rows_opt on blocked weights (blocked_weight_index; b.wb is the whole
// b.in-column layer's): columns [col0, col0 + cols), col0 even, in.x row r
// holding those columns' activations from in.x + r * in.stride on.
// Bit-identical to the reference. Output blocks outside, row groups inside,
// so that a block's weights stay in L1 across the rows.
inline void dense_rows_blocked(const InputRows& in, const BlockedWeights& b, const Requantization& q,
                               const OutputRows& y) {
  const bool fast = shifts_in_fast_range(q.rq, b.out);
  const std::int64_t block_stride = blocked_weight_count(b.in, kBlockOutputs);
  for (int o0 = 0; o0 < b.out; o0 += kBlockOutputs) {
    const int n = b.out - o0 < kBlockOutputs ? b.out - o0 : kBlockOutputs;
    const std::int16_t* w = b.wb + (o0 / kBlockOutputs) * block_stride + blocked_weight_index(0, b.col0, b.in);
    avx2::for_row_groups(in.rows, [&](int r, auto group) {
      const std::int16_t* xr = in.x + static_cast<std::int64_t>(r) * in.stride;
      std::int16_t* yr = y.y + static_cast<std::int64_t>(r) * y.stride;
      if (q.relu) {
        avx2::blocked_rows_requantized<decltype(group)::value, true>(xr, in.stride, w, b.cols, q.init_rows + r, q.rq,
                                                                     fast, o0, n, yr, y.stride);
      } else {
        avx2::blocked_rows_requantized<decltype(group)::value, false>(xr, in.stride, w, b.cols, q.init_rows + r, q.rq,
                                                                      fast, o0, n, yr, y.stride);
      }
    });
  }
}

// dense_rows_accumulate_opt on blocked weights, col0 even, in as in
// dense_rows_blocked.
inline void dense_rows_accumulate_blocked(const InputRows& in, const BlockedWeights& b, const std::int64_t* bias,
                                          const AccumulatorRows& acc) {
  const std::int64_t block_stride = blocked_weight_count(b.in, kBlockOutputs);
  for (int o0 = 0; o0 < b.out; o0 += kBlockOutputs) {
    const int n = b.out - o0 < kBlockOutputs ? b.out - o0 : kBlockOutputs;
    const std::int16_t* w = b.wb + (o0 / kBlockOutputs) * block_stride + blocked_weight_index(0, b.col0, b.in);
    avx2::for_row_groups(in.rows, [&](int r, auto group) {
      avx2::blocked_rows_accumulated<decltype(group)::value>(
          in.x + static_cast<std::int64_t>(r) * in.stride, in.stride, w, b.cols, bias, o0, n,
          acc.acc + static_cast<std::int64_t>(r) * acc.stride, acc.stride);
    });
  }
}

}  // namespace dsarl::q
