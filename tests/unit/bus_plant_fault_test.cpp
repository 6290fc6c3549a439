// The bus plant (the dsarl-plant program's lockstep policy) injecting faults
// through the shared FaultInjector into a firmware loop running in its own
// thread, as dsarl-firmware does, over the in-process bus on the monotonic
// clock: what the firmware sends back under each fault. The same
// expectations as the in-process firmware-in-the-loop tests (fil_test.cpp).
#include <atomic>
#include <cmath>
#include <memory>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "dsarl/bus/bus.hpp"
#include "dsarl/firmware/firmware_loop.hpp"
#include "dsarl/plant/bus_plant.hpp"

namespace dsarl::sim {
namespace {

constexpr double kPeriod = 0.1;  // firmware period and the plant's wait on a faulted step (s)
constexpr std::uint8_t kNode = 3;

// Always asks for motion: any command from bad data would show as motion.
void moving_kernel(void*, const q::Observation&, q::Decision& d) {
  d = {};
  d.status = q::DecisionStatus::kOk;
  d.action = 1;
  d.vx = Q16::from_raw(1 << 15);  // 0.5 m/s
}
std::uint64_t monotonic_us(void*) { return static_cast<std::uint64_t>(std::llround(monotonic_now_s() * 1e6)); }

bool zero(const can::VelocityCommand& c) { return c.vx == 0 && c.vy == 0; }
bool answers(const can::VelocityCommand& c, std::uint8_t echo) {
  return c.mode == can::CommandMode::kPolicy && c.sequence_echo == echo;
}

struct Step {
  std::uint8_t echo = 0;                       // the snapshot's sequence, low byte
  std::vector<can::VelocityCommand> commands;  // received while the plant waited on it
};

struct FaultRun {
  std::vector<Step> steps;
  BusPlantStats stats;
  fw::FirmwareCounters counters;
  can::RejectCounters rejects;
};

FaultRun run_with(std::vector<FaultWindow> faults, int steps, std::uint32_t max_snapshot_age_ms = 40) {
  auto hub = InProcessBusHub::create();
  hub->use_monotonic_clock();
  auto firmware_bus = hub->open_endpoint();
  auto plant_bus = hub->open_endpoint();
  firmware_bus->set_filters(firmware_receive_filters(kNode), true);
  fw::FirmwareConfig config;
  config.node = kNode;
  config.max_snapshot_age_ms = max_snapshot_age_ms;  // 40 < kPeriod: a snapshot one period late is stale
  fw::FirmwareCore<> core(config, {&moving_kernel, nullptr}, {&monotonic_us, nullptr});
  std::atomic<bool> stop{false};
  FirmwareLoopOptions lo;
  lo.period_s = kPeriod;
  std::thread firmware([&] { (void)run_firmware_loop(*firmware_bus, core, lo, stop); });

  BusPlantOptions po;
  po.node = kNode;
  po.reply_timeout_s = 2.0;
  po.period_s = kPeriod;
  po.faults = std::move(faults);
  BusPlantPolicy plant("plant", *plant_bus, po);
  FaultRun r;
  EXPECT_TRUE(plant.wait_for_firmware(2.0));
  CrowdWorld world{WorldConfig{}};
  world.reset(Phase::kTest, 0);
  plant.begin_episode(world);
  std::uint16_t sequence = 0;
  for (int k = 0; k < steps; ++k) {
    const std::size_t before = plant.commands().size();
    (void)plant.act(world);  // the world stands still: the bus traffic is what is tested
    sequence = next_snapshot_sequence(sequence);
    Step s;
    s.echo = static_cast<std::uint8_t>(sequence & 0xFFU);
    s.commands.assign(plant.commands().begin() + static_cast<std::ptrdiff_t>(before), plant.commands().end());
    r.steps.push_back(s);
  }
  stop = true;
  firmware.join();
  r.stats = plant.stats();
  r.counters = core.counters();
  r.rejects = core.rejects();
  return r;
}

TEST(BusPlantFaults, DroppedSnapshotsSafeStopThenResume) {
  const FaultRun r = run_with({{FaultKind::kDrop, 3, 4}}, 10);
  EXPECT_EQ(r.stats.faulted_steps, 4u);
  EXPECT_EQ(r.stats.unanswered, 0u);
  bool safe_stop = false;
  for (int k = 0; k < 10; ++k) {
    const Step& s = r.steps[static_cast<std::size_t>(k)];
    if (k < 3 || k > 6) {
      ASSERT_FALSE(s.commands.empty()) << k;
      EXPECT_TRUE(answers(s.commands.back(), s.echo)) << "step " << k << " answered, resumed after the drop";
    } else {
      for (const auto& c : s.commands) {
        EXPECT_TRUE(zero(c)) << k;
        EXPECT_NE(c.mode, can::CommandMode::kPolicy) << k;
        safe_stop |= c.mode == can::CommandMode::kSafeStop;
      }
    }
  }
  EXPECT_TRUE(safe_stop) << "four dropped periods: the firmware stops the robot on its own";
  EXPECT_GE(r.counters.missed_periods, 2u);
}

TEST(BusPlantFaults, CorruptedSnapshotsAreRejectedCountedAndNeverAnswered) {
  const FaultRun r = run_with({{FaultKind::kCorrupt, 3, 3}}, 8);
  EXPECT_EQ(r.rejects.crc, 3);
  EXPECT_EQ(r.counters.snapshots_accepted, 5u);
  EXPECT_EQ(r.stats.snapshots_sent, 8u);
  for (int k = 3; k < 6; ++k) {
    for (const auto& c : r.steps[static_cast<std::size_t>(k)].commands) {
      EXPECT_NE(c.mode, can::CommandMode::kPolicy) << k;
      EXPECT_TRUE(zero(c)) << k;
    }
  }
  for (const Step& s : r.steps) {
    for (const auto& c : s.commands) {
      if (c.mode == can::CommandMode::kPolicy) {
        EXPECT_TRUE(c.sequence_echo < r.steps[3].echo || c.sequence_echo > r.steps[5].echo);
      }
    }
  }
  EXPECT_TRUE(answers(r.steps[6].commands.back(), r.steps[6].echo));
}

TEST(BusPlantFaults, DelayedOrStaleDataNeverGetsANonZeroCommand) {
  for (FaultKind kind : {FaultKind::kDelay, FaultKind::kStale}) {
    const FaultRun r = run_with({{kind, 5, 4}}, 11);
    for (int k = 5; k < 10; ++k) {  // the fault window and the period the last delayed snapshot arrives
      for (const auto& c : r.steps[static_cast<std::size_t>(k)].commands) {
        if (k == 9 && answers(c, r.steps[9].echo)) continue;  // step 9's own fresh snapshot is answered
        EXPECT_TRUE(zero(c)) << to_string(kind) << " step " << k;
        EXPECT_NE(c.mode, can::CommandMode::kPolicy) << to_string(kind) << " step " << k;
      }
    }
    EXPECT_GE(r.rejects.stale, 4) << to_string(kind);
    EXPECT_EQ(r.stats.unanswered, 0u) << to_string(kind);
    EXPECT_EQ(r.stats.faulted_policy_commands, 0u) << to_string(kind);
  }
}

// The plant's own check (dsarl-plant fails a run on it): a firmware that
// trusted old data would answer it with motion on a faulted step.
TEST(BusPlantFaults, PolicyCommandsOnFaultedStepsAreCountedByThePlant) {
  const FaultRun r = run_with({{FaultKind::kStale, 5, 3}}, 9, /*max_snapshot_age_ms=*/60000);
  EXPECT_EQ(r.rejects.stale, 0);
  EXPECT_EQ(r.stats.faulted_steps, 3u);
  EXPECT_EQ(r.stats.faulted_policy_commands, 3u) << "each stale snapshot answered";
}

TEST(BusPlantFaults, BusOffErrorFrameLatchesAFaultUntilReset) {
  const FaultRun r = run_with({{FaultKind::kBusOff, 2, 1}, {FaultKind::kReset, 5, 1}}, 9);
  EXPECT_EQ(r.counters.error_frames, 1u);
  EXPECT_EQ(r.counters.resets, 1u);
  int fault_commands = 0;
  for (int k = 2; k <= 5; ++k) {
    for (const auto& c : r.steps[static_cast<std::size_t>(k)].commands) {
      EXPECT_NE(c.mode, can::CommandMode::kPolicy) << k;
      EXPECT_TRUE(zero(c)) << k;
      fault_commands += c.mode == can::CommandMode::kFault;
    }
  }
  EXPECT_GE(fault_commands, 2);
  EXPECT_GE(r.stats.fault_stops, 2u);
  EXPECT_TRUE(answers(r.steps[8].commands.back(), r.steps[8].echo)) << "policy again after the reset";
}

}  // namespace
}  // namespace dsarl::sim
