// The 32-bit paths of the Q16.16 functions and of the mean and softmax
// kernels (fewer instructions on a Cortex-M) against the 64-bit arithmetic
// they replaced, kept here as the reference: equal on every input tried,
// exhaustively where the domain allows it. Equal outputs are what keeps
// every generated kernel's decisions bit for bit what they were.
#include <cstdint>
#include <random>

#include <gtest/gtest.h>

#include "dsarl/runtime/lookahead/features.hpp"
#include "dsarl/runtime/nn/kernels_reference.hpp"
#include "dsarl/runtime/numeric/fixed_q16.hpp"

namespace dsarl {
namespace {

using namespace q16_detail;

std::uint32_t wide_isqrt_rounded(std::uint64_t n) {
  std::uint64_t rem = n;
  std::uint64_t root = 0;
  std::uint64_t bit = std::uint64_t{1} << 62;
  while (bit > n) bit >>= 2;
  while (bit != 0) {
    if (rem >= root + bit) {
      rem -= root + bit;
      root = (root >> 1) + bit;
    } else {
      root >>= 1;
    }
    bit >>= 2;
  }
  if (rem > root) ++root;
  return static_cast<std::uint32_t>(root);
}

std::int64_t wide_atan2_q29(std::int32_t y_raw, std::int32_t x_raw) {
  const std::int64_t ay = y_raw < 0 ? -std::int64_t{y_raw} : std::int64_t{y_raw};
  const std::int64_t ax = x_raw < 0 ? -std::int64_t{x_raw} : std::int64_t{x_raw};
  if (ay == 0) return x_raw < 0 ? kPiQ29 : 0;
  if (ax == 0) return y_raw < 0 ? -kHalfPiQ29 : kHalfPiQ29;
  std::int64_t x = ax;
  std::int64_t y = ay;
  const std::int64_t larger = ax > ay ? ax : ay;
  int up = 0;
  while ((larger << up) < (std::int64_t{1} << 28)) ++up;
  int down = 0;
  while ((larger >> down) >= (std::int64_t{1} << 29)) ++down;
  x = (x << up) >> down;
  y = (y << up) >> down;
  std::int64_t z = 0;
  for (int i = 0; i < kCordicSteps; ++i) {
    const std::int64_t dx = (y < 0 ? -y : y) >> i;
    const std::int64_t dy = x >> i;
    x += dx;
    if (y >= 0) {
      y -= dy;
      z += kAtanQ29[i];
    } else {
      y += dy;
      z -= kAtanQ29[i];
    }
  }
  if (z < 0) z = 0;
  if (z > kHalfPiQ29) z = kHalfPiQ29;
  if (x_raw < 0) z = kPiQ29 - z;
  return y_raw < 0 ? -z : z;
}

SinCosQ30 wide_sin_cos_q30(std::int32_t raw) {
  const std::int64_t a45 = std::int64_t{raw} * (std::int64_t{1} << 29);
  const std::int64_t periods = floor_div(a45 + kTwoPiQ45 / 2, kTwoPiQ45);
  std::int64_t z = round_shift(a45 - periods * kTwoPiQ45, 16);
  bool flip = false;
  if (z > kHalfPiQ29) {
    z -= kPiQ29;
    flip = true;
  } else if (z < -kHalfPiQ29) {
    z += kPiQ29;
    flip = true;
  }
  std::int64_t x = kInvCordicGainQ30;
  std::int64_t y = 0;
  for (int i = 0; i < kCordicSteps; ++i) {
    const std::int64_t dx = floor_shift(y, i);
    const std::int64_t dy = floor_shift(x, i);
    if (z >= 0) {
      x -= dx;
      y += dy;
      z -= kAtanQ29[i];
    } else {
      x += dx;
      y -= dy;
      z += kAtanQ29[i];
    }
  }
  return flip ? SinCosQ30{-y, -x} : SinCosQ30{y, x};
}

std::int32_t wide_exp_raw(std::int32_t raw) {
  if (raw < -13 * 65536) return 0;
  if (raw > 11 * 65536) return kMaxRaw;
  const std::int64_t t46 = std::int64_t{raw} * kInvLn2Q30;
  const std::int64_t k = floor_shift(t46, 46);
  const std::int64_t f30 = floor_shift(t46 - k * (std::int64_t{1} << 46), 16);
  const std::int64_t u30 = round_shift(f30 * kLn2Q30, 30);
  constexpr std::int64_t kOneQ30 = std::int64_t{1} << 30;
  std::int64_t p = kOneQ30;
  for (std::int64_t n = 10; n >= 1; --n) p = kOneQ30 + round_shift(u30 * p, 30) / n;
  const std::int64_t shift = 14 - k;
  if (shift <= 0) return saturate(p << -shift);
  return saturate(round_shift(p, static_cast<int>(shift)));
}

TEST(NarrowArithmetic, SqrtEqualsTheWideMethod) {
  // Every Q16 argument below 2^22 (64.0), then random ones over the range.
  for (std::int32_t raw = 0; raw < (1 << 22); ++raw) {
    ASSERT_EQ(sqrt_raw(raw), static_cast<std::int32_t>(wide_isqrt_rounded(static_cast<std::uint64_t>(raw) << 16)))
        << raw;
  }
  std::mt19937_64 gen(1);
  for (int i = 0; i < 1000000; ++i) {
    const auto raw = static_cast<std::int32_t>(gen() & 0x7fffffff);
    ASSERT_EQ(sqrt_raw(raw), static_cast<std::int32_t>(wide_isqrt_rounded(static_cast<std::uint64_t>(raw) << 16)))
        << raw;
  }
  // isqrt_rounded itself, around the 32-bit limit 2^58, near squares and at the top.
  for (int i = 0; i < 1000000; ++i) {
    const std::uint64_t n = gen() >> (2 + gen() % 60);
    ASSERT_EQ(isqrt_rounded(n), wide_isqrt_rounded(n)) << n;
    const std::uint64_t r = gen() >> 35;
    for (std::uint64_t m : {r * r - 1, r * r, r * r + r, r * r + r + 1})
      ASSERT_EQ(isqrt_rounded(m), wide_isqrt_rounded(m));
  }
  for (std::uint64_t n : {std::uint64_t{0}, std::uint64_t{1}, (std::uint64_t{1} << 58) - 1, std::uint64_t{1} << 58,
                          (std::uint64_t{1} << 62) - 1}) {
    EXPECT_EQ(isqrt_rounded(n), wide_isqrt_rounded(n)) << n;
  }
}

TEST(NarrowArithmetic, ExpEqualsTheWideMethodOnEveryArgument) {
  for (std::int32_t raw = -14 * 65536; raw <= 12 * 65536; ++raw) ASSERT_EQ(exp_raw(raw), wide_exp_raw(raw)) << raw;
}

TEST(NarrowArithmetic, CordicEqualsTheWideMethod) {
  std::mt19937_64 gen(2);
  auto any = [&] { return static_cast<std::int32_t>(static_cast<std::uint32_t>(gen())); };
  // Features' magnitudes (|v| < 64 m) and the whole range.
  auto small = [&] { return static_cast<std::int32_t>(gen() % (1u << 23)) - (1 << 22); };
  for (int i = 0; i < 300000; ++i) {
    for (auto [y, x] : {std::pair{any(), any()}, std::pair{small(), small()}, std::pair{small(), any()}}) {
      ASSERT_EQ(atan2_q29(y, x), wide_atan2_q29(y, x)) << y << " " << x;
    }
    for (std::int32_t a : {any(), small()}) {
      const SinCosQ30 n = sin_cos_q30(a), w = wide_sin_cos_q30(a);
      ASSERT_EQ(n.sin, w.sin) << a;
      ASSERT_EQ(n.cos, w.cos) << a;
    }
  }
  for (std::int32_t v : {kMinRaw, kMinRaw + 1, -1, 0, 1, kMaxRaw}) {
    for (std::int32_t u : {kMinRaw, -1, 0, 1, kMaxRaw}) EXPECT_EQ(atan2_q29(v, u), wide_atan2_q29(v, u));
    EXPECT_EQ(sin_cos_q30(v).sin, wide_sin_cos_q30(v).sin);
    EXPECT_EQ(sin_cos_q30(v).cos, wide_sin_cos_q30(v).cos);
  }
  // sin_cos() is sin() and cos().
  for (int i = 0; i < 100000; ++i) {
    const Q16 a = Q16::from_raw(any());
    Q16 s, c;
    sin_cos(a, s, c);
    ASSERT_EQ(s, sin(a));
    ASSERT_EQ(c, cos(a));
  }
}

TEST(NarrowArithmetic, MeanAndSoftmaxEqualTheWideDivision) {
  std::mt19937_64 gen(3);
  std::int16_t rows[64][8];
  std::int16_t logits[64];
  std::int16_t mean[8];
  std::int32_t w[64];
  for (int trial = 0; trial < 20000; ++trial) {
    const int n = 1 + static_cast<int>(gen() % 64);
    const bool extreme = trial % 4 == 0;  // rows of +-32767/-32768: the sums' limits
    for (int i = 0; i < n; ++i) {
      for (auto& v : rows[i]) {
        v = extreme ? (gen() % 2 ? 32767 : -32768) : static_cast<std::int16_t>(gen());
      }
      logits[i] = static_cast<std::int16_t>(gen());
    }
    q::mean_rows_ref(&rows[0][0], n, 8, 8, mean);
    for (int k = 0; k < 8; ++k) {
      std::int64_t sum = 0;
      for (int i = 0; i < n; ++i) sum += rows[i][k];
      ASSERT_EQ(mean[k], q::saturate16(q::round_div(sum, n)));
    }
    const q::Multiplier to_q16{static_cast<std::int32_t>(16384 + gen() % 16384),
                               static_cast<std::int32_t>(1 + gen() % 20)};
    q::softmax_q15_ref(logits, n, to_q16, w);
    std::int32_t m = logits[0];
    for (int i = 1; i < n; ++i) m = logits[i] > m ? logits[i] : m;
    std::int64_t e[64];
    std::int64_t sum = 0;
    for (int i = 0; i < n; ++i) {
      e[i] = exp(Q16::from_raw(q::saturate32(q::apply_multiplier(std::int64_t{logits[i]} - m, to_q16)))).raw;
      sum += e[i];
    }
    for (int i = 0; i < n; ++i) ASSERT_EQ(w[i], q::round_div(e[i] << 15, sum)) << n << " " << i;
  }
}

}  // namespace
}  // namespace dsarl
