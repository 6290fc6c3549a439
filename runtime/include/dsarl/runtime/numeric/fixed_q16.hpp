// Q16.16 fixed point: the number type the board runs the feature and reward
// templates with (features.hpp, step_rules.hpp), so that no floating-point
// operation happens at run time (on a Cortex-M4 a double is a soft-float call).
//
// Value = raw / 65536, raw a signed 32-bit integer: range [-32768, 32768),
// resolution 2^-16 = 1.53e-5.
//
// One rounding rule everywhere (from_double, *, /, the rescaling at the end of
// sqrt, atan2, sin, cos, exp): round to nearest, ties toward +infinity
// ("add half, then floor"; qmath.hpp's round_shift, the project's one rule).
// Every operation saturates to [min(), max()] instead of wrapping; no
// operation has undefined behaviour for any input.
//
// The math functions are hidden friends: `sqrt(q)` finds them by ADL (so the
// templates' `using std::sqrt; sqrt(x)` works) but they do not hide ::sqrt for
// double code in namespace dsarl. Max errors against <cmath> on the exact
// value of the argument, measured by tests/unit/fixed_q16_test.cpp (0.5 raw of
// each is the final rounding; 1 raw = 1.53e-5):
//   sqrt   correctly rounded (<= 0.5 raw)
//   atan2  0.501 raw (7.6e-6); CORDIC, 28 iterations
//   sin    0.501 raw (7.6e-6), cos likewise; CORDIC, 28 iterations
//   exp    0.5 raw + 2.7e-9 relative; 2^k times a degree-10 Taylor series
// Beware, a property of Q16 rather than of sqrt: sqrt(x * x + y * y) rounds
// the squares first, so a vector of length L comes out within
// min(2^-8, 2^-16 / L) + 0.5 raw of L: up to 3.9e-3 for L near 4 mm.
//
// Portable C++17 for the board: no heap, no exceptions, no <cmath>.
#pragma once

#include <cstdint>

#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl {

