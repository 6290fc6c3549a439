// The fixed-point kernels: the one rounding rule, requantization, and the
// optimized kernels bit-exact with the reference ones on generated vectors.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

#include "dsarl/runtime/nn/kernels.hpp"
#include "dsarl/runtime/numeric/qmath.hpp"

namespace q = dsarl::q;

TEST(QMath, RoundShiftIsHalfUpForBothSigns) {
  EXPECT_EQ(q::round_shift(5, 1), 3);    // 2.5 -> 3
  EXPECT_EQ(q::round_shift(-5, 1), -2);  // -2.5 -> -2 (ties toward +inf)
  EXPECT_EQ(q::round_shift(-6, 1), -3);
  EXPECT_EQ(q::round_shift(7, 2), 2);    // 1.75 -> 2
  EXPECT_EQ(q::round_shift(-7, 2), -2);  // -1.75 -> -2
  EXPECT_EQ(q::round_shift(-2, 2), 0);   // -0.5 -> 0
  EXPECT_EQ(q::round_shift(-3, 2), -1);  // -0.75 -> -1
}

TEST(QMath, RoundDivMatchesTheRuleExactly) {
  for (std::int64_t a = -50; a <= 50; ++a) {
    for (std::int64_t b = 1; b <= 7; ++b) {
      // floor(a / b + 1/2) computed in exact rationals: floor((2a + b) / 2b).
      const std::int64_t num = 2 * a + b, den = 2 * b;
      const std::int64_t expect = num >= 0 ? num / den : -((-num + den - 1) / den);
      EXPECT_EQ(q::round_div(a, b), expect) << a << "/" << b;
    }
  }
}

TEST(QMath, SaturationIsSymmetric) {
  EXPECT_EQ(q::saturate16(40000), 32767);
  EXPECT_EQ(q::saturate16(-40000), -32767);  // never -32768: pair products stay exact in int32
  EXPECT_EQ(q::saturate16(-32768), -32767);
  EXPECT_EQ(q::requantize16(1 << 20, {16384, 1}), 32767);
}

TEST(QMath, RequantizeAppliesTheMultiplierWithOneRounding) {
  // 0.75 = 24576 * 2^-15
  EXPECT_EQ(q::requantize16(1000, {24576, 15}), 750);
  EXPECT_EQ(q::requantize16(2, {24576, 15}), 2);    // 1.5 -> 2
  EXPECT_EQ(q::requantize16(-2, {24576, 15}), -1);  // -1.5 -> -1
  EXPECT_EQ(q::requantize32(-(std::int64_t{1} << 40), {16384, 14}), INT32_MIN);
}

// The multiply-high requantization (nn/kernels_portable.hpp) against qmath's, on
// accumulators around every range boundary, every shift, both activations.
TEST(QMath, FastRequantizationEqualsRequantize16) {
  std::mt19937_64 rng(7);
  const std::int64_t edges[] = {0,
                                1,
                                -1,
                                (std::int64_t{1} << 31),
                                -(std::int64_t{1} << 31),
                                (std::int64_t{1} << 42) - 1,
                                -(std::int64_t{1} << 42),
                                std::int64_t{1} << 42,
                                -(std::int64_t{1} << 42) - 1,
                                (std::int64_t{1} << 46) - 1,
                                -(std::int64_t{1} << 46) + 1};
  for (int shift = 1; shift <= 40; ++shift) {
    for (int trial = 0; trial < 3000; ++trial) {
      const q::Multiplier m{trial == 0 ? 0 : 16384 + static_cast<std::int32_t>(rng() % 16384), shift};
      std::int64_t acc;
      if (trial < 11) {
        acc = edges[trial];
      } else {
        const int bits = 1 + static_cast<int>(rng() % 46);
        acc = static_cast<std::int64_t>(rng() & ((std::uint64_t{1} << bits) - 1));
        if (rng() & 1) acc = -acc;
      }
      const std::int16_t v = q::requantize16(acc, m);
      ASSERT_EQ((q::requantize16_act<false>(acc, m)), v) << acc << " " << m.mult << " " << shift;
      ASSERT_EQ((q::requantize16_act<true>(acc, m)), v < 0 ? 0 : v) << acc << " " << m.mult << " " << shift;
      if (shift >= 27 && shift <= 33) {
        ASSERT_EQ((q::requantize16_act<false, true>(acc, m)), v) << acc << " " << m.mult << " " << shift;
        ASSERT_EQ((q::requantize16_act<true, true>(acc, m)), v < 0 ? 0 : v) << acc << " " << m.mult << " " << shift;
      }
    }
  }
}

