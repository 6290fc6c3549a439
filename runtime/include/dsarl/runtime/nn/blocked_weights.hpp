// The blocked weight layout of the x86 output-stationary kernels
// (nn/kernels_x86.hpp). Portable: the codegen builds these tables on any
// host and emits them next to the row-major ones for AVX2 builds.
#pragma once

#include <cstdint>

namespace dsarl::q {

// The layout: outputs in blocks of kBlockOutputs, each block column pair by column pair,
// one pair as 8 outputs x 2 columns (16 int16, one AVX2 vector), so that one
// vpmaddwd with a broadcast activation pair gives 8 outputs' pair sums with
// no horizontal sums. Each pair is stored twice, as the halves of the
// exactness argument of dot_rows_exact: hi = w >> 8, then lo = w & 255
// (pre-split: the kernel's loop then needs no registers to split them).
// Entries past the last output or column are 0.
inline constexpr int kBlockOutputs = 8;
inline constexpr int kBlockedPairSize = 2 * 2 * kBlockOutputs;  // int16 per column pair: hi, then lo

constexpr std::int64_t blocked_weight_count(int in, int out) {
  return static_cast<std::int64_t>((out + kBlockOutputs - 1) / kBlockOutputs) * ((in + 1) / 2) * kBlockedPairSize;
}

// Where the hi half of w[o][k] of an `in`-column layer sits in the blocked
// layout; its lo half is 2 * kBlockOutputs further.
constexpr std::int64_t blocked_weight_index(int o, int k, int in) {
  return (static_cast<std::int64_t>(o / kBlockOutputs) * ((in + 1) / 2) + k / 2) * kBlockedPairSize +
         (o % kBlockOutputs) * 2 + k % 2;
}

// Stores weight w[o][k] = v into the blocked table b (both halves).
inline void set_blocked_weight(std::int16_t* b, int o, int k, int in, std::int16_t v) {
  const std::int64_t i = blocked_weight_index(o, k, in);
  b[i] = static_cast<std::int16_t>(v >> 8);
  b[i + 2 * kBlockOutputs] = static_cast<std::int16_t>(v & 255);
}

}  // namespace dsarl::q
