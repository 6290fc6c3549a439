// The CAN protocol between the plant (robot + perception) and the firmware:
// frame IDs, the signal layout of every message, pack/unpack, the two CRCs,
// and the conversion of a snapshot's scaled integers into the Q16
// Observation the generated kernel decides on.
//
// The signal table below (kMessages) is the one definition of the layout:
// pack/unpack go through it, PROTOCOL.md describes it, and dsarl.dbc must
// equal it (tests/unit/can_protocol_test.cpp parses the DBC and compares).
//
// Portable C++17 for the board: no heap, no exceptions, no float.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dsarl/runtime/nn/qpolicy.hpp"
#include "dsarl/runtime/numeric/qmath.hpp"

namespace dsarl::can {

// ---------------------------------------------------------------- frames --

// One frame as the bus carries it: the Linux can_frame/canfd_frame fields we
// use, so the SocketCAN transport copies it without translation.
inline constexpr std::uint32_t kEffFlag = 0x80000000U;  // 29-bit ID (we send none)
inline constexpr std::uint32_t kRtrFlag = 0x40000000U;  // remote request (we send none)
inline constexpr std::uint32_t kErrFlag = 0x20000000U;  // error frame (from the controller)
inline constexpr std::uint32_t kSffMask = 0x000007FFU;
inline constexpr std::uint8_t kClassicMaxLen = 8;
inline constexpr std::uint8_t kFdMaxLen = 64;

struct Frame {
  std::uint32_t id = 0;  // 11-bit ID, plus the flags above
  std::uint8_t len = 0;  // payload bytes: 0..8 classic, 0..64 FD
  bool fd = false;       // CAN FD frame (len may exceed 8)
  std::uint8_t data[kFdMaxLen] = {};
};

// Error-frame classes (linux/can/error.h, in the ID of an error frame).
inline constexpr std::uint32_t kErrBusOff = 0x00000040U;
inline constexpr std::uint32_t kErrCrtl = 0x00000004U;   // controller problem (data[1])
inline constexpr std::uint8_t kErrCrtlRxPassive = 0x10;  // data[1] bits
inline constexpr std::uint8_t kErrCrtlTxPassive = 0x20;

// ------------------------------------------------------------------- IDs --

// 11-bit ID = message type << 4 | node. The type is the high part so that a
// lower type wins arbitration on every node: reset and commands first, the
// bulky snapshot frames last. Node 0..15: up to 16 robots on one bus.
enum class MessageType : std::uint8_t {
  kReset = 0x01,            // plant/operator -> firmware: clear a latched fault
  kVelocityCommand = 0x02,  // firmware -> robot
  kFirmwareStatus = 0x03,   // firmware -> all: state, faults, timing
  kRejectCounters = 0x04,   // firmware -> all: why snapshots were refused
  kRobotMotion = 0x10,      // plant -> firmware: snapshot record
  kRobotGoal = 0x11,        // plant -> firmware: snapshot record
  kRobotParams = 0x12,      // plant -> firmware: snapshot record
  kHumanTrack = 0x13,       // plant -> firmware: snapshot record, one per human (FD: up to 8)
  kSnapshotCommit = 0x14,   // plant -> firmware: ends a snapshot, with its CRC
};

inline constexpr std::uint8_t kMaxNode = 15;

constexpr std::uint32_t frame_id(MessageType type, std::uint8_t node) {
  return (static_cast<std::uint32_t>(type) << 4) | (node & 0x0FU);
}
constexpr std::uint8_t node_of(std::uint32_t id) { return static_cast<std::uint8_t>(id & 0x0FU); }
constexpr std::uint8_t type_of(std::uint32_t id) { return static_cast<std::uint8_t>((id & kSffMask) >> 4); }

// --------------------------------------------------------- signal table --

enum class Sender : std::uint8_t { kPlant, kFirmware };

// A named raw value of an enumerated signal (DBC VAL_).
struct ValueName {
  std::uint32_t raw;
  const char* name;
};

// The legal raw values of a signal that carries less than its bit field:
// DBC [min|max] is this range times the factor. kWholeField: all of them.
struct RawRange {
  std::int64_t min;
  std::int64_t max;
};
inline constexpr RawRange kWholeField = {1, 0};  // empty: "the field's own range"

// A signal: little-endian (DBC @1) bit field. physical = raw * factor.
struct SignalSpec {
  const char* name;
  std::uint8_t start_bit;
  std::uint8_t length;
  bool is_signed;
  const char* factor;  // as written in the DBC
  const char* unit;
  RawRange legal = kWholeField;
  const ValueName* values = nullptr;  // value table, or none
  std::uint8_t value_count = 0;
  const char* comment = nullptr;  // DBC CM_ SG_, or none
};

// The raw range a signal's bit field can carry.
constexpr RawRange field_range(const SignalSpec& s) {
  return s.is_signed ? RawRange{-(std::int64_t{1} << (s.length - 1)), (std::int64_t{1} << (s.length - 1)) - 1}
                     : RawRange{0, (std::int64_t{1} << s.length) - 1};
}
// What a sender may put in it: the legal range, or the whole field.
constexpr RawRange legal_range(const SignalSpec& s) { return s.legal.min <= s.legal.max ? s.legal : field_range(s); }

struct MessageSpec {
  const char* name;
  MessageType type;
  std::uint8_t length;  // classic payload bytes
  Sender sender;
  std::uint16_t cycle_ms;  // 0: event-driven
  const SignalSpec* signals;
  std::uint8_t signal_count;
  const char* comment;
};

// Units of the scaled integers (the factors in the table).
inline constexpr std::int32_t kPositionUnitsPerM = 500;        // 2 mm
inline constexpr std::int32_t kVelocityUnitsPerMs = 1000;      // 1 mm/s (robot, commands)
inline constexpr std::int32_t kHumanVelocityUnitsPerMs = 200;  // 5 mm/s, 12-bit
inline constexpr std::int32_t kHeadingUnitsPerRad = 10000;     // 0.1 mrad
inline constexpr std::int32_t kRobotRadiusUnitsPerM = 1000;    // 1 mm
inline constexpr std::int32_t kHumanRadiusUnitsPerM = 100;     // 1 cm
inline constexpr std::int32_t kDecisionTimeUnitUs = 10;        // status: 10 us

// Value tables of the enumerated signals. The enumerations they name
// (CommandMode, FirmwareState, the kFault* bits) are below; a test holds
// them equal.
inline constexpr ValueName kCmdActionValues[] = {{255, "none"}};
inline constexpr ValueName kCmdModeValues[] = {{0, "policy"}, {1, "safe_stop"}, {2, "fault"}, {3, "idle"}};
inline constexpr ValueName kFwStateValues[] = {
    {0, "boot"}, {1, "wait_for_goal"}, {2, "run"}, {3, "safe_stop"}, {4, "fault"}};
// FwFaults is a set of 4 flags; the table names every combination, so a
// DBC tool shows any legal value by name.
inline constexpr ValueName kFwFaultsValues[] = {
    {0x0, "none"},
    {0x1, "bus_off"},
    {0x2, "error_passive"},
    {0x3, "bus_off+error_passive"},
    {0x4, "bus_error"},
    {0x5, "bus_off+bus_error"},
    {0x6, "error_passive+bus_error"},
    {0x7, "bus_off+error_passive+bus_error"},
    {0x8, "tx_failure"},
    {0x9, "bus_off+tx_failure"},
    {0xA, "error_passive+tx_failure"},
    {0xB, "bus_off+error_passive+tx_failure"},
    {0xC, "bus_error+tx_failure"},
    {0xD, "bus_off+bus_error+tx_failure"},
    {0xE, "error_passive+bus_error+tx_failure"},
    {0xF, "bus_off+error_passive+bus_error+tx_failure"},
};
template <std::size_t N>
constexpr std::uint8_t count_of(const ValueName (&)[N]) {
  return static_cast<std::uint8_t>(N);
}

inline constexpr const char* kCrc8Comment =
    "CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF) over the ID as 2 bytes little-endian, then bytes 0..6.";
inline constexpr RawRange kCommandVelocityRange = {-32767, 32767};  // q16_to_velocity_units saturates symmetrically

inline constexpr SignalSpec kResetSignals[] = {
    {"ResetMagic",
     0,
     32,
     false,
     "1",
     "",
     {0x21545352, 0x21545352},
     nullptr,
     0,
     "Must be 0x21545352; bytes 4..6 must be zero."},
    {"ResetCrc", 56, 8, false, "1", "", kWholeField, nullptr, 0, kCrc8Comment},
};
inline constexpr SignalSpec kVelocityCommandSignals[] = {
    {"CmdVx", 0, 16, true, "0.001", "m/s", kCommandVelocityRange},
    {"CmdVy", 16, 16, true, "0.001", "m/s", kCommandVelocityRange},
    {"CmdAction", 32, 8, false, "1", "", kWholeField, kCmdActionValues, count_of(kCmdActionValues),
     "Index into the policy's action table; 255 = no action (safe-stop, fault, idle)."},
    {"CmdSequenceEcho", 40, 8, false, "1", "", kWholeField, nullptr, 0,
     "Low byte of the SnapSequence this command answers; 0 when none."},
    {"CmdCounter", 48, 4, false, "1", "", {0, 14}, nullptr, 0, "Rolling 0..14, +1 per command; 15 is never sent."},
    {"CmdMode", 52, 4, false, "1", "", {0, 3}, kCmdModeValues, count_of(kCmdModeValues)},
    {"CmdCrc", 56, 8, false, "1", "", kWholeField, nullptr, 0, kCrc8Comment},
};
inline constexpr SignalSpec kFirmwareStatusSignals[] = {
    {"FwState", 0, 8, false, "1", "", {0, 4}, kFwStateValues, count_of(kFwStateValues)},
    {"FwFaults",
     8,
     8,
     false,
     "1",
     "",
     {0, 15},
     kFwFaultsValues,
     count_of(kFwFaultsValues),
     "Bit 0 bus-off, bit 1 error-passive, bit 2 bus error, bit 3 transmit failure (bits 0..2 latched until Reset)."},
    {"FwDecisionTime", 16, 16, false, "10", "us", kWholeField, nullptr, 0,
     "Time of the last decision, saturating at 655350 us."},
    {"FwDeadlineMisses", 32, 8, false, "1", "", kWholeField, nullptr, 0,
     "Periods whose decision was late, saturating at 255."},
    {"FwRejectedSnapshots", 40, 16, false, "1", "", kWholeField, nullptr, 0, "All refused snapshots, wraps at 65536."},
    {"FwCounter", 56, 8, false, "1", ""},
};
inline constexpr SignalSpec kRejectCountersSignals[] = {
    {"RejCrc", 0, 8, false, "1", ""},         {"RejSequence", 8, 8, false, "1", ""},
    {"RejIncomplete", 16, 8, false, "1", ""}, {"RejStale", 24, 8, false, "1", ""},
    {"RejRange", 32, 8, false, "1", ""},      {"RejMalformed", 40, 8, false, "1", ""},
    {"RejOverrun", 48, 8, false, "1", ""},    {"RejTruncatedTracks", 56, 8, false, "1", ""},
};
inline constexpr SignalSpec kRobotMotionSignals[] = {
    {"RobotPx", 0, 16, true, "0.002", "m"},
    {"RobotPy", 16, 16, true, "0.002", "m"},
    {"RobotVx", 32, 16, true, "0.001", "m/s"},
    {"RobotVy", 48, 16, true, "0.001", "m/s"},
};
inline constexpr SignalSpec kRobotGoalSignals[] = {
    {"GoalX", 0, 16, true, "0.002", "m"},
    {"GoalY", 16, 16, true, "0.002", "m"},
    {"RobotTheta", 32, 16, true, "0.0001", "rad"},
};
inline constexpr SignalSpec kRobotParamsSignals[] = {
    {"RobotRadius", 0, 16, false, "0.001", "m"},
    {"RobotVPref", 16, 16, false, "0.001", "m/s"},
};
inline constexpr const char* kHumanVelocityComment = "12-bit signed: raw -2048..2047.";
inline constexpr SignalSpec kHumanTrackSignals[] = {
    {"HumanPx", 0, 16, true, "0.002", "m"},
    {"HumanPy", 16, 16, true, "0.002", "m"},
    {"HumanVx", 32, 12, true, "0.005", "m/s", kWholeField, nullptr, 0, kHumanVelocityComment},
    {"HumanVy", 44, 12, true, "0.005", "m/s", kWholeField, nullptr, 0, kHumanVelocityComment},
    {"HumanRadius", 56, 8, false, "0.01", "m"},
};
inline constexpr SignalSpec kSnapshotCommitSignals[] = {
    {"SnapSequence", 0, 16, false, "1", "", kWholeField, nullptr, 0,
     "Must be newer than the last accepted snapshot (1..32767 ahead, mod 65536)."},
    {"SnapHumanCount", 16, 8, false, "1", "", {0, 64}, nullptr, 0, "HumanTrack records in this snapshot (0..64)."},
    {"SnapFlags", 24, 8, false, "1", "", {0, 0}, nullptr, 0, "Reserved, 0."},
    {"SnapTimestamp", 32, 16, false, "1", "ms", kWholeField, nullptr, 0,
     "Plant clock at measurement, wraps at 65.536 s."},
    {"SnapCrc", 48, 16, false, "1", "", kWholeField, nullptr, 0,
     "CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, xorout 0) over every record's 8 bytes in snapshot order, then "
     "bytes 0..5 of this frame."},
};

template <std::size_t N>
constexpr std::uint8_t count_of(const SignalSpec (&)[N]) {
  return static_cast<std::uint8_t>(N);
}

inline constexpr MessageSpec kMessages[] = {
    {"Reset", MessageType::kReset, 8, Sender::kPlant, 0, kResetSignals, count_of(kResetSignals),
     "Clears a latched fault. ResetMagic = 0x21545352 (\"RST!\"); CRC-8/SAE-J1850 over ID + bytes 0..6."},
    {"VelocityCommand", MessageType::kVelocityCommand, 8, Sender::kFirmware, 250, kVelocityCommandSignals,
     count_of(kVelocityCommandSignals),
     "Sent every period. CmdAction 255 = none. CmdMode 0 policy, 1 safe-stop, 2 fault, 3 idle. "
     "CmdCounter 0..14 rolling. CRC-8/SAE-J1850 over ID + bytes 0..6."},
    {"FirmwareStatus", MessageType::kFirmwareStatus, 8, Sender::kFirmware, 250, kFirmwareStatusSignals,
     count_of(kFirmwareStatusSignals), "Heartbeat, every period."},
    {"RejectCounters", MessageType::kRejectCounters, 8, Sender::kFirmware, 250, kRejectCountersSignals,
     count_of(kRejectCountersSignals), "Refused snapshots by reason, each counter wraps at 256."},
    {"RobotMotion", MessageType::kRobotMotion, 8, Sender::kPlant, 250, kRobotMotionSignals,
     count_of(kRobotMotionSignals), "Snapshot record 1 of 3 (robot)."},
    {"RobotGoal", MessageType::kRobotGoal, 8, Sender::kPlant, 250, kRobotGoalSignals, count_of(kRobotGoalSignals),
     "Snapshot record 2 of 3 (robot). Bytes 6..7 are zero."},
    {"RobotParams", MessageType::kRobotParams, 8, Sender::kPlant, 250, kRobotParamsSignals,
     count_of(kRobotParamsSignals), "Snapshot record 3 of 3 (robot). Bytes 4..7 are zero."},
    {"HumanTrack", MessageType::kHumanTrack, 8, Sender::kPlant, 250, kHumanTrackSignals, count_of(kHumanTrackSignals),
     "Snapshot record, one per tracked human, in snapshot order. FD: up to 8 records per frame."},
    {"SnapshotCommit", MessageType::kSnapshotCommit, 8, Sender::kPlant, 250, kSnapshotCommitSignals,
     count_of(kSnapshotCommitSignals),
     "Ends a snapshot. SnapCrc = CRC-16/CCITT-FALSE over every record's 8 bytes in order, then bytes 0..5 here."},
};
inline constexpr std::size_t kMessageCount = sizeof(kMessages) / sizeof(kMessages[0]);

constexpr const MessageSpec* find_message(std::uint8_t type) {
  for (const MessageSpec& m : kMessages) {
    if (static_cast<std::uint8_t>(m.type) == type) return &m;
  }
  return nullptr;
}

// -------------------------------------------------------------- bit fields --

// Little-endian bit field at start..start+length-1 (DBC @1 numbering).
constexpr void put_bits(std::uint8_t* data, int start, int length, std::uint32_t raw) {
  for (int i = 0; i < length; ++i) {
    const int bit = start + i;
    const auto mask = static_cast<std::uint8_t>(1U << (bit % 8));
    if ((raw >> i) & 1U) {
      data[bit / 8] = static_cast<std::uint8_t>(data[bit / 8] | mask);
    } else {
      data[bit / 8] = static_cast<std::uint8_t>(data[bit / 8] & ~mask);
    }
  }
}

constexpr std::uint32_t get_bits(const std::uint8_t* data, int start, int length) {
  std::uint32_t raw = 0;
  for (int i = 0; i < length; ++i) {
    const int bit = start + i;
    raw |= static_cast<std::uint32_t>((data[bit / 8] >> (bit % 8)) & 1U) << i;
  }
  return raw;
}

constexpr std::int32_t get_signed_bits(const std::uint8_t* data, int start, int length) {
  const std::uint32_t raw = get_bits(data, start, length);
  const std::uint32_t sign = 1U << (length - 1);
  // Two's complement sign extension without implementation-defined casts.
  return (raw & sign) ? static_cast<std::int32_t>(raw & (sign - 1)) - static_cast<std::int32_t>(sign)
                      : static_cast<std::int32_t>(raw);
}

// Write/read signal `index` of message spec `m` (the table is the layout).
constexpr void put_signal(const MessageSpec& m, int index, std::uint8_t* data, std::int32_t value) {
  const SignalSpec& s = m.signals[index];
  const std::uint32_t mask = s.length >= 32 ? 0xFFFFFFFFU : ((1U << s.length) - 1U);
  put_bits(data, s.start_bit, s.length, static_cast<std::uint32_t>(value) & mask);
}
constexpr std::int32_t get_signal(const MessageSpec& m, int index, const std::uint8_t* data) {
  const SignalSpec& s = m.signals[index];
  if (s.is_signed) return get_signed_bits(data, s.start_bit, s.length);
  return static_cast<std::int32_t>(get_bits(data, s.start_bit, s.length));
}

// ------------------------------------------------------------------ CRCs --

// CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, xorout 0xFF.
// Check value over "123456789": 0x4B (AUTOSAR E2E profile 1's CRC).
constexpr std::uint8_t crc8_sae_j1850(const std::uint8_t* p, std::size_t n) {
  std::uint8_t c = 0xFF;
  for (std::size_t k = 0; k < n; ++k) {
    c = static_cast<std::uint8_t>(c ^ p[k]);
    for (int i = 0; i < 8; ++i) {
      c = (c & 0x80U) ? static_cast<std::uint8_t>((c << 1) ^ 0x1DU) : static_cast<std::uint8_t>(c << 1);
    }
  }
  return static_cast<std::uint8_t>(c ^ 0xFFU);
}

// The command's CRC: over the 11-bit ID (2 bytes, little-endian; the ID is
// the E2E data ID, so a frame from another node or type cannot pass) and
// payload bytes 0..6.
constexpr std::uint8_t frame_crc8(std::uint32_t id, const std::uint8_t* data) {
  std::uint8_t buf[9] = {static_cast<std::uint8_t>(id & 0xFFU), static_cast<std::uint8_t>((id >> 8) & 0x07U)};
  for (int i = 0; i < 7; ++i) buf[2 + i] = data[i];
  return crc8_sae_j1850(buf, 9);
}

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0.
// Check value over "123456789": 0x29B1. Incremental: pass the running value.
inline constexpr std::uint16_t kCrc16Init = 0xFFFF;
constexpr std::uint16_t crc16_ccitt_update(std::uint16_t c, const std::uint8_t* p, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k) {
    c = static_cast<std::uint16_t>(c ^ (static_cast<std::uint16_t>(p[k]) << 8));
    for (int i = 0; i < 8; ++i) {
      c = (c & 0x8000U) ? static_cast<std::uint16_t>((c << 1) ^ 0x1021U) : static_cast<std::uint16_t>(c << 1);
    }
  }
  return c;
}

