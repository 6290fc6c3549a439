#include "dsarl/firmware/firmware_loop.hpp"

#include <time.h>

#include <cerrno>
#include <cmath>

namespace dsarl::sim {

double monotonic_now_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void sleep_until_monotonic(double t_s) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(std::floor(t_s));
  ts.tv_nsec = static_cast<long>((t_s - std::floor(t_s)) * 1e9);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

std::int64_t to_timeout_us(double dt_s) { return dt_s <= 0 ? 0 : static_cast<std::int64_t>(dt_s * 1e6) + 1; }

std::vector<BusFilter> firmware_receive_filters(std::uint8_t node) {
  std::vector<BusFilter> f;
  for (can::MessageType t :
       {can::MessageType::kReset, can::MessageType::kRobotMotion, can::MessageType::kRobotGoal,
        can::MessageType::kRobotParams, can::MessageType::kHumanTrack, can::MessageType::kSnapshotCommit}) {
    f.push_back(exact_filter(can::frame_id(t, node)));
  }
  return f;
}

std::vector<BusFilter> plant_receive_filters(std::uint8_t node) {
  return {exact_filter(can::frame_id(can::MessageType::kVelocityCommand, node)),
          exact_filter(can::frame_id(can::MessageType::kFirmwareStatus, node)),
          exact_filter(can::frame_id(can::MessageType::kRejectCounters, node))};
}

FirmwareLoopReport run_firmware_loop(Bus& bus, fw::FirmwareCore<>& core, const FirmwareLoopOptions& o,
                                     const std::atomic<bool>& stop, const SentFrameHook& on_sent) {
  FirmwareLoopReport report;
  auto send_all = [&](const fw::Outbox& out) {
    for (int i = 0; i < out.count; ++i) {
      std::string err;
      if (!bus.send(out.frames[i], &err)) {
        ++report.send_failures;
        report.last_error = err;
        core.on_transport_fault(can::kFaultTxFailure);
        continue;
      }
      if (on_sent) on_sent(out.frames[i], monotonic_now_s());
    }
  };
  double next = o.first_deadline_s > 0 ? o.first_deadline_s : monotonic_now_s() + o.period_s;
  while (!stop.load()) {
    const double now = monotonic_now_s();
    if (now >= next) {
      report.lateness_us.push_back((now - next) * 1e6);
      ++report.periods;
      fw::Outbox out;
      core.on_period(out);
      send_all(out);
      next += o.period_s;
      continue;
    }
    const Received r = bus.receive(to_timeout_us(next - now));
    if (r.status == ReceiveStatus::kError) {
      ++report.receive_errors;
      report.last_error = r.error;
      core.on_transport_fault(can::kFaultBusError);  // the firmware cannot trust what it hears: latched
      sleep_until_monotonic(next);                   // a failing socket must not spin the loop
      continue;
    }
    if (r.status != ReceiveStatus::kFrame) continue;
    ++report.frames_received;
    fw::Outbox out;
    core.on_frame(r.frame, static_cast<std::uint64_t>(std::llround(r.timestamp_s * 1e6)), out);
    send_all(out);
  }
  return report;
}

}  // namespace dsarl::sim