namespace q16_detail {

inline constexpr std::int32_t kMaxRaw = 2147483647;
inline constexpr std::int32_t kMinRaw = -2147483647 - 1;

// The integer primitives and the rounding rule are qmath.hpp's.
using q::floor_div;
using q::floor_shift;
using q::round_shift;
constexpr std::int32_t saturate(std::int64_t v) { return q::saturate32(v); }

// The CORDIC and square-root loops are out of line: -O3 unrolls each into
// a kilobyte or more, and inlined at every call site they would cost flash
// for no gain (a call is a few instructions of several hundred).
#if defined(__GNUC__)
#define DSARL_Q16_OUT_OF_LINE [[gnu::noinline]]
#else
#define DSARL_Q16_OUT_OF_LINE
#endif

// Angles inside the CORDIC in Q29 (pi fits in 31 bits), vectors in Q28..Q30.
inline constexpr int kCordicSteps = 28;
// round(atan(2^-i) * 2^29), i = 0..27.
inline constexpr std::int32_t kAtanQ29[kCordicSteps] = {
    421657428, 248918915, 131521918, 66762579, 33510843, 16771758, 8387925, 4194219, 2097141, 1048575,
    524288,    262144,    131072,    65536,    32768,    16384,    8192,    4096,    2048,    1024,
    512,       256,       128,       64,       32,       16,       8,       4};
inline constexpr std::int64_t kPiQ29 = 1686629713;
inline constexpr std::int64_t kHalfPiQ29 = 843314857;
// round(2^30 / K), K = prod sqrt(1 + 2^-2i): the CORDIC gain, pre-divided out.
inline constexpr std::int32_t kInvCordicGainQ30 = 652032874;
// 2 pi with 45 fractional bits, so that reducing |x| < 32768 by up to 5215
// periods adds < 1e-10 of error.
inline constexpr std::int64_t kTwoPiQ45 = 221069929750889;
inline constexpr std::int64_t kInvLn2Q30 = 1549082005;  // round(2^30 / ln 2)
inline constexpr std::int64_t kLn2Q30 = 744261118;      // round(2^30 * ln 2)

// One digit of the digit-by-digit square root: `pair` is the argument's next
// two bits; root and rem (argument so far minus root^2) are updated.
constexpr void isqrt_digit(std::uint32_t pair, std::uint32_t& root, std::uint32_t& rem) {
  rem = (rem << 2) | pair;
  const std::uint32_t trial = (root << 2) | 1u;  // (2 root + 1)^2 - 4 root^2
  root <<= 1;
  if (rem >= trial) {
    rem -= trial;
    root |= 1u;
  }
}

// The digits of one 32-bit word of the argument, from pair `top` down.
constexpr void isqrt_word(std::uint32_t word, int top, std::uint32_t& root, std::uint32_t& rem) {
  for (int i = top; i >= 0; --i) isqrt_digit((word >> (2 * i)) & 3u, root, rem);
}

// The index of the highest nonzero bit pair of w (w != 0).
constexpr int top_pair(std::uint32_t w) {
  int i = 15;
  while ((w >> (2 * i)) == 0) --i;
  return i;
}

// round(sqrt(n)), ties impossible, for n < 2^62 (then the result fits 31
// bits). Below 2^58, the common case (the board's squared distances), it
// runs in 32-bit arithmetic, a third of the instructions on a Cortex-M4:
// the root is then below 2^29 and the remainder, at most 2 root, below 2^30,
// so (rem << 2) fits. Above, the same method in 64 bits. Both give exactly
// floor(sqrt(n)) and n - floor(sqrt(n))^2 before the rounding.
DSARL_Q16_OUT_OF_LINE constexpr std::uint32_t isqrt_rounded(std::uint64_t n) {
  if (n < (std::uint64_t{1} << 58)) {
    const auto hi = static_cast<std::uint32_t>(n >> 32);
    const auto lo = static_cast<std::uint32_t>(n);
    std::uint32_t root = 0;
    std::uint32_t rem = 0;
    if (hi != 0) {
      isqrt_word(hi, top_pair(hi), root, rem);
      isqrt_word(lo, 15, root, rem);
    } else if (lo != 0) {
      isqrt_word(lo, top_pair(lo), root, rem);
    }
    // n > root^2 + root means n > (root + 1/2)^2: round up (no ties:
    // (r + 1/2)^2 is not an integer).
    if (rem > root) ++root;
    return root;
  }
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

constexpr std::int32_t sqrt_raw(std::int32_t raw) {
  if (raw <= 0) return 0;
  // sqrt(raw / 2^16) * 2^16 = sqrt(raw * 2^16); the argument is < 2^47.
  return static_cast<std::int32_t>(isqrt_rounded(static_cast<std::uint64_t>(raw) << 16));
}

// atan2 in Q29, CORDIC vectoring on the first quadrant, then mirrored.
DSARL_Q16_OUT_OF_LINE constexpr std::int64_t atan2_q29(std::int32_t y_raw, std::int32_t x_raw) {
  const std::int64_t ay = y_raw < 0 ? -std::int64_t{y_raw} : std::int64_t{y_raw};
  const std::int64_t ax = x_raw < 0 ? -std::int64_t{x_raw} : std::int64_t{x_raw};
  if (ay == 0) return x_raw < 0 ? kPiQ29 : 0;  // also atan2(0, 0) = 0, like std::atan2
  if (ax == 0) return y_raw < 0 ? -kHalfPiQ29 : kHalfPiQ29;
  // The angle does not depend on the scale: bring the larger component into
  // [2^28, 2^29) for full precision; the gain 1.65 then keeps x below 2^31.
  const std::int64_t x = ax;
  const std::int64_t y = ay;
  const std::int64_t larger = ax > ay ? ax : ay;
  int up = 0;
  while ((larger << up) < (std::int64_t{1} << 28)) ++up;
  int down = 0;
  while ((larger >> down) >= (std::int64_t{1} << 29)) ++down;
  // From here every value fits 32 bits (x < 1.65 * sqrt 2 * 2^29 < 2^31,
  // |y| < 2^30, |z| < 2^31): the loop runs in 32-bit arithmetic, which a
  // Cortex-M does in single instructions, with the same results.
  std::int32_t xs = static_cast<std::int32_t>((x << up) >> down);
  std::int32_t ys = static_cast<std::int32_t>((y << up) >> down);
  std::int32_t zs = 0;
  for (int i = 0; i < kCordicSteps; ++i) {
    // Rotate toward y = 0; x >= 0 throughout, so only y's sign matters.
    const std::int32_t dx = (ys < 0 ? -ys : ys) >> i;
    const std::int32_t dy = xs >> i;
    xs += dx;
    if (ys >= 0) {
      ys -= dy;
      zs += kAtanQ29[i];
    } else {
      ys += dy;
      zs -= kAtanQ29[i];
    }
  }
  std::int64_t z = zs;
  if (z < 0) z = 0;
  if (z > kHalfPiQ29) z = kHalfPiQ29;
  if (x_raw < 0) z = kPiQ29 - z;
  return y_raw < 0 ? -z : z;
}

struct SinCosQ30 {
  std::int64_t sin, cos;
};

DSARL_Q16_OUT_OF_LINE constexpr SinCosQ30 sin_cos_q30(std::int32_t raw) {
  // Reduce to [-pi, pi] by whole periods in Q45, then to [-pi/2, pi/2] by
  // half periods (sin and cos both change sign).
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
  // CORDIC rotation mode in 32-bit arithmetic (same results, fewer
  // instructions on a Cortex-M): each step's x and y are the components of
  // a vector no longer than 2^30, and |z| <= pi/2 + pi/4 in Q29 < 2^31.
  std::int32_t x = kInvCordicGainQ30;
  std::int32_t y = 0;
  auto zs = static_cast<std::int32_t>(z);
  for (int i = 0; i < kCordicSteps; ++i) {
    const std::int32_t dx = y >> i;  // floor: arithmetic shift (qmath.hpp's check)
    const std::int32_t dy = x >> i;
    if (zs >= 0) {
      x -= dx;
      y += dy;
      zs -= kAtanQ29[i];
    } else {
      x += dx;
      y -= dy;
      zs += kAtanQ29[i];
    }
  }
  return flip ? SinCosQ30{-std::int64_t{y}, -std::int64_t{x}} : SinCosQ30{y, x};
}

constexpr std::int32_t exp_raw(std::int32_t raw) {
  // exp(-13) = 0.15 raw rounds to 0; exp(11) > max().
  if (raw < -13 * 65536) return 0;
  if (raw > 11 * 65536) return kMaxRaw;
  // x / ln 2 = k + f, f in [0, 1): exp(x) = 2^k * exp(f ln 2).
  const std::int64_t t46 = std::int64_t{raw} * kInvLn2Q30;
  const std::int64_t k = floor_shift(t46, 46);
  const std::int64_t f30 = floor_shift(t46 - k * (std::int64_t{1} << 46), 16);
  const std::int64_t u30 = round_shift(f30 * kLn2Q30, 30);  // in [0, ln 2)
  // Taylor to degree 10 in Horner form 1 + u(1 + u/2(1 + u/3(...))):
  // remainder < 0.7^11 / 11! * 2 < 1e-9 relative.
  constexpr std::int64_t kOneQ30 = std::int64_t{1} << 30;
  std::int64_t p = kOneQ30;
  // u p / 2^30 < ln 2 * 2^31 fits 32 bits unsigned: a 32-bit division (the
  // same quotient as in 64 bits) instead of a 64-bit library call.
  for (std::uint32_t n = 10; n >= 1; --n) {
    p = kOneQ30 + static_cast<std::uint32_t>(round_shift(u30 * p, 30)) / n;
  }
  // p in [2^30, 2^31) is 2^f in Q30; raw = p * 2^(k - 14), k in [-19, 15].
  const std::int64_t shift = 14 - k;
  if (shift <= 0) return saturate(p << -shift);
  return saturate(round_shift(p, static_cast<int>(shift)));
}

}  // namespace q16_detail

struct Q16 {
  std::int32_t raw = 0;

