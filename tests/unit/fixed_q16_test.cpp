// Q16.16 fixed point (runtime/fixed_q16.hpp): exact rounding and saturation of
// the arithmetic, accuracy of the math functions against <cmath>, and the
// feature and step-rule templates instantiated with Q16 against double.
#include "dsarl/runtime/numeric/fixed_q16.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "dsarl/runtime/lookahead/action_space.hpp"
#include "dsarl/runtime/lookahead/features.hpp"
#include "dsarl/runtime/lookahead/step_rules.hpp"

namespace dsarl {
namespace {

constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();
constexpr double kRaw = 1.0 / 65536.0;  // one raw unit
constexpr double kPi = 3.14159265358979323846;

Q16 raw(std::int32_t r) { return Q16::from_raw(r); }

// Q16 inputs and their exact double values, so that double and fixed point
// start from the same numbers and only their arithmetic differs.
Q16 quantize(double v) { return Q16::from_double(v); }

// The edge and tie values every exact-arithmetic test goes through.
std::vector<std::int32_t> edge_raws() {
  return {0,      1,     -1,     2,    -2,       3,    -3,       32767,   32768,      -32768,     65535,        65536,
          -65536, 98304, -98304, kMax, kMax - 1, kMin, kMin + 1, 1 << 30, -(1 << 30), 46341 << 8, -(46341 << 8)};
}

// An independent reference for the rounding rule: long double holds the
// int64 products and quotients below exactly on x86-64 (64-bit mantissa).
// Measured errors go to the test report (--gtest_output=xml).
void record(const char* key, double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  ::testing::Test::RecordProperty(key, text);
}

bool long_double_is_exact() { return std::numeric_limits<long double>::digits >= 64; }

std::int64_t clamp32(long double v) {
  if (v > static_cast<long double>(kMax)) return kMax;
  if (v < static_cast<long double>(kMin)) return kMin;
  return static_cast<std::int64_t>(v);
}

TEST(FixedQ16, ConstructionFromIntSaturates) {
  static_assert(Q16(1).raw == 65536, "constexpr");
  EXPECT_EQ(Q16(-3).raw, -3 * 65536);
  EXPECT_EQ(Q16(32767).raw, 32767 * 65536);
  EXPECT_EQ(Q16(-32768).raw, kMin);
  EXPECT_EQ(Q16(32768).raw, kMax);
  EXPECT_EQ(Q16(-32769).raw, kMin);
  EXPECT_EQ(Q16(std::numeric_limits<int>::max()).raw, kMax);
  EXPECT_EQ(Q16(std::numeric_limits<int>::min()).raw, kMin);
  EXPECT_EQ(Q16().raw, 0);
}

TEST(FixedQ16, FromDoubleRoundsHalfTowardPlusInfinityAndSaturates) {
  static_assert(Q16(0.5).raw == 32768, "constexpr");
  static_assert(Q16::from_double(-0.01).raw == -655, "-655.36 rounds to -655");
  EXPECT_EQ(quantize(0.5 * kRaw).raw, 1);   // tie -> up
  EXPECT_EQ(quantize(-0.5 * kRaw).raw, 0);  // tie -> up, not away from zero
  EXPECT_EQ(quantize(1.5 * kRaw).raw, 2);
  EXPECT_EQ(quantize(-1.5 * kRaw).raw, -1);
  EXPECT_EQ(quantize(-2.5 * kRaw).raw, -2);
  EXPECT_EQ(quantize(-2.5000001 * kRaw).raw, -3);
  EXPECT_EQ(quantize(2.4999999 * kRaw).raw, 2);
  // Just below one half: adding 0.5 in double would round up to 1.
  EXPECT_EQ(quantize(std::nextafter(0.5, 0.0) * kRaw).raw, 0);
  EXPECT_EQ(quantize(-std::nextafter(0.5, 1.0) * kRaw).raw, -1);
  EXPECT_EQ(quantize(std::numeric_limits<double>::quiet_NaN()).raw, 0);
  EXPECT_EQ(quantize(std::numeric_limits<double>::infinity()).raw, kMax);
  EXPECT_EQ(quantize(-std::numeric_limits<double>::infinity()).raw, kMin);
  EXPECT_EQ(quantize(1e300).raw, kMax);
  EXPECT_EQ(quantize(-1e300).raw, kMin);
  EXPECT_EQ(quantize(32768.0 - 0.5 * kRaw).raw, kMax);      // rounds to 2^31: saturates
  EXPECT_EQ(quantize(32768.0 - 0.50001 * kRaw).raw, kMax);  // rounds to 2^31 - 1
  EXPECT_EQ(quantize(32768.0 - 0.6 * kRaw).raw, kMax);
  EXPECT_EQ(quantize(32768.0 - 1.6 * kRaw).raw, kMax - 1);
  EXPECT_EQ(quantize(-32768.0 - 0.5 * kRaw).raw, kMin);   // tie up to -2^31
  EXPECT_EQ(quantize(-32768.0 - 0.75 * kRaw).raw, kMin);  // below: saturates
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<std::int32_t> any(kMin, kMax);
  for (int k = 0; k < 100000; ++k) {
    const Q16 a = raw(any(rng));
    EXPECT_EQ(quantize(a.to_double()).raw, a.raw);  // every Q16 is a double
  }
}

TEST(FixedQ16, ToIntTruncatesTowardZero) {
  EXPECT_EQ(static_cast<int>(quantize(1.99)), 1);
  EXPECT_EQ(static_cast<int>(quantize(-1.99)), -1);
  EXPECT_EQ(static_cast<int>(raw(-1)), 0);
  EXPECT_EQ(static_cast<int>(Q16(-7)), -7);
  EXPECT_EQ(static_cast<int>(Q16::max()), 32767);
  EXPECT_EQ(static_cast<int>(Q16::min()), -32768);
  for (double v = -100.0; v <= 100.0; v += 0.013) {
    const Q16 q = quantize(v);
    EXPECT_EQ(static_cast<int>(q), static_cast<int>(q.to_double())) << v;
  }
}

TEST(FixedQ16, AddSubtractNegateSaturate) {
  EXPECT_EQ((Q16::max() + raw(1)).raw, kMax);
  EXPECT_EQ((Q16::min() - raw(1)).raw, kMin);
  EXPECT_EQ((Q16::min() + Q16::min()).raw, kMin);
  EXPECT_EQ((Q16::max() - Q16::min()).raw, kMax);
  EXPECT_EQ((-Q16::min()).raw, kMax);
  EXPECT_EQ((-Q16::max()).raw, kMin + 1);
  EXPECT_EQ((+raw(-5)).raw, -5);
  Q16 acc = Q16(3);
  acc += Q16(2);
  acc -= Q16(7);
  EXPECT_EQ(acc.raw, -2 * 65536);
  const std::vector<std::int32_t> edges = edge_raws();
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<std::int32_t> any(kMin, kMax);
  for (int k = 0; k < 200000; ++k) {
    const std::int32_t a = k < 500 ? edges[static_cast<std::size_t>(k) % edges.size()] : any(rng);
    const std::int32_t b = k < 500 ? edges[static_cast<std::size_t>(k / 23) % edges.size()] : any(rng);
    const std::int64_t sum = std::clamp<std::int64_t>(std::int64_t{a} + b, kMin, kMax);
    const std::int64_t diff = std::clamp<std::int64_t>(std::int64_t{a} - b, kMin, kMax);
    ASSERT_EQ((raw(a) + raw(b)).raw, sum) << a << " + " << b;
    ASSERT_EQ((raw(a) - raw(b)).raw, diff) << a << " - " << b;
  }
}

TEST(FixedQ16, MultiplyRoundsOnceTiesTowardPlusInfinity) {
  if (!long_double_is_exact()) GTEST_SKIP() << "needs a 64-bit long double mantissa for the reference";
  const Q16 half = quantize(0.5);
  EXPECT_EQ((raw(1) * half).raw, 1);    // 0.5 raw -> 1
  EXPECT_EQ((raw(-1) * half).raw, 0);   // -0.5 raw -> 0
  EXPECT_EQ((raw(3) * half).raw, 2);    // 1.5 -> 2
  EXPECT_EQ((raw(-3) * half).raw, -1);  // -1.5 -> -1
  EXPECT_EQ((raw(-3) * raw(-half.raw)).raw, 2);
  EXPECT_EQ((raw(1) * raw(1)).raw, 0);  // 2^-32 rounds to 0
  EXPECT_EQ((Q16::max() * Q16::max()).raw, kMax);
  EXPECT_EQ((Q16::min() * Q16::max()).raw, kMin);
  EXPECT_EQ((Q16::min() * Q16::min()).raw, kMax);
  EXPECT_EQ((Q16::min() * Q16(-1)).raw, kMax);
  EXPECT_EQ((Q16::min() * Q16(1)).raw, kMin);
  EXPECT_EQ((quantize(1.5) * quantize(-2.25)).raw, quantize(-3.375).raw);
  Q16 m = Q16(3);
  m *= quantize(0.25);
  EXPECT_EQ(m.raw, quantize(0.75).raw);
  const std::vector<std::int32_t> edges = edge_raws();
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<std::int32_t> any(kMin, kMax);
  std::uniform_int_distribution<std::int32_t> small(-(8 << 16), 8 << 16);
  for (int k = 0; k < 300000; ++k) {
    std::int32_t a, b;
    if (k < 529) {
      a = edges[static_cast<std::size_t>(k) % edges.size()];
      b = edges[static_cast<std::size_t>(k / 23) % edges.size()];
    } else if (k % 2 == 0) {
      a = any(rng);
      b = small(rng);
    } else {
      a = small(rng);
      b = small(rng);
    }
    const long double exact = static_cast<long double>(std::int64_t{a} * b) / 65536.0L;
    const std::int64_t want = clamp32(std::floor(exact + 0.5L));
    ASSERT_EQ((raw(a) * raw(b)).raw, want) << a << " * " << b;
  }
}

// r is a / b rounded to nearest, ties toward +inf, or saturated.
void expect_quotient(std::int32_t a, std::int32_t b) {
  const std::int32_t r = (raw(a) / raw(b)).raw;
  const long double n = static_cast<long double>(a) * 65536.0L * (b < 0 ? -1.0L : 1.0L);
  const long double d = std::fabs(static_cast<long double>(b));
  const long double q = n / d;
  if (r == kMax && q >= static_cast<long double>(kMax)) return;
  if (r == kMin && q <= static_cast<long double>(kMin)) return;
  // (r - 1/2) d <= n < (r + 1/2) d, all exact in long double.
  ASSERT_LE((2.0L * r - 1.0L) * d, 2.0L * n) << a << " / " << b << " = " << r;
  ASSERT_LT(2.0L * n, (2.0L * r + 1.0L) * d) << a << " / " << b << " = " << r;
}

TEST(FixedQ16, DivideRoundsTiesTowardPlusInfinityAndSaturates) {
  if (!long_double_is_exact()) GTEST_SKIP() << "needs a 64-bit long double mantissa for the reference";
  EXPECT_EQ((Q16(1) / Q16(3)).raw, 21845);  // 21845.33
  EXPECT_EQ((Q16(2) / Q16(3)).raw, 43691);  // 43690.67
  EXPECT_EQ((Q16(-1) / Q16(3)).raw, -21845);
  EXPECT_EQ((Q16(-2) / Q16(3)).raw, -43691);
  EXPECT_EQ((Q16(2) / Q16(-3)).raw, -43691);
  EXPECT_EQ((Q16(-2) / Q16(-3)).raw, 43691);
  EXPECT_EQ((raw(1) / Q16(2)).raw, 1);   // 0.5 -> 1
  EXPECT_EQ((raw(-1) / Q16(2)).raw, 0);  // -0.5 -> 0
  EXPECT_EQ((raw(1) / Q16(-2)).raw, 0);
  EXPECT_EQ((raw(-1) / Q16(-2)).raw, 1);
  EXPECT_EQ((raw(3) / Q16(-2)).raw, -1);  // -1.5 -> -1
  EXPECT_EQ((raw(-5) / Q16(2)).raw, -2);  // -2.5 -> -2
  EXPECT_EQ((Q16(5) / Q16(0)).raw, kMax);
  EXPECT_EQ((raw(1) / Q16(0)).raw, kMax);
  EXPECT_EQ((Q16(-5) / Q16(0)).raw, kMin);
  EXPECT_EQ((Q16(0) / Q16(0)).raw, 0);
  EXPECT_EQ((Q16::min() / raw(-1)).raw, kMax);
  EXPECT_EQ((Q16::min() / Q16(-1)).raw, kMax);
  EXPECT_EQ((Q16::min() / Q16(1)).raw, kMin);
  EXPECT_EQ((Q16::max() / raw(1)).raw, kMax);
  EXPECT_EQ((Q16::max() / Q16::max()).raw, 65536);
  EXPECT_EQ((Q16::min() / Q16::min()).raw, 65536);
  Q16 m = Q16(3);
  m /= Q16(4);
  EXPECT_EQ(m.raw, quantize(0.75).raw);
  const std::vector<std::int32_t> edges = edge_raws();
  for (std::int32_t a : edges) {
    for (std::int32_t b : edges) {
      if (b != 0) expect_quotient(a, b);
    }
  }
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<std::int32_t> any(kMin, kMax);
  std::uniform_int_distribution<std::int32_t> small(-(1 << 18), 1 << 18);
  for (int k = 0; k < 300000; ++k) {
    const std::int32_t a = k % 3 == 0 ? any(rng) : small(rng);
    const std::int32_t b = k % 3 == 1 ? any(rng) : small(rng);
    if (b == 0) continue;
    expect_quotient(a, b);
    if (::testing::Test::HasFatalFailure()) return;
  }
  // Exact ties: (2m + 1) / 2 for m of both signs.
  for (std::int32_t mm = -3000; mm <= 3000; ++mm) {
    EXPECT_EQ((raw(2 * mm + 1) / Q16(2)).raw, mm + 1) << mm;
  }
}

TEST(FixedQ16, FloorAbsAndComparisons) {
  EXPECT_EQ(floor(quantize(1.75)).raw, Q16(1).raw);
  EXPECT_EQ(floor(quantize(-1.25)).raw, Q16(-2).raw);
  EXPECT_EQ(floor(Q16(-2)).raw, Q16(-2).raw);
  EXPECT_EQ(floor(raw(-1)).raw, Q16(-1).raw);
  EXPECT_EQ(floor(raw(1)).raw, 0);
  EXPECT_EQ(floor(Q16::min()).raw, kMin);
  EXPECT_EQ(floor(Q16::max()).raw, Q16(32767).raw);
  for (double v = -50.0; v <= 50.0; v += 0.0071) {
    const Q16 q = quantize(v);
    EXPECT_EQ(floor(q).to_double(), std::floor(q.to_double())) << v;
  }
  EXPECT_EQ(abs(quantize(-2.5)).raw, quantize(2.5).raw);
  EXPECT_EQ(fabs(quantize(2.5)).raw, quantize(2.5).raw);
  EXPECT_EQ(abs(Q16::min()).raw, kMax);
  const Q16 a = raw(-7), b = raw(5);
  EXPECT_TRUE(a < b && a <= b && b > a && b >= a && a != b && !(a == b));
  EXPECT_TRUE(a <= a && a >= a && a == a && !(a < a) && !(a != a));
  EXPECT_TRUE(Q16::min() < Q16::max());
}

TEST(FixedQ16, CordicConstantsMatchTheirDefinitions) {
  for (int i = 0; i < q16_detail::kCordicSteps; ++i) {
    EXPECT_EQ(q16_detail::kAtanQ29[i], std::llround(std::atan(std::ldexp(1.0, -i)) * 536870912.0)) << i;
  }
  double gain = 1.0;
  for (int i = 0; i < q16_detail::kCordicSteps; ++i) gain *= std::sqrt(1.0 + std::ldexp(1.0, -2 * i));
  EXPECT_EQ(q16_detail::kInvCordicGainQ30, std::llround(1073741824.0 / gain));
  EXPECT_EQ(q16_detail::kPiQ29, std::llround(kPi * 536870912.0));
  EXPECT_EQ(q16_detail::kHalfPiQ29, std::llround(kPi / 2 * 536870912.0));
  EXPECT_NEAR(static_cast<double>(q16_detail::kTwoPiQ45), 2 * kPi * 35184372088832.0, 0.5);
  EXPECT_EQ(q16_detail::kInvLn2Q30, std::llround(1073741824.0 / std::log(2.0)));
  EXPECT_EQ(q16_detail::kLn2Q30, std::llround(std::log(2.0) * 1073741824.0));
}

TEST(FixedQ16, SqrtIsRoundedToNearest) {
  static_assert(sqrt(Q16(4)).raw == 2 * 65536, "constexpr");
  EXPECT_EQ(sqrt(Q16(0)).raw, 0);
  EXPECT_EQ(sqrt(Q16(-4)).raw, 0);
  EXPECT_EQ(sqrt(Q16::min()).raw, 0);
  EXPECT_EQ(sqrt(Q16(2)).raw, 92682);  // 92681.9
  EXPECT_EQ(sqrt(raw(1)).raw, 256);    // sqrt(2^-16) = 2^-8 exactly
  // Exact check: (r - 1/2)^2 <= n < (r + 1/2)^2 with n = raw * 2^16.
  auto check = [](std::int32_t a) {
    const std::int64_t r = sqrt(raw(a)).raw;
    const std::int64_t four_n = std::int64_t{a} * 65536 * 4;
    if (r == 0) {
      EXPECT_LT(four_n, 1) << a;
      return;
    }
    EXPECT_LE((2 * r - 1) * (2 * r - 1), four_n) << a;
    EXPECT_LT(four_n, (2 * r + 1) * (2 * r + 1)) << a;
  };
  double worst = 0;
  for (std::int32_t a = 0; a <= (1 << 21); ++a) {
    check(a);
    worst = std::max(worst, std::fabs(sqrt(raw(a)).to_double() - std::sqrt(raw(a).to_double())));
  }
  std::mt19937_64 rng(4);
  std::uniform_int_distribution<std::int32_t> pos(0, kMax);
  for (int k = 0; k < 300000; ++k) {
    const std::int32_t a = k == 0 ? kMax : pos(rng);
    check(a);
    worst = std::max(worst, std::fabs(sqrt(raw(a)).to_double() - std::sqrt(raw(a).to_double())));
  }
  EXPECT_LE(worst, 0.5 * kRaw);
}

// Max absolute error of f against ref over the inputs, in raw units.
template <class F, class R>
double worst_raw_error(const std::vector<std::int32_t>& inputs, F f, R ref) {
  double worst = 0;
  for (std::int32_t a : inputs) {
    const double got = f(raw(a)).to_double();
    worst = std::max(worst, std::fabs(got - ref(raw(a).to_double())) * 65536.0);
  }
  return worst;
}

std::vector<std::int32_t> angle_inputs() {
  std::vector<std::int32_t> in;
  // Dense: every 3rd raw value over four periods, then every value near the
  // quadrant boundaries (where the reduction folds).
  const std::int32_t span = static_cast<std::int32_t>(4 * kPi * 65536);
  for (std::int32_t a = -span; a <= span; a += 3) in.push_back(a);
  for (int quarter = -16; quarter <= 16; ++quarter) {
    const auto c = static_cast<std::int32_t>(std::lround(quarter * kPi / 2 * 65536));
    for (std::int32_t a = c - 300; a <= c + 300; ++a) in.push_back(a);
  }
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<std::int32_t> any(kMin, kMax);
  for (int k = 0; k < 200000; ++k) in.push_back(any(rng));  // reduction of large arguments
  in.push_back(kMin);
  in.push_back(kMax);
  return in;
}

TEST(FixedQ16, SinCosWithinBound) {
  static_assert(cos(Q16(0)).raw == 65536, "constexpr");
  EXPECT_EQ(sin(Q16(0)).raw, 0);
  EXPECT_EQ(cos(Q16(0)).raw, 65536);
  const std::vector<std::int32_t> in = angle_inputs();
  const double sin_err = worst_raw_error(
      in, [](Q16 x) { return sin(x); }, [](double x) { return std::sin(x); });
  const double cos_err = worst_raw_error(
      in, [](Q16 x) { return cos(x); }, [](double x) { return std::cos(x); });
  // 0.5 is the rounding of the result alone; the CORDIC adds < 0.02.
  EXPECT_LE(sin_err, 0.52) << "raw units";
  EXPECT_LE(cos_err, 0.52) << "raw units";
  record("sin_max_error_raw", sin_err);
  record("cos_max_error_raw", cos_err);
}

TEST(FixedQ16, Atan2WithinBoundAndInRange) {
  static_assert(atan2(Q16(1), Q16(1)).raw == 51472, "constexpr: pi/4 = 51471.85 raw");
  EXPECT_EQ(atan2(Q16(0), Q16(0)).raw, 0);
  EXPECT_EQ(atan2(Q16(0), Q16(3)).raw, 0);
  EXPECT_EQ(atan2(Q16(0), Q16(-3)).raw, 205887);  // pi, not -pi
  EXPECT_EQ(atan2(Q16(2), Q16(0)).raw, 102944);   // pi/2 = 102943.7
  EXPECT_EQ(atan2(Q16(-2), Q16(0)).raw, -102944);
  EXPECT_EQ(atan2(raw(kMin), raw(kMin)).raw, -154416);  // -3 pi / 4 = -154415.56
  struct Pair {
    std::int32_t y, x;
  };
  std::vector<Pair> in;
  const std::int32_t lim = 3 << 16;
  for (std::int32_t y = -lim; y <= lim; y += 997) {
    for (std::int32_t x = -lim; x <= lim; x += 1009) in.push_back({y, x});
  }
  for (std::int32_t y = -40; y <= 40; ++y) {
    for (std::int32_t x = -40; x <= 40; ++x) in.push_back({y, x});  // tiny vectors: few raw bits
  }
  std::mt19937_64 rng(6);
  std::uniform_int_distribution<std::int32_t> any(kMin, kMax);
  std::uniform_real_distribution<double> octave(0.0, 31.0);
  std::bernoulli_distribution neg(0.5);
  auto log_uniform = [&] {
    const auto m = static_cast<std::int32_t>(std::min(std::exp2(octave(rng)), 2147483647.0));
    return neg(rng) ? -m : m;
  };
  for (int k = 0; k < 200000; ++k) in.push_back({any(rng), any(rng)});
  for (int k = 0; k < 200000; ++k) in.push_back({log_uniform(), log_uniform()});
  in.push_back({kMin, kMax});
  in.push_back({kMax, kMin});
  in.push_back({kMin, 0});
  in.push_back({0, kMin});
  double worst = 0;
  for (const Pair& p : in) {
    const Q16 got = atan2(raw(p.y), raw(p.x));
    ASSERT_GE(got.raw, -205887) << p.y << ", " << p.x;  // (-pi, pi]
    ASSERT_LE(got.raw, 205887) << p.y << ", " << p.x;
    const double want = std::atan2(raw(p.y).to_double(), raw(p.x).to_double());
    worst = std::max(worst, std::fabs(got.to_double() - want) * 65536.0);
  }
  EXPECT_LE(worst, 0.52) << "raw units";
  record("atan2_max_error_raw", worst);
}

TEST(FixedQ16, ExpWithinBoundUnderflowsAndSaturates) {
  static_assert(exp(Q16(0)).raw == 65536, "constexpr");
  EXPECT_EQ(exp(Q16::min()).raw, 0);
  EXPECT_EQ(exp(Q16(-12)).raw, 0);
  EXPECT_EQ(exp(Q16::max()).raw, kMax);
  EXPECT_EQ(exp(Q16(11)).raw, kMax);
  EXPECT_EQ(exp(Q16(1)).raw, 178145);  // e * 65536 = 178145.03
  // Every raw value from -13 to 11, the whole non-trivial range.
  double worst_abs_small = 0;  // raw units, for results below 1
  double worst_excess = 0;     // relative error beyond the 0.5 raw of rounding
  for (std::int32_t a = -13 * 65536; a <= 11 * 65536; ++a) {
    const Q16 got = exp(raw(a));
    const double want = std::exp(raw(a).to_double()) * 65536.0;
    if (want >= 2147483647.5) {
      ASSERT_EQ(got.raw, kMax) << a;
      continue;
    }
    const double err = std::fabs(got.raw - want);
    if (want < 65536.0) worst_abs_small = std::max(worst_abs_small, err);
    worst_excess = std::max(worst_excess, (err - 0.5) / want);
  }
  EXPECT_LE(worst_abs_small, 0.51) << "raw units";
  EXPECT_LE(worst_excess, 5e-9) << "relative";
  record("exp_max_error_raw_below_1", worst_abs_small);
  record("exp_max_relative_error_beyond_rounding", worst_excess);
  // gamma^(dt v_pref) as the lookahead needs it: exp(dt v_pref ln gamma).
  const Q16 ln_gamma = quantize(std::log(0.9));
  const Q16 discount = exp(quantize(0.25) * ln_gamma);
  EXPECT_NEAR(discount.to_double(), std::pow(0.9, 0.25), 2 * kRaw);
}

// --- the feature and step-rule templates with Q16 against double ---------

struct Rng {
  std::mt19937_64 gen;
  explicit Rng(std::uint64_t seed) : gen(seed) {}
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(gen); }
  int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(gen); }
  // A velocity with |v| <= 1, uniform over the disc.
  void velocity(double& vx, double& vy) {
    const double speed = std::sqrt(uniform(0.0, 1.0));
    const double angle = uniform(-kPi, kPi);
    vx = speed * std::cos(angle);
    vy = speed * std::sin(angle);
  }
};

