// The plant side of the CAN protocol: the world's state in bus units, the
// velocity a command asks for, fault injection (fault_injector.hpp) on the snapshot frames, and
// two robot policies built on them:
// - BusQuantizedPolicy: the in-process evaluation of a kernel with exactly
//   the quantization the frames carry (states in bus units, commands in mm/s);
// - FirmwareInTheLoopPolicy: the plant publishes snapshots over a bus, the
//   firmware core answers over the same bus, the robot moves only by the
//   commands received. Lockstep: one snapshot, its answer, one step.
// With no fault injected both give the same episodes case by case.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dsarl/bus/bus.hpp"
#include "dsarl/bus/fault_injector.hpp"
#include "dsarl/runtime/can/can_protocol.hpp"
#include "dsarl/runtime/firmware/firmware_core.hpp"
#include "dsarl/world/agent.hpp"
#include "dsarl/world/episode.hpp"

namespace dsarl::sim {

// World state -> bus units: round to nearest, saturate to each field's range.
// Non-finite values become 0 with *clipped set (the plant's sensor fault).
can::Snapshot snapshot_from_world(const FullState& robot, const std::vector<ObservableState>& humans,
                                  std::uint16_t sequence, std::uint16_t timestamp_ms, bool* clipped = nullptr);

// The observation a receiver assembles from a snapshot (units -> Q16).
// More humans than an Observation holds keep the nearest, as the assembler.
q::Observation observation_from_snapshot(const can::Snapshot& s);

// The velocity a command asks for (m/s).
Vec2d command_velocity(const can::VelocityCommand& c);
// The command a decision turns into (what the firmware core sends).
can::VelocityCommand command_from_decision(const q::Decision& d);

struct FilOptions {
  fw::FirmwareConfig firmware;
  bool fd = false;                                     // CAN FD framing of snapshots
  double period_s = 0.25;                              // = the world's time step
  int flood_frames = kDefaultFloodFrames;              // frames per kFlood period
  int stale_age_periods = kDefaultStaleAgePeriods;     // how old kStale data is
  std::vector<FaultWindow> faults;                     // applied in every episode
  std::function<void(double, const can::Frame&)> tap;  // every frame on the bus (logs)
};

// Per-episode and whole-run bus figures.
struct FilStats {
  std::uint64_t frames_on_bus = 0;
  std::uint64_t snapshots_sent = 0;
  std::uint64_t commands_received = 0;
  std::uint64_t bad_commands = 0;  // failed decode (CRC, length, field)
  std::uint64_t steps_without_command = 0;
  std::vector<double> decision_us;  // firmware-measured decision times
};

class FirmwareInTheLoopPolicy final : public RobotPolicy {
 public:
  FirmwareInTheLoopPolicy(std::string name, fw::DecisionKernel kernel, fw::MicrosecondClock clock, FilOptions options);
  ~FirmwareInTheLoopPolicy() override;
  std::string name() const override { return name_; }
  void begin_episode(CrowdWorld& world) override;
  Vec2d act(CrowdWorld& world) override;

  const FilStats& stats() const { return stats_; }
  const fw::FirmwareCore<>& firmware() const;
  // Commands the plant received, in order (for fault tests).
  const std::vector<can::VelocityCommand>& commands() const { return commands_; }
  const std::vector<can::FirmwareStatus>& statuses() const { return statuses_; }

 private:
  void firmware_turn(double now_s);
  void plant_drain(std::uint16_t sequence, bool* got, Vec2d* velocity);

  std::string name_;
  FilOptions options_;
  std::shared_ptr<InProcessBusHub> hub_;
  std::unique_ptr<Bus> plant_bus_;
  std::unique_ptr<Bus> firmware_bus_;
  std::unique_ptr<fw::FirmwareCore<>> core_;
  fw::DecisionKernel kernel_;
  fw::MicrosecondClock clock_;
  std::uint16_t sequence_ = 0;
  double episode_start_s_ = 0.0;
  Vec2d last_velocity_{};
  FaultInjector injector_;
  FilStats stats_;
  std::vector<can::VelocityCommand> commands_;
  std::vector<can::FirmwareStatus> statuses_;
};

// The in-process evaluation with the frames' quantization.
class BusQuantizedPolicy final : public RobotPolicy {
 public:
  BusQuantizedPolicy(std::string name, fw::DecisionKernel kernel) : name_(std::move(name)), kernel_(kernel) {}
  std::string name() const override { return name_; }
  Vec2d act(CrowdWorld& world) override;

 private:
  std::string name_;
  fw::DecisionKernel kernel_;
  q::Decision decision_{};
};

}  // namespace dsarl::sim
