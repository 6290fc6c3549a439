// The firmware core: a pure state machine around the generated kernel.
// Frames in, frames out, time passed in explicitly; no OS call, so the same
// code runs in the simulator, on the host and on a Cortex-M.
//
// States: boot -> wait-for-goal -> run <-> safe-stop, and fault (latched).
// - A snapshot is used only if it was assembled whole, in order, with the
//   right CRC and a newer sequence (snapshot_assembler.hpp), and is not
//   stale: its age, the transport delay beyond the smallest one seen, is at
//   most max_snapshot_age_ms. Every refusal is counted by reason and
//   reported in the RejectCounters frame; no command is computed from it.
// - Each accepted snapshot is answered at once by one VelocityCommand that
//   echoes its sequence. If the decision took longer than the budget, the
//   answer is a zero safe-stop command instead of a late one (counted).
// - At each period boundary (on_period): a period in run or safe-stop
//   without an answered snapshot is missed; after safe_stop_after_missed_periods the firmware is
//   in safe-stop and sends a zero command every period until a fresh valid
//   snapshot arrives. It sends its status and reject counters every period.
// - An error frame (bus-off, error-passive, bus or protocol errors) or a
//   transport fault latches the fault state: zero commands until a Reset.
//
// Portable C++17 for the board: no heap, no exceptions, no float.
#pragma once

#include <cstdint>

#include "dsarl/runtime/can/can_protocol.hpp"
#include "dsarl/runtime/can/snapshot_assembler.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"

namespace dsarl::fw {

// The generated decide(), behind a context pointer so host tools can pass an
// in-memory engine too.
struct DecisionKernel {
  void (*decide)(void* context, const q::Observation& observation, q::Decision& decision);
  void* context;
};

// A monotonic microsecond clock for measuring the decision (SysTick or DWT
// on a board, steady_clock on the host, a virtual clock in tests).
struct MicrosecondClock {
  std::uint64_t (*now_us)(void* context);
  void* context;
};

struct FirmwareConfig {
  std::uint8_t node = 0;
  std::uint32_t max_snapshot_age_ms = 150;  // older (beyond the best delay seen) is stale
  std::uint32_t safe_stop_after_missed_periods = 2;
  std::uint32_t decision_budget_us = 200000;  // inside the 250 ms period
};

struct FirmwareCounters {
  std::uint32_t snapshots_accepted = 0;
  std::uint32_t commands_sent = 0;
  std::uint32_t safe_stop_commands = 0;
  std::uint32_t missed_periods = 0;  // in run or safe-stop, without an answered snapshot
  std::uint32_t deadline_misses = 0;
  std::uint32_t rejected = 0;          // all reasons
  std::uint32_t truncated_tracks = 0;  // humans dropped by the nearest-N rule
  std::uint32_t error_frames = 0;
  std::uint32_t resets = 0;
};

// Up to three frames per call: a command, the status, the reject counters.
struct Outbox {
  can::Frame frames[3];
  int count = 0;
  void push(const can::Frame& f) {
    if (count < 3) frames[count++] = f;
  }
};

template <int Capacity = q::kObservationCapacity>
class FirmwareCore {
 public:
  FirmwareCore(const FirmwareConfig& config, DecisionKernel kernel, MicrosecondClock clock)
      : config_(config), kernel_(kernel), clock_(clock), assembler_(config.node) {}

  // One received frame (already filtered to this node's IDs, or not: others
  // are ignored). rx_us: when it was received, on the firmware's clock.
  void on_frame(const can::Frame& f, std::uint64_t rx_us, Outbox& out) {
    if (f.id & can::kErrFlag) {
      on_error_frame(f);
      return;
    }
    if ((f.id & (can::kEffFlag | can::kRtrFlag)) != 0 || can::node_of(f.id) != config_.node) return;
    if (can::type_of(f.id) == static_cast<std::uint8_t>(can::MessageType::kReset)) {
      if (can::is_valid_reset(f)) on_reset();
      return;
    }
    using Result = typename can::SnapshotAssembler<Capacity>::Result;
    const Result r = assembler_.on_frame(f);
    if (r == Result::kRejected) {
      count_reject(assembler_.reason());
      return;
    }
    if (r != Result::kAccepted) return;
    const can::AssembledSnapshot& s = assembler_.snapshot();
    if (state_ == can::FirmwareState::kFault) return;  // latched: nothing is decided
    if (is_stale(s.timestamp_ms, rx_us)) {
      ++rejects_.stale;
      ++counters_.rejected;
      return;
    }
    counters_.truncated_tracks += static_cast<std::uint32_t>(assembler_.truncated_tracks());
    if (assembler_.truncated_tracks() > 0) ++rejects_.truncated_tracks;
    decide_and_answer(s, out);
  }

