// On-target test program: every bundled recorded observation through the
// generated kernel's decide() (the firmware core's snapshot -> decision
// step), one line per decision over semihosting. The host test compares the
// lines with the host build's (decision_text.hpp); the instruction count of
// each decision (SysTick, meaningful under `-icount shift=0`) and the stack
// high-water mark follow on lines of their own.
#include <cstdint>

#include DSARL_KERNEL_HEADER
#include "decision_text.hpp"
#include "observation_bundle.hpp"
#include "entry.hpp"
#include "semihosting.hpp"
#include "stack_paint.hpp"
#include "systick.hpp"

namespace dsarl_target {
extern const ObservationBundle kRecordedObservations;
}

namespace {
dsarl::q::Observation g_observation;
dsarl::q::Decision g_decision;
dsarl_target::LineBuffer g_line;
}  // namespace

int target_main() {
  using namespace dsarl_target;
  const ObservationBundle& bundle = kRecordedObservations;
  g_line.text("dsarl-target kernel ");
  g_line.text(DSARL_KERNEL_NAME);
  g_line.text(" max_humans");
  g_line.field(DSARL_KERNEL::kMaxHumans);
  g_line.text(" observations");
  g_line.field(bundle.observation_count);
  g_line.text("\n");
  write(g_line.c_str());

  SysTick::start();
  paint_stack();
  const std::uintptr_t call_sp = stack_pointer();
  int offset = 0;
  for (int i = 0; i < bundle.observation_count; ++i) {
    const int used = unpack_observation(bundle.words + offset, g_observation);
    if (used == 0 || offset + used > bundle.word_count) {
      write("error: malformed observation bundle\n");
      return 1;
    }
    offset += used;
    const std::uint64_t t0 = SysTick::now();
    DSARL_KERNEL::decide(g_observation, g_decision);
    const std::uint64_t t1 = SysTick::now();
    format_decision(i, g_decision, g_line);
    write(g_line.c_str());
    g_line.clear();
    g_line.text("instructions");
    g_line.field(i);
    g_line.field(g_observation.human_count);
    g_line.field(static_cast<std::int64_t>(t1 - t0) * kInstructionsPerTick);
    g_line.text("\n");
    write(g_line.c_str());
  }
  g_line.clear();
  g_line.text("stack_bytes");
  g_line.field(stack_used_below(call_sp));
  g_line.text("\nend\n");
  write(g_line.c_str());
  return 0;
}