// ------------------------------------------------------- typed messages --

// The scaled integers as they travel (units: the kMessages table).
struct RobotMotionRecord {
  std::int16_t px, py, vx, vy;
};
struct RobotGoalRecord {
  std::int16_t gx, gy, theta;
};
struct RobotParamsRecord {
  std::uint16_t radius, v_pref;
};
struct HumanTrackRecord {
  std::int16_t px, py;
  std::int16_t vx, vy;  // 12-bit signed: [-2048, 2047]
  std::uint8_t radius;
};
inline constexpr std::int16_t kHumanVelocityMin = -2048;
inline constexpr std::int16_t kHumanVelocityMax = 2047;

struct SnapshotCommit {
  std::uint16_t sequence;
  std::uint8_t human_count;
  std::uint8_t flags;          // reserved, 0
  std::uint16_t timestamp_ms;  // plant clock at measurement, wraps at 65.536 s
  std::uint16_t crc;
};

enum class CommandMode : std::uint8_t { kPolicy = 0, kSafeStop = 1, kFault = 2, kIdle = 3 };
inline constexpr std::uint8_t kNoAction = 255;
inline constexpr std::uint8_t kCounterModulo = 15;  // 0..14; 15 is reserved (E2E convention)

struct VelocityCommand {
  std::int16_t vx, vy;         // mm/s
  std::uint8_t action;         // action index, kNoAction when none
  std::uint8_t sequence_echo;  // low byte of the snapshot it answers (0 when none)
  std::uint8_t counter;        // 0..14
  CommandMode mode;
};

