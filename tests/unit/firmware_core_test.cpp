// The firmware core's state machine, frame by frame: what it sends for good
// snapshots and for every fault the plant can inject.
#include <gtest/gtest.h>

#include <vector>

#include "dsarl/runtime/firmware/firmware_core.hpp"

namespace {

using namespace dsarl;

// A stand-in kernel: always action 7 at (0.5, -0.25) m/s; counts its calls
// and remembers the observation, so tests can see what was decided on.
struct FakeKernel {
  int calls = 0;
  q::Observation last{};
  q::DecisionStatus status = q::DecisionStatus::kOk;
  static void decide(void* ctx, const q::Observation& o, q::Decision& d) {
    auto* k = static_cast<FakeKernel*>(ctx);
    ++k->calls;
    k->last = o;
    d = {};
    d.status = k->status;
    d.action = 7;
    d.vx = Q16::from_double(0.5);
    d.vy = Q16::from_double(-0.25);
  }
};

// A virtual clock: each reading advances by `step_us` (the decision's cost).
struct FakeClock {
  std::uint64_t t = 0;
  std::uint64_t step_us = 1000;
  static std::uint64_t now(void* ctx) {
    auto* c = static_cast<FakeClock*>(ctx);
    c->t += c->step_us;
    return c->t;
  }
};

constexpr std::uint8_t kNode = 3;

can::Snapshot snapshot(std::uint16_t seq, std::uint16_t ts_ms, int humans = 3) {
  can::Snapshot s{};
  s.motion = {0, -2000, 100, 200};  // (0, -4) m
  s.goal = {0, 2000, 15708};        // (0, 4) m, heading pi/2
  s.params = {300, 1000};           // 0.3 m, 1 m/s
  s.human_count = humans;
  for (int i = 0; i < humans; ++i) {
    s.humans[i] = {static_cast<std::int16_t>(100 * (i + 1)), static_cast<std::int16_t>(-50 * i), 40, -40, 30};
  }
  s.sequence = seq;
  s.timestamp_ms = ts_ms;
  return s;
}

std::vector<can::Frame> frames_of(const can::Snapshot& s, bool fd = false, std::uint8_t node = kNode) {
  std::vector<can::Frame> f(can::kMaxSnapshotHumans + 4);
  const int n = can::encode_snapshot(node, s, fd, f.data(), static_cast<int>(f.size()));
  EXPECT_GT(n, 0);
  f.resize(static_cast<std::size_t>(n));
  return f;
}

struct Harness {
  FakeKernel kernel;
  FakeClock clock;
  fw::FirmwareConfig config = [] {
    fw::FirmwareConfig c;
    c.node = kNode;
    c.max_snapshot_age_ms = 150;
    c.safe_stop_after_missed_periods = 2;
    c.decision_budget_us = 200000;
    return c;
  }();
  fw::FirmwareCore<> core{config, {&FakeKernel::decide, &kernel}, {&FakeClock::now, &clock}};
  std::vector<can::VelocityCommand> commands;
  std::vector<can::FirmwareStatus> statuses;
  std::vector<can::RejectCounters> rejects;

