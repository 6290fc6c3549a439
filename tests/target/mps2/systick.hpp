// SysTick as a deterministic instruction counter under QEMU. With
// `-icount shift=0` every instruction advances virtual time by 1 ns, and on
// mps2-an386/an500 (25 MHz) SysTick on the processor clock ticks every 40
// instructions. These are instruction counts, not cycles: QEMU models no
// pipeline, wait states or caches.
#pragma once

#include <cstdint>

namespace dsarl_target {

inline constexpr std::uint32_t kInstructionsPerTick = 40;

// The counter runs at its full 24-bit reload and interrupts at each wrap
// (every 671 M instructions), so spans of any length can be measured.
class SysTick {
 public:
  static void start();
  // Ticks since start().
  static std::uint64_t now();
};

}  // namespace dsarl_target

// The SysTick exception (vector 15): counts the wraps.
extern "C" void dsarl_systick_handler();
