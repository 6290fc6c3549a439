// The fixed-point network kernels: the one header to include. It picks one
// optimized path per build at compile time, as CMSIS-NN and TFLite Micro do:
//   nn/kernels_x86.hpp      AVX2 (x86 hosts, cmake/HostCpu.cmake);
//   nn/kernels_armv7em.hpp  the Armv7E-M DSP extension (Cortex-M4/M7:
//                           SMLALD/SMLAD dual 16-bit MACs);
//   nn/kernels_portable.hpp portable C++ otherwise.
// DSARL_PORTABLE_KERNELS forces the portable path (the host test that keeps
// it honest). Every path gives the integers of nn/kernels_reference.hpp
// bit for bit; fast paths are chosen by properties of the call (alignment,
// strides, the compile-time widths of UnrolledWidths), never by a model.
#pragma once

#include <cstdint>

#if !defined(DSARL_PORTABLE_KERNELS) && defined(__AVX2__)
#define DSARL_KERNELS_AVX2 1
#elif !defined(DSARL_PORTABLE_KERNELS) && defined(__ARM_FEATURE_DSP)
#define DSARL_KERNELS_ARM_DSP 1
#endif

#include "dsarl/runtime/nn/blocked_weights.hpp"
#include "dsarl/runtime/nn/kernel_args.hpp"
#include "dsarl/runtime/nn/kernels_portable.hpp"
#include "dsarl/runtime/nn/kernels_reference.hpp"
#if defined(DSARL_KERNELS_AVX2)
#include "dsarl/runtime/nn/kernels_x86.hpp"
#elif defined(DSARL_KERNELS_ARM_DSP)
#include "dsarl/runtime/nn/kernels_armv7em.hpp"
#endif

namespace dsarl::q {

#if defined(DSARL_KERNELS_AVX2)
namespace isa = avx2;
#elif defined(DSARL_KERNELS_ARM_DSP)
namespace isa = arm_dsp;
#else
namespace isa {
using portable::Dots;
template <class W, bool kInt32Accumulate, class Widths>
void dense_rows(const InputRows& in, const WeightRows<W>& wr, const Requantization& q, const OutputRows& y) {
  dense_rows_loop<Dots, W, kInt32Accumulate>(in, wr, q, y);
}
template <class W, class Widths>
void dense_rows_accumulate(const InputRows& in, const WeightRows<W>& wr, const std::int64_t* bias,
                           const AccumulatorRows& acc) {
  dense_rows_accumulate_loop<Dots, W>(in, wr, bias, acc);
}
}  // namespace isa
#endif

// Four rows against one weight row: out[r] = x_r . w (exact int64; with
// kInt32Accumulate, int32 sums the codegen proved cannot overflow).
template <class W, bool kInt32Accumulate>
inline void dot4(const std::int16_t* x0, const std::int16_t* x1, const std::int16_t* x2, const std::int16_t* x3,
                 const W* w, int cols, std::int64_t* out) {
  const std::int16_t* const x[4] = {x0, x1, x2, x3};
  isa::Dots::dot4<W, kInt32Accumulate>(x, w, cols, out);
}

// One row against one weight row, same integers as dot4.
template <class W, bool kInt32Accumulate>
inline std::int64_t dot1(const std::int16_t* x, const W* w, int cols) {
  return isa::Dots::dot1<W, kInt32Accumulate>(x, w, cols);
}

// Several rows through one layer (several humans or several candidate
// actions): y[r][o] = act(requantize(init_rows[r][o] + W[o][0..cols) . x[r])),
// init_rows[r] pointing at row r's starting accumulators (the bias, or the
// bias plus a part of the layer computed ahead). Bit-identical to the
// reference. Widths: the generated code's UnrolledWidths.
template <class W, bool kInt32Accumulate = false, class Widths = UnrolledWidths<>>
void dense_rows_opt(const InputRows& in, const WeightRows<W>& wr, const Requantization& q, const OutputRows& y) {
  isa::dense_rows<W, kInt32Accumulate, Widths>(in, wr, q, y);
}

// acc[r][o] = bias[o] + W[o][0..cols) . x[r], no requantization: the part of
// a split layer that is computed ahead (once per decision or per action).
template <class W, class Widths = UnrolledWidths<>>
void dense_rows_accumulate_opt(const InputRows& in, const WeightRows<W>& wr, const std::int64_t* bias,
                               const AccumulatorRows& acc) {
  isa::dense_rows_accumulate<W, Widths>(in, wr, bias, acc);
}

}  // namespace dsarl::q
