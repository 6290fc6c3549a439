// Real-time mode: the plant and the firmware as two threads, each on
// absolute CLOCK_MONOTONIC deadlines at the control period, talking over the
// in-process bus with real waiting. The plant steps the world every period
// with the last valid command it received and publishes the next snapshot;
// the firmware answers snapshots as they arrive and runs its period work
// (missed-period accounting, status) at its own deadlines.
// What it measures: the time from the plant sending a snapshot's commit to
// the firmware sending the command answering it, and how late each loop
// wakes up against its deadline (period jitter).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "dsarl/runtime/firmware/firmware_core.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::sim {

struct RealtimeOptions {
  fw::FirmwareConfig firmware;
  double period_s = 0.25;
  int periods = 1000;
  bool fd = false;
  Phase phase = Phase::kTest;
  std::uint32_t first_case = 0;  // episodes run back to back from this case
  // Firmware deadlines sit this far after the plant's (its status goes out
  // between two snapshots).
  double firmware_offset_s = 0.125;
  std::function<void(double, const can::Frame&)> tap;  // every frame (logs), monotonic seconds
};

struct RealtimeReport {
  int periods = 0;
  int episodes_finished = 0;
  std::uint64_t snapshots_sent = 0;
  std::uint64_t commands_received = 0;
  std::vector<double> commit_to_command_us;  // per answered snapshot
  std::vector<double> plant_lateness_us;     // wake-up minus deadline, per period
  std::vector<double> firmware_lateness_us;
  std::vector<double> decision_us;  // as the firmware measured it
  fw::FirmwareCounters firmware;
};

RealtimeReport run_realtime(const WorldConfig& config, const RealtimeOptions& options, fw::DecisionKernel kernel,
                            fw::MicrosecondClock clock);

}  // namespace dsarl::sim
