// On-target test program: the Armv7E-M layer kernels (unrolled widths of
// UnrolledWidths, the word-aligned and odd-stride row kernels, the LDM
// accumulate) at widths other than the shipped model's, against the
// reference kernels, on the core they are written for. Prints
//   kernel_widths cases <n> mismatches <m>
// and exits 1 on any mismatch. No heap: static buffers, an LCG.
#include <cstdint>
#include <initializer_list>

#include "decision_text.hpp"
#include "dsarl/runtime/nn/kernels.hpp"
#include "entry.hpp"
#include "semihosting.hpp"

namespace {

namespace q = dsarl::q;
using Widths = q::UnrolledWidths<q::Cols<32, 38, 48, 100>, q::Cols<13, 37, 61>, q::Cols<32, 48>>;

constexpr int kMaxStride = 200, kMaxRows = 9, kMaxOut = 24;
alignas(8) std::int16_t g_x[kMaxRows * kMaxStride];
alignas(8) std::int16_t g_w[kMaxOut * kMaxStride];
std::int64_t g_bias[kMaxOut], g_init[kMaxRows][kMaxOut], g_acc[kMaxRows * kMaxOut], g_ref_acc[kMaxOut];
const std::int64_t* g_init_rows[kMaxRows];
q::Multiplier g_rq[kMaxOut];
std::int16_t g_y[kMaxRows * kMaxOut], g_ref[kMaxOut];
std::uint32_t g_seed = 27;
dsarl_target::LineBuffer g_line;

std::uint32_t next() {
  g_seed = g_seed * 1664525u + 1013904223u;
  return g_seed >> 8;
}
std::int16_t any16() { return static_cast<std::int16_t>(static_cast<int>(next() % 65535) - 32767); }

// Mismatching outputs and accumulators of one case.
int check(int cols, int col0, int stride, int x_stride, int out, int rows, bool relu, bool fast) {
  for (int i = 0; i < rows * x_stride; ++i) g_x[i] = any16();
  for (int i = 0; i < out * stride; ++i) g_w[i] = any16();
  for (int o = 0; o < out; ++o) {
    g_bias[o] = static_cast<std::int64_t>(static_cast<int>(next() % 2000001) - 1000000) * 1000;
    const int shift = fast ? 27 + static_cast<int>(next() % 7) : 14 + static_cast<int>(next() % 26);
    g_rq[o] = {16384 + static_cast<std::int32_t>(next() % 16384), shift};
  }
  for (int r = 0; r < rows; ++r) {
    for (int o = 0; o < out; ++o) g_init[r][o] = g_bias[o] + static_cast<int>(next() % 2000001) - 1000000;
    g_init_rows[r] = g_init[r];
  }
  q::dense_rows_opt<std::int16_t, false, Widths>({g_x + col0, x_stride, rows}, {g_w + col0, stride, cols, out},
                                                 {g_init_rows, g_rq, relu}, {g_y, out});
  q::dense_rows_accumulate_opt<std::int16_t, Widths>({g_x + col0, x_stride, rows}, {g_w + col0, stride, cols, out},
                                                     g_bias, {g_acc, out});
  int bad = 0;
  for (int r = 0; r < rows; ++r) {
    for (int o = 0; o < out; ++o) g_ref_acc[o] = g_init[r][o];
    q::dense_accumulate_ref(g_x + r * x_stride + col0, cols, g_w + col0, stride, out, g_ref_acc);
    q::requantize_ref(g_ref_acc, g_rq, out, relu, g_ref);
    for (int o = 0; o < out; ++o) bad += g_y[r * out + o] != g_ref[o];
    for (int o = 0; o < out; ++o) g_ref_acc[o] = g_bias[o];
    q::dense_accumulate_ref(g_x + r * x_stride + col0, cols, g_w + col0, stride, out, g_ref_acc);
    for (int o = 0; o < out; ++o) bad += g_acc[r * out + o] != g_ref_acc[o];
  }
  return bad;
}

}  // namespace

int target_main() {
  int cases = 0, mismatches = 0;
  for (int cols : {13, 37, 48, 32, 38, 61, 100, 7, 17, 150}) {
    for (int layout = 0; layout < 4; ++layout) {
      const int col0 = layout < 2 ? 0 : (layout == 2 ? 13 : 32);
      const int stride = layout == 0 ? cols : col0 + cols + (layout == 1 ? 1 : static_cast<int>(next() % 3));
      for (int variant = 0; variant < 8; ++variant) {
        const int x_stride = (variant & 4) != 0 ? (stride + 1) / 2 * 2 : stride;  // even: the odd-stride row kernel
        const int out = 1 + static_cast<int>(next() % kMaxOut);
        const int rows = 1 + static_cast<int>(next() % kMaxRows);
        mismatches += check(cols, col0, stride, x_stride, out, rows, (variant & 1) != 0, (variant & 2) != 0);
        ++cases;
      }
    }
  }
  g_line.text("kernel_widths cases");
  g_line.field(cases);
  g_line.text(" mismatches");
  g_line.field(mismatches);
  g_line.text("\n");
  dsarl_target::write(g_line.c_str());
  return mismatches == 0 ? 0 : 1;
}
