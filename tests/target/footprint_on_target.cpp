// Footprint image: the firmware as it would ship, the firmware core
// (dsarl::fw::FirmwareCore: snapshot assembly, staleness, decision, command
// out) with the generated kernel, startup and one snapshot (the benchmark's
// 16-human scene as the CAN frames the plant sends) and nothing else, so
// that its size is the firmware's flash and static RAM. The frames go
// through on_frame() one at a time, read from flash into one Frame (a board
// receives them one by one too), then on_period() runs once. Prints the
// decision, the stack high-water mark of those calls and the whole stack
// used since reset (startup and target_main's frames too), which is the
// figure the footprint table adds to the static RAM.
#include <cstdint>

#include DSARL_KERNEL_HEADER
#include "entry.hpp"
#include "firmware_run.hpp"
#include "semihosting.hpp"
#include "stack_paint.hpp"
#include "systick.hpp"

namespace dsarl_target {
extern const ObservationBundle kBenchSnapshot;
}

namespace {

void decide(void*, const dsarl::q::Observation& observation, dsarl::q::Decision& decision) {
  DSARL_KERNEL::decide(observation, decision);
}

// SysTick in microseconds at the boards' 25 MHz (decide_on_target.cpp).
std::uint64_t systick_us(void*) { return dsarl_target::SysTick::now() * 8 / 5; }

dsarl_target::TestFirmware g_core(dsarl_target::test_firmware_config(), {decide, nullptr}, {systick_us, nullptr});
dsarl::can::Frame g_frame;
dsarl::fw::Outbox g_out;
dsarl_target::TextBuffer<192> g_line;  // small (the image is measured), but holds the one line

}  // namespace

int target_main() {
  using namespace dsarl_target;
  const ObservationBundle& bundle = kBenchSnapshot;
  if (bundle.word_count < 2) return 1;
  const auto rx_us = static_cast<std::uint64_t>(static_cast<std::uint32_t>(bundle.words[0])) * 1000U;
  const int frames = bundle.words[1];
  SysTick::start();
  paint_stack();
  const std::uintptr_t call_sp = stack_pointer();
  int offset = 2;
  for (int i = 0; i < frames; ++i) {
    const int used = unpack_frame(bundle.words + offset, bundle.word_count - offset, g_frame);
    if (used == 0) return 1;
    offset += used;
    g_core.on_frame(g_frame, rx_us, g_out);
  }
  const int commands = g_out.count;
  g_out.count = 0;
  g_core.on_period(g_out);
  const std::uint32_t stack = stack_used_below(call_sp);
  const std::uint32_t stack_total = stack_used_since_reset();
  const dsarl::q::Decision& d = g_core.last_decision();
  g_line.text("footprint ");
  g_line.text(DSARL_KERNEL_NAME);
  g_line.text(" frames");
  g_line.field(frames);
  g_line.text(" humans_used");
  g_line.field(d.humans_used);
  g_line.text(" status");
  g_line.field(static_cast<int>(d.status));
  g_line.text(" commands");
  g_line.field(commands);
  g_line.text(" period_frames");
  g_line.field(g_out.count);
  g_line.text(" rejected");
  g_line.field(g_core.counters().rejected);
  g_line.text(" stack_bytes");
  g_line.field(stack);
  g_line.text(" stack_since_reset_bytes");
  g_line.field(stack_total);
  g_line.text("\n");
  write(g_line.c_str());
  const bool ok = d.status == dsarl::q::DecisionStatus::kOk && commands == 1 && g_core.counters().rejected == 0;
  return ok ? 0 : 1;
}
