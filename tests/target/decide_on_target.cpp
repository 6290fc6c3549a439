// On-target test program: the firmware core (dsarl::fw::FirmwareCore) with
// the generated kernel, fed each bundled recorded snapshot as the CAN frames
// the plant sends (snapshot in -> decision -> VelocityCommand frame out),
// printing over semihosting the frames it sent and its decision
// (firmware_run.hpp). The host test compares the lines with the host build's.
// The instruction count of each snapshot's frames through the core (SysTick,
// meaningful under `-icount shift=0`) follows on a line of its own, and at
// the end the most stack one decide() call took (painted around each call),
// which the host test holds against the codegen report's call-graph bound.
// (The whole image's stack is footprint_on_target.cpp's.)
#include <cstdint>

#include DSARL_KERNEL_HEADER
#include "entry.hpp"
#include "firmware_run.hpp"
#include "semihosting.hpp"
#include "stack_paint.hpp"
#include "systick.hpp"

namespace dsarl_target {
extern const ObservationBundle kRecordedSnapshots;
}

namespace {

// Words painted below the stack pointer for each decide(): 8 KB, well
// above the kernels' bounds (about 2 KB); a full window reads as 8192 and
// fails the host test's bound check.
constexpr int kDecideStackWindowWords = 2048;
std::uint32_t g_decide_stack_max = 0;

void decide(void*, const dsarl::q::Observation& observation, dsarl::q::Decision& decision) {
  const std::uint32_t used =
      dsarl_target::stack_of_call<kDecideStackWindowWords>([&] { DSARL_KERNEL::decide(observation, decision); });
  if (used > g_decide_stack_max) g_decide_stack_max = used;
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
  g_line.text("decide_stack_bytes");
  g_line.field(g_decide_stack_max);
  g_line.text("\nend\n");
  write(g_line.c_str());
  return 0;
}
