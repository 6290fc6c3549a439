// Instruction counts of the float32 kernel under QEMU (`-icount shift=0`,
// SysTick: 40 instructions a tick): whole decisions on the benchmark's two
// observations (5 and 16 humans), with the core's FPU (M4: fpv4-sp-d16, M7:
// fpv5-d16; cmake/CortexM.cmake). Lines: "decide float <humans used>
// <instructions> <status> <action>", as measure_on_target's "decide" lines
// plus what was decided. Exits 1 if a decision is not a valued one.
#include <cstdint>

#include DSARL_KERNEL_HEADER
#include "decision_text.hpp"
#include "entry.hpp"
#include "observation_bundle.hpp"
#include "semihosting.hpp"
#include "systick.hpp"

namespace dsarl_target {
extern const ObservationBundle kBenchObservations;
}

namespace {

using namespace dsarl_target;
namespace q = dsarl::q;

q::Observation g_obs[2];
q::Decision g_decision;
LineBuffer g_line;

}  // namespace

int target_main() {
  const int first = unpack_observation(kBenchObservations.words, g_obs[0]);
  if (first == 0 || unpack_observation(kBenchObservations.words + first, g_obs[1]) == 0) return 1;
  g_line.text("dsarl-measure kernel ");
  g_line.text(DSARL_KERNEL_NAME);
  g_line.text("\n");
  write(g_line.c_str());
  SysTick::start();
  for (const q::Observation& o : g_obs) {
    const std::uint64_t t0 = SysTick::now();
    DSARL_KERNEL::decide(o, g_decision);
    const std::uint64_t t1 = SysTick::now();
    g_line.clear();
    g_line.text("decide float");
    g_line.field(g_decision.humans_used);
    g_line.field(static_cast<std::int64_t>(t1 - t0) * kInstructionsPerTick);
    g_line.field(static_cast<int>(g_decision.status));
    g_line.field(g_decision.action);
    g_line.text("\n");
    write(g_line.c_str());
    if (g_decision.status != q::DecisionStatus::kOk) return 1;
  }
  write("end\n");
  return 0;
}