  static constexpr int kFracBits = 16;
  static constexpr std::int32_t kOneRaw = 65536;

  constexpr Q16() = default;
  // Saturates outside [-32768, 32767].
  constexpr explicit Q16(int v) : raw(q16_detail::saturate(std::int64_t{v} * kOneRaw)) {}
  // For compile-time constants and host code only: on the board this is a
  // soft-float routine. Rounded by the one rule (nearest, ties toward
  // +infinity), saturating outside the range, NaN -> 0.
  constexpr explicit Q16(double v) : raw(raw_of(v)) {}

  static constexpr Q16 from_raw(std::int32_t r) {
    Q16 q;
    q.raw = r;
    return q;
  }
  static constexpr Q16 from_double(double v) { return Q16(v); }
  static constexpr Q16 max() { return from_raw(q16_detail::kMaxRaw); }
  static constexpr Q16 min() { return from_raw(q16_detail::kMinRaw); }

  // Host and tests only (exact: every Q16 is a double).
  constexpr double to_double() const { return static_cast<double>(raw) / 65536.0; }
  // Truncation toward zero, like static_cast<int>(double).
  constexpr explicit operator int() const { return raw / kOneRaw; }

  constexpr Q16 operator+() const { return *this; }
  constexpr Q16 operator-() const { return from_raw(q16_detail::saturate(-std::int64_t{raw})); }

