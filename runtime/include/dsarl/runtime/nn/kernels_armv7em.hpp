// The Armv7E-M kernels (Cortex-M4/M7 with the DSP extension): SMLALD adds
// x_lo*w_lo + x_hi*w_hi to a 64-bit accumulator, exactly the int32 pair sum
// of dot_pairs widened (the pair is exact, see there); SMLAD adds it to an
// int32, for layers the codegen proved to fit. Inner loops are inline
// assembly where gcc 12's code was measurably slower. Chosen by
// nn/kernels.hpp when the compiler targets the DSP extension.
// Bit-identical with nn/kernels_reference.hpp.
#pragma once

#include <arm_acle.h>

#include <cstdint>
#include <cstring>
#include <type_traits>

#include "dsarl/runtime/nn/kernel_args.hpp"
#include "dsarl/runtime/nn/kernels_portable.hpp"
#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl::q {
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
  const std::uint32_t odd =
      static_cast<std::uint32_t>(__sxtb16(static_cast<std::int32_t>((v >> 8) | (v << 24))));  // (w1, w3)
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
#define DSARL_LDM_BLOCK8               \
  "ldm %[w]!, {r4, r5, r6, r8}\n\t"    \
  "ldm %[x]!, {r9, r10, r11, r12}\n\t" \
  "smlald %Q[a], %R[a], r9, r4\n\t"    \
  "smlald %Q[a], %R[a], r10, r5\n\t"   \
  "smlald %Q[a], %R[a], r11, r6\n\t"   \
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
#define DSARL_DOT_UNROLLED(W, X, ALO, AHI) \
  ".rept %c[n8]\n\t"                       \
  ".if %c[uw]\n\t"                         \
  "ldm " X                                 \
  "!, {r9, r10, r11, r12}\n\t"             \
  "ldr r4, [" W                            \
  "], #4\n\t"                              \
  "ldr r5, [" W                            \
  "], #4\n\t"                              \
  "ldr r6, [" W                            \
  "], #4\n\t"                              \
  "ldr r8, [" W                            \
  "], #4\n\t"                              \
  ".else\n\t"                              \
  "ldm " W                                 \
  "!, {r4, r5, r6, r8}\n\t"                \
  "ldm " X                                 \
  "!, {r9, r10, r11, r12}\n\t"             \
  ".endif\n\t"                             \
  "smlald " ALO ", " AHI                   \
  ", r9, r4\n\t"                           \
  "smlald " ALO ", " AHI                   \
  ", r10, r5\n\t"                          \
  "smlald " ALO ", " AHI                   \
  ", r11, r6\n\t"                          \
  "smlald " ALO ", " AHI                   \
  ", r12, r8\n\t"                          \
  ".endr\n\t"                              \
  ".if %c[t4]\n\t"                         \
  ".if %c[uw]\n\t"                         \
  "ldr r4, [" W                            \
  "], #4\n\t"                              \
  "ldr r5, [" W                            \
  "], #4\n\t"                              \
  ".else\n\t"                              \
  "ldm " W                                 \
  "!, {r4, r5}\n\t"                        \
  ".endif\n\t"                             \
  "ldm " X                                 \
  "!, {r9, r10}\n\t"                       \
  "smlald " ALO ", " AHI                   \
  ", r9, r4\n\t"                           \
  "smlald " ALO ", " AHI                   \
  ", r10, r5\n\t"                          \
  ".endif\n\t"                             \
  ".if %c[t2]\n\t"                         \
  "ldr r4, [" W                            \
  "], #4\n\t"                              \
  "ldr r9, [" X                            \
  "], #4\n\t"                              \
  "smlald " ALO ", " AHI                   \
  ", r9, r4\n\t"                           \
  ".endif\n\t"                             \
  ".if %c[t1]\n\t"                         \
  "ldrsh r4, [" W                          \
  "]\n\t"                                  \
  "ldrsh r9, [" X                          \
  "]\n\t"                                  \
  "smlalbb " ALO ", " AHI                  \
  ", r9, r4\n\t"                           \
  ".endif\n\t"
