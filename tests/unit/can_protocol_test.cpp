// The CAN protocol (runtime/include/dsarl/runtime/can/can_protocol.hpp): CRC
// test vectors, the bit layout of every message, command/reset validation,
// snapshot framing (classic and FD), unit conversions; and PROTOCOL.md
// against the C++ table. The DBC files: dbc_test.cpp.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "can_examples.hpp"
#include "dsarl/bus/candump_log.hpp"
#include "dsarl/runtime/can/can_protocol.hpp"

namespace {

using namespace dsarl::can;

std::vector<std::uint8_t> bytes_of(const char* s) { return {s, s + std::strlen(s)}; }

// ------------------------------------------------------------------ CRCs --

TEST(CanCrc, Crc8SaeJ1850CheckValueAndAutosarVectors) {
  const auto check = bytes_of("123456789");
  EXPECT_EQ(crc8_sae_j1850(check.data(), check.size()), 0x4B);
  // AUTOSAR SWS CRC Library, CRC8 (SAE-J1850) examples.
  struct Vector {
    std::vector<std::uint8_t> data;
    std::uint8_t crc;
  };
  const Vector vectors[] = {
      {{0x00, 0x00, 0x00, 0x00}, 0x59},
      {{0xF2, 0x01, 0x83}, 0x37},
      {{0x0F, 0xAA, 0x00, 0x55}, 0x79},
      {{0x00, 0xFF, 0x55, 0x11}, 0xB8},
      {{0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}, 0xCB},
      {{0x92, 0x6B, 0x55}, 0x8C},
      {{0xFF, 0xFF, 0xFF, 0xFF}, 0x74},
  };
  for (const Vector& v : vectors) EXPECT_EQ(crc8_sae_j1850(v.data.data(), v.data.size()), v.crc);
  EXPECT_EQ(crc8_sae_j1850(nullptr, 0), 0x00);  // init 0xFF, xorout 0xFF
  constexpr std::uint8_t kZeros[4] = {};
  static_assert(crc8_sae_j1850(kZeros, 4) == 0x59, "usable at compile time");
}

TEST(CanCrc, Crc16CcittFalseCheckValueAndIncrementalUse) {
  const auto check = bytes_of("123456789");
  EXPECT_EQ(crc16_ccitt_update(kCrc16Init, check.data(), check.size()), 0x29B1);
  EXPECT_EQ(crc16_ccitt_update(kCrc16Init, nullptr, 0), 0xFFFF);  // xorout 0
  for (std::size_t split = 0; split <= check.size(); ++split) {
    const std::uint16_t first = crc16_ccitt_update(kCrc16Init, check.data(), split);
    EXPECT_EQ(crc16_ccitt_update(first, check.data() + split, check.size() - split), 0x29B1) << split;
  }
}

TEST(CanCrc, FrameCrcCoversTheElevenBitIdLittleEndianThenBytes0To6) {
  std::uint8_t data[8] = {0x10, 0x20, 0x30, 0x40, 0x50, 0x60, 0x70, 0xEE};
  const std::uint32_t id = 0x5A3;
  const std::uint8_t buf[9] = {0xA3, 0x05, 0x10, 0x20, 0x30, 0x40, 0x50, 0x60, 0x70};
  EXPECT_EQ(frame_crc8(id, data), crc8_sae_j1850(buf, 9));
  EXPECT_EQ(frame_crc8(id | kEffFlag, data), frame_crc8(id, data));  // only the 11 ID bits count
  data[7] = 0x00;
  EXPECT_EQ(frame_crc8(id, data), crc8_sae_j1850(buf, 9)) << "byte 7 (the CRC itself) is not covered";
  EXPECT_NE(frame_crc8(0x5A4, data), frame_crc8(id, data));
}

// ------------------------------------------------------------ the table --

TEST(CanTable, EveryMessageFitsItsPayloadWithoutOverlapsAndTypesAreUnique) {
  std::set<int> types;
  for (const MessageSpec& m : kMessages) {
    EXPECT_TRUE(types.insert(static_cast<int>(m.type)).second) << m.name;
    EXPECT_EQ(find_message(static_cast<std::uint8_t>(m.type)), &m);
    EXPECT_EQ(m.length, 8) << m.name;
    EXPECT_LE(frame_id(m.type, kMaxNode), kSffMask) << m.name;
    std::uint64_t used = 0;
    for (int i = 0; i < m.signal_count; ++i) {
      const SignalSpec& s = m.signals[i];
      ASSERT_GE(s.length, 1) << s.name;
      ASSERT_LE(s.start_bit + s.length, 8 * m.length) << s.name;
      const std::uint64_t bits = (s.length == 64 ? ~0ULL : ((1ULL << s.length) - 1)) << s.start_bit;
      EXPECT_EQ(used & bits, 0u) << m.name << "." << s.name << " overlaps another signal";
      used |= bits;
    }
  }
  EXPECT_EQ(find_message(0x00), nullptr);
  EXPECT_EQ(find_message(0x7F), nullptr);
}

TEST(CanTable, IdIsTypeThenNodeAndLowerTypesWinArbitration) {
  for (const MessageSpec& m : kMessages) {
    for (std::uint8_t node = 0; node <= kMaxNode; ++node) {
      const std::uint32_t id = frame_id(m.type, node);
      EXPECT_EQ(id, (static_cast<std::uint32_t>(m.type) << 4) + node);
      EXPECT_EQ(node_of(id), node);
      EXPECT_EQ(type_of(id), static_cast<std::uint8_t>(m.type));
    }
  }
  // Reset and commands of every node before any snapshot frame of any node.
  EXPECT_LT(frame_id(MessageType::kReset, kMaxNode), frame_id(MessageType::kVelocityCommand, 0));
  EXPECT_LT(frame_id(MessageType::kRejectCounters, kMaxNode), frame_id(MessageType::kRobotMotion, 0));
  EXPECT_EQ(frame_id(MessageType::kReset, 17), frame_id(MessageType::kReset, 1)) << "node is 4 bits";
}

// --------------------------------------------------- records, bit layout --

TEST(CanRecords, RobotMotionRoundTripsExtremesLittleEndian) {
  const RobotMotionRecord cases[] = {
      {0, 0, 0, 0}, {-32768, 32767, -1, 1}, {0x1234, -0x1234, 32767, -32768}, {-2000, 2000, 250, -100}};
  for (const RobotMotionRecord& r : cases) {
    std::uint8_t d[8];
    std::memset(d, 0xA5, sizeof d);
    pack(r, d);
    const RobotMotionRecord u = unpack_robot_motion(d);
    EXPECT_EQ(u.px, r.px);
    EXPECT_EQ(u.py, r.py);
    EXPECT_EQ(u.vx, r.vx);
    EXPECT_EQ(u.vy, r.vy);
  }
  std::uint8_t d[8] = {};
  pack(RobotMotionRecord{0x1234, -2, 0x0102, -32768}, d);
  const std::uint8_t expected[8] = {0x34, 0x12, 0xFE, 0xFF, 0x02, 0x01, 0x00, 0x80};
  EXPECT_EQ(0, std::memcmp(d, expected, 8));
}

TEST(CanRecords, RobotGoalAndParamsRoundTripAndZeroTheirUnusedBytes) {
  std::uint8_t d[8];
  std::memset(d, 0xFF, sizeof d);
  pack(RobotGoalRecord{-32768, 32767, -31416}, d);
  EXPECT_EQ(d[6], 0);
  EXPECT_EQ(d[7], 0);
  const RobotGoalRecord g = unpack_robot_goal(d);
  EXPECT_EQ(g.gx, -32768);
  EXPECT_EQ(g.gy, 32767);
  EXPECT_EQ(g.theta, -31416);

  std::memset(d, 0xFF, sizeof d);
  pack(RobotParamsRecord{65535, 0}, d);
  for (int i = 4; i < 8; ++i) EXPECT_EQ(d[i], 0) << i;
  RobotParamsRecord p = unpack_robot_params(d);
  EXPECT_EQ(p.radius, 65535);
  EXPECT_EQ(p.v_pref, 0);
  pack(RobotParamsRecord{300, 1000}, d);
  p = unpack_robot_params(d);
  EXPECT_EQ(p.radius, 300);
  EXPECT_EQ(p.v_pref, 1000);
}

TEST(CanRecords, HumanTrackTwelveBitVelocitiesKeepSignAtTheBoundaries) {
  const std::int16_t velocities[] = {kHumanVelocityMin, -2047, -1, 0, 1, 2046, kHumanVelocityMax};
  for (std::int16_t vx : velocities) {
    for (std::int16_t vy : velocities) {
      const HumanTrackRecord r{-32768, 32767, vx, vy, 255};
      std::uint8_t d[8];
      pack(r, d);
      const HumanTrackRecord u = unpack_human_track(d);
      EXPECT_EQ(u.px, r.px);
      EXPECT_EQ(u.py, r.py);
      EXPECT_EQ(u.vx, vx);
      EXPECT_EQ(u.vy, vy);
      EXPECT_EQ(u.radius, 255);
    }
  }
  std::uint8_t d[8];
  pack(HumanTrackRecord{750, 0, -1, 0x7FF, 30}, d);
  // vx = 0xFFF in bits 32..43, vy = 0x7FF in bits 44..55.
  const std::uint8_t expected[8] = {0xEE, 0x02, 0x00, 0x00, 0xFF, 0xFF, 0x7F, 0x1E};
  EXPECT_EQ(0, std::memcmp(d, expected, 8));
  // Out of the 12-bit range the field keeps its low 12 bits (2048 reads back
  // as -2048): senders clamp to [kHumanVelocityMin, kHumanVelocityMax].
  pack(HumanTrackRecord{0, 0, 2048, -2049, 0}, d);
  EXPECT_EQ(unpack_human_track(d).vx, -2048);
  EXPECT_EQ(unpack_human_track(d).vy, 2047);
}

TEST(CanRecords, SnapshotCommitRoundTrips) {
  const SnapshotCommit cases[] = {{0, 0, 0, 0, 0}, {65535, 255, 255, 65535, 65535}, {1234, 64, 0, 60000, 0xBEEF}};
  for (const SnapshotCommit& c : cases) {
    std::uint8_t d[8];
    pack(c, d);
    const SnapshotCommit u = unpack_snapshot_commit(d);
    EXPECT_EQ(u.sequence, c.sequence);
    EXPECT_EQ(u.human_count, c.human_count);
    EXPECT_EQ(u.flags, c.flags);
    EXPECT_EQ(u.timestamp_ms, c.timestamp_ms);
    EXPECT_EQ(u.crc, c.crc);
  }
}

// ------------------------------------------------------------- commands --

TEST(CanCommand, EncodeDecodeRoundTripsEveryModeCounterAndExtremes) {
  for (std::uint8_t node : {std::uint8_t{0}, std::uint8_t{7}, kMaxNode}) {
    for (int mode = 0; mode <= 3; ++mode) {
      for (std::uint8_t counter = 0; counter < kCounterModulo; ++counter) {
        const VelocityCommand c{static_cast<std::int16_t>(-32768 + counter),
                                static_cast<std::int16_t>(32767 - mode),
                                kNoAction,
                                static_cast<std::uint8_t>(255 - counter),
                                counter,
                                static_cast<CommandMode>(mode)};
        const Frame f = encode_command(node, c);
        EXPECT_EQ(f.id, frame_id(MessageType::kVelocityCommand, node));
        EXPECT_EQ(f.len, 8);
        EXPECT_FALSE(f.fd);
        EXPECT_EQ(f.data[7], frame_crc8(f.id, f.data));
        VelocityCommand u{};
        ASSERT_EQ(decode_command(f, u), DecodeError::kOk);
        EXPECT_EQ(u.vx, c.vx);
        EXPECT_EQ(u.vy, c.vy);
        EXPECT_EQ(u.action, c.action);
        EXPECT_EQ(u.sequence_echo, c.sequence_echo);
        EXPECT_EQ(u.counter, counter);
        EXPECT_EQ(u.mode, c.mode);
      }
    }
  }
}

Frame command_with(std::uint8_t counter, std::uint8_t mode) {
  Frame f = encode_command(1, VelocityCommand{250, -100, 17, 5, 0, CommandMode::kPolicy});
  const MessageSpec& m = *find_message(static_cast<std::uint8_t>(MessageType::kVelocityCommand));
  put_signal(m, 4, f.data, counter);
  put_signal(m, 5, f.data, mode);
  put_signal(m, 6, f.data, frame_crc8(f.id, f.data));  // a correct CRC: only the field is wrong
  return f;
}

TEST(CanCommand, DecodeRejectsEverySingleBitErrorAndOtherNodesAndTypes) {
  const Frame good = encode_command(1, VelocityCommand{250, -100, 17, 5, 3, CommandMode::kPolicy});
  VelocityCommand out{};
  for (int bit = 0; bit < 64; ++bit) {
    Frame f = good;
    f.data[bit / 8] = static_cast<std::uint8_t>(f.data[bit / 8] ^ (1U << (bit % 8)));
    EXPECT_EQ(decode_command(f, out), DecodeError::kBadCrc) << "bit " << bit;
  }
  // The same payload under another node's ID: the ID is in the CRC.
  Frame other = good;
  other.id = frame_id(MessageType::kVelocityCommand, 2);
  EXPECT_EQ(decode_command(other, out), DecodeError::kBadCrc);
  Frame wrong_type = good;
  wrong_type.id = frame_id(MessageType::kFirmwareStatus, 1);
  EXPECT_EQ(decode_command(wrong_type, out), DecodeError::kWrongId);
  for (std::uint32_t flag : {kEffFlag, kRtrFlag, kErrFlag}) {
    Frame f = good;
    f.id |= flag;
    EXPECT_EQ(decode_command(f, out), DecodeError::kWrongId) << flag;
  }
  for (int len : {0, 7, 12}) {
    Frame f = good;
    f.len = static_cast<std::uint8_t>(len);
    EXPECT_EQ(decode_command(f, out), DecodeError::kWrongLength) << len;
  }
}

TEST(CanCommand, DecodeRejectsReservedCounterAndUnknownModesWithAValidCrc) {
  VelocityCommand out{};
  EXPECT_EQ(decode_command(command_with(14, 3), out), DecodeError::kOk);
  EXPECT_EQ(decode_command(command_with(15, 0), out), DecodeError::kBadField);
  for (std::uint8_t mode = 4; mode < 16; ++mode)
    EXPECT_EQ(decode_command(command_with(0, mode), out), DecodeError::kBadField) << int(mode);
}

TEST(CanStatus, StatusAndRejectCountersRoundTrip) {
  const FirmwareStatus s{FirmwareState::kFault, 0x0F, 65535, 255, 40000, 200};
  const Frame f = encode_status(3, s);
  EXPECT_EQ(f.id, 0x033u);
  FirmwareStatus u{};
  ASSERT_EQ(decode_status(f, u), DecodeError::kOk);
  EXPECT_EQ(u.state, s.state);
  EXPECT_EQ(u.faults, s.faults);
  EXPECT_EQ(u.decision_time, s.decision_time);
  EXPECT_EQ(u.deadline_misses, s.deadline_misses);
  EXPECT_EQ(u.rejected_snapshots, s.rejected_snapshots);
  EXPECT_EQ(u.counter, s.counter);
  Frame bad = f;
  bad.data[0] = 5;  // no such state
  EXPECT_EQ(decode_status(bad, u), DecodeError::kBadField);
  bad = f;
  bad.len = 6;
  EXPECT_EQ(decode_status(bad, u), DecodeError::kWrongLength);
  EXPECT_EQ(decode_status(encode_command(3, VelocityCommand{}), u), DecodeError::kWrongId);

  const RejectCounters r{1, 2, 3, 4, 5, 6, 7, 255};
  const Frame rf = encode_reject_counters(15, r);
  EXPECT_EQ(rf.id, 0x04Fu);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(rf.data[i], i < 7 ? i + 1 : 255) << "one byte per counter, in order";
  RejectCounters ru{};
  ASSERT_EQ(decode_reject_counters(rf, ru), DecodeError::kOk);
  EXPECT_EQ(ru.crc, 1);
  EXPECT_EQ(ru.truncated_tracks, 255);
  EXPECT_EQ(decode_reject_counters(f, ru), DecodeError::kWrongId);
}

// ---------------------------------------------------------------- reset --

TEST(CanReset, EncodedResetIsValidAndEachDefectIsRefused) {
  for (std::uint8_t node = 0; node <= kMaxNode; ++node) EXPECT_TRUE(is_valid_reset(encode_reset(node))) << int(node);
  const Frame good = encode_reset(1);
  EXPECT_EQ(good.id, 0x011u);
  const std::uint8_t magic[4] = {0x52, 0x53, 0x54, 0x21};  // "RST!"
  EXPECT_EQ(0, std::memcmp(good.data, magic, 4));
  auto fixed_crc = [](Frame f) {
    f.data[7] = frame_crc8(f.id, f.data);
    return f;
  };
  Frame f = good;
  f.data[0] ^= 0x01;
  EXPECT_FALSE(is_valid_reset(f)) << "bad CRC";
  EXPECT_FALSE(is_valid_reset(fixed_crc(f))) << "wrong magic";
  for (int i = 4; i < 7; ++i) {
    f = good;
    f.data[i] = 1;
    EXPECT_FALSE(is_valid_reset(fixed_crc(f))) << "byte " << i << " not zero";
  }
  f = good;
  f.id = frame_id(MessageType::kReset, 2);
  EXPECT_FALSE(is_valid_reset(f)) << "node 1's reset relabelled for node 2";
  f = good;
  f.len = 7;
  EXPECT_FALSE(is_valid_reset(f));
  for (std::uint32_t flag : {kEffFlag, kRtrFlag, kErrFlag}) {
    f = good;
    f.id |= flag;
    EXPECT_FALSE(is_valid_reset(f)) << flag;
  }
  f = good;
  f.id = frame_id(MessageType::kVelocityCommand, 1);
  EXPECT_FALSE(is_valid_reset(fixed_crc(f)));
}

// ------------------------------------------------------------ snapshots --

Snapshot make_snapshot(int humans) {
  Snapshot s{};
  s.motion = {0, -2000, 120, 480};
  s.goal = {0, 2000, 15708};
  s.params = {300, 1000};
  s.human_count = humans;
  for (int i = 0; i < humans; ++i) {
    s.humans[i] = {static_cast<std::int16_t>(100 * i - 3000), static_cast<std::int16_t>(-50 * i),
                   static_cast<std::int16_t>(i % 2 ? -2048 : 2047), static_cast<std::int16_t>(i - 30), 30};
  }
  s.sequence = 42;
  s.timestamp_ms = 65000;
  return s;
}

// The snapshot CRC as a receiver computes it from the frames (FD: the first
// `count` human slots, padding excluded).
std::uint16_t crc_from_frames(const Frame* frames, int n) {
  const SnapshotCommit c = unpack_snapshot_commit(frames[n - 1].data);
  SnapshotCrc crc;
  int humans = 0;
  for (int k = 0; k + 1 < n; ++k) {
    const bool human = type_of(frames[k].id) == static_cast<std::uint8_t>(MessageType::kHumanTrack);
    for (int slot = 0; slot < frames[k].len / 8; ++slot) {
      if (human && humans++ >= c.human_count) continue;
      crc.add_record(frames[k].data + 8 * slot);
    }
  }
  return crc.finish(frames[n - 1].data);
}

TEST(CanSnapshot, ClassicFramingIsThreeRobotRecordsOnePerHumanThenTheCommit) {
  static Frame frames[kMaxSnapshotHumans + 4];
  for (int humans : {0, 1, 5, 32, kMaxSnapshotHumans}) {
    const Snapshot s = make_snapshot(humans);
    const int n = encode_snapshot(4, s, false, frames, kMaxSnapshotHumans + 4);
    ASSERT_EQ(n, 3 + humans + 1) << humans;
    const MessageType order[3] = {MessageType::kRobotMotion, MessageType::kRobotGoal, MessageType::kRobotParams};
    for (int k = 0; k < n; ++k) {
      const MessageType t = k < 3 ? order[k] : (k < n - 1 ? MessageType::kHumanTrack : MessageType::kSnapshotCommit);
      EXPECT_EQ(frames[k].id, frame_id(t, 4)) << k;
      EXPECT_EQ(frames[k].len, 8) << k;
      EXPECT_FALSE(frames[k].fd) << k;
    }
    for (int i = 0; i < humans; ++i) {
      const HumanTrackRecord h = unpack_human_track(frames[3 + i].data);
      EXPECT_EQ(h.px, s.humans[i].px);
      EXPECT_EQ(h.vx, s.humans[i].vx);
    }
    const SnapshotCommit c = unpack_snapshot_commit(frames[n - 1].data);
    EXPECT_EQ(c.sequence, 42);
    EXPECT_EQ(c.human_count, humans);
    EXPECT_EQ(c.flags, 0);
    EXPECT_EQ(c.timestamp_ms, 65000);
    EXPECT_EQ(c.crc, snapshot_crc(s));
    EXPECT_EQ(crc_from_frames(frames, n), c.crc);
  }
}

TEST(CanSnapshot, FdFramingPacksRobotRecordsInOneFrameAndEightHumansAFrame) {
  struct Case {
    int humans, frames;
    std::vector<int> human_lengths;
  };
  const Case cases[] = {{0, 2, {}},
                        {1, 3, {8}},
                        {2, 3, {16}},
                        {3, 3, {24}},
                        {5, 3, {48}},
                        {7, 3, {64}},
                        {8, 3, {64}},
                        {9, 4, {64, 8}},
                        {32, 6, {64, 64, 64, 64}},
                        {kMaxSnapshotHumans, 10, {64, 64, 64, 64, 64, 64, 64, 64}}};
  static Frame classic[kMaxSnapshotHumans + 4];
  for (const Case& cs : cases) {
    const Snapshot s = make_snapshot(cs.humans);
    Frame frames[12];
    const int n = encode_snapshot(2, s, true, frames, 12);
    ASSERT_EQ(n, cs.frames) << cs.humans;
    const int nc = encode_snapshot(2, s, false, classic, kMaxSnapshotHumans + 4);
    for (int k = 0; k < n; ++k) EXPECT_TRUE(frames[k].fd) << k;
    EXPECT_EQ(frames[0].id, frame_id(MessageType::kRobotMotion, 2));
    EXPECT_EQ(frames[0].len, 24);
    for (int r = 0; r < 3; ++r)
      EXPECT_EQ(0, std::memcmp(frames[0].data + 8 * r, classic[r].data, 8)) << "robot record " << r;
    int human = 0;
    for (std::size_t k = 0; k < cs.human_lengths.size(); ++k) {
      const Frame& h = frames[1 + k];
      EXPECT_EQ(h.id, frame_id(MessageType::kHumanTrack, 2));
      EXPECT_EQ(h.len, cs.human_lengths[k]) << cs.humans << " humans, frame " << k;
      for (int slot = 0; slot < h.len / 8; ++slot, ++human) {
        if (human < cs.humans) {
          EXPECT_EQ(0, std::memcmp(h.data + 8 * slot, classic[3 + human].data, 8)) << "human " << human;
        } else {
          for (int i = 0; i < 8; ++i) EXPECT_EQ(h.data[8 * slot + i], 0) << "padding slot " << slot;
        }
      }
    }
    const Frame& commit = frames[n - 1];
    EXPECT_EQ(commit.id, frame_id(MessageType::kSnapshotCommit, 2));
    EXPECT_EQ(commit.len, 8);
    EXPECT_EQ(0, std::memcmp(commit.data, classic[nc - 1].data, 8)) << "FD and classic commits are the same bytes";
    EXPECT_EQ(unpack_snapshot_commit(commit.data).crc, snapshot_crc(s));
    EXPECT_EQ(crc_from_frames(frames, n), snapshot_crc(s));
  }
}

TEST(CanSnapshot, RefusesTooSmallBuffersAndBadCountsAndTheCrcSeesEveryRecord) {
  static Frame frames[kMaxSnapshotHumans + 4];
  Snapshot s = make_snapshot(5);
  EXPECT_EQ(encode_snapshot(0, s, false, frames, 8), -1);
  EXPECT_EQ(encode_snapshot(0, s, false, frames, 9), 9);
  EXPECT_EQ(encode_snapshot(0, s, true, frames, 2), -1);
  s.human_count = -1;
  EXPECT_EQ(encode_snapshot(0, s, false, frames, kMaxSnapshotHumans + 4), -1);
  s.human_count = kMaxSnapshotHumans + 1;
  EXPECT_EQ(encode_snapshot(0, s, true, frames, kMaxSnapshotHumans + 4), -1);

  const Snapshot base = make_snapshot(3);
  const std::uint16_t crc = snapshot_crc(base);
  Snapshot t = base;
  std::swap(t.humans[0], t.humans[1]);
  EXPECT_NE(snapshot_crc(t), crc) << "order of humans";
  t = base;
  t.goal.theta = static_cast<std::int16_t>(t.goal.theta + 1);
  EXPECT_NE(snapshot_crc(t), crc);
  t = base;
  t.params.v_pref = static_cast<std::uint16_t>(t.params.v_pref + 1);
  EXPECT_NE(snapshot_crc(t), crc);
  t = base;
  t.sequence = static_cast<std::uint16_t>(t.sequence + 1);
  EXPECT_NE(snapshot_crc(t), crc) << "commit bytes 0..5";
  t = base;
  t.timestamp_ms = static_cast<std::uint16_t>(t.timestamp_ms + 1);
  EXPECT_NE(snapshot_crc(t), crc);
  t = base;
  t.human_count = 2;
  EXPECT_NE(snapshot_crc(t), crc) << "a dropped track";
}

// ------------------------------------------------------------------ units --

TEST(CanUnits, UnitsToQ16RoundsHalfUp) {
  EXPECT_EQ(units_to_q16(500, kPositionUnitsPerM).raw, 65536);
  EXPECT_EQ(units_to_q16(1, kPositionUnitsPerM).raw, 131);                // 131.072
  EXPECT_EQ(units_to_q16(-1, kPositionUnitsPerM).raw, -131);              // -131.072
  EXPECT_EQ(units_to_q16(3, kPositionUnitsPerM).raw, 393);                // 393.216
  EXPECT_EQ(units_to_q16(-32768, kPositionUnitsPerM).raw, -4294967);      // -4294967.296: -65.536 m
  EXPECT_EQ(units_to_q16(32767, kPositionUnitsPerM).raw, 4294836);        // 4294836.224
  EXPECT_EQ(units_to_q16(1, kVelocityUnitsPerMs).raw, 66);                // 65.536
  EXPECT_EQ(units_to_q16(-2048, kHumanVelocityUnitsPerMs).raw, -671089);  // -671088.64
  EXPECT_EQ(units_to_q16(1, kHeadingUnitsPerRad).raw, 7);                 // 6.5536
  EXPECT_EQ(units_to_q16(255, kHumanRadiusUnitsPerM).raw, 167117);        // 167116.8
  // Exact halves: up, also for negative values (-0.5 -> 0, -1.5 -> -1).
  EXPECT_EQ(units_to_q16(1, 131072).raw, 1);
  EXPECT_EQ(units_to_q16(-1, 131072).raw, 0);
  EXPECT_EQ(units_to_q16(3, 131072).raw, 2);
  EXPECT_EQ(units_to_q16(-3, 131072).raw, -1);
}

TEST(CanUnits, SnapshotRecordsBecomeTheKernelsObservation) {
  const dsarl::q::ObservedRobot r = to_observed_robot({500, -2000, 250, -1000}, {1000, 2000, 15708}, {300, 1000});
  EXPECT_EQ(r.px.raw, 65536);
  EXPECT_EQ(r.py.raw, -4 * 65536);
  EXPECT_EQ(r.vx.raw, 16384);
  EXPECT_EQ(r.vy.raw, -65536);
  EXPECT_EQ(r.gx.raw, 2 * 65536);
  EXPECT_EQ(r.gy.raw, 4 * 65536);
  EXPECT_EQ(r.theta.raw, 102944);  // 1.5708 rad = 102943.9... -> 102944
  EXPECT_EQ(r.radius.raw, 19661);  // 0.3 m = 19660.8
  EXPECT_EQ(r.v_pref.raw, 65536);
  const dsarl::q::ObservedHuman h = to_observed_human({-750, 250, -200, 2047, 30});
  EXPECT_EQ(h.px.raw, -98304);
  EXPECT_EQ(h.py.raw, 32768);
  EXPECT_EQ(h.vx.raw, -65536);
  EXPECT_EQ(h.vy.raw, 670761);  // 10.235 m/s = 670760.96
  EXPECT_EQ(h.radius.raw, 19661);
}

TEST(CanUnits, Q16ToVelocityUnitsRoundsHalfUpAndSaturatesSymmetrically) {
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(16384)), 250);
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(-6554)), -100);  // -100.006
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(4096)), 63);     // 62.5 exactly
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(-4096)), -62);   // -62.5 exactly
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(0)), 0);
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(32767 * 65536 / 1000)), 32767);
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(40 * 65536)), 32767);
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(-40 * 65536)), -32767);
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(INT32_MAX)), 32767);
  EXPECT_EQ(q16_to_velocity_units(dsarl::Q16::from_raw(INT32_MIN)), -32767);
}