// sqrt(x * x + y * y) in Q16 rounds the squares to 2^-16 first (inherent to
// the formula, not to sqrt): a vector of length L comes out within
// min(2^-8, 2^-16 / L) of L, up to 3.9e-3 for L around 4 mm.
double short_vector_error(double length) {
  const double squares = 1.0 / 65536.0;  // two products, 0.5 raw each
  return std::min(std::sqrt(squares), squares / length);
}

// Rounded to Q16 so both types see identical inputs.
double q(double v) { return quantize(v).to_double(); }

template <class T>
T as(double v);
template <>
double as<double>(double v) {
  return v;
}
template <>
Q16 as<Q16>(double v) {
  return quantize(v);
}

TEST(FeaturesQ16, RotateAgreesWithDouble) {
  Rng rng(7);
  double worst[kJointDim] = {};
  for (int n = 0; n < 40000; ++n) {
    double vx, vy, hvx, hvy;
    rng.velocity(vx, vy);
    rng.velocity(hvx, hvy);
    const double r[9] = {q(rng.uniform(-10, 10)),
                         q(rng.uniform(-10, 10)),
                         q(vx),
                         q(vy),
                         q(0.3),
                         q(rng.uniform(-10, 10)),
                         q(rng.uniform(-10, 10)),
                         q(1.0),
                         q(rng.uniform(-kPi, kPi))};
    const double h[5] = {q(rng.uniform(-10, 10)), q(rng.uniform(-10, 10)), q(hvx), q(hvy), q(0.3)};
    const bool unicycle = n % 2 == 1;
    const RobotFeatureState<double> rd{r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]};
    const HumanFeatureState<double> hd{h[0], h[1], h[2], h[3], h[4]};
    const RobotFeatureState<Q16> rq{as<Q16>(r[0]), as<Q16>(r[1]), as<Q16>(r[2]), as<Q16>(r[3]), as<Q16>(r[4]),
                                    as<Q16>(r[5]), as<Q16>(r[6]), as<Q16>(r[7]), as<Q16>(r[8])};
    const HumanFeatureState<Q16> hq{as<Q16>(h[0]), as<Q16>(h[1]), as<Q16>(h[2]), as<Q16>(h[3]), as<Q16>(h[4])};
    double out_d[kJointDim];
    Q16 out_q[kJointDim];
    rotate(rd, hd, out_d, unicycle);
    rotate(rq, hq, out_q, unicycle);
    // rotate() is robot_frame + rotate_self + rotate_human; check the parts too.
    const RobotFrame<Q16> f = robot_frame(rq);
    Q16 self_q[kSelfDim], human_q[kHumanDim];
    rotate_self(rq, f, self_q, unicycle);
    rotate_human(rq, f, hq, human_q);
    for (int k = 0; k < kSelfDim; ++k) ASSERT_EQ(self_q[k], out_q[k]);
    for (int k = 0; k < kHumanDim; ++k) ASSERT_EQ(human_q[k], out_q[kSelfDim + k]);
    for (int k = 0; k < kJointDim; ++k) {
      double d = out_d[k];
      double got = out_q[k].to_double();
      if (k == 2 && unicycle) {  // theta - rot: an angle, compare modulo 2 pi
        d = std::remainder(d - got, 2 * kPi);
        got = 0;
      }
      // dg and da are lengths: the short-vector error of sqrt(x*x + y*y) is
      // allowed on top (it only matters below a few centimetres).
      double excess = std::fabs(got - d);
      if (k == 0 || k == kSelfDim + 5) excess -= short_vector_error(d);
      worst[k] = std::max(worst[k], excess);
    }
  }
  // Budget 1e-3; achieved < 5e-4: the frame's angle and its sin/cos are within
  // 1.6e-5 each, positions up to 28 m away turn that into < 5e-4.
  for (int k = 0; k < kJointDim; ++k) EXPECT_LE(worst[k], 5e-4) << "feature " << k;
  record("rotate_max_error", *std::max_element(worst, worst + kJointDim));
}

