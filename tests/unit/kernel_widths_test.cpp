// The optimized layer kernels at widths other than the shipped model's
// (DSARL-like 48/32, odd 37 and 13, one past a 16-column block, one below
// 8), through every fast path this build has: the unrolled widths of
// UnrolledWidths (Armv7E-M), word-aligned and odd weight strides, split
// layers' column offsets, ReLU and not, shifts in and out of the fast
// requantization range, int16 and int8 weights, and on x86 the blocked
// kernels. Each must give the reference kernels' integers.
#include <gtest/gtest.h>

#include <cstdint>
#include <initializer_list>
#include <random>
#include <string>
#include <vector>

#include "dsarl/runtime/nn/kernels.hpp"

namespace q = dsarl::q;

namespace {

// The widths a generated model of these sizes would list (the Armv7E-M
// kernels unroll them; other builds ignore the list).
using TestWidths = q::UnrolledWidths<q::Cols<32, 38, 48, 100>, q::Cols<13, 37, 61>, q::Cols<32, 48>>;

struct Case {
  int cols, col0, stride, x_stride, out, rows;  // stride: the weights'
  bool relu, fast;
};

std::string describe(const Case& c) {
  return "cols " + std::to_string(c.cols) + " col0 " + std::to_string(c.col0) + " stride " + std::to_string(c.stride) +
         " x_stride " + std::to_string(c.x_stride) + " out " + std::to_string(c.out) + " rows " +
         std::to_string(c.rows) + " relu " + std::to_string(c.relu) + " fast " + std::to_string(c.fast);
}

struct Layer {
  std::vector<std::int16_t> x;  // rows x x_stride activations, the used ones at [col0, col0 + cols)
  std::vector<std::int16_t> w16;
  std::vector<std::int8_t> w8;
  std::vector<std::int64_t> bias;
  std::vector<q::Multiplier> rq;
  std::vector<std::vector<std::int64_t>> init;  // per row: bias + a part computed ahead
  std::vector<const std::int64_t*> init_rows;
};

Layer make_layer(const Case& c, std::mt19937& rng, bool extremes) {
  Layer L;
  std::uniform_int_distribution<int> act(-32767, 32767), w16(-32767, 32767), w8(-127, 127);
  L.x.resize(static_cast<std::size_t>(c.rows) * c.x_stride);
  for (auto& v : L.x) v = static_cast<std::int16_t>(extremes ? ((rng() & 1) ? 32767 : -32767) : act(rng));
  L.w16.resize(static_cast<std::size_t>(c.out) * c.stride);
  L.w8.resize(L.w16.size());
  for (std::size_t i = 0; i < L.w16.size(); ++i) {
    L.w16[i] = static_cast<std::int16_t>(extremes ? ((rng() & 1) ? 32767 : -32767) : w16(rng));
    L.w8[i] = static_cast<std::int8_t>(w8(rng));
  }
  for (int o = 0; o < c.out; ++o) {
    const int bits = 1 + static_cast<int>(rng() % 40);
    L.bias.push_back(static_cast<std::int64_t>(rng() % (std::uint64_t{1} << bits)) * ((rng() & 1) ? 1 : -1));
    const std::int32_t shift =
        c.fast ? 27 + static_cast<std::int32_t>(rng() % 7) : 14 + static_cast<std::int32_t>(rng() % 26);
    L.rq.push_back({(rng() % 16) == 0 ? 0 : 16384 + static_cast<std::int32_t>(rng() % 16384), shift});
  }
  for (int r = 0; r < c.rows; ++r) {
    L.init.push_back(L.bias);
    for (auto& v : L.init.back()) v += static_cast<std::int64_t>(rng() % 2000001) - 1000000;
  }
  for (const auto& row : L.init) L.init_rows.push_back(row.data());
  return L;
}

// The reference: row by row, int64, qmath's requantization.
template <class W>
std::vector<std::int16_t> reference_rows(const Case& c, const Layer& L, const std::vector<W>& w) {
  std::vector<std::int16_t> y(static_cast<std::size_t>(c.rows) * c.out);
  for (int r = 0; r < c.rows; ++r) {
    std::vector<std::int64_t> acc = L.init[static_cast<std::size_t>(r)];
    q::dense_accumulate_ref(L.x.data() + static_cast<std::size_t>(r) * c.x_stride + c.col0, c.cols, w.data() + c.col0,
                            c.stride, c.out, acc.data());
    q::requantize_ref(acc.data(), L.rq.data(), c.out, c.relu, y.data() + static_cast<std::size_t>(r) * c.out);
  }
  return y;
}

template <class W, bool kInt32>
std::vector<std::int16_t> optimized_rows(const Case& c, const Layer& L, const std::vector<W>& w) {
  std::vector<std::int16_t> y(static_cast<std::size_t>(c.rows) * c.out);
  q::dense_rows_opt<W, kInt32, TestWidths>({L.x.data() + c.col0, c.x_stride, c.rows},
                                           {w.data() + c.col0, c.stride, c.cols, c.out},
                                           {L.init_rows.data(), L.rq.data(), c.relu}, {y.data(), c.out});
  return y;
}

template <class W>
void expect_accumulate_exact(const Case& c, const Layer& L, const std::vector<W>& w) {
  std::vector<std::int64_t> got(static_cast<std::size_t>(c.rows) * c.out);
  q::dense_rows_accumulate_opt<W, TestWidths>({L.x.data() + c.col0, c.x_stride, c.rows},
                                              {w.data() + c.col0, c.stride, c.cols, c.out}, L.bias.data(),
                                              {got.data(), c.out});
  for (int r = 0; r < c.rows; ++r) {
    std::vector<std::int64_t> want = L.bias;
    q::dense_accumulate_ref(L.x.data() + static_cast<std::size_t>(r) * c.x_stride + c.col0, c.cols, w.data() + c.col0,
                            c.stride, c.out, want.data());
    for (int o = 0; o < c.out; ++o) {
      ASSERT_EQ(got[static_cast<std::size_t>(r) * c.out + o], want[static_cast<std::size_t>(o)])
          << "accumulate, " << describe(c) << " row " << r << " output " << o;
    }
  }
}

// Every width with its own stride (odd widths: odd strides), one wider (a
// split layer's part), and offsets into a wider matrix.
std::vector<Case> cases(std::mt19937& rng) {
  std::vector<Case> v;
  for (int cols : {13, 37, 48, 32, 38, 61, 100, 7, 17, 150}) {
    for (int layout = 0; layout < 4; ++layout) {
      const int col0 = layout < 2 ? 0 : (layout == 2 ? 13 : 32);  // 13: the maps' columns after the action features
      const int stride = layout == 0 ? cols : col0 + cols + (layout == 1 ? 1 : static_cast<int>(rng() % 3));
      for (int variant = 0; variant < 8; ++variant) {
        // Activation rows as wide as the weight rows, or rounded up to even
        // (the hoisted engine's feature rows against mlp1's odd-width weights).
        const int x_stride = (variant & 4) != 0 ? (stride + 1) / 2 * 2 : stride;
        const int out = 1 + static_cast<int>(rng() % 24);
        const int rows = 1 + static_cast<int>(rng() % 9);
        v.push_back({cols, col0, stride, x_stride, out, rows, (variant & 1) != 0, (variant & 2) != 0});
      }
    }
  }
  return v;
}

}  // namespace

