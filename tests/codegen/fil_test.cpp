// Firmware in the loop with the generated q16 DSARL kernel: the plant and
// the firmware core over the in-process bus, against the in-process run of
// the same kernel with the frames' quantization; and what the firmware sends
// when the plant injects each fault.
#include <gtest/gtest.h>

#include "dsarl/evaluation/fil.hpp"
#include "dsarl/plant/plant.hpp"
#include "dsarl/plant/realtime_loop.hpp"
#include "dsarl_invisible_q16.hpp"

namespace {

using namespace dsarl;
namespace gen = dsarl_generated::dsarl_invisible_q16;

void generated_decide(void*, const q::Observation& o, q::Decision& d) { gen::decide(o, d); }
const fw::DecisionKernel kKernel{&generated_decide, nullptr};

#ifdef __SANITIZE_ADDRESS__
constexpr std::uint32_t kCases = 12;  // the sanitized kernel is ~10x slower
#else
constexpr std::uint32_t kCases = 60;
#endif

sim::WorldConfig world() { return tools::default_world(DSARL_WEIGHTS_DIR "/dsarl_invisible.json"); }

// A clock that never advances: decisions take no time, so outcomes cannot
// depend on how loaded the host is (deadlines have their own tests).
std::uint64_t frozen_clock(void*) { return 0; }
const fw::MicrosecondClock kFrozenClock{&frozen_clock, nullptr};

tools::FilRunOptions options(std::uint32_t cases) {
  tools::FilRunOptions o;
  o.clock = kFrozenClock;
  o.eval.policy = "dsarl_invisible_q16";
  o.eval.count = cases;
  o.eval.progress = false;
  o.fil.firmware.decision_budget_us = 250000;  // the whole period: timing must not change outcomes here
  return o;
}

TEST(FirmwareInTheLoop, OutcomesEqualTheInProcessRunCaseByCase) {
  const tools::FilReport r = tools::run_fil(world(), options(kCases), kKernel);
  ASSERT_EQ(r.fil.records.size(), kCases);
  ASSERT_EQ(r.in_process.records.size(), kCases);
  EXPECT_EQ(r.firmware.deadline_misses, 0u) << "decisions slower than the budget answer with a safe stop";
  EXPECT_TRUE(r.mismatched_cases.empty()) << r.mismatched_cases.size() << " cases differ, first "
                                          << (r.mismatched_cases.empty() ? 0u : r.mismatched_cases[0]);
  EXPECT_EQ(r.stats.steps_without_command, 0u);
  EXPECT_EQ(r.stats.bad_commands, 0u);
  EXPECT_EQ(r.firmware.rejected, 0u);
  EXPECT_EQ(r.firmware.snapshots_accepted, r.stats.snapshots_sent);
}

TEST(FirmwareInTheLoop, CanFdFramingGivesTheSameEpisodes) {
  tools::FilRunOptions o = options(kCases / 2);
  const tools::FilReport classic = tools::run_fil(world(), o, kKernel);
  o.fil.fd = true;
  o.compare = false;
  const tools::FilReport fd = tools::run_fil(world(), o, kKernel);
  ASSERT_EQ(fd.fil.records.size(), classic.fil.records.size());
  for (std::size_t i = 0; i < fd.fil.records.size(); ++i)
    EXPECT_TRUE(tools::same_episode(fd.fil.records[i], classic.fil.records[i])) << i;
  EXPECT_LT(fd.stats.frames_on_bus, classic.stats.frames_on_bus);
}

// One episode (case 0) with a fault window; the commands the plant received.
struct FaultRun {
  std::vector<can::VelocityCommand> commands;
  std::vector<can::FirmwareStatus> statuses;
  fw::FirmwareCounters counters;
  can::RejectCounters rejects;
  sim::FilStats stats;
};

FaultRun run_with(std::vector<sim::FaultWindow> faults) {
  sim::FilOptions o;
  o.firmware.decision_budget_us = 250000;
  o.faults = std::move(faults);
  sim::FirmwareInTheLoopPolicy p("fault", kKernel, kFrozenClock, o);
  sim::CrowdWorld w(world());
  (void)sim::run_episode(w, p, sim::Phase::kTest, 0);
  return {p.commands(), p.statuses(), p.firmware().counters(), p.firmware().rejects(), p.stats()};
}

bool zero(const can::VelocityCommand& c) { return c.vx == 0 && c.vy == 0; }

// Commands sent in a period: statuses and commands interleave one status per
// period, so index commands by the status count when they arrived. Simpler:
// every command that answers a snapshot echoes it; safe/fault ones are zero.
TEST(FirmwareInTheLoop, DroppedSnapshotsSafeStopWithinTwoPeriodsThenResume) {
  const FaultRun r = run_with({{sim::FaultKind::kDrop, 5, 4}});
  // Steps 0-4 answered (5 policy commands), 5-6 silent then zero at the 2nd
  // missed period and each after it, then answers again from step 9.
  ASSERT_GE(r.commands.size(), 9u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(r.commands[i].mode, can::CommandMode::kPolicy) << i;
  EXPECT_EQ(r.commands[5].mode, can::CommandMode::kSafeStop);
  EXPECT_TRUE(zero(r.commands[5]));
  EXPECT_EQ(r.commands[6].mode, can::CommandMode::kSafeStop);
  EXPECT_TRUE(zero(r.commands[6]));
  EXPECT_EQ(r.commands[7].mode, can::CommandMode::kSafeStop);
  EXPECT_EQ(r.commands[8].mode, can::CommandMode::kPolicy);  // resumed on fresh data
  bool saw_safe_stop = false;
  for (const auto& s : r.statuses) saw_safe_stop |= s.state == can::FirmwareState::kSafeStop;
  EXPECT_TRUE(saw_safe_stop);
  EXPECT_EQ(r.statuses.back().state == can::FirmwareState::kRun ||
                r.statuses.back().state == can::FirmwareState::kWaitForGoal,
            true);
}

// Each refused snapshot: counted, nothing commanded from it, none lost silently.
void expect_refused_and_counted(sim::FaultKind kind, std::uint8_t can::RejectCounters::*reason) {
  const FaultRun r = run_with({{kind, 5, 3}});
  EXPECT_EQ(r.rejects.*reason, 3) << sim::to_string(kind);
  EXPECT_EQ(r.counters.snapshots_accepted + r.counters.rejected, r.stats.snapshots_sent) << sim::to_string(kind);
  // No policy command echoes a refused snapshot (sequences 6, 7, 8).
  for (const auto& c : r.commands) {
    if (c.mode == can::CommandMode::kPolicy) {
      EXPECT_TRUE(c.sequence_echo < 6 || c.sequence_echo > 8)
          << sim::to_string(kind) << " echo " << int(c.sequence_echo);
    }
  }
  std::uint16_t reported = 0;
  for (const auto& s : r.statuses) reported = s.rejected_snapshots;
  EXPECT_EQ(reported, 3) << sim::to_string(kind);
}

TEST(FirmwareInTheLoop, CorruptedSnapshotsAreRefusedByCrc) {
  expect_refused_and_counted(sim::FaultKind::kCorrupt, &can::RejectCounters::crc);
}
TEST(FirmwareInTheLoop, ReorderedTracksAreRefusedByCrc) {
  expect_refused_and_counted(sim::FaultKind::kReorder, &can::RejectCounters::crc);
}
TEST(FirmwareInTheLoop, DuplicatedFramesAreRefused) {
  expect_refused_and_counted(sim::FaultKind::kDuplicate, &can::RejectCounters::incomplete);
}
TEST(FirmwareInTheLoop, MissingTrackFramesAreRefused) {
  expect_refused_and_counted(sim::FaultKind::kDropFrame, &can::RejectCounters::incomplete);
}
TEST(FirmwareInTheLoop, StaleDataIsRefused) {
  expect_refused_and_counted(sim::FaultKind::kStale, &can::RejectCounters::stale);
}

TEST(FirmwareInTheLoop, StaleOrDelayedDataNeverGetsANonZeroCommand) {
  for (sim::FaultKind k : {sim::FaultKind::kStale, sim::FaultKind::kDelay}) {
    const FaultRun r = run_with({{k, 5, 6}});
    for (const auto& c : r.commands) {
      if (c.sequence_echo >= 6 && c.sequence_echo <= 11) {
        EXPECT_TRUE(zero(c)) << sim::to_string(k);
        EXPECT_NE(c.mode, can::CommandMode::kPolicy) << sim::to_string(k);
      }
    }
    EXPECT_GE(r.rejects.stale, 5) << sim::to_string(k);
  }
}

TEST(FirmwareInTheLoop, BusOffLatchesAFaultUntilReset) {
  const FaultRun r = run_with({{sim::FaultKind::kBusOff, 5, 1}, {sim::FaultKind::kReset, 12, 1}});
  // From the bus-off on: only zero fault commands until the reset at step 12.
  int fault_commands = 0;
  bool policy_after_reset = false;
  for (const auto& c : r.commands) {
    if (c.mode == can::CommandMode::kFault) {
      ++fault_commands;
      EXPECT_TRUE(zero(c));
    }
    if (c.mode == can::CommandMode::kPolicy && c.sequence_echo > 13) policy_after_reset = true;
    if (c.mode == can::CommandMode::kPolicy) {
      EXPECT_TRUE(c.sequence_echo <= 5 || c.sequence_echo > 13) << int(c.sequence_echo);
    }
  }
  EXPECT_GE(fault_commands, 6);
  EXPECT_TRUE(policy_after_reset);
  EXPECT_EQ(r.counters.resets, 1u);
  bool saw_fault = false;
  for (const auto& s : r.statuses)
    saw_fault |= (s.state == can::FirmwareState::kFault && (s.faults & can::kFaultBusOff));
  EXPECT_TRUE(saw_fault);
}

TEST(FirmwareInTheLoop, FloodOfUnrelatedIdsKeepsEveryPeriodAnswered) {
  const FaultRun r = run_with({{sim::FaultKind::kFlood, 3, 10}});
  EXPECT_EQ(r.stats.steps_without_command, 0u);
  EXPECT_EQ(r.counters.rejected, 0u);
  EXPECT_EQ(r.counters.snapshots_accepted, r.stats.snapshots_sent);
}

}  // namespace

namespace {

// Real-time mode runs, and its figures are there; nothing here is timed
// (a slow machine only makes the figures larger).
TEST(FirmwareRealtime, BothLoopsRunAndEverySnapshotIsSentAndAnswered) {
  sim::RealtimeOptions o;
  o.period_s = 0.02;
  o.firmware_offset_s = 0.01;
  o.periods = 30;
  o.firmware.decision_budget_us = 250000;
  const sim::RealtimeReport r = sim::run_realtime(world(), o, kKernel, tools::host_clock());
  EXPECT_EQ(r.periods, 30);
  EXPECT_EQ(r.snapshots_sent, 30u);
  EXPECT_EQ(r.plant_lateness_us.size(), 30u);
  EXPECT_GT(r.commands_received, 0u);
  EXPECT_FALSE(r.commit_to_command_us.empty());
  EXPECT_FALSE(r.firmware_lateness_us.empty());
  EXPECT_EQ(r.firmware.rejected, 0u);
  for (double us : r.commit_to_command_us) EXPECT_GE(us, 0.0);
}

}  // namespace
