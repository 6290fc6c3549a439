// On-target test program: the firmware core (dsarl::fw::FirmwareCore) with
// the generated kernel, fed each bundled recorded snapshot as the CAN frames
// the plant sends (snapshot in -> decision -> VelocityCommand frame out),
// printing over semihosting the frames it sent and its decision
// (firmware_run.hpp). The host test compares the lines with the host build's.
// The instruction count of each snapshot's frames through the core (SysTick,
// meaningful under `-icount shift=0`) and the stack high-water mark follow on
// lines of their own.
#include <cstdint>

#include DSARL_KERNEL_HEADER
#include "firmware_run.hpp"
#include "entry.hpp"
#include "semihosting.hpp"
#include "stack_paint.hpp"
#include "systick.hpp"

namespace dsarl_target {
extern const ObservationBundle kRecordedSnapshots;
}

namespace {

void decide(void*, const dsarl::q::Observation& observation, dsarl::q::Decision& decision) {
  DSARL_KERNEL::decide(observation, decision);
}

// SysTick in microseconds at the boards' 25 MHz (40 instructions a tick
// under -icount shift=0, so one tick is 1.6 us of virtual time).
std::uint64_t systick_us(void*) { return dsarl_target::SysTick::now() * 8 / 5; }

dsarl_target::SnapshotFrames g_snapshot;
dsarl::fw::Outbox g_out;
dsarl_target::TestFirmware g_core(dsarl_target::test_firmware_config(), {decide, nullptr}, {systick_us, nullptr});
dsarl_target::LineBuffer g_line;

}  // namespace

int target_main() {
  using namespace dsarl_target;
  const ObservationBundle& bundle = kRecordedSnapshots;
  g_line.text("dsarl-target kernel ");
  g_line.text(DSARL_KERNEL_NAME);
  g_line.text(" max_humans");
  g_line.field(DSARL_KERNEL::kMaxHumans);
  g_line.text(" snapshots");
  g_line.field(bundle.observation_count);
  g_line.text("\n");
  write(g_line.c_str());

  SysTick::start();
  paint_stack();
  const std::uintptr_t call_sp = stack_pointer();
  int offset = 0;
  for (int i = 0; i < bundle.observation_count; ++i) {
    const int used = unpack_snapshot(bundle.words + offset, bundle.word_count - offset, g_snapshot);
    if (used == 0) {
      write("error: malformed snapshot bundle\n");
      return 1;
    }
    offset += used;
    const std::uint64_t t0 = SysTick::now();
    feed_snapshot(g_core, g_snapshot, g_out);
    const std::uint64_t t1 = SysTick::now();
    format_command(i, g_out, g_line);
    write(g_line.c_str());
    format_decision(i, g_core.last_decision(), g_line);
    write(g_line.c_str());
    g_line.clear();
    g_line.text("instructions");
    g_line.field(i);
    g_line.field(g_core.last_decision().humans_used);
    g_line.field(static_cast<std::int64_t>(t1 - t0) * kInstructionsPerTick);
    g_line.text("\n");
    write(g_line.c_str());
  }
  format_firmware(g_core, g_line);
  write(g_line.c_str());
  g_line.clear();
  g_line.text("stack_bytes");
  g_line.field(stack_used_below(call_sp));
  g_line.text("\nend\n");
  write(g_line.c_str());
  return 0;
}