// A crowd where about half the humans are near human 0, so local maps fill.
template <class T>
std::vector<HumanFeatureState<T>> crowd(const std::vector<double>& v) {
  std::vector<HumanFeatureState<T>> hs;
  for (std::size_t k = 0; k + 4 < v.size(); k += 5) {
    hs.push_back({as<T>(v[k]), as<T>(v[k + 1]), as<T>(v[k + 2]), as<T>(v[k + 3]), as<T>(v[k + 4])});
  }
  return hs;
}

// Whether any other human lies within `margin` metres of a cell boundary of
// human i's map (computed in double), where the two types may disagree.
bool near_cell_boundary(const std::vector<HumanFeatureState<double>>& hs, int i, const LocalMapSpec& spec,
                        double margin) {
  const HumanFeatureState<double>& me = hs[static_cast<std::size_t>(i)];
  const double heading = std::atan2(me.vy, me.vx);
  for (std::size_t j = 0; j < hs.size(); ++j) {
    if (static_cast<int>(j) == i) continue;
    const double dx = hs[j].px - me.px, dy = hs[j].py - me.py;
    const double rot = std::atan2(dy, dx) - heading;
    const double dist = std::sqrt(dx * dx + dy * dy);
    const double half = spec.cell_num / 2.0;
    for (double c : {dist * std::cos(rot) / spec.cell_size + half, dist * std::sin(rot) / spec.cell_size + half}) {
      if (std::fabs(c - std::round(c)) * spec.cell_size < margin) return true;
    }
  }
  return false;
}