enum class FirmwareState : std::uint8_t { kBoot = 0, kWaitForGoal = 1, kRun = 2, kSafeStop = 3, kFault = 4 };
// Fault flags (latched until a Reset frame).
inline constexpr std::uint8_t kFaultBusOff = 0x01;
inline constexpr std::uint8_t kFaultErrorPassive = 0x02;
inline constexpr std::uint8_t kFaultBusError = 0x04;   // other error frames / transport errors
inline constexpr std::uint8_t kFaultTxFailure = 0x08;  // send failed (not latched: reported)

// The value tables in kMessages name these enumerations: one definition.
static_assert(kCmdActionValues[0].raw == kNoAction);
static_assert(kCmdModeValues[static_cast<int>(CommandMode::kIdle)].raw ==
                  static_cast<std::uint32_t>(CommandMode::kIdle) &&
              count_of(kCmdModeValues) == static_cast<int>(CommandMode::kIdle) + 1);
static_assert(count_of(kFwStateValues) == static_cast<int>(FirmwareState::kFault) + 1 &&
              kFwStateValues[static_cast<int>(FirmwareState::kFault)].raw ==
                  static_cast<std::uint32_t>(FirmwareState::kFault));
static_assert(count_of(kFwFaultsValues) == (kFaultBusOff | kFaultErrorPassive | kFaultBusError | kFaultTxFailure) + 1);
static_assert(kVelocityCommandSignals[4].legal.max == kCounterModulo - 1);

