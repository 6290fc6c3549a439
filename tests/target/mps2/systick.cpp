#include "systick.hpp"

namespace {

constexpr std::uint32_t kCsr = 0xE000E010u, kRvr = 0xE000E014u, kCvr = 0xE000E018u;
constexpr std::uint32_t kReload = 0x00FFFFFFu;
volatile std::uint32_t g_wraps = 0;
std::uint64_t g_last_now = 0;  // now()'s last answer (not touched by the handler)

volatile std::uint32_t& reg(std::uint32_t address) { return *reinterpret_cast<volatile std::uint32_t*>(address); }

}  // namespace

extern "C" void dsarl_systick_handler() { g_wraps = g_wraps + 1; }

namespace dsarl_target {

void SysTick::start() {
  reg(kCsr) = 0;
  reg(kRvr) = kReload;
  reg(kCvr) = 0;
  g_wraps = 0;
  reg(kCsr) = 7;  // ENABLE | TICKINT | CLKSOURCE (processor clock)
  while (reg(kCvr) == 0) {
  }
  g_wraps = 0;  // count from the first reload on
  g_last_now = 0;
}

std::uint64_t SysTick::now() {
  std::uint32_t wraps, current;
  do {  // a wrap between the two reads shows as a changed count: read again
    wraps = g_wraps;
    current = reg(kCvr);
  } while (wraps != g_wraps);
  // Ticks into the period: the counter goes reload, ..., 1, then reloads
  // (and wraps is counted) where it would reach 0.
  std::uint64_t ticks = (static_cast<std::uint64_t>(wraps) << 24) + ((kReload + 1 - current) & kReload);
  // The counter can reach the end of its period before the exception has
  // counted the wrap: on a board while interrupts are masked, and under QEMU
  // without -icount whenever its timer callback runs late (a loaded host),
  // when CVR reads 0 until it does. That reads as a step back by one period;
  // count the wrap here. (systick_on_target.cpp saw 1-4 such steps in 4 wraps
  // before this.)
  if (ticks < g_last_now) ticks += std::uint64_t{kReload} + 1;
  g_last_now = ticks;
  return ticks;
}

}  // namespace dsarl_target
