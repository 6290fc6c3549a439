// On-target test program: SysTick::now() (mps2/systick.hpp) never goes back,
// read as fast as the core can across several counter wraps. Run under QEMU
// without -icount, as the decide tests are: there QEMU's timer callback can
// run late on a loaded host, and until it does the counter reads 0 with the
// wrap not yet counted. A clock that jumps back by one period there made a
// decision look 2^64 us long, and the firmware core safe-stopped
// (target_m7_sarl_q8w16_h16_same_as_host, once, beside a training run).
#include <cstdint>

#include "decision_text.hpp"
#include "entry.hpp"
#include "semihosting.hpp"
#include "systick.hpp"

namespace {

constexpr std::uint64_t kPeriod = std::uint64_t{1} << 24;  // ticks per wrap
constexpr std::uint64_t kWraps = 4;                        // about 2.7 s of host time without -icount

dsarl_target::LineBuffer g_line;

}  // namespace

int target_main() {
  using dsarl_target::SysTick;
  SysTick::start();
  std::uint64_t reads = 0, backwards = 0, largest_step_back = 0;
  std::uint64_t last = SysTick::now();
  while (last < kWraps * kPeriod) {
    const std::uint64_t t = SysTick::now();
    ++reads;
    if (t < last) {
      ++backwards;
      if (last - t > largest_step_back) largest_step_back = last - t;
    }
    last = t;
  }
  g_line.text("systick reads");
  g_line.field(static_cast<std::int64_t>(reads));
  g_line.text(" backwards");
  g_line.field(static_cast<std::int64_t>(backwards));
  g_line.text(" largest_step_back");
  g_line.field(static_cast<std::int64_t>(largest_step_back));
  g_line.text("\n");
  dsarl_target::write(g_line.c_str());
  return backwards == 0 ? 0 : 1;
}