struct FirmwareStatus {
  FirmwareState state;
  std::uint8_t faults;
  std::uint16_t decision_time;       // 10 us units, saturating
  std::uint8_t deadline_misses;      // saturating at 255
  std::uint16_t rejected_snapshots;  // wraps
  std::uint8_t counter;
};

struct RejectCounters {
  std::uint8_t crc, sequence, incomplete, stale, range, malformed, overrun, truncated_tracks;
};

inline constexpr std::uint32_t kResetMagic = 0x21545352U;  // "RST!" little-endian

namespace detail {
constexpr const MessageSpec& spec(MessageType t) { return *find_message(static_cast<std::uint8_t>(t)); }
constexpr Frame blank(MessageType t, std::uint8_t node) {
  Frame f{};
  f.id = frame_id(t, node);
  f.len = spec(t).length;
  return f;
}
}  // namespace detail

// Packs one 8-byte record (snapshot records also go 8 to a slot in FD frames).
constexpr void pack(const RobotMotionRecord& r, std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kRobotMotion);
  for (int i = 0; i < 8; ++i) d[i] = 0;  // put_bits reads each byte: never read an unset one
  put_signal(m, 0, d, r.px);
  put_signal(m, 1, d, r.py);
  put_signal(m, 2, d, r.vx);
  put_signal(m, 3, d, r.vy);
}
constexpr void pack(const RobotGoalRecord& r, std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kRobotGoal);
  for (int i = 0; i < 8; ++i) d[i] = 0;
  put_signal(m, 0, d, r.gx);
  put_signal(m, 1, d, r.gy);
  put_signal(m, 2, d, r.theta);
}
constexpr void pack(const RobotParamsRecord& r, std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kRobotParams);
  for (int i = 0; i < 8; ++i) d[i] = 0;
  put_signal(m, 0, d, r.radius);
  put_signal(m, 1, d, r.v_pref);
}
constexpr void pack(const HumanTrackRecord& r, std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kHumanTrack);
  for (int i = 0; i < 8; ++i) d[i] = 0;  // put_bits reads each byte: never read an unset one
  put_signal(m, 0, d, r.px);
  put_signal(m, 1, d, r.py);
  put_signal(m, 2, d, r.vx);
  put_signal(m, 3, d, r.vy);
  put_signal(m, 4, d, r.radius);
}
constexpr void pack(const SnapshotCommit& c, std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kSnapshotCommit);
  for (int i = 0; i < 8; ++i) d[i] = 0;  // put_bits reads each byte: never read an unset one
  put_signal(m, 0, d, c.sequence);
  put_signal(m, 1, d, c.human_count);
  put_signal(m, 2, d, c.flags);
  put_signal(m, 3, d, c.timestamp_ms);
  put_signal(m, 4, d, c.crc);
}