  void collect(const fw::Outbox& out) {
    for (int i = 0; i < out.count; ++i) {
      const can::Frame& f = out.frames[i];
      const auto type = static_cast<can::MessageType>(can::type_of(f.id));
      ASSERT_EQ(can::node_of(f.id), kNode);
      if (type == can::MessageType::kVelocityCommand) {
        can::VelocityCommand c{};
        ASSERT_EQ(can::decode_command(f, c), can::DecodeError::kOk);
        commands.push_back(c);
      } else if (type == can::MessageType::kFirmwareStatus) {
        can::FirmwareStatus s{};
        ASSERT_EQ(can::decode_status(f, s), can::DecodeError::kOk);
        statuses.push_back(s);
      } else if (type == can::MessageType::kRejectCounters) {
        can::RejectCounters r{};
        ASSERT_EQ(can::decode_reject_counters(f, r), can::DecodeError::kOk);
        rejects.push_back(r);
      } else {
        ADD_FAILURE() << "unexpected frame type " << int(can::type_of(f.id));
      }
    }
  }
  void feed(const std::vector<can::Frame>& frames, std::uint64_t rx_us) {
    for (const can::Frame& f : frames) {
      fw::Outbox out;
      core.on_frame(f, rx_us, out);
      collect(out);
    }
  }
  void period() {
    fw::Outbox out;
    core.on_period(out);
    collect(out);
  }
  // One lockstep period at time t_ms: the snapshot, then the period boundary.
  void run_period(const std::vector<can::Frame>& frames, std::uint64_t t_ms) {
    feed(frames, t_ms * 1000);
    period();
  }
};

TEST(FirmwareCore, AnswersAValidSnapshotWithOneCrcProtectedCommand) {
  Harness h;
  h.period();  // boot -> wait-for-goal
  EXPECT_EQ(h.core.state(), can::FirmwareState::kWaitForGoal);
  EXPECT_TRUE(h.commands.empty());
  h.feed(frames_of(snapshot(1, 0)), 0);
  ASSERT_EQ(h.commands.size(), 1u);
  EXPECT_EQ(h.commands[0].mode, can::CommandMode::kPolicy);
  EXPECT_EQ(h.commands[0].vx, 500);
  EXPECT_EQ(h.commands[0].vy, -250);
  EXPECT_EQ(h.commands[0].action, 7);
  EXPECT_EQ(h.commands[0].sequence_echo, 1);
  EXPECT_EQ(h.core.state(), can::FirmwareState::kRun);
  // What the kernel saw: the snapshot in Q16 (0.3 m radius, 3 humans).
  EXPECT_EQ(h.kernel.last.human_count, 3);
  EXPECT_EQ(h.kernel.last.robot.radius.raw, can::units_to_q16(300, 1000).raw);
  EXPECT_EQ(h.kernel.last.robot.py.raw, -4 * 65536);
  h.period();
  ASSERT_FALSE(h.statuses.empty());
  EXPECT_EQ(h.statuses.back().state, can::FirmwareState::kRun);
  EXPECT_EQ(h.statuses.back().decision_time, 100);  // 1000 us in 10 us units
}

TEST(FirmwareCore, CommandCounterRollsOverAtFifteen) {
  Harness h;
  for (int k = 0; k < 20; ++k)
    h.run_period(frames_of(snapshot(static_cast<std::uint16_t>(k + 1), static_cast<std::uint16_t>(250 * k))), 250u * k);
  ASSERT_EQ(h.commands.size(), 20u);
  for (int k = 0; k < 20; ++k) EXPECT_EQ(h.commands[k].counter, k % 15);
}

TEST(FirmwareCore, CorruptedFrameIsRejectedByTheCrcAndNothingIsDecided) {
  Harness h;
  auto f = frames_of(snapshot(1, 0));
  f[4].data[2] ^= 0x10;  // one bit of a human track
  h.run_period(f, 0);
  EXPECT_EQ(h.kernel.calls, 0);
  EXPECT_TRUE(h.commands.empty());
  ASSERT_FALSE(h.rejects.empty());
  EXPECT_EQ(h.rejects.back().crc, 1);
  EXPECT_EQ(h.statuses.back().rejected_snapshots, 1);
}

TEST(FirmwareCore, ReorderedTracksFailTheCrc) {
  Harness h;
  auto f = frames_of(snapshot(1, 0));
  std::swap(f[3], f[4]);
  h.run_period(f, 0);
  EXPECT_EQ(h.kernel.calls, 0);
  EXPECT_EQ(h.rejects.back().crc, 1);
}

TEST(FirmwareCore, ReplayedOrOlderSequenceIsRejected) {
  Harness h;
  h.run_period(frames_of(snapshot(5, 0)), 0);
  h.run_period(frames_of(snapshot(5, 250)), 250);  // same sequence, even with a fresh timestamp
  h.run_period(frames_of(snapshot(4, 500)), 500);  // older
  EXPECT_EQ(h.kernel.calls, 1);
  ASSERT_EQ(h.commands.size(), 2u);  // the answer, then safe-stop after two periods without one
  EXPECT_EQ(h.commands[1].mode, can::CommandMode::kSafeStop);
  EXPECT_EQ(h.rejects.back().sequence, 2);
  // Wrap-around is newer: 65535 -> 0.
  Harness w;
  w.run_period(frames_of(snapshot(65535, 0)), 0);
  w.run_period(frames_of(snapshot(0, 250)), 250);
  EXPECT_EQ(w.kernel.calls, 2);
}

TEST(FirmwareCore, DuplicatedTrackFrameIsAnIncompleteSnapshot) {
  Harness h;
  auto f = frames_of(snapshot(1, 0));
  f.insert(f.begin() + 4, f[4]);
  h.run_period(f, 0);
  EXPECT_EQ(h.kernel.calls, 0);
  EXPECT_EQ(h.rejects.back().incomplete, 1);
}

TEST(FirmwareCore, DuplicatedCommitIsRejectedAsASequenceReplay) {
  Harness h;
  auto f = frames_of(snapshot(1, 0));
  f.push_back(f.back());
  h.run_period(f, 0);
  EXPECT_EQ(h.kernel.calls, 1);
  EXPECT_EQ(h.commands.size(), 1u);
  // The second commit arrives with no snapshot in progress.
  EXPECT_EQ(h.rejects.back().incomplete + h.rejects.back().sequence, 1);
}

TEST(FirmwareCore, MissingTrackAndOutOfOrderRecordsAreRefused) {
  Harness h;
  auto f = frames_of(snapshot(1, 0));
  f.erase(f.begin() + 3);  // a human track lost
  h.run_period(f, 0);
  auto g = frames_of(snapshot(2, 250));
  std::swap(g[1], g[2]);  // params before goal
  h.run_period(g, 250);
  EXPECT_EQ(h.kernel.calls, 0);
  EXPECT_EQ(h.rejects.back().incomplete, 1);
  EXPECT_EQ(h.rejects.back().malformed, 1);
  EXPECT_EQ(h.statuses.back().rejected_snapshots, 2);
}

TEST(FirmwareCore, DroppedSnapshotsLeadToSafeStopThenItResumes) {
  Harness h;
  h.run_period(frames_of(snapshot(1, 0)), 0);
  ASSERT_EQ(h.commands.size(), 1u);
  h.period();  // missed 1: no command yet (the drive holds)
  EXPECT_EQ(h.commands.size(), 1u);
  EXPECT_EQ(h.core.state(), can::FirmwareState::kRun);
  h.period();  // missed 2 = N: safe-stop, zero command
  EXPECT_EQ(h.core.state(), can::FirmwareState::kSafeStop);
  ASSERT_EQ(h.commands.size(), 2u);
  EXPECT_EQ(h.commands[1].mode, can::CommandMode::kSafeStop);
  EXPECT_EQ(h.commands[1].vx, 0);
  EXPECT_EQ(h.commands[1].vy, 0);
  h.period();  // still nothing: another zero command
  ASSERT_EQ(h.commands.size(), 3u);
  EXPECT_EQ(h.commands[2].vx, 0);
  EXPECT_EQ(h.statuses.back().state, can::FirmwareState::kSafeStop);
  h.run_period(frames_of(snapshot(2, 1000)), 1000);  // fresh valid data
  EXPECT_EQ(h.core.state(), can::FirmwareState::kRun);
  ASSERT_EQ(h.commands.size(), 4u);
  EXPECT_EQ(h.commands[3].mode, can::CommandMode::kPolicy);
  EXPECT_EQ(h.commands[3].vx, 500);
}

TEST(FirmwareCore, OnlyADrivingFirmwareMissesPeriods) {
  Harness h;
  for (int k = 0; k < 5; ++k) h.period();  // booting, then waiting for a goal
  EXPECT_EQ(h.core.state(), can::FirmwareState::kWaitForGoal);
  EXPECT_EQ(h.core.counters().missed_periods, 0u);
  EXPECT_TRUE(h.commands.empty());
  h.run_period(frames_of(snapshot(1, 0)), 0);  // driving now
  h.period();
  h.period();
  EXPECT_EQ(h.core.counters().missed_periods, 2u);
  EXPECT_EQ(h.core.state(), can::FirmwareState::kSafeStop);
  h.period();  // a safe stop without data still misses
  EXPECT_EQ(h.core.counters().missed_periods, 3u);
}

TEST(FirmwareCore, StaleSnapshotNeverGetsANonZeroCommand) {
  Harness h;
  h.run_period(frames_of(snapshot(1, 0)), 0);
  h.run_period(frames_of(snapshot(2, 250)), 250);
  // Newly sequenced, CRC-correct, but measured 1 s before it arrives.
  for (int k = 0; k < 4; ++k) {
    const std::uint64_t t = 500 + 250u * k;
    h.run_period(frames_of(snapshot(static_cast<std::uint16_t>(3 + k), static_cast<std::uint16_t>(t - 1000))), t);
  }
  EXPECT_EQ(h.kernel.calls, 2);
  EXPECT_EQ(h.rejects.back().stale, 4);
  for (std::size_t i = 2; i < h.commands.size(); ++i) {
    EXPECT_EQ(h.commands[i].vx, 0);
    EXPECT_EQ(h.commands[i].vy, 0);
    EXPECT_NE(h.commands[i].mode, can::CommandMode::kPolicy);
  }
  EXPECT_EQ(h.core.state(), can::FirmwareState::kSafeStop);
  // A 100 ms transport delay on top of the best seen is still fresh.
  h.run_period(frames_of(snapshot(20, 1400)), 1500);
  EXPECT_EQ(h.kernel.calls, 3);
}

TEST(FirmwareCore, BusOffLatchesAFaultUntilAReset) {
  Harness h;
  h.run_period(frames_of(snapshot(1, 0)), 0);
  can::Frame busoff{};
  busoff.id = can::kErrFlag | can::kErrBusOff;
  busoff.len = 8;
  h.feed({busoff}, 100000);
  EXPECT_EQ(h.core.state(), can::FirmwareState::kFault);
  h.run_period(frames_of(snapshot(2, 250)), 250);  // valid data is not decided on
  EXPECT_EQ(h.kernel.calls, 1);
  ASSERT_EQ(h.commands.size(), 2u);
  EXPECT_EQ(h.commands[1].mode, can::CommandMode::kFault);
  EXPECT_EQ(h.commands[1].vx, 0);
  EXPECT_EQ(h.statuses.back().state, can::FirmwareState::kFault);
  EXPECT_EQ(h.statuses.back().faults & can::kFaultBusOff, can::kFaultBusOff);
  // A reset frame with a bad CRC does nothing; a good one clears the fault.
  can::Frame bad = can::encode_reset(kNode);
  bad.data[7] ^= 1;
  h.feed({bad}, 400000);
  EXPECT_EQ(h.core.state(), can::FirmwareState::kFault);
  h.feed({can::encode_reset(kNode)}, 400000);
  EXPECT_EQ(h.core.state(), can::FirmwareState::kWaitForGoal);
  EXPECT_EQ(h.core.faults(), 0);
  h.run_period(frames_of(snapshot(3, 500)), 500);
  EXPECT_EQ(h.kernel.calls, 2);
  EXPECT_EQ(h.commands.back().mode, can::CommandMode::kPolicy);
}

TEST(FirmwareCore, ErrorPassiveLatchesButLostArbitrationDoesNot) {
  Harness h;
  can::Frame lostarb{};
  lostarb.id = can::kErrFlag | 0x2U;
  lostarb.len = 8;
  h.feed({lostarb}, 0);
  EXPECT_NE(h.core.state(), can::FirmwareState::kFault);
  can::Frame passive{};
  passive.id = can::kErrFlag | can::kErrCrtl;
  passive.len = 8;
  passive.data[1] = can::kErrCrtlTxPassive;
  h.feed({passive}, 0);
  EXPECT_EQ(h.core.state(), can::FirmwareState::kFault);
  EXPECT_EQ(h.core.faults(), can::kFaultErrorPassive);
}

TEST(FirmwareCore, FloodOfUnrelatedIdsChangesNothing) {
  Harness h;
  std::vector<can::Frame> flood;
  for (int i = 0; i < 5000; ++i) {
    can::Frame f{};
    f.id = static_cast<std::uint32_t>(i % 0x800);
    if (can::node_of(f.id) == kNode) f.id ^= 1;  // other nodes' and unknown IDs
    f.len = static_cast<std::uint8_t>(i % 9);
    for (int b = 0; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(i * 7 + b);
    flood.push_back(f);
  }
  auto f = frames_of(snapshot(1, 0));
  flood.insert(flood.end(), f.begin(), f.end());
  h.run_period(flood, 0);
  EXPECT_EQ(h.kernel.calls, 1);
  ASSERT_EQ(h.commands.size(), 1u);
  EXPECT_EQ(h.commands[0].vx, 500);
  EXPECT_EQ(h.statuses.size(), 1u);  // the period's status went out
  EXPECT_EQ(h.statuses.back().rejected_snapshots, 0);
}

TEST(FirmwareCore, OtherNodesSnapshotsAreIgnored) {
  Harness h;
  h.run_period(frames_of(snapshot(1, 0), false, 4), 0);
  EXPECT_EQ(h.kernel.calls, 0);
  EXPECT_TRUE(h.commands.empty());
}

TEST(FirmwareCore, OverrunIsAnsweredWithASafeStopNotALateCommand) {
  Harness h;
  h.clock.step_us = 300000;  // the decision takes 300 ms > 200 ms budget
  h.run_period(frames_of(snapshot(1, 0)), 0);
  ASSERT_EQ(h.commands.size(), 1u);
  EXPECT_EQ(h.commands[0].mode, can::CommandMode::kSafeStop);
  EXPECT_EQ(h.commands[0].vx, 0);
  EXPECT_EQ(h.commands[0].sequence_echo, 1);
  EXPECT_EQ(h.statuses.back().deadline_misses, 1);
  EXPECT_EQ(h.rejects.back().overrun, 1);
}

TEST(FirmwareCore, OutOfRangeObservationIsCountedAndNotCommanded) {
  Harness h;
  h.kernel.status = q::DecisionStatus::kInvalidObservation;
  h.run_period(frames_of(snapshot(1, 0)), 0);
  EXPECT_TRUE(h.commands.empty());
  EXPECT_EQ(h.rejects.back().range, 1);
}

TEST(FirmwareCore, AtGoalAnswersIdleZeroAndWaitsForAGoal) {
  Harness h;
  h.kernel.status = q::DecisionStatus::kAtGoal;
  h.run_period(frames_of(snapshot(1, 0)), 0);
  ASSERT_EQ(h.commands.size(), 1u);
  EXPECT_EQ(h.commands[0].mode, can::CommandMode::kIdle);
  EXPECT_EQ(h.commands[0].vx, 0);
  EXPECT_EQ(h.core.state(), can::FirmwareState::kWaitForGoal);
}

TEST(FirmwareCore, TooManyTracksKeepsTheNearestInSnapshotOrder) {
  Harness h;
  can::Snapshot s = snapshot(1, 0, 40);
  // Robot at (0, -2000 units); human i at distance that shrinks with i for
  // odd i, so the nearest 32 are not simply the first 32.
  for (int i = 0; i < 40; ++i) {
    const auto d = static_cast<std::int16_t>(i % 2 ? 4000 - 50 * i : 100 + 50 * i);
    s.humans[i] = {d, -2000, 0, 0, 30};
  }
  h.run_period(frames_of(s), 0);
  ASSERT_EQ(h.kernel.calls, 1);
  ASSERT_EQ(h.kernel.last.human_count, q::kObservationCapacity);
  std::vector<int> kept_px;
  for (int k = 0; k < h.kernel.last.human_count; ++k) kept_px.push_back(h.kernel.last.humans[k].px.raw);
  // Expected: sort by distance, take 32, restore snapshot order.
  std::vector<int> idx(40);
  for (int i = 0; i < 40; ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(),
                   [&](int a, int b) { return std::abs(s.humans[a].px) < std::abs(s.humans[b].px); });
  idx.resize(32);
  std::sort(idx.begin(), idx.end());
  ASSERT_EQ(kept_px.size(), idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k) {
    EXPECT_EQ(kept_px[k], can::units_to_q16(s.humans[idx[k]].px, can::kPositionUnitsPerM).raw) << k;
  }
  EXPECT_EQ(h.rejects.back().truncated_tracks, 1);
  EXPECT_EQ(h.core.counters().truncated_tracks, 8u);
}

TEST(FirmwareCore, FdSnapshotGivesTheSameObservationAsClassic) {
  for (int humans : {0, 1, 5, 7, 8, 9, 16, 33}) {
    Harness classic, fd;
    classic.run_period(frames_of(snapshot(1, 0, humans)), 0);
    fd.run_period(frames_of(snapshot(1, 0, humans), true), 0);
    ASSERT_EQ(classic.kernel.calls, 1) << humans;
    ASSERT_EQ(fd.kernel.calls, 1) << humans;
    ASSERT_EQ(fd.kernel.last.human_count, classic.kernel.last.human_count);
    for (int k = 0; k < fd.kernel.last.human_count; ++k) {
      EXPECT_EQ(fd.kernel.last.humans[k].px.raw, classic.kernel.last.humans[k].px.raw);
      EXPECT_EQ(fd.kernel.last.humans[k].vy.raw, classic.kernel.last.humans[k].vy.raw);
    }
  }
}

TEST(FirmwareCore, EveryRejectionIsCountedInTheStatusFrame) {
  Harness h;
  std::uint16_t seq = 1;
  auto next = [&](std::uint64_t t) { return frames_of(snapshot(seq++, static_cast<std::uint16_t>(t))); };
  h.run_period(next(0), 0);
  auto a = next(250);
  a[0].data[0] ^= 1;
  h.run_period(a, 250);  // crc
  auto b = next(500);
  b.erase(b.begin() + 3);
  h.run_period(b, 500);                            // incomplete
  h.run_period(frames_of(snapshot(1, 750)), 750);  // sequence
  auto c = next(1000);
  c[1].len = 7;
  h.run_period(c, 1000);  // malformed
  EXPECT_EQ(h.statuses.back().rejected_snapshots, 4);
  const can::RejectCounters& r = h.rejects.back();
  EXPECT_EQ(r.crc + r.incomplete + r.sequence + r.malformed, 4);
  EXPECT_EQ(h.core.counters().rejected, 4u);
}

}  // namespace
