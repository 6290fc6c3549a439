// The argument structs of the multi-row layer kernels (CMSIS-NN's style:
// a few small structs instead of a dozen positional integers), and the
// compile-time column counts that generated code hands to the kernels.
#pragma once

#include <cstdint>
#include <type_traits>

#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl::q {

// Activation rows read by a kernel.
struct InputRows {
  const std::int16_t* x;  // row r's first activation at x + r * stride
  int stride;             // int16 elements from one row to the next
  int rows;               // rows to compute, >= 0
};

// `out` weight rows, of which a kernel uses the columns [0, cols). A layer
// that is split into parts computed at different times passes its weights
// from the part's first column on (w = layer weights + col0).
template <class W>
struct WeightRows {
  const W* w;  // output o's weight row at w + o * stride (row-major, torch's nn.Linear layout)
  int stride;  // the layer's full input width
  int cols;    // columns used, >= 0
  int out;     // outputs, >= 0
};

// The x86 blocked weight layout of a whole layer (blocked_weights.hpp) and
// the column range [col0, col0 + cols) a kernel uses.
struct BlockedWeights {
  const std::int16_t* wb;  // blocked_weight_count(in, out) int16
  int in;                  // the layer's full input width
  int col0;                // first column used, even
  int cols;                // columns used
  int out;                 // outputs
};

// How accumulators become int16 outputs.
struct Requantization {
  const std::int64_t* const* init_rows;  // row r's starting accumulators, one per output (bias, or bias + a part)
  const Multiplier* rq;                  // one multiplier per output
  bool relu;                             // ReLU after requantization
};

// int16 output rows.
struct OutputRows {
  std::int16_t* y;  // row r's first output at y + r * stride
  int stride;
};

// int64 accumulator rows (a split layer's part computed ahead).
struct AccumulatorRows {
  std::int64_t* acc;  // row r's first accumulator at acc + r * stride
  int stride;
};

// A list of column counts known at compile time.
template <int... kCols>
struct Cols {};

// The column counts the generated code passes to the layer kernels, emitted
// by the codegen as a template argument of decide_hoisted so that the
// Armv7E-M kernels unroll exactly those widths and no others (code size):
//   WordRows:      requantized layer calls whose weight rows are all
//                  word-aligned (even stride);
//   OddStrideRows: requantized ReLU calls whose weight stride is odd;
//   Accumulated:   split-layer parts computed ahead, even stride.
// Any other width, and every width on the other ISAs, takes a loop that
// gives the same integers; the lists change speed, never results.
template <class WordRows = Cols<>, class OddStrideRows = Cols<>, class AccumulatedRows = Cols<>>
struct UnrolledWidths {
  using Word = WordRows;
  using OddStride = OddStrideRows;
  using Accumulated = AccumulatedRows;
};

// f(std::integral_constant<int, N>{}) when cols is one of kCols, else
// f(std::integral_constant<int, 0>{}) (0: the width is only known at run time).
template <class F>
inline void with_width(Cols<>, int, F&& f) {
  f(std::integral_constant<int, 0>{});
}
template <int kFirst, int... kRest, class F>
inline void with_width(Cols<kFirst, kRest...>, int cols, F&& f) {
  if (cols == kFirst) {
    f(std::integral_constant<int, kFirst>{});
  } else {
    with_width(Cols<kRest...>{}, cols, static_cast<F&&>(f));
  }
}

// True when cols is one of kCols.
template <int... kCols>
constexpr bool is_listed(Cols<kCols...>, int cols) {
  return ((cols == kCols) || ... || false);
}

}  // namespace dsarl::q