constexpr RobotMotionRecord unpack_robot_motion(const std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kRobotMotion);
  return {static_cast<std::int16_t>(get_signal(m, 0, d)), static_cast<std::int16_t>(get_signal(m, 1, d)),
          static_cast<std::int16_t>(get_signal(m, 2, d)), static_cast<std::int16_t>(get_signal(m, 3, d))};
}
constexpr RobotGoalRecord unpack_robot_goal(const std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kRobotGoal);
  return {static_cast<std::int16_t>(get_signal(m, 0, d)), static_cast<std::int16_t>(get_signal(m, 1, d)),
          static_cast<std::int16_t>(get_signal(m, 2, d))};
}
constexpr RobotParamsRecord unpack_robot_params(const std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kRobotParams);
  return {static_cast<std::uint16_t>(get_signal(m, 0, d)), static_cast<std::uint16_t>(get_signal(m, 1, d))};
}
constexpr HumanTrackRecord unpack_human_track(const std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kHumanTrack);
  return {static_cast<std::int16_t>(get_signal(m, 0, d)), static_cast<std::int16_t>(get_signal(m, 1, d)),
          static_cast<std::int16_t>(get_signal(m, 2, d)), static_cast<std::int16_t>(get_signal(m, 3, d)),
          static_cast<std::uint8_t>(get_signal(m, 4, d))};
}
constexpr SnapshotCommit unpack_snapshot_commit(const std::uint8_t* d) {
  const MessageSpec& m = detail::spec(MessageType::kSnapshotCommit);
  return {static_cast<std::uint16_t>(get_signal(m, 0, d)), static_cast<std::uint8_t>(get_signal(m, 1, d)),
          static_cast<std::uint8_t>(get_signal(m, 2, d)), static_cast<std::uint16_t>(get_signal(m, 3, d)),
          static_cast<std::uint16_t>(get_signal(m, 4, d))};
}

