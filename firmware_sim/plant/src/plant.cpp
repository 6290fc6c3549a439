#include "dsarl/plant/plant.hpp"

#include <array>
#include <cmath>

namespace dsarl::sim {

namespace {

std::int32_t to_units(double v, std::int32_t units_per_si, std::int32_t lo, std::int32_t hi, bool* clipped) {
  if (!std::isfinite(v)) {
    if (clipped) *clipped = true;
    return 0;
  }
  const double u = std::floor(v * units_per_si + 0.5);  // round half up, as the runtime rounds
  if (u < lo || u > hi) {
    if (clipped) *clipped = true;
    return u < lo ? lo : hi;
  }
  return static_cast<std::int32_t>(u);
}

std::int16_t i16(double v, std::int32_t k, bool* c) {
  return static_cast<std::int16_t>(to_units(v, k, -32767, 32767, c));
}
std::uint16_t u16(double v, std::int32_t k, bool* c) { return static_cast<std::uint16_t>(to_units(v, k, 0, 65535, c)); }

// The receiver's view of a snapshot: through the real framing and assembler,
// so this is the firmware's conversion by construction.
struct Assembled {
  bool ok = false;
  q::Observation observation{};
};

Assembled assemble(const can::Snapshot& s) {
  // Local, not static: the bus plant runs this reference in its own thread.
  std::array<can::Frame, can::kMaxSnapshotHumans + 4> frames;
  Assembled a;
  const int n = can::encode_snapshot(0, s, false, frames.data(), static_cast<int>(frames.size()));
  if (n < 0) return a;
  can::SnapshotAssembler<> assembler(0);
  for (int i = 0; i < n; ++i) {
    if (assembler.on_frame(frames[i]) == can::SnapshotAssembler<>::Result::kAccepted) {
      a.ok = true;
      a.observation = assembler.snapshot().observation;
    }
  }
  return a;
}

}  // namespace

can::Snapshot snapshot_from_world(const FullState& r, const std::vector<ObservableState>& humans,
                                  std::uint16_t sequence, std::uint16_t timestamp_ms, bool* clipped) {
  can::Snapshot s{};
  s.motion = {i16(r.px, can::kPositionUnitsPerM, clipped), i16(r.py, can::kPositionUnitsPerM, clipped),
              i16(r.vx, can::kVelocityUnitsPerMs, clipped), i16(r.vy, can::kVelocityUnitsPerMs, clipped)};
  s.goal = {i16(r.gx, can::kPositionUnitsPerM, clipped), i16(r.gy, can::kPositionUnitsPerM, clipped),
            i16(r.theta, can::kHeadingUnitsPerRad, clipped)};
  s.params = {u16(r.radius, can::kRobotRadiusUnitsPerM, clipped), u16(r.v_pref, can::kVelocityUnitsPerMs, clipped)};
  const std::size_t n = humans.size() > static_cast<std::size_t>(can::kMaxSnapshotHumans)
                            ? static_cast<std::size_t>(can::kMaxSnapshotHumans)
                            : humans.size();
  if (n < humans.size() && clipped) *clipped = true;
  s.human_count = static_cast<std::int32_t>(n);
  for (std::size_t i = 0; i < n; ++i) {
    const ObservableState& h = humans[i];
    s.humans[i] = {i16(h.px, can::kPositionUnitsPerM, clipped), i16(h.py, can::kPositionUnitsPerM, clipped),
                   static_cast<std::int16_t>(to_units(h.vx, can::kHumanVelocityUnitsPerMs, can::kHumanVelocityMin,
                                                      can::kHumanVelocityMax, clipped)),
                   static_cast<std::int16_t>(to_units(h.vy, can::kHumanVelocityUnitsPerMs, can::kHumanVelocityMin,
                                                      can::kHumanVelocityMax, clipped)),
                   static_cast<std::uint8_t>(to_units(h.radius, can::kHumanRadiusUnitsPerM, 0, 255, clipped))};
  }
  s.sequence = sequence;
  s.timestamp_ms = timestamp_ms;
  return s;
}

q::Observation observation_from_snapshot(const can::Snapshot& s) { return assemble(s).observation; }

Vec2d command_velocity(const can::VelocityCommand& c) {
  return {static_cast<double>(c.vx) / can::kVelocityUnitsPerMs, static_cast<double>(c.vy) / can::kVelocityUnitsPerMs};
}

can::VelocityCommand command_from_decision(const q::Decision& d) {
  can::VelocityCommand c{};
  c.action = can::kNoAction;
  c.mode = can::CommandMode::kSafeStop;
  if (d.status == q::DecisionStatus::kInvalidObservation) return c;
  if (d.status == q::DecisionStatus::kAtGoal) {
    c.mode = can::CommandMode::kIdle;
    return c;
  }
  c.vx = can::q16_to_velocity_units(d.vx);
  c.vy = can::q16_to_velocity_units(d.vy);
  c.action = d.action < 0 ? can::kNoAction : static_cast<std::uint8_t>(d.action);
  c.mode = can::CommandMode::kPolicy;
  return c;
}

// ------------------------------------------------------------ in-process --

Vec2d BusQuantizedPolicy::act(CrowdWorld& world) {
  (void)world.rng().random();  // as every learned policy draws once per decision
  const can::Snapshot s = snapshot_from_world(world.robot(), world.observation(), 0, 0);
  const Assembled a = assemble(s);
  if (!a.ok) return {0.0, 0.0};
  kernel_.decide(kernel_.context, a.observation, decision_);
  return command_velocity(command_from_decision(decision_));
}

// ---------------------------------------------------- firmware in the loop --

FirmwareInTheLoopPolicy::FirmwareInTheLoopPolicy(std::string name, fw::DecisionKernel kernel,
                                                 fw::MicrosecondClock clock, FilOptions options)
    : name_(std::move(name)),
      options_(std::move(options)),
      kernel_(kernel),
      clock_(clock),
      injector_({options_.firmware.node, options_.fd, options_.period_s, options_.flood_frames,
                 options_.stale_age_periods, options_.faults}) {
  hub_ = InProcessBusHub::create();
  if (options_.tap) hub_->set_tap(options_.tap);
  plant_bus_ = hub_->open_endpoint();
  firmware_bus_ = hub_->open_endpoint();
  const std::uint8_t node = options_.firmware.node;
  // Kernel-style filters: each side receives exactly the IDs it consumes.
  plant_bus_->set_filters({exact_filter(can::frame_id(can::MessageType::kVelocityCommand, node)),
                           exact_filter(can::frame_id(can::MessageType::kFirmwareStatus, node)),
                           exact_filter(can::frame_id(can::MessageType::kRejectCounters, node))},
                          false);
  std::vector<BusFilter> fw_filters;
  for (can::MessageType t :
       {can::MessageType::kReset, can::MessageType::kRobotMotion, can::MessageType::kRobotGoal,
        can::MessageType::kRobotParams, can::MessageType::kHumanTrack, can::MessageType::kSnapshotCommit}) {
    fw_filters.push_back(exact_filter(can::frame_id(t, node)));
  }
  firmware_bus_->set_filters(fw_filters, true);
}

FirmwareInTheLoopPolicy::~FirmwareInTheLoopPolicy() = default;

const fw::FirmwareCore<>& FirmwareInTheLoopPolicy::firmware() const { return *core_; }

void FirmwareInTheLoopPolicy::begin_episode(CrowdWorld& /*world*/) {
  // A fresh firmware per episode: a robot boots for each run.
  core_ = std::make_unique<fw::FirmwareCore<>>(options_.firmware, kernel_, clock_);
  // The bus clock runs on across episodes (1 s apart) so a log's time only grows.
  episode_start_s_ = hub_->time() + 1.0;
  last_velocity_ = {};
  injector_.begin_episode();
  commands_.clear();
  statuses_.clear();
}

void FirmwareInTheLoopPolicy::firmware_turn(double now_s) {
  const auto now_us = static_cast<std::uint64_t>(std::llround(now_s * 1e6));
  for (;;) {
    const Received r = firmware_bus_->receive(0);
    if (r.status != ReceiveStatus::kFrame) break;
    fw::Outbox out;
    core_->on_frame(r.frame, now_us, out);
    for (int i = 0; i < out.count; ++i) {
      std::string err;
      if (!firmware_bus_->send(out.frames[i], &err)) core_->on_transport_fault(can::kFaultTxFailure);
    }
    if (out.count > 0) stats_.decision_us.push_back(static_cast<double>(core_->last_decision_us()));
  }
}

void FirmwareInTheLoopPolicy::plant_drain(std::uint16_t sequence, bool* got, Vec2d* velocity) {
  for (;;) {
    const Received r = plant_bus_->receive(0);
    if (r.status != ReceiveStatus::kFrame) break;
    const auto type = static_cast<can::MessageType>(can::type_of(r.frame.id));
    if (type == can::MessageType::kVelocityCommand) {
      can::VelocityCommand c{};
      if (can::decode_command(r.frame, c) != can::DecodeError::kOk) {
        ++stats_.bad_commands;
        continue;
      }
      ++stats_.commands_received;
      commands_.push_back(c);
      // The drive obeys any valid command: an answer to this snapshot, or a
      // safe/fault stop the firmware sends on its own.
      if (c.mode != can::CommandMode::kPolicy || c.sequence_echo == static_cast<std::uint8_t>(sequence & 0xFFU)) {
        *velocity = command_velocity(c);
        *got = true;
      }
    } else if (type == can::MessageType::kFirmwareStatus) {
      can::FirmwareStatus s{};
      if (can::decode_status(r.frame, s) == can::DecodeError::kOk) statuses_.push_back(s);
    }
  }
}

Vec2d FirmwareInTheLoopPolicy::act(CrowdWorld& world) {
  (void)world.rng().random();  // as BusQuantizedPolicy: identical worlds
  const double now = world.global_time();
  hub_->set_time(episode_start_s_ + now);
  const auto ts = static_cast<std::uint16_t>(static_cast<std::uint64_t>(std::llround(now * 1000.0)) & 0xFFFFU);
  ++sequence_;
  const can::Snapshot snap = snapshot_from_world(world.robot(), world.observation(), sequence_, ts);
  const InjectedPeriod period = injector_.next(snap);
  for (const can::Frame& f : period.frames) {
    std::string err;
    if (f.id & can::kErrFlag) {
      hub_->inject(f);  // from outside the nodes
    } else {
      (void)plant_bus_->send(f, &err);  // in-process sends fail only for bad lengths, which we do not build
    }
  }
  stats_.snapshots_sent += static_cast<std::uint64_t>(period.snapshots);

  // Lockstep: the firmware answers, the plant reads the answer, then the
  // period ends (status frames) and the world steps.
  bool got = false;
  Vec2d v = last_velocity_;
  firmware_turn(now);
  plant_drain(sequence_, &got, &v);
  hub_->set_time(episode_start_s_ + now + options_.period_s);
  fw::Outbox tick;
  core_->on_period(tick);
  for (int i = 0; i < tick.count; ++i) {
    std::string err;
    if (!firmware_bus_->send(tick.frames[i], &err)) core_->on_transport_fault(can::kFaultTxFailure);
  }
  plant_drain(sequence_, &got, &v);
  if (!got) ++stats_.steps_without_command;
  stats_.frames_on_bus = hub_->frames_on_bus();
  last_velocity_ = v;
  return v;
}

}  // namespace dsarl::sim