#define DSARL_DOT_UNROLLED_OPERANDS(kCols, kUnalignedW)                                          \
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

// Widths past this are not unrolled (code size; SUBW's immediate in
// row_requantized): they take the loops.
constexpr int kMaxUnrolledCols = 512;

// dense_rows for int16 weights and int64 accumulators, activation rows
// word-aligned and, unless kUnalignedW, weight rows too: one row against
// one weight row at a time (LDM makes the loads cheap, so sharing a weight
// row across rows no longer pays for the registers it takes).
// kCols > 0: the layer has exactly that many columns, unrolled (with every
// shift in range: the assembly row kernel); 0: wr.cols, a loop.
// Not inlined: one call per layer, and inlined copies of each width crowd
// out gcc's inlining of the code around them.
template <bool kRelu, bool kShiftInRange, int kCols, bool kUnalignedW = false>
__attribute__((noinline)) void dense_rows_int16(const InputRows& in, const WeightRows<std::int16_t>& wr,
                                                const std::int64_t* const* init_rows, const Multiplier* rq,
                                                const OutputRows& y) {
  static_assert(kCols >= 0 && kCols <= kMaxUnrolledCols, "unrolled widths");
  static_assert(!kUnalignedW || kCols > 0, "unaligned weight rows: unrolled widths only");
  // Locals, not the structs' fields: the row kernel's assembly clobbers
  // memory, which would reload every field once per row.
  const std::int16_t* const x = in.x;
  const int x_stride = in.stride, rows = in.rows;
  const std::int16_t* const w = wr.w;
  const int w_stride = wr.stride, cols = wr.cols, out = wr.out;
  std::int16_t* const y_rows = y.y;
  const int y_stride = y.stride;
  if constexpr (kShiftInRange && kCols > 0) {
    if (out > 0) {
      constexpr int kWalk = kCols & ~1;  // columns the dot product moves w on
      RowArgs args{w, nullptr, nullptr, rq, nullptr, out, (w_stride - kWalk) * 2};
      for (int r = 0; r < rows; ++r) {
        args.x = x + r * x_stride;
        args.init = init_rows[r];
        args.y = y_rows + r * y_stride;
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
    std::int16_t* yr = y_rows + r * y_stride;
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

// dense_rows_int16 at wr.cols unrolled when it is one of kList (and not too
// wide), else with the loop.
template <bool kRelu, bool kShiftInRange, class List>
inline void dense_rows_int16_listed(const InputRows& in, const WeightRows<std::int16_t>& wr,
                                    const std::int64_t* const* init_rows, const Multiplier* rq, const OutputRows& y) {
  with_width(List{}, wr.cols, [&](auto width) {
    constexpr int kCols = decltype(width)::value <= kMaxUnrolledCols ? decltype(width)::value : 0;
    dense_rows_int16<kRelu, kShiftInRange, kCols>(in, wr, init_rows, rq, y);
  });
}

// The dot products of the generic multi-row loop (int8 weights, and int16
// rows that are not word-aligned).
struct Dots {
  template <class W, bool kInt32Accumulate>
  static void dot4(const std::int16_t* const* x, const W* w, int cols, std::int64_t* out) {
    if constexpr (kInt32Accumulate) {
      dot_rows<4, W, true>(x, w, cols, out);
    } else {
      dot_rows<2, W, false>(x, w, cols, out);
      dot_rows<2, W, false>(x + 2, w, cols, out + 2);
    }
  }
  template <class W, bool kInt32Accumulate>
  static std::int64_t dot1(const std::int16_t* x, const W* w, int cols) {
    std::int64_t out;
    if constexpr (sizeof(W) == 2 && !kInt32Accumulate) {
      if (ldm_aligned(x, 0, w, 0)) return dot_ldm<0>(0, x, w, cols);
      dot_rows<1, W, false>(&x, w, cols, &out);
    } else {
      dot_rows<1, W, kInt32Accumulate>(&x, w, cols, &out);
    }
    return out;
  }
};

// Several rows through one layer (nn/kernels.hpp's dense_rows_opt). int16
// weights with word-aligned rows take dense_rows_int16, unrolled at the
// widths of Widths::Word; ReLU layers in the fast shift range whose weight
// stride is odd (weight rows not all word-aligned) but whose activation
// rows are aligned take the unaligned-weight row kernel at the widths of
// Widths::OddStride; everything else the generic loop.
template <class W, bool kInt32Accumulate, class Widths>
void dense_rows(const InputRows& in, const WeightRows<W>& wr, const Requantization& q, const OutputRows& y) {
  if constexpr (sizeof(W) == 2 && !kInt32Accumulate) {
    using Word = typename Widths::Word;
    using OddStride = typename Widths::OddStride;
    if (ldm_aligned(in.x, in.stride, wr.w, wr.stride)) {
      const bool fast = shifts_in_fast_range(q.rq, wr.out);
      if (q.relu && fast) {
        dense_rows_int16_listed<true, true, Word>(in, wr, q.init_rows, q.rq, y);
      } else if (q.relu) {
        dense_rows_int16_listed<true, false, Word>(in, wr, q.init_rows, q.rq, y);
      } else if (fast) {
        dense_rows_int16_listed<false, true, Word>(in, wr, q.init_rows, q.rq, y);
      } else {
        dense_rows_int16_listed<false, false, Word>(in, wr, q.init_rows, q.rq, y);
      }
      return;
    }
    if (is_listed(OddStride{}, wr.cols) && ((reinterpret_cast<std::uintptr_t>(in.x) & 3u) | (in.stride & 1)) == 0 &&
        q.relu && shifts_in_fast_range(q.rq, wr.out)) {
      with_width(OddStride{}, wr.cols, [&](auto width) {
        constexpr int kCols = decltype(width)::value;
        if constexpr (kCols > 0 && kCols <= kMaxUnrolledCols) {
          dense_rows_int16<true, true, kCols, true>(in, wr, q.init_rows, q.rq, y);
        } else {
          dense_rows_loop<Dots, W, false>(in, wr, q, y);
        }
      });
      return;
    }
  }
  dense_rows_loop<Dots, W, kInt32Accumulate>(in, wr, q, y);
}

// A split layer's part computed ahead (nn/kernels.hpp's
// dense_rows_accumulate_opt): int16 weights with word-aligned rows at a
// width of Widths::Accumulated take the unrolled LDM dot product.
template <class W, class Widths>
void dense_rows_accumulate(const InputRows& in, const WeightRows<W>& wr, const std::int64_t* bias,
                           const AccumulatorRows& acc) {
  if constexpr (sizeof(W) == 2) {
    using Listed = typename Widths::Accumulated;
    if (is_listed(Listed{}, wr.cols) && ldm_aligned(in.x, in.stride, wr.w, wr.stride)) {
      const std::int16_t* const x = in.x;  // locals: see dense_rows_int16
      const int x_stride = in.stride, rows = in.rows;
      const int w_stride = wr.stride, cols = wr.cols, out = wr.out;
      std::int64_t* const acc_rows = acc.acc;
      const int acc_stride = acc.stride;
      with_width(Listed{}, cols, [&](auto width) {
        constexpr int kCols = decltype(width)::value <= kMaxUnrolledCols ? decltype(width)::value : 0;
        for (int r = 0; r < rows; ++r) {
          const std::int16_t* xr = x + r * x_stride;
          const W* wo = wr.w;
          std::int64_t* a = acc_rows + r * acc_stride;
          for (int o = 0; o < out; ++o, wo += w_stride) a[o] = dot_ldm<kCols>(bias[o], xr, wo, cols);
        }
      });
      return;
    }
  }
  dense_rows_accumulate_loop<Dots, W>(in, wr, bias, acc);
}
}  // namespace arm_dsp
}  // namespace dsarl::q