constexpr Frame encode_command(std::uint8_t node, const VelocityCommand& c) {
  Frame f = detail::blank(MessageType::kVelocityCommand, node);
  const MessageSpec& m = detail::spec(MessageType::kVelocityCommand);
  put_signal(m, 0, f.data, c.vx);
  put_signal(m, 1, f.data, c.vy);
  put_signal(m, 2, f.data, c.action);
  put_signal(m, 3, f.data, c.sequence_echo);
  put_signal(m, 4, f.data, c.counter);
  put_signal(m, 5, f.data, static_cast<std::int32_t>(c.mode));
  put_signal(m, 6, f.data, frame_crc8(f.id, f.data));
  return f;
}

enum class DecodeError : std::uint8_t { kOk = 0, kWrongId, kWrongLength, kBadCrc, kBadField };

constexpr DecodeError decode_command(const Frame& f, VelocityCommand& out) {
  if ((f.id & (kEffFlag | kRtrFlag | kErrFlag)) != 0 ||
      type_of(f.id) != static_cast<std::uint8_t>(MessageType::kVelocityCommand)) {
    return DecodeError::kWrongId;
  }
  if (f.len != 8) return DecodeError::kWrongLength;
  const MessageSpec& m = detail::spec(MessageType::kVelocityCommand);
  if (get_signal(m, 6, f.data) != frame_crc8(f.id, f.data)) return DecodeError::kBadCrc;
  const std::int32_t mode = get_signal(m, 5, f.data);
  const std::int32_t counter = get_signal(m, 4, f.data);
  if (mode > static_cast<std::int32_t>(CommandMode::kIdle) || counter >= kCounterModulo) return DecodeError::kBadField;
  out.vx = static_cast<std::int16_t>(get_signal(m, 0, f.data));
  out.vy = static_cast<std::int16_t>(get_signal(m, 1, f.data));
  out.action = static_cast<std::uint8_t>(get_signal(m, 2, f.data));
  out.sequence_echo = static_cast<std::uint8_t>(get_signal(m, 3, f.data));
  out.counter = static_cast<std::uint8_t>(counter);
  out.mode = static_cast<CommandMode>(mode);
  return DecodeError::kOk;
}

