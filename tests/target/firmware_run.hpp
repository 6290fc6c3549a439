// The firmware core as the on-target test program and its host side run it:
// one dsarl::fw::FirmwareCore, each recorded snapshot's CAN frames fed in
// through on_frame(), and what came out printed as lines that the host test
// compares (decision_text.hpp):
//   command <index> <frames out> then per frame: <id> <len> <payload bytes...>
//   decision ... (the core's last decision: status, action, all values)
//   firmware <snapshots accepted> <commands sent> <rejected> <state>
// The same code on the host and on the target: no stdio, no heap.
//
// Time. The core takes the receive time of each frame as an argument (the
// bundle's rx_ms, the same on both sides) and measures its decision with a
// MicrosecondClock: SysTick on the target, a clock that stays at 0 on the
// host. The CTest runs of QEMU have no -icount, so SysTick follows the host
// machine's time there; the decision budget is therefore set beyond reach
// (kNoBudget) on both sides, so that it cannot turn a policy command into a
// safe-stop on a loaded machine, and SysTick::now() never steps back, which
// would make a decision look 2^64 us long (systick_on_target.cpp). The command frame has no time field (ID,
// velocity, action, mode, sequence echo, counter, CRC), and the status frame,
// which carries the decision time, is not sent (on_period is not called), so
// every compared byte is independent of the clocks. The budget check itself
// is tested on the host (tests/unit firmware core tests).
#pragma once

#include <cstdint>

#include "decision_text.hpp"
#include "dsarl/runtime/firmware/firmware_core.hpp"
#include "observation_bundle.hpp"

namespace dsarl_target {

inline constexpr std::uint32_t kNoBudget = 0xFFFFFFFFu;

using TestFirmware = dsarl::fw::FirmwareCore<>;

inline dsarl::fw::FirmwareConfig test_firmware_config() {
  dsarl::fw::FirmwareConfig c;
  c.node = 0;
  c.decision_budget_us = kNoBudget;
  return c;
}

// Every frame of one snapshot into the core, received at s.rx_ms.
inline void feed_snapshot(TestFirmware& core, const SnapshotFrames& s, dsarl::fw::Outbox& out) {
  out.count = 0;
  for (int i = 0; i < s.count; ++i) core.on_frame(s.frames[i], static_cast<std::uint64_t>(s.rx_ms) * 1000U, out);
}

inline void format_command(int index, const dsarl::fw::Outbox& out, LineBuffer& line) {
  line.clear();
  line.text("command");
  line.field(index);
  line.field(out.count);
  for (int i = 0; i < out.count; ++i) {
    const dsarl::can::Frame& f = out.frames[i];
    line.field(f.id);
    line.field(f.len);
    for (int b = 0; b < f.len; ++b) line.field(f.data[b]);
  }
  line.text("\n");
}

inline void format_firmware(const TestFirmware& core, LineBuffer& line) {
  const dsarl::fw::FirmwareCounters& c = core.counters();
  line.clear();
  line.text("firmware");
  line.field(c.snapshots_accepted);
  line.field(c.commands_sent);
  line.field(c.rejected);
  line.field(static_cast<int>(core.state()));
  line.text("\n");
}

}  // namespace dsarl_target