TEST(FeaturesQ16, LocalMapAgreesWithDouble) {
  Rng rng(8);
  int maps = 0, skipped = 0, occupied = 0;
  double worst_velocity = 0;
  for (int n = 0; n < 6000; ++n) {
    LocalMapSpec spec;
    spec.cell_size = n % 3 == 0 ? 1.0 : (n % 3 == 1 ? 0.75 : q(0.6));  // exact in Q16 too
    spec.channels = n % 5 == 4 ? 1 : 3;
    spec.cell_num = n % 7 == 6 ? 6 : 4;
    const int count = rng.integer(2, 10);
    std::vector<double> v;
    const double cx = rng.uniform(-8, 8), cy = rng.uniform(-8, 8);
    for (int k = 0; k < count; ++k) {
      double vx, vy;
      rng.velocity(vx, vy);
      const bool near = k % 2 == 0;
      v.push_back(q(near ? cx + rng.uniform(-2.5, 2.5) : rng.uniform(-10, 10)));
      v.push_back(q(near ? cy + rng.uniform(-2.5, 2.5) : rng.uniform(-10, 10)));
      v.push_back(q(vx));
      v.push_back(q(vy));
      v.push_back(q(0.3));
    }
    const std::vector<HumanFeatureState<double>> hd = crowd<double>(v);
    const std::vector<HumanFeatureState<Q16>> hq = crowd<Q16>(v);
    const LocalMapGrid<Q16> grid = local_map_grid<Q16>(spec);
    ASSERT_EQ(grid.size(), spec.size());
    for (int i = 0; i < count; ++i) {
      if (near_cell_boundary(hd, i, spec, 1e-3)) {
        ++skipped;
        continue;
      }
      // The speeds sqrt(vx * vx + vy * vy) of slow humans carry the short-vector error.
      double speed_error = 0;
      for (int j = 0; j < count; ++j) {
        const HumanFeatureState<double>& h = hd[static_cast<std::size_t>(j)];
        if (j != i) speed_error = std::max(speed_error, short_vector_error(std::hypot(h.vx, h.vy)));
      }
      ++maps;
      std::vector<double> md(static_cast<std::size_t>(spec.size()), -1.0);
      std::vector<Q16> mq(static_cast<std::size_t>(spec.size()), Q16(-1));
      local_map(hd.data(), count, i, spec, md.data());
      local_map(hq.data(), count, i, grid, mq.data());
      std::vector<Q16> via_spec(static_cast<std::size_t>(spec.size()), Q16(-1));
      local_map(hq.data(), count, i, spec, via_spec.data());  // host wrapper: same result
      for (int c = 0; c < spec.cell_num * spec.cell_num; ++c) {
        const std::size_t o = static_cast<std::size_t>(c * spec.channels);
        ASSERT_EQ(mq[o].to_double(), md[o]) << "map " << n << " human " << i << " cell " << c;
        if (md[o] > 0) ++occupied;
        for (int ch = 1; ch < spec.channels; ++ch) {
          const std::size_t at = o + static_cast<std::size_t>(ch);
          worst_velocity = std::max(worst_velocity, std::fabs(mq[at].to_double() - md[at]) - speed_error);
        }
      }
      for (std::size_t k = 0; k < mq.size(); ++k) ASSERT_EQ(mq[k], via_spec[k]);
    }
  }
  EXPECT_LE(worst_velocity, 2e-5);  // speeds <= 1, angles within 1.6e-5
  record("local_map_velocity_max_error", worst_velocity);
  record("local_map_skipped_fraction", static_cast<double>(skipped) / (maps + skipped));
  // The comparison must have compared something.
  EXPECT_GT(maps, 20000);
  EXPECT_LT(skipped, maps / 20);
  EXPECT_GT(occupied, 15000);
}

