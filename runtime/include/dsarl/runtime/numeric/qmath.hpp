// Integer arithmetic of the fixed-point network: saturation, the one rounding
// rule, requantization and rounded division.
//
// The rounding rule, used everywhere in the fixed-point path (here, in the
// kernels and in Q16 scalar math): ROUND HALF UP, i.e. add half of the divisor
// and floor. For a right shift by s: (x + 2^(s-1)) >> s with an arithmetic
// shift. Ties go toward +infinity (-2.5 -> -2, 2.5 -> 3). One rule, applied
// once per conversion: no double rounding inside a requantization.
//
// Activations are int16 saturated to the SYMMETRIC range [-32767, 32767]:
// then a pair of int16 x int16 products always fits an int32
// (2 * 32767^2 < 2^31), which is what a dual-MAC (SMLALD, pmaddwd) needs.
//
// Portable C++17: no heap, no exceptions, no floating point.
#pragma once

#include <cstdint>

namespace dsarl::q {

inline constexpr std::int32_t kActMax = 32767;
inline constexpr std::int32_t kActMin = -32767;

constexpr std::int16_t saturate16(std::int64_t x) {
  return static_cast<std::int16_t>(x > kActMax ? kActMax : (x < kActMin ? kActMin : x));
}

constexpr std::int32_t saturate32(std::int64_t x) {
  return static_cast<std::int32_t>(x > INT32_MAX ? INT32_MAX : (x < INT32_MIN ? INT32_MIN : x));
}

// floor(v / 2^s) for either sign of v (0 <= s <= 62): an arithmetic right
// shift. C++20 defines >> on negative values so; GCC and Clang (host and
// arm-none-eabi) document it for C++17 too, and this check refuses any
// compiler that differs.
static_assert((std::int64_t{-5} >> 1) == -3 && (std::int64_t{-1} >> 40) == -1 && (std::int32_t{-5} >> 1) == -3,
              "arithmetic right shift required");
constexpr std::int64_t floor_shift(std::int64_t v, int s) { return v >> s; }

// Round half up: floor((x + 2^(s-1)) / 2^s), for 1 <= s <= 62 and |x| < 2^62.
constexpr std::int64_t round_shift(std::int64_t x, int s) { return floor_shift(x + (std::int64_t{1} << (s - 1)), s); }

// real multiplier ~= mult * 2^-shift with mult in [2^14, 2^15) (a 15-bit
// significand) and 1 <= shift <= 62. mult = 0 is the zero multiplier.
struct Multiplier {
  std::int32_t mult;
  std::int32_t shift;
};

// acc * M, rounded half up, not saturated. |acc| < 2^47 keeps the product
// below 2^62 (the codegen checks every layer's accumulator bound).
constexpr std::int64_t apply_multiplier(std::int64_t acc, Multiplier m) { return round_shift(acc * m.mult, m.shift); }

constexpr std::int16_t requantize16(std::int64_t acc, Multiplier m) { return saturate16(apply_multiplier(acc, m)); }

constexpr std::int32_t requantize32(std::int64_t acc, Multiplier m) { return saturate32(apply_multiplier(acc, m)); }

// floor(a / b) for b > 0 (C++ division truncates toward zero).
constexpr std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  const std::int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

// a / b rounded half up, for b > 0: floor((2a + b) / 2b).
constexpr std::int64_t round_div(std::int64_t a, std::int64_t b) { return floor_div(2 * a + b, 2 * b); }

// round_div for |a| < 2^29 and 0 < b < 2^29, in 32-bit arithmetic: the same
// quotient, without a 64-bit division (a library call on a Cortex-M).
constexpr std::int32_t round_div_small(std::int32_t a, std::int32_t b) {
  const std::int32_t n = 2 * a + b;
  const std::int32_t d = 2 * b;
  const std::int32_t q = n / d;
  return (n % d != 0 && n < 0) ? q - 1 : q;
}

// round_div for 0 <= a < 2^31 and 0 < b < 2^31, unsigned 32-bit:
// floor((2a + b) / 2b) = floor((a + floor(b / 2)) / b), since for odd b
// (a + b/2) / b is never an integer; a + b/2 < 2^32.
constexpr std::uint32_t round_div_unsigned(std::uint32_t a, std::uint32_t b) { return (a + b / 2) / b; }

// A Q16.16 value (features, rewards, values) to an int16 network input with
// `frac_bits` fractional bits (0..16), rounded half up and saturated.
constexpr std::int16_t q16_to_input(std::int32_t raw, int frac_bits) {
  return frac_bits >= 16 ? saturate16(raw) : saturate16(round_shift(raw, 16 - frac_bits));
}

}  // namespace dsarl::q
