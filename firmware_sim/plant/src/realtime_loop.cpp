#include "dsarl/plant/realtime_loop.hpp"

#include <array>
#include <atomic>
#include <mutex>
#include <thread>

#include "dsarl/bus/bus.hpp"
#include "dsarl/firmware/firmware_loop.hpp"
#include "dsarl/plant/bus_plant.hpp"

namespace dsarl::sim {

RealtimeReport run_realtime(const WorldConfig& config, const RealtimeOptions& o, fw::DecisionKernel kernel,
                            fw::MicrosecondClock clock) {
  RealtimeReport report;
  auto hub = InProcessBusHub::create();
  hub->use_monotonic_clock();
  if (o.tap) hub->set_tap(o.tap);
  auto plant_bus = hub->open_endpoint();
  auto firmware_bus = hub->open_endpoint();
  const std::uint8_t node = o.firmware.node;
  firmware_bus->set_filters(firmware_receive_filters(node), true);

  // Commit send times by sequence (low byte, as the command echoes it). The
  // bus's mutex orders the plant's write before the firmware's read.
  std::array<std::atomic<double>, 256> commit_time{};
  std::atomic<bool> stop{false};
  std::mutex report_mutex;
  const double t0 = monotonic_now_s() + 0.05;

  std::thread firmware([&] {
    fw::FirmwareCore<> core(o.firmware, kernel, clock);
    std::vector<double> latency, decision;
    FirmwareLoopOptions lo;
    lo.period_s = o.period_s;
    lo.first_deadline_s = t0 + o.firmware_offset_s;
    FirmwareLoopReport loop =
        run_firmware_loop(*firmware_bus, core, lo, stop, [&](const can::Frame& sent, double at_s) {
          can::VelocityCommand c{};
          if (can::decode_command(sent, c) == can::DecodeError::kOk && c.mode == can::CommandMode::kPolicy) {
            latency.push_back((at_s - commit_time[c.sequence_echo].load()) * 1e6);
            decision.push_back(static_cast<double>(core.last_decision_us()));
          }
        });
    std::lock_guard<std::mutex> lock(report_mutex);
    report.commit_to_command_us = std::move(latency);
    report.firmware_lateness_us = std::move(loop.lateness_us);
    report.decision_us = std::move(decision);
    report.firmware = core.counters();
  });

  BusPlantRealtimeOptions po;
  po.plant.node = node;
  po.plant.fd = o.fd;
  po.period_s = o.period_s;
  po.periods = o.periods;
  po.phase = o.phase;
  po.first_case = o.first_case;
  po.start_s = t0;
  po.on_commit = [&](std::uint16_t sequence, double at_s) { commit_time[sequence & 0xFFU].store(at_s); };
  BusPlantRealtimeReport plant = run_bus_plant_realtime(config, *plant_bus, po);
  report.plant_lateness_us = std::move(plant.lateness_us);
  report.episodes_finished = plant.episodes_finished;
  report.snapshots_sent = plant.stats.snapshots_sent;
  report.commands_received = plant.commands_received;
  stop.store(true);
  firmware.join();
  report.periods = o.periods;
  return report;
}

}  // namespace dsarl::sim