// A human stopped at its goal (test case 468: ORCA's residual velocity,
// 3.4e-7 m/s) arrives in Q16.16 as velocity 0. Its map from those frames must
// be the float policy's map from the unrounded velocity, which it is because
// a human standing still has no heading in either (features.hpp).
TEST(FeaturesQ16, LocalMapOfAStoppedHumanIsTheFloatPolicysFromItsFrames) {
  const double residue_vx = -3.2595968946225184e-07, residue_vy = -9.8894751943134906e-08;
  const std::vector<HumanFeatureState<double>> hd = {
      {-3.85968692867077, -0.79301743282226733, residue_vx, residue_vy, 0.3},
      {-2.2141274970940867, 0.2, 0.0, 0.5, 0.3},
      {-3.0, -1.6, 0.4, 0.1, 0.3}};
  std::vector<HumanFeatureState<Q16>> hq;
  for (const auto& h : hd)
    hq.push_back({quantize(h.px), quantize(h.py), quantize(h.vx), quantize(h.vy), quantize(h.radius)});
  ASSERT_EQ(hq[0].vx.raw, 0);  // the residue is below half an LSB
  ASSERT_EQ(hq[0].vy.raw, 0);
  const LocalMapSpec spec;
  std::vector<double> md(static_cast<std::size_t>(spec.size()));
  std::vector<Q16> mq(static_cast<std::size_t>(spec.size()));
  local_map(hd.data(), 3, 0, spec, md.data());
  local_map(hq.data(), 3, 0, local_map_grid<Q16>(spec), mq.data());
  int occupied = 0;
  for (int c = 0; c < spec.cell_num * spec.cell_num; ++c) {
    const std::size_t o = static_cast<std::size_t>(c * spec.channels);
    EXPECT_EQ(mq[o].to_double(), md[o]) << "cell " << c;
    occupied += md[o] > 0 ? 1 : 0;
    for (int ch = 1; ch < spec.channels; ++ch) EXPECT_NEAR(mq[o + ch].to_double(), md[o + ch], 1e-4) << "cell " << c;
  }
  EXPECT_EQ(occupied, 2);
}