constexpr Frame encode_status(std::uint8_t node, const FirmwareStatus& s) {
  Frame f = detail::blank(MessageType::kFirmwareStatus, node);
  const MessageSpec& m = detail::spec(MessageType::kFirmwareStatus);
  put_signal(m, 0, f.data, static_cast<std::int32_t>(s.state));
  put_signal(m, 1, f.data, s.faults);
  put_signal(m, 2, f.data, s.decision_time);
  put_signal(m, 3, f.data, s.deadline_misses);
  put_signal(m, 4, f.data, s.rejected_snapshots);
  put_signal(m, 5, f.data, s.counter);
  return f;
}
constexpr DecodeError decode_status(const Frame& f, FirmwareStatus& s) {
  if ((f.id & (kEffFlag | kRtrFlag | kErrFlag)) != 0 ||
      type_of(f.id) != static_cast<std::uint8_t>(MessageType::kFirmwareStatus)) {
    return DecodeError::kWrongId;
  }
  if (f.len != 8) return DecodeError::kWrongLength;
  const MessageSpec& m = detail::spec(MessageType::kFirmwareStatus);
  const std::int32_t state = get_signal(m, 0, f.data);
  if (state > static_cast<std::int32_t>(FirmwareState::kFault)) return DecodeError::kBadField;
  s.state = static_cast<FirmwareState>(state);
  s.faults = static_cast<std::uint8_t>(get_signal(m, 1, f.data));
  s.decision_time = static_cast<std::uint16_t>(get_signal(m, 2, f.data));
  s.deadline_misses = static_cast<std::uint8_t>(get_signal(m, 3, f.data));
  s.rejected_snapshots = static_cast<std::uint16_t>(get_signal(m, 4, f.data));
  s.counter = static_cast<std::uint8_t>(get_signal(m, 5, f.data));
  return DecodeError::kOk;
}

constexpr Frame encode_reject_counters(std::uint8_t node, const RejectCounters& r) {
  Frame f = detail::blank(MessageType::kRejectCounters, node);
  const MessageSpec& m = detail::spec(MessageType::kRejectCounters);
  const std::uint8_t v[8] = {r.crc,   r.sequence,  r.incomplete, r.stale,
                             r.range, r.malformed, r.overrun,    r.truncated_tracks};
  for (int i = 0; i < 8; ++i) put_signal(m, i, f.data, v[i]);
  return f;
}
constexpr DecodeError decode_reject_counters(const Frame& f, RejectCounters& r) {
  if ((f.id & (kEffFlag | kRtrFlag | kErrFlag)) != 0 ||
      type_of(f.id) != static_cast<std::uint8_t>(MessageType::kRejectCounters)) {
    return DecodeError::kWrongId;
  }
  if (f.len != 8) return DecodeError::kWrongLength;
  const MessageSpec& m = detail::spec(MessageType::kRejectCounters);
  std::uint8_t* v[8] = {&r.crc,   &r.sequence,  &r.incomplete, &r.stale,
                        &r.range, &r.malformed, &r.overrun,    &r.truncated_tracks};
  for (int i = 0; i < 8; ++i) *v[i] = static_cast<std::uint8_t>(get_signal(m, i, f.data));
  return DecodeError::kOk;
}

constexpr Frame encode_reset(std::uint8_t node) {
  Frame f = detail::blank(MessageType::kReset, node);
  const MessageSpec& m = detail::spec(MessageType::kReset);
  put_signal(m, 0, f.data, static_cast<std::int32_t>(kResetMagic));
  put_signal(m, 1, f.data, frame_crc8(f.id, f.data));
  return f;
}
constexpr bool is_valid_reset(const Frame& f) {
  if ((f.id & (kEffFlag | kRtrFlag | kErrFlag)) != 0 ||
      type_of(f.id) != static_cast<std::uint8_t>(MessageType::kReset) || f.len != 8)
    return false;
  const MessageSpec& m = detail::spec(MessageType::kReset);
  return static_cast<std::uint32_t>(get_signal(m, 0, f.data)) == kResetMagic &&
         get_signal(m, 1, f.data) == frame_crc8(f.id, f.data) && f.data[4] == 0 && f.data[5] == 0 && f.data[6] == 0;
}

// ------------------------------------------------------------- snapshots --

// A whole snapshot in bus units. Humans on the bus: up to kMaxSnapshotHumans
// (the commit's count is 8 bits; more than the firmware's capacity keeps the
// nearest, see firmware_core.hpp).
inline constexpr int kMaxSnapshotHumans = 64;
static_assert(kSnapshotCommitSignals[1].legal.max == kMaxSnapshotHumans, "SnapHumanCount's legal range");

struct Snapshot {
  RobotMotionRecord motion;
  RobotGoalRecord goal;
  RobotParamsRecord params;
  std::int32_t human_count;
  HumanTrackRecord humans[kMaxSnapshotHumans];
  std::uint16_t sequence;
  std::uint16_t timestamp_ms;
};

// The snapshot CRC, computed record by record as a receiver sees them.
struct SnapshotCrc {
  std::uint16_t value = kCrc16Init;
  constexpr void add_record(const std::uint8_t* record8) { value = crc16_ccitt_update(value, record8, 8); }
  // The commit's own bytes 0..5 (sequence, count, flags, timestamp) close it.
  constexpr std::uint16_t finish(const std::uint8_t* commit_bytes) const {
    return crc16_ccitt_update(value, commit_bytes, 6);
  }
};

