// dsarl-firmware: the firmware core as its own process on a CAN bus
// (SocketCAN, e.g. vcan0): answers every snapshot for its node with a
// velocity command, sends status and reject counters every period, latches
// faults from error frames until a Reset. Runs until SIGINT or SIGTERM, then
// prints its counters and exits 0.
#include <atomic>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "dsarl/bus/open_bus.hpp"
#include "dsarl/evaluation/fil.hpp"
#include "dsarl/firmware/firmware_loop.hpp"
#include "process_kernel.hpp"
#include "program_exit.hpp"
#include "stop_signal.hpp"

int main(int argc, char** argv) {
  using namespace dsarl;
  CLI::App app{"dsarl-firmware: the firmware core on a CAN bus (one node), until SIGINT/SIGTERM"};
  std::string bus_spec = "socketcan:vcan0";
  int node = 0;
  bool fd = false;
  double period_ms = 250.0;
  fw::FirmwareConfig config;
  tools::ProcessKernelOptions kernel_options;
  app.add_option("--bus", bus_spec, "socketcan:IFACE or inprocess")->capture_default_str();
  app.add_option("--node", node, "node ID in the CAN IDs (0..15)")->check(CLI::Range(0, 15))->capture_default_str();
  app.add_flag("--fd", fd, "accept CAN FD snapshot frames (CAN_RAW_FD_FRAMES)");
  app.add_option("--period-ms", period_ms, "control period: status, missed periods, safe stop")
      ->check(CLI::Range(1.0, 10000.0))
      ->capture_default_str();
  app.add_option("--decision-budget-us", config.decision_budget_us, "a slower decision is answered with a safe stop")
      ->check(CLI::Range(1u, 10000000u))
      ->capture_default_str();
  app.add_option("--max-age-ms", config.max_snapshot_age_ms, "snapshots older than this are stale")
      ->check(CLI::Range(1u, 10000u))
      ->capture_default_str();
  app.add_option("--safe-stop-after", config.safe_stop_after_missed_periods, "missed periods before safe-stop")
      ->check(CLI::Range(1u, 100u))
      ->capture_default_str();
  tools::add_process_kernel_options(app, kernel_options);
  if (const int code = tools::parse_command_line(app, argc, argv, "dsarl-firmware"); code >= 0) return code;
  config.node = static_cast<std::uint8_t>(node);

  tools::stop_on_sigint_and_sigterm();
  const std::atomic<bool>& stop = tools::stop_requested();

  try {
    const tools::ProcessKernel kernel = tools::load_process_kernel(kernel_options);
    sim::BusOpenOptions bo;
    bo.fd = fd;
    bo.filters = sim::firmware_receive_filters(config.node);
    bo.receive_errors = true;  // bus-off and controller errors latch a fault
    auto bus = sim::open_bus(bus_spec, bo);
    fw::FirmwareCore<> core(config, kernel.kernel(), tools::host_clock());
    std::fprintf(stderr, "dsarl-firmware: node %d on %s, period %.0f ms: running\n", node, bus_spec.c_str(), period_ms);
    sim::FirmwareLoopOptions lo;
    lo.period_s = period_ms / 1000.0;
    const sim::FirmwareLoopReport r = sim::run_firmware_loop(*bus, core, lo, stop);
    const fw::FirmwareCounters& c = core.counters();
    const sim::BusStats s = bus->stats();
    std::printf(
        "firmware node %d: state %d faults 0x%02x; %u snapshots answered, %u rejected (%s), %u commands sent (%u "
        "safe/idle), "
        "%u error frames, %u resets, %u missed periods, %u deadline misses; bus: %llu received, %llu sent, %llu send "
        "failures, %llu receive errors, %llu kernel drops; %llu periods\n",
        node, static_cast<int>(core.state()), core.faults(), c.snapshots_accepted, c.rejected,
        tools::reject_reasons_text(core.rejects()).c_str(), c.commands_sent, c.safe_stop_commands, c.error_frames,
        c.resets, c.missed_periods, c.deadline_misses, static_cast<unsigned long long>(s.received),
        static_cast<unsigned long long>(s.sent), static_cast<unsigned long long>(r.send_failures),
        static_cast<unsigned long long>(r.receive_errors), static_cast<unsigned long long>(s.receive_drops),
        static_cast<unsigned long long>(r.periods));
    if (!r.last_error.empty()) std::printf("last bus error: %s\n", r.last_error.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dsarl-firmware: %s\n", e.what());
    return tools::is_usage_error(e) ? tools::kExitUsage : 1;
  }
}