TEST(FeaturesQ16, LocalMapGridIsACompileTimeConstant) {
  constexpr LocalMapGrid<Q16> grid = local_map_grid<Q16>(LocalMapSpec{});
  static_assert(grid.cell_size == Q16(1) && grid.cell_num == 4 && grid.channels == 3 && grid.size() == 48, "");
  static_assert(valid(grid), "");
  LocalMapGrid<Q16> bad = grid;
  bad.cell_size = Q16(0);
  EXPECT_FALSE(valid(bad));
  std::vector<HumanFeatureState<Q16>> hs = {{Q16(0), Q16(0), Q16(1), Q16(0), Q16(0)},
                                            {Q16(1), Q16(0), Q16(1), Q16(0), Q16(0)}};
  std::vector<Q16> m(48, Q16(-7));
  local_map(hs.data(), 2, 0, bad, m.data());
  for (Q16 x : m) EXPECT_EQ(x, Q16(-7));  // invalid grid: untouched
}

TEST(StepRulesQ16, RewardConstantsAreCompileTimeConstants) {
  constexpr RewardConstants<Q16> c = reward_constants<Q16>(RewardParams{});
  static_assert(c.kind == RewardKind::kCrowdNav, "");
  static_assert(c.success_reward == Q16(1), "");
  static_assert(c.collision_penalty.raw == -16384, "-0.25");
  static_assert(c.discomfort_dist.raw == 13107, "0.2 = 13107.2 raw");
  static_assert(c.discomfort_penalty_factor.raw == 32768, "0.5");
  // Paper discomfort -0.01 + dmin / 20 at dmin 0.1: -0.005.
  RewardConstants<Q16> paper = c;
  paper.kind = RewardKind::kPaper;
  EXPECT_NEAR(discomfort_reward(paper, quantize(0.1), quantize(0.25)).to_double(), -0.005, 2 * kRaw);
  EXPECT_NEAR(discomfort_reward(c, quantize(0.1), quantize(0.25)).to_double(), -0.0125, 2 * kRaw);
  EXPECT_EQ(reward_for(c, StepOutcome::kCollision, Q16(0), Q16(0)).raw, -16384);
  EXPECT_EQ(reward_for(c, StepOutcome::kReachGoal, Q16(0), Q16(0)).raw, 65536);
  EXPECT_EQ(reward_for(c, StepOutcome::kTimeout, Q16(0), Q16(0)).raw, 0);
}

