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
// episodes differ by design). --reference-out FILE computes only the
// in-process run (no bus) and writes its cases; --expect FILE compares the
// bus run with such a file instead of computing it here (an emulated guest
// thus spends its time on the bus run; the comparison then spans machines).
#include <atomic>
#include <cstdio>
#include <exception>
#include <fstream>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "dsarl/bus/open_bus.hpp"
#include "dsarl/codegen/emit.hpp"
#include "dsarl/evaluation/eval.hpp"
#include "dsarl/evaluation/fil.hpp"
#include "dsarl/evaluation/text_file.hpp"
#include "dsarl/firmware/firmware_loop.hpp"
#include "dsarl/model/model.hpp"
#include "dsarl/plant/bus_plant.hpp"
#include "dsarl/plant/plant.hpp"
#include "process_kernel.hpp"
#include "program_exit.hpp"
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
  std::string reference_out, expect;
  tools::ProcessKernelOptions kernel_options;
  app.add_option("--bus", bus_spec, "socketcan:IFACE or inprocess")->capture_default_str();
  app.add_option("--node", node, "the firmware node to drive (0..15)")->check(CLI::Range(0, 15))->capture_default_str();
  app.add_flag("--fd", fd, "CAN FD framing of snapshots");
  app.add_option("--phase", phase, "case set: test, val or train")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  app.add_option("--first", first, "index of the first case")->capture_default_str();
  app.add_option("--cases", count, "number of cases (lockstep)")
      ->check(CLI::Range(1u, 1000000u))
      ->capture_default_str();
  app.add_option("--reply-timeout-ms", reply_timeout_ms, "lockstep: wait this long for each answer")
      ->check(CLI::Range(1.0, 600000.0))
      ->capture_default_str();
  app.add_option("--wait-firmware-s", wait_firmware_s, "wait this long for the node's first status frame")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  auto* no_compare_flag = app.add_flag("--no-compare", no_compare, "skip the in-process run");
  auto* reference_out_opt =
      app.add_option("--reference-out", reference_out,
                     "compute only the in-process run (no bus) and write its cases to this JSON file, for --expect");
  app.add_option(
         "--expect", expect,
         "compare the bus run with the in-process cases in this file (from --reference-out) instead of computing them")
      ->check(CLI::ExistingFile)
      ->excludes(reference_out_opt)
      ->excludes(no_compare_flag);
  app.add_flag("--reset", reset, "send a Reset first (clears a latched fault)");
  app.add_flag("--quiet-cases", quiet_cases, "no line per case");
  app.add_option("--fault", faults,
                 "lockstep: inject KIND@STEP[+COUNT] in every episode, e.g. drop@10+3 (kinds as dsarl fil --fault)");
  app.add_flag("--realtime", realtime, "real-time mode: one snapshot per period, the last valid command drives");
  app.add_option("--periods", periods, "real-time mode: periods to run")
      ->check(CLI::Range(1, 10000000))
      ->capture_default_str();
  app.add_option("--period-ms", period_ms, "real-time mode: period (default: the world's time step)")
      ->check(CLI::Range(1.0, 10000.0));
  tools::add_process_kernel_options(app, kernel_options);
  if (const int code = tools::parse_command_line(app, argc, argv, "dsarl-plant"); code >= 0) return code;

  tools::stop_on_sigint_and_sigterm();
  const std::atomic<bool>& stop = tools::stop_requested();

  try {
    const sim::Phase ph = tools::parse_phase(phase);
    tools::validate_case_range(ph, first, count);
    const sim::WorldConfig config = tools::default_world(kernel_options.policy);
    tools::resolve_kernel_options(kernel_options);  // a built-in kernel must be this file's
    const bool reference_file = !reference_out.empty() || !expect.empty();
    if (reference_file && (realtime || !faults.empty())) {
      throw std::invalid_argument(
          "--reference-out/--expect: the in-process comparison is of fault-free lockstep runs (drop --realtime and "
          "--fault)");
    }
    if (!faults.empty()) no_compare = true;
    tools::EvalOptions eo;
    eo.policy = kernel_options.policy;
    eo.phase = ph;
    eo.first = first;
    eo.count = count;
    eo.progress = false;

    // The in-process run: the same kernel deciding on the frames' quantization.
    tools::ProcessKernel kernel;
    auto in_process_options = [&]() {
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
      return io;
    };
    // What makes two in-process runs the same, wherever the weights file
    // lies (read only when a reference file is written or checked).
    const nlohmann::json kernel_identity =
        reference_file ? nlohmann::json{{"weights_fingerprint",
                                         codegen::fingerprint_of(model::read_weights_file(kernel_options.policy))},
                                        {"kernel", kernel_options.kernel},
                                        {"engine", kernel_options.engine},
                                        {"calibration_episodes", kernel_options.calibration_episodes},
                                        {"max_humans", kernel_options.max_humans}}
                       : nlohmann::json();
    if (!reference_out.empty()) {
      const tools::EvalReport r = tools::run_eval(config, in_process_options());
      nlohmann::json j = tools::to_json(r);
      j["plant_kernel"] = kernel_identity;
      tools::write_text_file(reference_out, j.dump(1) + "\n");
      std::printf("%s\n%s\nwrote %s (%zu cases, %.1f s wall)\n", tools::table_header().c_str(),
                  tools::table_row("in-process (frame quantization)", r.summary).c_str(), reference_out.c_str(),
                  r.records.size(), r.wall_seconds);
      return 0;
    }
    std::vector<sim::EpisodeRecord> expected;
    if (!expect.empty()) {
      std::ifstream in(expect);
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(in);
        expected = tools::records_from_json(j);
      } catch (const std::exception& e) {
        throw std::invalid_argument("--expect " + expect + ": " + e.what());
      }
      const bool same_run = j.value("plant_kernel", nlohmann::json()) == kernel_identity &&
                            j.value("phase", "") == sim::to_string(ph) &&
                            j.value("first", -1L) == static_cast<long>(first) &&
                            j.value("count", -1L) == static_cast<long>(count) && expected.size() == count;
      if (!same_run) {
        throw std::invalid_argument("--expect " + expect + ": it holds " + j.value("phase", "?") + " cases " +
                                    std::to_string(j.value("first", -1L)) + " (+" + std::to_string(expected.size()) +
                                    ") of " + j.value("plant_kernel", nlohmann::json()).dump() + "; this run is " +
                                    sim::to_string(ph) + " cases " + std::to_string(first) + " (+" +
                                    std::to_string(count) + ") of " + kernel_identity.dump() +
                                    " (rerun --reference-out with the same options)");
      }
    }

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
    if (!faults.empty() && realtime)
      throw std::invalid_argument("--fault: fault injection runs in lockstep mode only (drop --realtime)");
    auto plant = std::make_shared<sim::BusPlantPolicy>("plant", *bus, po);
    if (wait_firmware_s > 0 && !plant->wait_for_firmware(wait_firmware_s)) {
      std::fprintf(
          stderr,
          "dsarl-plant: no status frame from node %d on %s within %.0f s (is dsarl-firmware --node %d running?)\n",
          node, bus_spec.c_str(), wait_firmware_s, node);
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
      std::printf(
          "plant node %d real-time: %d periods of %.0f ms, %d episodes finished, %llu snapshots sent, %llu commands "
          "received, %llu answering their snapshot, %llu bad, %llu send failures\n",
          node, r.periods, ro.period_s * 1e3, r.episodes_finished,
          static_cast<unsigned long long>(r.stats.snapshots_sent), static_cast<unsigned long long>(r.commands_received),
          static_cast<unsigned long long>(r.stats.answers), static_cast<unsigned long long>(r.stats.bad_commands),
          static_cast<unsigned long long>(r.stats.send_failures));
      return stop.load() ? 130 : 0;
    }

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
    const bool compute_reference = !no_compare && expect.empty();
    if (compute_reference) {
      reference =
          std::async(std::launch::async, [config, io = in_process_options()] { return tools::run_eval(config, io); });
    }
    const tools::EvalReport over_bus = tools::run_eval(config, eo);
    const sim::BusPlantStats& s = plant->stats();
    if (!quiet_cases) {
      for (const sim::EpisodeRecord& rec : over_bus.records) {
        std::printf("case %u: %s, %d steps, %.2f s\n", rec.index, sim::to_string(rec.outcome), rec.steps, rec.time);
      }
    }
    std::printf("%s\n%s\n", tools::table_header().c_str(),
                tools::table_row("over the bus (" + bus_spec + ")", over_bus.summary).c_str());
    std::printf(
        "plant node %d: %.1f s wall for %zu cases over the bus; %llu snapshots sent, %llu answered, %llu unanswered, "
        "%llu other commands, %llu bad, %llu send failures, %llu faulted steps, %llu fault stops, %llu policy commands "
        "on faulted steps; "
        "firmware status: state %d faults 0x%02x rejected %u\n",
        node, over_bus.wall_seconds, over_bus.records.size(), static_cast<unsigned long long>(s.snapshots_sent),
        static_cast<unsigned long long>(s.answers), static_cast<unsigned long long>(s.unanswered),
        static_cast<unsigned long long>(s.other_commands), static_cast<unsigned long long>(s.bad_commands),
        static_cast<unsigned long long>(s.send_failures), static_cast<unsigned long long>(s.faulted_steps),
        static_cast<unsigned long long>(s.fault_stops), static_cast<unsigned long long>(s.faulted_policy_commands),
        static_cast<int>(s.last_status.state), s.last_status.faults, s.last_status.rejected_snapshots);
    int rc = s.unanswered == 0 && s.send_failures == 0 && s.faulted_policy_commands == 0 ? 0 : 1;
    if (!no_compare) {
      if (compute_reference) expected = reference.get().records;
      std::size_t same = 0;
      std::printf("%s\n",
                  tools::table_row(expect.empty() ? "in-process (frame quantization)" : "in-process, from " + expect,
                                   sim::summarize(expected, config))
                      .c_str());
      std::printf("differ:");
      for (std::size_t i = 0; i < over_bus.records.size(); ++i) {
        if (i < expected.size() && tools::same_episode(over_bus.records[i], expected[i])) {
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
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dsarl-plant: %s\n", e.what());
    return tools::is_usage_error(e) ? tools::kExitUsage : 1;
  }
}