  // The period boundary: missed-period accounting, the safe command when
  // due, then status and reject counters.
  void on_period(Outbox& out) {
    if (state_ == can::FirmwareState::kBoot) state_ = can::FirmwareState::kWaitForGoal;
    // Only a firmware that is driving (run) or holding a safe stop can miss
    // a period: one booting or waiting for a goal expects nothing yet.
    const bool operating = state_ == can::FirmwareState::kRun || state_ == can::FirmwareState::kSafeStop;
    if (!answered_ && operating) {
      ++missed_in_a_row_;
      ++counters_.missed_periods;
      if (state_ == can::FirmwareState::kRun && missed_in_a_row_ >= config_.safe_stop_after_missed_periods) {
        state_ = can::FirmwareState::kSafeStop;
      }
    }
    answered_ = false;
    if (state_ == can::FirmwareState::kSafeStop && missed_in_a_row_ > 0) {
      send_zero(can::CommandMode::kSafeStop, 0, out);
    } else if (state_ == can::FirmwareState::kFault) {
      send_zero(can::CommandMode::kFault, 0, out);
    }
    out.push(can::encode_status(config_.node, status()));
    out.push(can::encode_reject_counters(config_.node, rejects_));
    ++status_counter_;
  }

  // The transport could not send or reported an error of its own.
  void on_transport_fault(std::uint8_t fault_flag) {
    faults_ = static_cast<std::uint8_t>(faults_ | fault_flag);
    if (fault_flag != can::kFaultTxFailure) state_ = can::FirmwareState::kFault;
  }

  can::FirmwareState state() const { return state_; }
  std::uint8_t faults() const { return faults_; }
  const can::RejectCounters& rejects() const { return rejects_; }
  const FirmwareCounters& counters() const { return counters_; }
  const q::Decision& last_decision() const { return decision_; }
  std::uint64_t last_decision_us() const { return last_decision_us_; }

  can::FirmwareStatus status() const {
    const std::uint64_t t = last_decision_us_ / can::kDecisionTimeUnitUs;
    return {state_,
            faults_,
            static_cast<std::uint16_t>(t > 65535 ? 65535 : t),
            static_cast<std::uint8_t>(counters_.deadline_misses > 255 ? 255 : counters_.deadline_misses),
            static_cast<std::uint16_t>(counters_.rejected & 0xFFFFU),
            status_counter_};
  }

 private:
  void count_reject(can::RejectReason r) {
    ++counters_.rejected;
    switch (r) {
      case can::RejectReason::kCrc: ++rejects_.crc; break;
      case can::RejectReason::kSequence: ++rejects_.sequence; break;
      case can::RejectReason::kIncomplete: ++rejects_.incomplete; break;
      case can::RejectReason::kMalformed: ++rejects_.malformed; break;
      case can::RejectReason::kNone: break;
    }
  }

  // Age = this snapshot's delay (rx - timestamp) beyond the smallest delay
  // seen, so the plant's and the firmware's clocks need no synchronisation.
  bool is_stale(std::uint16_t timestamp_ms, std::uint64_t rx_us) {
    const auto rx_ms = static_cast<std::uint16_t>((rx_us / 1000U) & 0xFFFFU);
    const auto delay = static_cast<std::uint16_t>(rx_ms - timestamp_ms);
    if (!have_delay_) {
      best_delay_ = delay;
      have_delay_ = true;
      return false;
    }
    const auto age = static_cast<std::int16_t>(static_cast<std::uint16_t>(delay - best_delay_));
    if (age < 0) {
      best_delay_ = delay;  // a faster path than any seen: the new reference
      return false;
    }
    return static_cast<std::uint32_t>(age) > config_.max_snapshot_age_ms;
  }