// ---------------------------------------------------- PROTOCOL.md drift --

struct DocExample {
  const char* what;
  Frame frame;
};

// The hand-built frames PROTOCOL.md shows as `cansend` lines.
std::vector<DocExample> doc_examples() {
  std::vector<DocExample> ex;
  ex.push_back({"Reset, node 1", encode_reset(1)});
  ex.push_back({"Reset, node 0", encode_reset(0)});
  ex.push_back(
      {"VelocityCommand, node 1", encode_command(1, VelocityCommand{250, -100, 17, 5, 3, CommandMode::kPolicy})});
  const Snapshot s = test::protocol_example_snapshot();
  Frame frames[8];
  const int n = encode_snapshot(1, s, false, frames, 8);
  for (int k = 0; k < n; ++k) ex.push_back({"classic snapshot, node 1", frames[k]});
  const int nfd = encode_snapshot(1, s, true, frames, 8);
  for (int k = 0; k < nfd; ++k) ex.push_back({"FD snapshot, node 1", frames[k]});
  return ex;
}

TEST(CanDoc, CansendExamplesAreTheEncodersOutput) {
  const std::string doc = dsarl::can::test::read_text(DSARL_PROTOCOL_MD_PATH);
  std::set<std::string> expected;
  for (const DocExample& e : doc_examples()) {
    const std::string line = "cansend can0 " + dsarl::sim::format_candump_frame(e.frame);
    expected.insert(line);
    EXPECT_NE(doc.find(line + "\n"), std::string::npos) << "PROTOCOL.md lacks the " << e.what << " line:\n" << line;
  }
  std::istringstream in(doc);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("cansend ", 0) == 0) {
      EXPECT_TRUE(expected.count(line)) << "PROTOCOL.md shows a frame no test checks: " << line;
    }
  }
}

