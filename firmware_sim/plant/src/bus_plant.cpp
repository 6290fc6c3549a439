#include "dsarl/plant/bus_plant.hpp"

#include <cmath>

#include "dsarl/firmware/firmware_loop.hpp"
#include "dsarl/plant/plant.hpp"

namespace dsarl::sim {

namespace {

std::uint16_t monotonic_ms16() {
  return static_cast<std::uint16_t>(static_cast<std::uint64_t>(std::llround(monotonic_now_s() * 1000.0)) & 0xFFFFU);
}

}  // namespace

std::uint16_t next_snapshot_sequence(std::uint16_t s) {
  s = static_cast<std::uint16_t>(s + 1);
  if ((s & 0xFFU) == 0) s = static_cast<std::uint16_t>(s + 1);
  return s;
}

BusPlantPolicy::BusPlantPolicy(std::string name, Bus& bus, BusPlantOptions options)
    : name_(std::move(name)),
      bus_(bus),
      options_(std::move(options)),
      injector_({options_.node, options_.fd, options_.period_s, kDefaultFloodFrames, kDefaultStaleAgePeriods,
                 options_.faults}) {
  bus_.set_filters(plant_receive_filters(options_.node), false);
}

void BusPlantPolicy::begin_episode(CrowdWorld& /*world*/) { injector_.begin_episode(); }

bool BusPlantPolicy::send_reset() {
  std::string err;
  if (bus_.send(can::encode_reset(options_.node), &err)) return true;
  ++stats_.send_failures;
  stats_.last_error = err;
  return false;
}

bool BusPlantPolicy::wait_for_firmware(double timeout_s) {
  const std::uint64_t before = stats_.statuses;
  const double end = monotonic_now_s() + timeout_s;
  Vec2d ignored{};
  bool answered = false;
  while (stats_.statuses == before) {
    if (options_.stop && options_.stop->load()) throw PlantStopped();
    const double now = monotonic_now_s();
    if (now >= end) return false;
    const Received r = bus_.receive(to_timeout_us(std::fmin(end - now, 0.1)));
    if (r.status == ReceiveStatus::kFrame) handle(r.frame, 0, &answered, &ignored);
  }
  return true;
}

void BusPlantPolicy::handle(const can::Frame& f, std::uint8_t awaited_echo, bool* answered, Vec2d* velocity,
                            bool* fault_stop) {
  const auto type = static_cast<can::MessageType>(can::type_of(f.id));
  if (type == can::MessageType::kFirmwareStatus) {
    if (can::decode_status(f, stats_.last_status) == can::DecodeError::kOk) ++stats_.statuses;
    return;
  }
  if (type != can::MessageType::kVelocityCommand) return;
  can::VelocityCommand c{};
  if (can::decode_command(f, c) != can::DecodeError::kOk) {
    ++stats_.bad_commands;
    return;
  }
  commands_.push_back(c);
  if (fault_stop && c.mode == can::CommandMode::kFault) *fault_stop = true;
  // The echo of a snapshot's answer is never 0 (next_snapshot_sequence).
  if (awaited_echo != 0 && c.sequence_echo == awaited_echo) {
    ++stats_.answers;
    *velocity = command_velocity(c);
    *answered = true;
    return;
  }
  ++stats_.other_commands;
  // A drive obeys a stop whenever it comes; a late policy answer is not obeyed.
  if (c.mode != can::CommandMode::kPolicy) *velocity = command_velocity(c);
}

Vec2d BusPlantPolicy::act(CrowdWorld& world) {
  (void)world.rng().random();  // as BusQuantizedPolicy: identical worlds
  sequence_ = next_snapshot_sequence(sequence_);
  const can::Snapshot snap = snapshot_from_world(world.robot(), world.observation(), sequence_, monotonic_ms16());
  const InjectedPeriod period = injector_.next(snap);  // no fault: just the snapshot's frames
  for (const can::Frame& f : period.frames) {
    std::string err;
    if (!bus_.send(f, &err)) {
      ++stats_.send_failures;
      stats_.last_error = err;
    }
  }
  stats_.snapshots_sent += static_cast<std::uint64_t>(period.snapshots);
  const bool expect_answer = fault_expects_answer(period.fault);
  if (!expect_answer) ++stats_.faulted_steps;
  const auto echo = static_cast<std::uint8_t>(sequence_ & 0xFFU);
  bool answered = false, fault_stop = false;
  const std::size_t heard_before = commands_.size();
  Vec2d v{0.0, 0.0};  // no answer: the robot stands for this step
  const double end = monotonic_now_s() + (expect_answer ? options_.reply_timeout_s : options_.period_s);
  while (!answered && !fault_stop) {
    if (options_.stop && options_.stop->load()) throw PlantStopped();
    const double now = monotonic_now_s();
    if (now >= end) {
      if (expect_answer) ++stats_.unanswered;
      break;
    }
    // Short waits so a signal is seen promptly.
    const Received r = bus_.receive(to_timeout_us(std::fmin(end - now, 0.1)));
    if (r.status == ReceiveStatus::kError) stats_.last_error = r.error;
    if (r.status == ReceiveStatus::kFrame) handle(r.frame, echo, &answered, &v, expect_answer ? &fault_stop : nullptr);
  }
  if (fault_stop && !answered) ++stats_.fault_stops;
  if (!expect_answer) {
    for (std::size_t i = heard_before; i < commands_.size(); ++i) {
      if (commands_[i].mode == can::CommandMode::kPolicy) ++stats_.faulted_policy_commands;
    }
  }
  return v;
}

BusPlantRealtimeReport run_bus_plant_realtime(const WorldConfig& config, Bus& bus, const BusPlantRealtimeOptions& o) {
  BusPlantRealtimeReport report;
  bus.set_filters(plant_receive_filters(o.plant.node), false);
  CrowdWorld world(config);
  std::uint32_t case_index = o.first_case;
  world.reset(o.phase, case_index);
  Vec2d velocity{};
  std::uint16_t sequence = 0;
  std::vector<can::Frame> frames(can::kMaxSnapshotHumans + 4);
  const double t0 = o.start_s > 0 ? o.start_s : monotonic_now_s() + 0.05;
  int k = 0;
  for (; k < o.periods; ++k) {
    if (o.plant.stop && o.plant.stop->load()) break;
    const double deadline = t0 + k * o.period_s;
    sleep_until_monotonic(deadline);
    report.lateness_us.push_back((monotonic_now_s() - deadline) * 1e6);
    if (k > 0) {
      const StepResult r = world.step(velocity);
      if (r.done) {
        ++report.episodes_finished;
        world.reset(o.phase, ++case_index);
        velocity = {};
      }
    }
    sequence = next_snapshot_sequence(sequence);
    const can::Snapshot snap = snapshot_from_world(world.robot(), world.observation(), sequence, monotonic_ms16());
    const int n = can::encode_snapshot(o.plant.node, snap, o.plant.fd, frames.data(), static_cast<int>(frames.size()));
    for (int i = 0; i < n; ++i) {
      if (i == n - 1 && o.on_commit) o.on_commit(sequence, monotonic_now_s());
      std::string err;
      if (!bus.send(frames[static_cast<std::size_t>(i)], &err)) {
        ++report.stats.send_failures;
        report.stats.last_error = err;
      }
    }
    ++report.stats.snapshots_sent;
    const double next = deadline + o.period_s;
    for (;;) {
      const double now = monotonic_now_s();
      if (now >= next) break;
      const Received r = bus.receive(to_timeout_us(next - now));
      if (r.status != ReceiveStatus::kFrame) continue;
      can::VelocityCommand c{};
      if (can::type_of(r.frame.id) != static_cast<std::uint8_t>(can::MessageType::kVelocityCommand)) continue;
      if (can::decode_command(r.frame, c) != can::DecodeError::kOk) {
        ++report.stats.bad_commands;
        continue;
      }
      ++report.commands_received;
      if (c.sequence_echo == static_cast<std::uint8_t>(sequence & 0xFFU)) ++report.stats.answers;
      velocity = command_velocity(c);
    }
  }
  report.periods = k;  // fewer than asked when stopped by a signal
  return report;
}

}  // namespace dsarl::sim