namespace {

template <class W>
std::vector<W> random_weights(std::mt19937& rng, std::size_t n, int qmax) {
  std::uniform_int_distribution<int> d(-qmax, qmax);
  std::vector<W> v(n);
  for (auto& x : v) x = static_cast<W>(d(rng));
  return v;
}

// Optimized dense_rows_opt against the reference, row by row, for odd and even
// widths, row counts that are and are not multiples of four, extreme values.
template <class W, bool kInt32>
void check_dense(int qmax, std::uint32_t seed) {
  std::mt19937 rng(seed);
  for (int trial = 0; trial < 40; ++trial) {
    const int cols = 1 + static_cast<int>(rng() % 70);
    const int out = 1 + static_cast<int>(rng() % 40);
    const int rows = 1 + static_cast<int>(rng() % 11);
    const bool relu = (rng() & 1) != 0;
    std::vector<std::int16_t> x = random_weights<std::int16_t>(rng, static_cast<std::size_t>(rows) * cols, 32767);
    if (trial % 5 == 0) {
      for (auto& v : x) v = (rng() & 1) ? 32767 : -32767;  // worst case for the int32 pair sums
    }
    const std::vector<W> w = random_weights<W>(rng, static_cast<std::size_t>(out) * cols, qmax);
    std::vector<std::int64_t> bias(static_cast<std::size_t>(out));
    std::vector<q::Multiplier> rq(static_cast<std::size_t>(out));
    for (int o = 0; o < out; ++o) {
      bias[static_cast<std::size_t>(o)] = static_cast<std::int64_t>(rng() % 2000001) - 1000000;
      rq[static_cast<std::size_t>(o)] = {16384 + static_cast<std::int32_t>(rng() % 16384),
                                         20 + static_cast<std::int32_t>(rng() % 14)};
    }
    std::vector<const std::int64_t*> init(static_cast<std::size_t>(rows), bias.data());
    std::vector<std::int16_t> y_opt(static_cast<std::size_t>(rows) * out), y_ref(y_opt.size());
    q::dense_rows_opt<W, kInt32>({x.data(), cols, rows}, {w.data(), cols, cols, out}, {init.data(), rq.data(), relu},
                                 {y_opt.data(), out});
    std::vector<std::int64_t> acc(static_cast<std::size_t>(out));
    for (int r = 0; r < rows; ++r) {
      q::dense_ref(x.data() + static_cast<std::size_t>(r) * cols, cols, w.data(), bias.data(), rq.data(), out, relu,
                   acc.data(), y_ref.data() + static_cast<std::size_t>(r) * out);
    }
    ASSERT_EQ(y_opt, y_ref) << "trial " << trial << " cols " << cols << " rows " << rows;
  }
}

}  // namespace

TEST(Kernels, DenseInt16OptimizedIsBitExact) { check_dense<std::int16_t, false>(32767, 1); }
TEST(Kernels, DenseInt8OptimizedIsBitExact) { check_dense<std::int8_t, false>(127, 2); }
TEST(Kernels, DenseInt8Int32AccumulationIsBitExact) { check_dense<std::int8_t, true>(127, 3); }

// The raw accumulators of the optimized dot products against the reference's
// int64 sums: widths past one int32 chunk of the x86 kernel (256 columns) and
// the inputs that make the partial sums largest (every product of one sign at
// the full int16 range, and weights whose low byte is 255).
template <class W>
void check_exact_dots(int qmax, std::uint32_t seed) {
  std::mt19937 rng(seed);
  for (int trial = 0; trial < 24; ++trial) {
    const int cols = trial < 8 ? 250 + trial * 47 : 1 + static_cast<int>(rng() % 700);
    std::vector<std::int16_t> x = random_weights<std::int16_t>(rng, static_cast<std::size_t>(4) * cols, 32767);
    std::vector<W> w = random_weights<W>(rng, static_cast<std::size_t>(cols), qmax);
    if (trial % 3 == 0) {
      const W big = static_cast<W>(qmax);  // 32767 = 127 * 256 + 255: both halves at their largest
      for (auto& v : w) v = (rng() & 1) ? big : static_cast<W>(-qmax);
      for (int k = 0; k < cols; ++k) {
        const std::int16_t sign = w[static_cast<std::size_t>(k)] > 0 ? 1 : -1;
        for (int r = 0; r < 4; ++r)
          x[static_cast<std::size_t>(r) * cols + k] = static_cast<std::int16_t>((r % 2 ? -sign : sign) * 32767);
      }
    }
    std::int64_t got[4];
    q::dot4<W, false>(x.data(), x.data() + cols, x.data() + 2 * cols, x.data() + 3 * cols, w.data(), cols, got);
    for (int r = 0; r < 4; ++r) {
      std::int64_t want = 0;
      q::dense_accumulate_ref(x.data() + static_cast<std::size_t>(r) * cols, cols, w.data(), cols, 1, &want);
      ASSERT_EQ(got[r], want) << "dot4, trial " << trial << " cols " << cols << " row " << r;
      ASSERT_EQ((q::dot1<W, false>(x.data() + static_cast<std::size_t>(r) * cols, w.data(), cols)), want)
          << "dot1, trial " << trial << " cols " << cols << " row " << r;
    }
    if (trial % 3 == 0 && static_cast<std::int64_t>(cols) * qmax * 32767 > (std::int64_t{1} << 31)) {
      EXPECT_GT(std::abs(got[0]), std::int64_t{1} << 31) << "the worst case must exceed int32, or it tests nothing";
    }
  }
}