  void decide_and_answer(const can::AssembledSnapshot& s, Outbox& out) {
    const std::uint64_t t0 = clock_.now_us(clock_.context);
    kernel_.decide(kernel_.context, s.observation, decision_);
    const std::uint64_t t1 = clock_.now_us(clock_.context);
    last_decision_us_ = t1 - t0;
    const auto echo = static_cast<std::uint8_t>(s.sequence & 0xFFU);
    if (decision_.status == q::DecisionStatus::kInvalidObservation) {
      ++rejects_.range;
      ++counters_.rejected;
      return;
    }
    ++counters_.snapshots_accepted;
    answered_ = true;
    missed_in_a_row_ = 0;
    if (last_decision_us_ > config_.decision_budget_us) {
      ++counters_.deadline_misses;
      ++rejects_.overrun;
      send_zero(can::CommandMode::kSafeStop, echo, out);
      return;
    }
    if (decision_.status == q::DecisionStatus::kAtGoal) {
      state_ = can::FirmwareState::kWaitForGoal;
      send_zero(can::CommandMode::kIdle, echo, out);
      return;
    }
    state_ = can::FirmwareState::kRun;
    can::VelocityCommand c{};
    c.vx = can::q16_to_velocity_units(decision_.vx);
    c.vy = can::q16_to_velocity_units(decision_.vy);
    c.action = decision_.action < 0 ? can::kNoAction : static_cast<std::uint8_t>(decision_.action);
    c.sequence_echo = echo;
    c.mode = can::CommandMode::kPolicy;
    send(c, out);
  }

  void send_zero(can::CommandMode mode, std::uint8_t echo, Outbox& out) {
    can::VelocityCommand c{};
    c.action = can::kNoAction;
    c.sequence_echo = echo;
    c.mode = mode;
    ++counters_.safe_stop_commands;
    send(c, out);
  }

  void send(can::VelocityCommand c, Outbox& out) {
    c.counter = command_counter_;
    command_counter_ = static_cast<std::uint8_t>((command_counter_ + 1) % can::kCounterModulo);
    ++counters_.commands_sent;
    out.push(can::encode_command(config_.node, c));
  }

  void on_error_frame(const can::Frame& f) {
    ++counters_.error_frames;
    const std::uint32_t cls = f.id & ~can::kErrFlag;
    std::uint8_t flag = 0;
    if (cls & can::kErrBusOff) flag |= can::kFaultBusOff;
    if ((cls & can::kErrCrtl) && f.len > 1 && (f.data[1] & (can::kErrCrtlRxPassive | can::kErrCrtlTxPassive))) {
      flag |= can::kFaultErrorPassive;
    }
    // Lost arbitration (0x2) and "restarted" (0x100) are not faults; every
    // other class (tx timeout, controller, protocol, transceiver, no ACK,
    // bus error) is.
    if (cls & ~(0x2U | 0x100U | can::kErrBusOff | can::kErrCrtl)) flag |= can::kFaultBusError;
    if (flag == 0) return;
    faults_ = static_cast<std::uint8_t>(faults_ | flag);
    state_ = can::FirmwareState::kFault;
  }

  void on_reset() {
    ++counters_.resets;
    faults_ = 0;
    state_ = can::FirmwareState::kWaitForGoal;
    assembler_.reset_history();
    have_delay_ = false;
    missed_in_a_row_ = 0;
  }

  FirmwareConfig config_;
  DecisionKernel kernel_;
  MicrosecondClock clock_;
  can::SnapshotAssembler<Capacity> assembler_;
  can::FirmwareState state_ = can::FirmwareState::kBoot;
  std::uint8_t faults_ = 0;
  can::RejectCounters rejects_{};
  FirmwareCounters counters_{};
  q::Decision decision_{};
  std::uint64_t last_decision_us_ = 0;
  bool answered_ = false;
  std::uint32_t missed_in_a_row_ = 0;
  std::uint8_t command_counter_ = 0;
  std::uint8_t status_counter_ = 0;
  bool have_delay_ = false;
  std::uint16_t best_delay_ = 0;
};

}  // namespace dsarl::fw
