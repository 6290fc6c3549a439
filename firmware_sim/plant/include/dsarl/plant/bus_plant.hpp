// The plant as its own program on any Bus (SocketCAN between processes): the
// world's state goes out as a snapshot each step, the robot moves only by
// the commands that come back.
// - Lockstep (BusPlantPolicy): after each snapshot the plant waits, up to a
//   timeout, for the command echoing its sequence, then the world steps; a
//   missing answer stops the robot for that step and is counted. With the
//   same kernel this gives the in-process run's episodes case by case.
// - Real time (run_bus_plant_realtime): one snapshot per period on absolute
//   deadlines, the world steps with the last valid command received.
// Snapshots carry the plant's CLOCK_MONOTONIC milliseconds, so the
// firmware's staleness check measures the transport, not the simulation.
// Lockstep with faults (--fault KIND@STEP[+COUNT], the FaultInjector the
// in-process firmware in the loop uses): a snapshot sent under a fault is
// not expected to be answered, so the plant waits one period for whatever
// the firmware sends on its own (safe stop, fault stop), then steps; a fault
// stop (a latched fault) also ends the wait for an expected answer.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsarl/bus/bus.hpp"
#include "dsarl/bus/fault_injector.hpp"
#include "dsarl/runtime/can/can_protocol.hpp"
#include "dsarl/world/episode.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::sim {

struct BusPlantOptions {
  std::uint8_t node = 0;
  bool fd = false;
  double reply_timeout_s = 5.0;             // lockstep: wait this long for the answer
  const std::atomic<bool>* stop = nullptr;  // set by a signal: act() throws PlantStopped
  std::vector<FaultWindow> faults;          // lockstep: injected in every episode
  double period_s = 0.25;                   // lockstep with faults: the wait on a faulted step; kStale's age unit
};

struct BusPlantStats {
  std::uint64_t snapshots_sent = 0;
  std::uint64_t answers = 0;                  // commands echoing the snapshot just sent
  std::uint64_t unanswered = 0;               // lockstep: timed out
  std::uint64_t faulted_steps = 0;            // lockstep: a fault injected, no answer expected
  std::uint64_t fault_stops = 0;              // lockstep: the wait ended by a fault stop (latched fault)
  std::uint64_t faulted_policy_commands = 0;  // lockstep: policy commands heard on a faulted step (must stay 0:
                                              // motion from dropped, damaged, late or stale data)
  std::uint64_t other_commands = 0;           // valid commands not answering (safe-stop/fault every period, late ones)
  std::uint64_t bad_commands = 0;             // failed decode
  std::uint64_t send_failures = 0;
  std::uint64_t statuses = 0;
  can::FirmwareStatus last_status{};
  std::string last_error;
};

struct PlantStopped : std::runtime_error {
  PlantStopped() : std::runtime_error("plant stopped by a signal") {}
};

class BusPlantPolicy final : public RobotPolicy {
 public:
  BusPlantPolicy(std::string name, Bus& bus, BusPlantOptions options);
  std::string name() const override { return name_; }
  void begin_episode(CrowdWorld& world) override;
  Vec2d act(CrowdWorld& world) override;
  const BusPlantStats& stats() const { return stats_; }
  // Commands received, in order (for fault tests).
  const std::vector<can::VelocityCommand>& commands() const { return commands_; }

  // Sends a Reset to the firmware (clears a latched fault).
  bool send_reset();
  // Waits up to timeout_s for a FirmwareStatus from the node: the firmware is up.
  bool wait_for_firmware(double timeout_s);

 private:
  void handle(const can::Frame& f, std::uint8_t awaited_echo, bool* answered, Vec2d* velocity,
              bool* fault_stop = nullptr);

  std::string name_;
  Bus& bus_;
  BusPlantOptions options_;
  FaultInjector injector_;
  std::uint16_t sequence_ = 0;
  BusPlantStats stats_;
  std::vector<can::VelocityCommand> commands_;
};

struct BusPlantRealtimeOptions {
  BusPlantOptions plant;
  double period_s = 0.25;
  int periods = 100;
  Phase phase = Phase::kTest;
  std::uint32_t first_case = 0;  // episodes back to back from this case
  double start_s = 0.0;          // CLOCK_MONOTONIC time of the first deadline (0: 50 ms from now)
  // Called just before each snapshot's commit frame is sent (latency figures).
  std::function<void(std::uint16_t sequence, double monotonic_s)> on_commit;
};

struct BusPlantRealtimeReport {
  BusPlantStats stats;
  int periods = 0;
  int episodes_finished = 0;
  std::uint64_t commands_received = 0;
  std::vector<double> lateness_us;  // wake-up minus deadline, per period
};

BusPlantRealtimeReport run_bus_plant_realtime(const WorldConfig& config, Bus& bus,
                                              const BusPlantRealtimeOptions& options);

// The next snapshot sequence after `s`, skipping low byte 0: a command's
// echo of 0 also means "answers none" (safe-stop and fault commands), so a
// snapshot with low byte 0 could not be told apart from them.
std::uint16_t next_snapshot_sequence(std::uint16_t s);

}  // namespace dsarl::sim