TEST(Kernels, Int16DotProductsAreExactPastInt32) { check_exact_dots<std::int16_t>(32767, 4); }
TEST(Kernels, Int8DotProductsAreExactPastInt32) { check_exact_dots<std::int8_t>(127, 5); }

TEST(Kernels, SplitLayerEqualsWholeLayer) {
  // [a | b] . x computed as (bias + W_b . x_b) then + W_a . x_a: what the
  // hoisted engine does with the local maps and the attention mean terms.
  std::mt19937 rng(4);
  const int ca = 13, cb = 48, out = 30, cols = ca + cb;
  const auto x = random_weights<std::int16_t>(rng, cols, 32767);
  const auto w = random_weights<std::int16_t>(rng, static_cast<std::size_t>(out) * cols, 32767);
  std::vector<std::int64_t> bias(out, 12345);
  std::vector<q::Multiplier> rq(out, q::Multiplier{20000, 30});
  std::vector<std::int64_t> part(out), acc(out);
  q::dense_rows_accumulate_opt<std::int16_t>({x.data() + ca, cols, 1}, {w.data() + ca, cols, cb, out}, bias.data(),
                                             {part.data(), out});
  const std::int64_t* init[1] = {part.data()};
  std::vector<std::int16_t> y_split(out), y_whole(out);
  q::dense_rows_opt<std::int16_t>({x.data(), cols, 1}, {w.data(), cols, ca, out}, {init, rq.data(), true},
                                  {y_split.data(), out});
  q::dense_ref(x.data(), cols, w.data(), bias.data(), rq.data(), out, true, acc.data(), y_whole.data());
  EXPECT_EQ(y_split, y_whole);
}

