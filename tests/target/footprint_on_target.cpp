// Footprint image: the kernel, startup and one decision (the benchmark's
// 16-human observation) and nothing else, so that its size is the kernel's
// flash and static RAM. Prints the decision's stack high-water mark.
#include <cstdint>

#include DSARL_KERNEL_HEADER
#include "decision_text.hpp"
#include "observation_bundle.hpp"
#include "entry.hpp"
#include "semihosting.hpp"
#include "stack_paint.hpp"

namespace dsarl_target {
extern const ObservationBundle kBenchObservations;
}

namespace {
dsarl::q::Observation g_observation;
dsarl::q::Decision g_decision;
dsarl_target::TextBuffer<96> g_line;  // small: the image is measured
}  // namespace

int target_main() {
  using namespace dsarl_target;
  const int first = unpack_observation(kBenchObservations.words, g_observation);
  if (first == 0 || unpack_observation(kBenchObservations.words + first, g_observation) == 0) return 1;
  paint_stack();
  const std::uintptr_t call_sp = stack_pointer();
  DSARL_KERNEL::decide(g_observation, g_decision);
  const std::uint32_t stack = stack_used_below(call_sp);
  g_line.text("footprint ");
  g_line.text(DSARL_KERNEL_NAME);
  g_line.text(" humans_used");
  g_line.field(g_decision.humans_used);
  g_line.text(" status");
  g_line.field(static_cast<int>(g_decision.status));
  g_line.text(" stack_bytes");
  g_line.field(stack);
  g_line.text("\n");
  write(g_line.c_str());
  return g_decision.status == dsarl::q::DecisionStatus::kOk ? 0 : 1;
}
