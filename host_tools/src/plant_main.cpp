// dsarl-plant: the crowd world as its own process on a CAN bus, driving a
// dsarl-firmware node. Lockstep (default): one snapshot per step, wait for
// the command echoing it, step the world; then (with --compare, default on)
// the same cases in-process with the same kernel at the frames'
// quantization, compared case by case. --realtime: one snapshot per period
// on wall-clock deadlines. Exit 1 if any case differs or a snapshot went
// unanswered in lockstep; 130 on SIGINT/SIGTERM. --fault KIND@STEP[+COUNT]
// (lockstep, as `dsarl fil --fault`): the plant injects drops, corruption,
// delays, stale data, floods, bus-off error frames or resets from its own
// process; with faults the in-process comparison is skipped (the faulted
// episodes differ by design).
#include <atomic>
#include <cstdio>
#include <exception>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "dsarl/sim/bus_plant.hpp"
#include "dsarl/sim/firmware_loop.hpp"
#include "dsarl/sim/open_bus.hpp"
#include "dsarl/sim/plant.hpp"
#include "dsarl/tools/eval.hpp"
#include "dsarl/tools/fil.hpp"
#include "process_kernel.hpp"
#include "stop_signal.hpp"

int main(int argc, char** argv) {
  using namespace dsarl;
  CLI::App app{"dsarl-plant: the world on a CAN bus, driving a dsarl-firmware node"};
  std::string bus_spec = "socketcan:vcan0";
  int node = 0;
  bool fd = false;
  std::string phase = "test";
  std::uint32_t first = 0, count = 50;
  double reply_timeout_ms = 5000;
  double wait_firmware_s = 30;
  bool no_compare = false, reset = false, realtime = false, quiet_cases = false;
  int periods = 100;
  double period_ms = 0;
  std::vector<std::string> faults;
  tools::ProcessKernelOptions kernel_options;
  app.add_option("--bus", bus_spec, "socketcan:IFACE or inprocess")->capture_default_str();
  app.add_option("--node", node, "the firmware node to drive (0..15)")->check(CLI::Range(0, 15))->capture_default_str();
  app.add_flag("--fd", fd, "CAN FD framing of snapshots");
  app.add_option("--phase", phase, "case set: test, val or train")->check(CLI::IsMember({"test", "val", "train"}))->capture_default_str();
  app.add_option("--first", first, "index of the first case")->capture_default_str();
  app.add_option("--cases", count, "number of cases (lockstep)")->check(CLI::Range(1u, 1000000u))->capture_default_str();
  app.add_option("--reply-timeout-ms", reply_timeout_ms, "lockstep: wait this long for each answer")->check(CLI::Range(1.0, 600000.0))->capture_default_str();
  app.add_option("--wait-firmware-s", wait_firmware_s, "wait this long for the node's first status frame")->check(CLI::Range(0.0, 3600.0))->capture_default_str();
  app.add_flag("--no-compare", no_compare, "skip the in-process run");
  app.add_flag("--reset", reset, "send a Reset first (clears a latched fault)");
  app.add_flag("--quiet-cases", quiet_cases, "no line per case");
  app.add_option("--fault", faults, "lockstep: inject KIND@STEP[+COUNT] in every episode, e.g. drop@10+3 (kinds as dsarl fil --fault)");
  app.add_flag("--realtime", realtime, "real-time mode: one snapshot per period, the last valid command drives");
  app.add_option("--periods", periods, "real-time mode: periods to run")->check(CLI::Range(1, 10000000))->capture_default_str();
  app.add_option("--period-ms", period_ms, "real-time mode: period (default: the world's time step)")->check(CLI::Range(1.0, 10000.0));
  tools::add_process_kernel_options(app, kernel_options);
  CLI11_PARSE(app, argc, argv);

  tools::stop_on_sigint_and_sigterm();
  const std::atomic<bool>& stop = tools::stop_requested();

  try {
    const sim::Phase ph = tools::parse_phase(phase);
    tools::validate_case_range(ph, first, count);
    const sim::WorldConfig config = tools::default_world(kernel_options.policy);
    sim::BusOpenOptions bo;
    bo.fd = fd;
    bo.filters = sim::plant_receive_filters(static_cast<std::uint8_t>(node));
    auto bus = sim::open_bus(bus_spec, bo);
    sim::BusPlantOptions po;
    po.node = static_cast<std::uint8_t>(node);
    po.fd = fd;
    po.reply_timeout_s = reply_timeout_ms / 1000.0;
    po.stop = &stop;
    po.period_s = config.time_step;
    for (const std::string& f : faults) po.faults.push_back(sim::parse_fault_window(f));
    if (!faults.empty() && realtime) throw std::invalid_argument("--fault: fault injection runs in lockstep mode only (drop --realtime)");
    if (!faults.empty()) no_compare = true;
    auto plant = std::make_shared<sim::BusPlantPolicy>("plant", *bus, po);
    if (wait_firmware_s > 0 && !plant->wait_for_firmware(wait_firmware_s)) {
      std::fprintf(stderr, "dsarl-plant: no status frame from node %d on %s within %.0f s (is dsarl-firmware --node %d running?)\n", node,
                   bus_spec.c_str(), wait_firmware_s, node);
      return 1;
    }
    if (reset && !plant->send_reset()) {
      std::fprintf(stderr, "dsarl-plant: reset: %s\n", plant->stats().last_error.c_str());
      return 1;
    }

    if (realtime) {
      sim::BusPlantRealtimeOptions ro;
      ro.plant = po;
      ro.period_s = period_ms > 0 ? period_ms / 1000.0 : config.time_step;
      ro.periods = periods;
      ro.phase = ph;
      ro.first_case = first;
      const sim::BusPlantRealtimeReport r = sim::run_bus_plant_realtime(config, *bus, ro);
      std::printf("plant node %d real-time: %d periods of %.0f ms, %d episodes finished, %llu snapshots sent, %llu commands "
                  "received, %llu answering their snapshot, %llu bad, %llu send failures\n",
                  node, r.periods, ro.period_s * 1e3, r.episodes_finished, static_cast<unsigned long long>(r.stats.snapshots_sent),
                  static_cast<unsigned long long>(r.commands_received), static_cast<unsigned long long>(r.stats.answers),
                  static_cast<unsigned long long>(r.stats.bad_commands), static_cast<unsigned long long>(r.stats.send_failures));
      return stop.load() ? 130 : 0;
    }

    tools::EvalOptions eo;
    eo.policy = kernel_options.policy;
    eo.phase = ph;
    eo.first = first;
    eo.count = count;
    eo.progress = false;
    eo.policy_factory = [plant]() -> std::unique_ptr<sim::RobotPolicy> {
      struct Ref final : sim::RobotPolicy {
        std::shared_ptr<sim::BusPlantPolicy> p;
        std::string name() const override { return p->name(); }
        void begin_episode(sim::CrowdWorld& w) override { p->begin_episode(w); }
        sim::Vec2d act(sim::CrowdWorld& w) override { return p->act(w); }
      };
      auto r = std::make_unique<Ref>();
      r->p = plant;
      return r;
    };
    // The in-process reference runs beside the bus run (its own thread: the
    // bus run only waits for the firmware, which decides in its own process).
    std::future<tools::EvalReport> reference;
    tools::ProcessKernel kernel;
    if (!no_compare) {
      kernel = tools::load_process_kernel(kernel_options);
      const fw::DecisionKernel k = kernel.kernel();
      tools::EvalOptions io = eo;
      io.policy_factory = [k, &stop]() -> std::unique_ptr<sim::RobotPolicy> {
        struct Stoppable final : sim::RobotPolicy {  // a signal also ends the reference run
          sim::BusQuantizedPolicy inner;
          const std::atomic<bool>& stop;
          Stoppable(fw::DecisionKernel kernel, const std::atomic<bool>& s) : inner("in-process", kernel), stop(s) {}
          std::string name() const override { return inner.name(); }
          sim::Vec2d act(sim::CrowdWorld& w) override {
            if (stop.load()) throw sim::PlantStopped();
            return inner.act(w);
          }
        };
        return std::make_unique<Stoppable>(k, stop);
      };
      reference = std::async(std::launch::async, [config, io] { return tools::run_eval(config, io); });
    }
    const tools::EvalReport over_bus = tools::run_eval(config, eo);
    const sim::BusPlantStats& s = plant->stats();
    if (!quiet_cases) {
      for (const sim::EpisodeRecord& rec : over_bus.records) {
        std::printf("case %u: %s, %d steps, %.2f s\n", rec.index, sim::to_string(rec.outcome), rec.steps, rec.time);
      }
    }
    std::printf("%s\n%s\n", tools::table_header().c_str(), tools::table_row("over the bus (" + bus_spec + ")", over_bus.summary).c_str());
    std::printf("plant node %d: %.1f s wall for %zu cases over the bus; %llu snapshots sent, %llu answered, %llu unanswered, %llu other commands, %llu bad, %llu send failures, %llu faulted steps, %llu fault stops; "
                "firmware status: state %d faults 0x%02x rejected %u\n",
                node, over_bus.wall_seconds, over_bus.records.size(), static_cast<unsigned long long>(s.snapshots_sent),
                static_cast<unsigned long long>(s.answers),
                static_cast<unsigned long long>(s.unanswered), static_cast<unsigned long long>(s.other_commands),
                static_cast<unsigned long long>(s.bad_commands), static_cast<unsigned long long>(s.send_failures),
                static_cast<unsigned long long>(s.faulted_steps), static_cast<unsigned long long>(s.fault_stops),
                static_cast<int>(s.last_status.state), s.last_status.faults, s.last_status.rejected_snapshots);
    int rc = s.unanswered == 0 && s.send_failures == 0 ? 0 : 1;
    if (!no_compare) {
      const tools::EvalReport in_process = reference.get();
      std::size_t same = 0;
      std::printf("%s\n", tools::table_row("in-process (frame quantization)", in_process.summary).c_str());
      std::printf("differ:");
      for (std::size_t i = 0; i < over_bus.records.size(); ++i) {
        if (i < in_process.records.size() && tools::same_episode(over_bus.records[i], in_process.records[i])) {
          ++same;
        } else {
          std::printf(" %u", over_bus.records[i].index);
        }
      }
      std::printf("\ncase by case: %zu of %zu identical\n", same, over_bus.records.size());
      if (same != over_bus.records.size()) rc = 1;
    }
    return rc;
  } catch (const sim::PlantStopped& e) {
    std::fprintf(stderr, "dsarl-plant: %s\n", e.what());
    return 130;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "dsarl-plant: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dsarl-plant: %s\n", e.what());
    return 1;
  }
}