#if defined(DSARL_KERNELS_AVX2)
// The x86 output-stationary kernels on blocked weights against the reference,
// over a column range [col0, col0 + cols) of a wider matrix as the hoisted
// engine uses them: odd widths and ones past one int32 chunk (256 columns),
// output counts that are not multiples of the 8-output block, relu on and
// off, layers all in the fast requantization range and ones with every shift,
// starting accumulators up to 2^46, and the extremes (+-32767 activations
// and weights, products all of one sign, weights whose low byte is 255).
TEST(Kernels, BlockedInt16KernelsAreBitExact) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 400; ++trial) {
    const int cols = trial < 16 ? 250 + trial * 23 : 1 + static_cast<int>(rng() % 160);
    const int col0 = 2 * static_cast<int>(rng() % 8);
    const int in = col0 + cols + static_cast<int>(rng() % 4);
    const int out = 1 + static_cast<int>(rng() % 40);
    const int rows = 1 + static_cast<int>(rng() % 11);
    const bool relu = (rng() & 1) != 0;
    const bool fast_range = trial % 4 != 3;
    std::vector<std::int16_t> x = random_weights<std::int16_t>(rng, static_cast<std::size_t>(rows) * in, 32767);
    std::vector<std::int16_t> w = random_weights<std::int16_t>(rng, static_cast<std::size_t>(out) * in, 32767);
    if (trial % 3 == 0) {
      for (auto& v : w) v = (rng() & 1) ? 32767 : -32767;  // 32767 = 127 * 256 + 255: both halves at their largest
      for (int r = 0; r < rows; ++r) {
        for (int k = 0; k < in; ++k) {
          const int sign = w[static_cast<std::size_t>(k)] > 0 ? 1 : -1;  // output 0's products all of one sign
          x[static_cast<std::size_t>(r) * in + k] = static_cast<std::int16_t>((r % 2 ? -sign : sign) * 32767);
        }
      }
    }
    std::vector<std::int16_t> blocked(static_cast<std::size_t>(q::blocked_weight_count(in, out)), 0);
    for (int o = 0; o < out; ++o) {
      for (int k = 0; k < in; ++k) {
        q::set_blocked_weight(blocked.data(), o, k, in, w[static_cast<std::size_t>(o) * in + k]);
      }
    }
    std::vector<std::int64_t> bias(static_cast<std::size_t>(out));
    std::vector<q::Multiplier> rq(static_cast<std::size_t>(out));
    for (int o = 0; o < out; ++o) {
      const int bits = 1 + static_cast<int>(rng() % 46);
      bias[static_cast<std::size_t>(o)] =
          static_cast<std::int64_t>(rng() % (std::uint64_t{1} << bits)) * ((rng() & 1) ? 1 : -1);
      const std::int32_t shift =
          fast_range ? 27 + static_cast<std::int32_t>(rng() % 7) : 1 + static_cast<std::int32_t>(rng() % 40);
      rq[static_cast<std::size_t>(o)] = {(rng() % 16) == 0 ? 0 : 16384 + static_cast<std::int32_t>(rng() % 16384),
                                         shift};
    }
    // Each row its own starting accumulators, as the hoisted engine's.
    std::vector<std::vector<std::int64_t>> init(static_cast<std::size_t>(rows), bias);
    std::vector<const std::int64_t*> init_rows;
    for (auto& row : init) {
      for (auto& v : row) v += static_cast<std::int64_t>(rng() % 2000001) - 1000000;
      init_rows.push_back(row.data());
    }
    std::vector<std::int16_t> y_opt(static_cast<std::size_t>(rows) * out), y_ref(y_opt.size());
    q::dense_rows_blocked({x.data() + col0, in, rows}, {blocked.data(), in, col0, cols, out},
                          {init_rows.data(), rq.data(), relu}, {y_opt.data(), out});
    std::vector<std::int64_t> acc_opt(static_cast<std::size_t>(rows) * out);
    q::dense_rows_accumulate_blocked({x.data() + col0, in, rows}, {blocked.data(), in, col0, cols, out}, bias.data(),
                                     {acc_opt.data(), out});
    for (int r = 0; r < rows; ++r) {
      std::vector<std::int64_t> acc = init[static_cast<std::size_t>(r)];
      const std::int16_t* xr = x.data() + static_cast<std::size_t>(r) * in + col0;
      q::dense_accumulate_ref(xr, cols, w.data() + col0, in, out, acc.data());
      q::requantize_ref(acc.data(), rq.data(), out, relu, y_ref.data() + static_cast<std::size_t>(r) * out);
      std::vector<std::int64_t> acc_ref = bias;
      q::dense_accumulate_ref(xr, cols, w.data() + col0, in, out, acc_ref.data());
      for (int o = 0; o < out; ++o) {
        ASSERT_EQ(acc_opt[static_cast<std::size_t>(r) * out + o], acc_ref[static_cast<std::size_t>(o)])
            << "accumulate, trial " << trial << " cols " << cols << " row " << r << " output " << o;
      }
    }
    ASSERT_EQ(y_opt, y_ref) << "trial " << trial << " col0 " << col0 << " cols " << cols << " out " << out << " rows "
                            << rows << " relu " << relu << " fast " << fast_range;
  }
}
#endif

TEST(Kernels, MeanRoundsHalfUp) {
  const std::int16_t rows[3][2] = {{1, -1}, {2, -2}, {2, -2}};  // means 5/3, -5/3
  std::int16_t mean[2];
  q::mean_rows_ref(&rows[0][0], 3, 2, 2, mean);
  EXPECT_EQ(mean[0], 2);
  EXPECT_EQ(mean[1], -2);
  const std::int16_t two[2][1] = {{1}, {2}};  // 1.5 -> 2
  q::mean_rows_ref(&two[0][0], 2, 1, 1, mean);
  EXPECT_EQ(mean[0], 2);
}

TEST(Kernels, SoftmaxWeightsSumToOneAndFollowExp) {
  // Logit scale 2^-10 per step: logits 0, -1024, -2048 are 0, -1, -2.
  const q::Multiplier to_q16{16384, 8};  // 2^-10 * 2^16 = 64 = 16384 * 2^-8
  const std::int16_t logits[3] = {0, -1024, -2048};
  std::int32_t w[3];
  q::softmax_q15_ref(logits, 3, to_q16, w);
  const double e1 = 0.36787944117144233, e2 = 0.1353352832366127, s = 1 + e1 + e2;
  EXPECT_NEAR(w[0] / 32768.0, 1 / s, 2e-4);
  EXPECT_NEAR(w[1] / 32768.0, e1 / s, 2e-4);
  EXPECT_NEAR(w[2] / 32768.0, e2 / s, 2e-4);
  EXPECT_NEAR(w[0] + w[1] + w[2], 32768, 2);
  // Shift invariance: the maximum is subtracted first.
  const std::int16_t shifted[3] = {20000, 18976, 17952};
  std::int32_t w2[3];
  q::softmax_q15_ref(shifted, 3, to_q16, w2);
  EXPECT_EQ(w2[0], w[0]);
  EXPECT_EQ(w2[2], w[2]);
  // One human: weight exactly one.
  q::softmax_q15_ref(logits, 1, to_q16, w);
  EXPECT_EQ(w[0], 32768);
}