  friend constexpr Q16 operator+(Q16 a, Q16 b) { return from_raw(q16_detail::saturate(std::int64_t{a.raw} + b.raw)); }
  friend constexpr Q16 operator-(Q16 a, Q16 b) { return from_raw(q16_detail::saturate(std::int64_t{a.raw} - b.raw)); }
  friend constexpr Q16 operator*(Q16 a, Q16 b) {
    return from_raw(q16_detail::saturate(q16_detail::round_shift(std::int64_t{a.raw} * b.raw, kFracBits)));
  }
  // x / 0 saturates as x / epsilon would: max() or min() by the sign of x; 0 / 0 = 0.
  friend constexpr Q16 operator/(Q16 a, Q16 b) {
    if (b.raw == 0) return a.raw > 0 ? max() : (a.raw < 0 ? min() : Q16());
    std::int64_t n = std::int64_t{a.raw} * kOneRaw;
    std::int64_t d = b.raw;
    if (d < 0) {
      n = -n;
      d = -d;
    }
    // round(n / d) = floor((2n + d) / 2d), ties toward +infinity.
    return from_raw(q16_detail::saturate(q16_detail::floor_div(2 * n + d, 2 * d)));
  }

  constexpr Q16& operator+=(Q16 b) { return *this = *this + b; }
  constexpr Q16& operator-=(Q16 b) { return *this = *this - b; }
  constexpr Q16& operator*=(Q16 b) { return *this = *this * b; }
  constexpr Q16& operator/=(Q16 b) { return *this = *this / b; }

  friend constexpr bool operator==(Q16 a, Q16 b) { return a.raw == b.raw; }
  friend constexpr bool operator!=(Q16 a, Q16 b) { return a.raw != b.raw; }
  friend constexpr bool operator<(Q16 a, Q16 b) { return a.raw < b.raw; }
  friend constexpr bool operator<=(Q16 a, Q16 b) { return a.raw <= b.raw; }
  friend constexpr bool operator>(Q16 a, Q16 b) { return a.raw > b.raw; }
  friend constexpr bool operator>=(Q16 a, Q16 b) { return a.raw >= b.raw; }

  // Negative arguments give 0.
  friend constexpr Q16 sqrt(Q16 x) { return from_raw(q16_detail::sqrt_raw(x.raw)); }
  // In (-pi, pi]; atan2(0, 0) = 0 and atan2(0, x < 0) = pi, like std::atan2 on +0.
  friend constexpr Q16 atan2(Q16 y, Q16 x) {
    return from_raw(q16_detail::saturate(q16_detail::round_shift(q16_detail::atan2_q29(y.raw, x.raw), 13)));
  }
  friend constexpr Q16 sin(Q16 x) {
    return from_raw(q16_detail::saturate(q16_detail::round_shift(q16_detail::sin_cos_q30(x.raw).sin, 14)));
  }
  friend constexpr Q16 cos(Q16 x) {
    return from_raw(q16_detail::saturate(q16_detail::round_shift(q16_detail::sin_cos_q30(x.raw).cos, 14)));
  }
  // Both from one CORDIC run: the same values as sin(x) and cos(x).
  friend constexpr void sin_cos(Q16 x, Q16& s, Q16& c) {
    const q16_detail::SinCosQ30 sc = q16_detail::sin_cos_q30(x.raw);
    s = from_raw(q16_detail::saturate(q16_detail::round_shift(sc.sin, 14)));
    c = from_raw(q16_detail::saturate(q16_detail::round_shift(sc.cos, 14)));
  }
  // Underflows to 0 below about -11.8, saturates to max() above about 10.4.
  friend constexpr Q16 exp(Q16 x) { return from_raw(q16_detail::exp_raw(x.raw)); }
  friend constexpr Q16 floor(Q16 x) {
    return from_raw(static_cast<std::int32_t>(q16_detail::floor_shift(x.raw, kFracBits) * kOneRaw));
  }
  friend constexpr Q16 abs(Q16 x) { return x.raw < 0 ? -x : x; }
  friend constexpr Q16 fabs(Q16 x) { return abs(x); }

 private:
  static constexpr std::int32_t raw_of(double v) {
    if (!(v == v)) return 0;            // NaN
    const double scaled = v * 65536.0;  // exact: a power-of-two scale
    if (scaled >= 2147483648.0) return q16_detail::kMaxRaw;
    if (scaled <= -2147483649.0) return q16_detail::kMinRaw;
    // Split into integer and fraction, both exact, so the tie test is exact
    // (adding 0.5 in double could round).
    const std::int64_t whole = static_cast<std::int64_t>(scaled);  // toward zero
    const double frac = scaled - static_cast<double>(whole);       // in (-1, 1)
    std::int64_t r = whole;
    if (frac >= 0.5) ++r;
    if (frac < -0.5) --r;
    return q16_detail::saturate(r);
  }
};

}  // namespace dsarl