// The Q16 specialization computes u from the exact dot product and len^2
// (int64, u in Q30), so the only errors left are the closest point rounded
// to Q16 (0.5 raw per coordinate, at most 0.71 along the distance) and the
// final rounding (0.5 raw): within 1.25 raw of the exact distance between the
// same Q16 points, for segments from 0.1 mm to 3 m. The generic template run
// in Q16 is off by up to 239 raw on this sample.
TEST(StepRulesQ16, PointToSegmentDistanceIsWithinOneRawOfExact) {
  Rng rng(21);
  double worst = 0;
  for (int n = 0; n < 200000; ++n) {
    const double x1 = q(rng.uniform(-10, 10)), y1 = q(rng.uniform(-10, 10));
    const double len = std::pow(10.0, rng.uniform(-4.0, 0.5)), a = rng.uniform(-kPi, kPi);
    const double x2 = q(x1 + len * std::cos(a)), y2 = q(y1 + len * std::sin(a));
    const double d = rng.uniform(0.0, 3.0), b = rng.uniform(-kPi, kPi);
    const double x3 = q(x1 + d * std::cos(b)), y3 = q(y1 + d * std::sin(b));
    const double exact = point_to_segment_dist(x1, y1, x2, y2, x3, y3);
    const Q16 got = point_to_segment_dist(as<Q16>(x1), as<Q16>(y1), as<Q16>(x2), as<Q16>(y2), as<Q16>(x3), as<Q16>(y3));
    worst = std::max(worst, std::fabs(got.to_double() - exact) * 65536.0);
  }
  EXPECT_LE(worst, 1.25);
  record("segment_dist_max_error_raw", worst);
  // Extreme inputs saturate (differences at 8192 m) instead of overflowing.
  const Q16 hi = Q16::max(), lo = Q16::min(), z = Q16(0);
  EXPECT_GE(point_to_segment_dist(lo, lo, hi, hi, z, z).raw, 0);
  EXPECT_GE(point_to_segment_dist(lo, hi, hi, lo, hi, hi).raw, 0);
  EXPECT_EQ(point_to_segment_dist(hi, z, hi, z, lo, z).raw, std::int32_t{1} << 29);
  EXPECT_EQ(point_to_segment_dist(z, z, z, z, z, z).raw, 0);
}

// A collision pair below Q16 resolution: the one (decision, action) pair
// of the 500 test cases whose q16 reward estimate was on the other side of
// the collision threshold from the float one with the model shipped until
// 2026-12-22 (weights/experiments/dsarl_invisible_full_schedule.json; dsarl compare):
// test case 335, t = 7.00 s, action 48, human 2, the states printed with
// %.17g from the world. The float separation is a 7.1 um penetration, under
// half a Q16.16 step, so even the exact separation of the Q16-rounded states
// rounds to 0 raw, which is no collision (CrowdNav's test is closest < 0).
// No Q16.16 result can carry it.
TEST(StepRulesQ16, ACollisionPairBelowQ16ResolutionCannotBeCarried) {
  const double rx = 1.6542174838172472, ry = 0.51796898084578746;
  const double hx = 1.0076929275032267, hy = 0.00054942578256866881;
  const double hvx = 0.92360466718673706, hvy = -0.38334637880325317;
  const ActionVelocity v = action_velocity(ActionSpaceSpec{}, 48, 1.0);
  const double dt = 0.25, radius = 0.3;
  const double float_sep = swept_separation(rx, ry, radius, v.vx, v.vy, hx, hy, hvx, hvy, radius, dt);
  EXPECT_LT(float_sep, 0.0);  // the float estimate: a collision
  EXPECT_GT(float_sep, -0.5 / 65536);
  const Q16 fixed_sep =
      swept_separation(as<Q16>(rx), as<Q16>(ry), as<Q16>(radius), as<Q16>(v.vx), as<Q16>(v.vy), as<Q16>(hx),
                       as<Q16>(hy), as<Q16>(hvx), as<Q16>(hvy), as<Q16>(radius), as<Q16>(dt));
  EXPECT_EQ(fixed_sep.raw, 0);
  // The same Q16 inputs in double: still inside half a step of 0.
  const double exact_on_q16 =
      swept_separation(q(rx), q(ry), q(radius), q(v.vx), q(v.vy), q(hx), q(hy), q(hvx), q(hvy), q(radius), q(dt));
  EXPECT_GT(exact_on_q16, -0.5 / 65536);
  EXPECT_LT(exact_on_q16, 0.0);
}