TEST(KernelWidths, Int16RowsAreBitExactAtOtherWidths) {
  std::mt19937 rng(27);
  int n = 0;
  for (const Case& c : cases(rng)) {
    const Layer L = make_layer(c, rng, ++n % 5 == 0);
    ASSERT_EQ((optimized_rows<std::int16_t, false>(c, L, L.w16)), reference_rows(c, L, L.w16)) << describe(c);
    expect_accumulate_exact(c, L, L.w16);
  }
}

TEST(KernelWidths, Int8RowsAreBitExactAtOtherWidths) {
  std::mt19937 rng(28);
  for (const Case& c : cases(rng)) {
    const Layer L = make_layer(c, rng, false);
    ASSERT_EQ((optimized_rows<std::int8_t, false>(c, L, L.w8)), reference_rows(c, L, L.w8)) << describe(c);
    // int32 row sums (what the codegen proves for int32 layers): at most
    // 150 * 127 * 32767 < 2^31 here.
    ASSERT_EQ((optimized_rows<std::int8_t, true>(c, L, L.w8)), reference_rows(c, L, L.w8)) << describe(c);
    expect_accumulate_exact(c, L, L.w8);
  }
}

#if defined(DSARL_KERNELS_AVX2)
// The x86 blocked kernels on the same cases (even column offsets: what the
// hoisted engine hands them).
TEST(KernelWidths, BlockedRowsAreBitExactAtOtherWidths) {
  std::mt19937 rng(29);
  for (const Case& c : cases(rng)) {
    if (c.col0 % 2 != 0) continue;
    const Layer L = make_layer(c, rng, false);
    std::vector<std::int16_t> blocked(static_cast<std::size_t>(q::blocked_weight_count(c.stride, c.out)), 0);
    for (int o = 0; o < c.out; ++o) {
      for (int k = 0; k < c.stride; ++k) {
        q::set_blocked_weight(blocked.data(), o, k, c.stride, L.w16[static_cast<std::size_t>(o) * c.stride + k]);
      }
    }
    std::vector<std::int16_t> y(static_cast<std::size_t>(c.rows) * c.out);
    q::dense_rows_blocked({L.x.data() + c.col0, c.x_stride, c.rows}, {blocked.data(), c.stride, c.col0, c.cols, c.out},
                          {L.init_rows.data(), L.rq.data(), c.relu}, {y.data(), c.out});
    ASSERT_EQ(y, reference_rows(c, L, L.w16)) << describe(c);
  }
}
#endif