constexpr std::uint16_t snapshot_crc(const Snapshot& s) {
  SnapshotCrc crc;
  std::uint8_t rec[8] = {};
  pack(s.motion, rec);
  crc.add_record(rec);
  pack(s.goal, rec);
  crc.add_record(rec);
  pack(s.params, rec);
  crc.add_record(rec);
  for (int i = 0; i < s.human_count; ++i) {
    pack(s.humans[i], rec);
    crc.add_record(rec);
  }
  std::uint8_t commit[8] = {};
  pack(SnapshotCommit{s.sequence, static_cast<std::uint8_t>(s.human_count), 0, s.timestamp_ms, 0}, commit);
  return crc.finish(commit);
}

// Valid FD payload lengths (DLC 9..15 -> 12..64 bytes).
constexpr std::uint8_t fd_length_for(int bytes) {
  constexpr std::uint8_t kLens[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (std::uint8_t l : kLens) {
    if (l >= bytes) return l;
  }
  return 64;
}

// Frames of one snapshot, commit last. Classic: 3 + human_count + 1 frames.
// FD: the three robot records in one 24-byte frame, humans 8 records to a
// frame (zero padding to a valid FD length), then the commit (8 bytes).
// Returns the number of frames written, or -1 if `capacity` is too small or
// the count is out of range.
constexpr int encode_snapshot(std::uint8_t node, const Snapshot& s, bool fd, Frame* out, int capacity) {
  if (s.human_count < 0 || s.human_count > kMaxSnapshotHumans) return -1;
  const int needed = fd ? 1 + (s.human_count + 7) / 8 + 1 : 3 + s.human_count + 1;
  if (needed > capacity) return -1;
  int n = 0;
  if (fd) {
    Frame f{};
    f.id = frame_id(MessageType::kRobotMotion, node);
    f.fd = true;
    f.len = 24;
    pack(s.motion, f.data);
    pack(s.goal, f.data + 8);
    pack(s.params, f.data + 16);
    out[n++] = f;
    for (int i = 0; i < s.human_count; i += 8) {
      Frame h{};
      h.id = frame_id(MessageType::kHumanTrack, node);
      h.fd = true;
      const int k = (s.human_count - i) < 8 ? (s.human_count - i) : 8;
      for (int j = 0; j < k; ++j) pack(s.humans[i + j], h.data + 8 * j);
      h.len = fd_length_for(8 * k);
      out[n++] = h;
    }
  } else {
    out[n] = detail::blank(MessageType::kRobotMotion, node);
    pack(s.motion, out[n++].data);
    out[n] = detail::blank(MessageType::kRobotGoal, node);
    pack(s.goal, out[n++].data);
    out[n] = detail::blank(MessageType::kRobotParams, node);
    pack(s.params, out[n++].data);
    for (int i = 0; i < s.human_count; ++i) {
      out[n] = detail::blank(MessageType::kHumanTrack, node);
      pack(s.humans[i], out[n++].data);
    }
  }
  Frame c = detail::blank(MessageType::kSnapshotCommit, node);
  c.fd = fd;
  pack(SnapshotCommit{s.sequence, static_cast<std::uint8_t>(s.human_count), 0, s.timestamp_ms, snapshot_crc(s)},
       c.data);
  out[n++] = c;
  return n;
}

// -------------------------------------------------- units -> Q16 values --

// round(units * 65536 / units_per_unit) with the project's one rounding rule.
constexpr Q16 units_to_q16(std::int32_t units, std::int32_t units_per_si) {
  return Q16::from_raw(static_cast<std::int32_t>(q::round_div(static_cast<std::int64_t>(units) * 65536, units_per_si)));
}

// A snapshot's robot as the kernel's Observation robot.
constexpr q::ObservedRobot to_observed_robot(const RobotMotionRecord& m, const RobotGoalRecord& g,
                                             const RobotParamsRecord& p) {
  return {units_to_q16(m.px, kPositionUnitsPerM),        units_to_q16(m.py, kPositionUnitsPerM),
          units_to_q16(m.vx, kVelocityUnitsPerMs),       units_to_q16(m.vy, kVelocityUnitsPerMs),
          units_to_q16(p.radius, kRobotRadiusUnitsPerM), units_to_q16(g.gx, kPositionUnitsPerM),
          units_to_q16(g.gy, kPositionUnitsPerM),        units_to_q16(p.v_pref, kVelocityUnitsPerMs),
          units_to_q16(g.theta, kHeadingUnitsPerRad)};
}
constexpr q::ObservedHuman to_observed_human(const HumanTrackRecord& h) {
  return {units_to_q16(h.px, kPositionUnitsPerM), units_to_q16(h.py, kPositionUnitsPerM),
          units_to_q16(h.vx, kHumanVelocityUnitsPerMs), units_to_q16(h.vy, kHumanVelocityUnitsPerMs),
          units_to_q16(h.radius, kHumanRadiusUnitsPerM)};
}

// Commanded velocity (Q16 m/s) -> command units (mm/s), saturating.
constexpr std::int16_t q16_to_velocity_units(Q16 v) {
  const std::int64_t u = q::round_div(static_cast<std::int64_t>(v.raw) * kVelocityUnitsPerMs, 65536);
  return static_cast<std::int16_t>(u > 32767 ? 32767 : (u < -32767 ? -32767 : u));
}

}  // namespace dsarl::can