// The one (decision, action) pair of the 500 test cases whose q16 reward
// estimate is on the other side of a threshold from the float one with the
// shipped model (weights/dsarl_invisible.json; dsarl compare; README,
// Agreement): test case 105, t = 11.00 s, action 38, the goal. The float end
// point is 4.9 um outside the goal radius (0.32 of a Q16.16 step); Q16.16
// rounds the radius 0.3 up by 3.05 um and the positions by up to half a step,
// which puts it inside: the fixed estimate is "reaching goal" (1.0), the float
// one "nothing" (0). The robot state is printed with %.17g from the world.
TEST(StepRulesQ16, TheTestSetsGoalPairIsWithinOneQ16StepOfTheRadius) {
  const double rx = 0.01008179911728764, ry = 3.6746940778315675, gx = 0.0, gy = 4.0;
  const ActionVelocity v = action_velocity(ActionSpaceSpec{}, 38, 1.0);
  const double dt = 0.25, radius = 0.3;
  const double end_distance = std::hypot(rx + v.vx * dt - gx, ry + v.vy * dt - gy);
  EXPECT_GE(end_distance, radius);                // float: not at the goal
  EXPECT_LT(end_distance - radius, 1.0 / 65536);  // within one Q16 step
  EXPECT_GT(q(radius), radius);                   // 19661 raw
  RewardParams p;
  p.kind = RewardKind::kPaper;
  const double far = 100.0;
  const StepVerdict<double> vd = evaluate_step(reward_constants<double>(p), rx, ry, radius, gx, gy, v.vx, v.vy,
                                               static_cast<const HumanKinematics<double>*>(nullptr), 0, dt, false, far);
  const StepVerdict<Q16> vq = evaluate_step(
      reward_constants<Q16>(p), as<Q16>(rx), as<Q16>(ry), as<Q16>(radius), as<Q16>(gx), as<Q16>(gy), as<Q16>(v.vx),
      as<Q16>(v.vy), static_cast<const HumanKinematics<Q16>*>(nullptr), 0, as<Q16>(dt), false, as<Q16>(far));
  EXPECT_NE(vd.outcome, StepOutcome::kReachGoal);
  EXPECT_DOUBLE_EQ(vd.reward, 0.0);
  EXPECT_EQ(vq.outcome, StepOutcome::kReachGoal);
  EXPECT_EQ(vq.reward.raw, 65536);
}

TEST(StepRulesQ16, EvaluateStepAgreesWithDouble) {
  Rng rng(9);
  constexpr double kTol = 1e-3;  // closer to a threshold than this: skipped
  int compared = 0, skipped = 0;
  int seen[5] = {};
  double worst_dmin = 0, worst_reward = 0;
  for (int n = 0; n < 60000; ++n) {
    RewardParams p;
    p.kind = n % 2 == 0 ? RewardKind::kCrowdNav : RewardKind::kPaper;
    const RewardConstants<double> cd = reward_constants<double>(p);
    const RewardConstants<Q16> cq = reward_constants<Q16>(p);
    const double dt = q(0.25), radius = q(0.3);
    const double px = q(rng.uniform(-10, 10)), py = q(rng.uniform(-10, 10));
    const double goal_dist = rng.uniform(0.0, 1.2), goal_angle = rng.uniform(-kPi, kPi);
    const double gx = q(px + goal_dist * std::cos(goal_angle)), gy = q(py + goal_dist * std::sin(goal_angle));
    double cvx, cvy;
    rng.velocity(cvx, cvy);
    cvx = q(cvx);
    cvy = q(cvy);
    const int count = rng.integer(0, 5);
    std::vector<HumanKinematics<double>> hd;
    std::vector<HumanKinematics<Q16>> hq;
    for (int k = 0; k < count; ++k) {
      double vx, vy;
      rng.velocity(vx, vy);
      const double d = rng.uniform(0.3, 2.5), a = rng.uniform(-kPi, kPi);
      const double h[5] = {q(px + d * std::cos(a)), q(py + d * std::sin(a)), q(vx), q(vy), q(0.3)};
      hd.push_back({h[0], h[1], h[2], h[3], h[4]});
      hq.push_back({as<Q16>(h[0]), as<Q16>(h[1]), as<Q16>(h[2]), as<Q16>(h[3]), as<Q16>(h[4])});
    }
    const bool timed_out = n % 20 == 0;
    // Near a threshold, rounding may decide either way.
    bool near = std::fabs(std::hypot(px + cvx * dt - gx, py + cvy * dt - gy) - radius) < kTol;
    for (const HumanKinematics<double>& h : hd) {
      const double s = swept_separation(px, py, radius, cvx, cvy, h.px, h.py, h.vx, h.vy, h.radius, dt);
      near = near || std::fabs(s) < kTol || std::fabs(s - p.discomfort_dist) < kTol;
    }
    if (near) {
      ++skipped;
      continue;
    }
    ++compared;
    const StepVerdict<double> vd = evaluate_step(cd, px, py, radius, gx, gy, cvx, cvy, hd.data(), count, dt, timed_out,
                                                 std::numeric_limits<double>::infinity());
    const StepVerdict<Q16> vq =
        evaluate_step(cq, as<Q16>(px), as<Q16>(py), as<Q16>(radius), as<Q16>(gx), as<Q16>(gy), as<Q16>(cvx),
                      as<Q16>(cvy), hq.data(), count, as<Q16>(dt), timed_out, Q16::max());
    // The RewardParams wrapper is the same function.
    const StepVerdict<double> vp = evaluate_step<double>(p, px, py, radius, gx, gy, cvx, cvy, hd.data(), count, dt,
                                                         timed_out, std::numeric_limits<double>::infinity());
    ASSERT_EQ(vp.outcome, vd.outcome);
    ASSERT_EQ(vp.reward, vd.reward);
    ASSERT_EQ(vp.dmin, vd.dmin);
    ASSERT_EQ(vq.outcome, vd.outcome) << "case " << n;
    ++seen[static_cast<int>(vd.outcome)];
    worst_reward = std::max(worst_reward, std::fabs(vq.reward.to_double() - vd.reward));
    if (count > 0) {
      // dmin = centre distance - radius sum: the swept segment's end is one
      // rounded product (velocity * dt) away from the exact one.
      worst_dmin = std::max(worst_dmin, std::fabs(vq.dmin.to_double() - vd.dmin));
    } else {
      ASSERT_EQ(vq.dmin, Q16::max());
    }
  }
  EXPECT_LE(worst_dmin, 3e-5);
  EXPECT_LE(worst_reward, 5e-5);
  record("dmin_max_error", worst_dmin);
  record("reward_max_error", worst_reward);
  record("step_skipped_fraction", static_cast<double>(skipped) / (compared + skipped));
  EXPECT_LT(skipped, compared / 50);
  for (int o = 0; o < 5; ++o) EXPECT_GT(seen[o], 500) << "outcome " << o;
}

}  // namespace
}  // namespace dsarl
