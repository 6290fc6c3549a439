#include "dsarl/sim/realtime_loop.hpp"

#include <time.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <mutex>
#include <thread>

#include "dsarl/sim/bus.hpp"
#include "dsarl/sim/plant.hpp"

namespace dsarl::sim {

namespace {

double now_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void sleep_until(double t_s) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(std::floor(t_s));
  ts.tv_nsec = static_cast<long>((t_s - std::floor(t_s)) * 1e9);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

std::int64_t to_timeout_us(double dt_s) { return dt_s <= 0 ? 0 : static_cast<std::int64_t>(dt_s * 1e6) + 1; }

std::vector<BusFilter> ids_of(std::uint8_t node, std::initializer_list<can::MessageType> types) {
  std::vector<BusFilter> f;
  for (can::MessageType t : types) f.push_back(exact_filter(can::frame_id(t, node)));
  return f;
}

}  // namespace

RealtimeReport run_realtime(const WorldConfig& config, const RealtimeOptions& o, fw::DecisionKernel kernel,
                            fw::MicrosecondClock clock) {
  RealtimeReport report;
  auto hub = InProcessBusHub::create();
  hub->use_monotonic_clock();
  if (o.tap) hub->set_tap(o.tap);
  auto plant_bus = hub->open_endpoint();
  auto firmware_bus = hub->open_endpoint();
  const std::uint8_t node = o.firmware.node;
  plant_bus->set_filters(ids_of(node, {can::MessageType::kVelocityCommand}), false);
  firmware_bus->set_filters(ids_of(node, {can::MessageType::kReset, can::MessageType::kRobotMotion, can::MessageType::kRobotGoal,
                                          can::MessageType::kRobotParams, can::MessageType::kHumanTrack,
                                          can::MessageType::kSnapshotCommit}),
                            true);

  // Commit send times by sequence (low byte, as the command echoes it). The
  // bus's mutex orders the plant's write before the firmware's read.
  std::array<std::atomic<double>, 256> commit_time{};
  std::atomic<bool> stop{false};
  std::mutex report_mutex;
  const double t0 = now_s() + 0.05;

  std::thread firmware([&] {
    fw::FirmwareCore<> core(o.firmware, kernel, clock);
    double next = t0 + o.firmware_offset_s;
    std::vector<double> latency, lateness, decision;
    while (!stop.load()) {
      const double now = now_s();
      if (now >= next) {
        lateness.push_back((now - next) * 1e6);
        fw::Outbox out;
        core.on_period(out);
        for (int i = 0; i < out.count; ++i) {
          std::string err;
          if (!firmware_bus->send(out.frames[i], &err)) core.on_transport_fault(can::kFaultTxFailure);
        }
        next += o.period_s;
        continue;
      }
      const Received r = firmware_bus->receive(to_timeout_us(next - now));
      if (r.status != ReceiveStatus::kFrame) continue;
      fw::Outbox out;
      core.on_frame(r.frame, static_cast<std::uint64_t>(std::llround(r.timestamp_s * 1e6)), out);
      for (int i = 0; i < out.count; ++i) {
        std::string err;
        if (!firmware_bus->send(out.frames[i], &err)) {
          core.on_transport_fault(can::kFaultTxFailure);
          continue;
        }
        can::VelocityCommand c{};
        if (can::decode_command(out.frames[i], c) == can::DecodeError::kOk && c.mode == can::CommandMode::kPolicy) {
          latency.push_back((now_s() - commit_time[c.sequence_echo].load()) * 1e6);
          decision.push_back(static_cast<double>(core.last_decision_us()));
        }
      }
    }
    std::lock_guard<std::mutex> lock(report_mutex);
    report.commit_to_command_us = std::move(latency);
    report.firmware_lateness_us = std::move(lateness);
    report.decision_us = std::move(decision);
    report.firmware = core.counters();
  });

  CrowdWorld world(config);
  std::uint32_t case_index = o.first_case;
  world.reset(o.phase, case_index);
  Vec2d velocity{};
  std::uint16_t sequence = 0;
  std::vector<can::Frame> frames(can::kMaxSnapshotHumans + 4);
  for (int k = 0; k < o.periods; ++k) {
    const double deadline = t0 + k * o.period_s;
    sleep_until(deadline);
    report.plant_lateness_us.push_back((now_s() - deadline) * 1e6);
    if (k > 0) {
      const StepResult r = world.step(velocity);
      if (r.done) {
        ++report.episodes_finished;
        world.reset(o.phase, ++case_index);
        velocity = {};
      }
    }
    ++sequence;
    const auto ts = static_cast<std::uint16_t>(static_cast<std::uint64_t>(std::llround(now_s() * 1000.0)) & 0xFFFFU);
    const can::Snapshot snap = snapshot_from_world(world.robot(), world.observation(), sequence, ts);
    const int n = can::encode_snapshot(node, snap, o.fd, frames.data(), static_cast<int>(frames.size()));
    for (int i = 0; i < n; ++i) {
      if (i == n - 1) commit_time[sequence & 0xFFU].store(now_s());
      std::string err;
      (void)plant_bus->send(frames[static_cast<std::size_t>(i)], &err);
    }
    ++report.snapshots_sent;
    // Until the next deadline: take the commands as they come.
    const double next = deadline + o.period_s;
    for (;;) {
      const double now = now_s();
      if (now >= next) break;
      const Received r = plant_bus->receive(to_timeout_us(next - now));
      if (r.status != ReceiveStatus::kFrame) continue;
      can::VelocityCommand c{};
      if (can::decode_command(r.frame, c) != can::DecodeError::kOk) continue;
      ++report.commands_received;
      velocity = command_velocity(c);
    }
  }
  stop.store(true);
  firmware.join();
  report.periods = o.periods;
  return report;
}

}  // namespace dsarl::sim