TEST(CanDoc, EveryMessageAndSignalIsDescribed) {
  const std::string doc = dsarl::can::test::read_text(DSARL_PROTOCOL_MD_PATH);
  for (const MessageSpec& m : kMessages) {
    char id[16];
    std::snprintf(id, sizeof id, "0x%03X", static_cast<unsigned>(frame_id(m.type, 0)));
    EXPECT_NE(doc.find("`" + std::string(m.name) + "`"), std::string::npos) << m.name;
    EXPECT_NE(doc.find(id), std::string::npos) << m.name << " ID " << id;
    for (int i = 0; i < m.signal_count; ++i) {
      EXPECT_NE(doc.find("`" + std::string(m.signals[i].name) + "`"), std::string::npos) << m.signals[i].name;
    }
  }
}

TEST(CanDoc, BusLoadFiguresFollowFromTheFrameCounts) {
  // can-utils canframelen, worst-case stuffing, 11-bit ID: 55 + 10 * len bits.
  const std::string doc = dsarl::can::test::read_text(DSARL_PROTOCOL_MD_PATH);
  static Frame frames[kMaxSnapshotHumans + 4];
  for (int humans : {5, 32}) {
    const int n = encode_snapshot(0, make_snapshot(humans), false, frames, kMaxSnapshotHumans + 4);
    int bits = 3 * (55 + 10 * 8);  // VelocityCommand, FirmwareStatus, RejectCounters
    for (int k = 0; k < n; ++k) bits += 55 + 10 * frames[k].len;
    const std::string figure = std::to_string(bits) + " bits";
    EXPECT_NE(doc.find(figure), std::string::npos) << humans << " humans: PROTOCOL.md should state " << figure;
    char percent[16];
    std::snprintf(percent, sizeof percent, "%.2f %%", 100.0 * bits / 0.25 / 500000.0);
    EXPECT_NE(doc.find(percent), std::string::npos) << humans << " humans: PROTOCOL.md should state " << percent;
  }
}

}  // namespace
