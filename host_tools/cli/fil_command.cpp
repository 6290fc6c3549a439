#include "fil_command.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsarl/bus/candump_log.hpp"
#include "dsarl/codegen/compare.hpp"
#include "dsarl/codegen/emit.hpp"
#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/evaluation/fil.hpp"
#include "dsarl/evaluation/text_file.hpp"
#include "dsarl/evaluation/trajectory_figure.hpp"
#include "dsarl/model/model.hpp"
#include "dsarl/plant/realtime_loop.hpp"

namespace dsarl::tools {

struct FilCommand {
  CLI::App* app = nullptr;
  std::string policy;
  std::string engine = "q16";
  std::string phase = "test";
  std::uint32_t first = 0;
  std::uint32_t count = 500;
  int node = 0;
  bool fd = false;
  bool no_compare = false;
  bool quiet = false;
  int max_humans = 10;
  codegen::CalibrationOptions calibration;
  std::vector<std::string> faults;
  std::string json;
  std::string log;
  std::string figure;
  bool realtime = false;
  int periods = 1000;
  double period_ms = 0.0;
  std::uint32_t budget_us = 250000;
  std::uint32_t max_age_ms = 150;
  std::uint32_t safe_stop_periods = 2;
  bool has_built_in = false;
  BuiltInKernel built_in{};
};

namespace {

void decide_with_engine(void* context, const q::Observation& o, q::Decision& d) {
  static_cast<codegen::DecisionEngine*>(context)->decide(o, d);
}

void decide_built_in(void* context, const q::Observation& o, q::Decision& d) {
  static_cast<const BuiltInKernel*>(context)->decide(o, d);
}

nlohmann::json rejects_json(const can::RejectCounters& r) {
  return {{"crc", r.crc},
          {"sequence", r.sequence},
          {"incomplete", r.incomplete},
          {"stale", r.stale},
          {"range", r.range},
          {"malformed", r.malformed},
          {"overrun", r.overrun},
          {"truncated_tracks", r.truncated_tracks}};
}

}  // namespace

static int run_realtime_command(const FilCommand& c, const FilRunOptions& o, const sim::WorldConfig& config,
                                fw::DecisionKernel kernel) {
  if (!c.faults.empty()) {
    throw std::invalid_argument("--fault: fault injection runs in lockstep mode only (drop --realtime)");
  }
  sim::RealtimeOptions ro;
  ro.firmware = o.fil.firmware;
  ro.period_s = c.period_ms > 0 ? c.period_ms / 1000.0 : config.time_step;
  ro.firmware_offset_s = ro.period_s / 2;
  ro.periods = c.periods;
  ro.fd = c.fd;
  ro.phase = o.eval.phase;
  ro.first_case = c.first;
  std::unique_ptr<sim::CandumpLogWriter> log;
  if (!c.log.empty()) {
    log = std::make_unique<sim::CandumpLogWriter>(c.log);
    auto* writer = log.get();
    ro.tap = [writer](double t, const can::Frame& frame) { writer->write(t, frame); };
  }
  if (!c.quiet) {
    std::fprintf(stderr, "[fil realtime] %d periods of %.0f ms: %.0f s\n", ro.periods, ro.period_s * 1e3,
                 ro.periods * ro.period_s);
  }
  const sim::RealtimeReport r = sim::run_realtime(config, ro, kernel, host_clock());
  const Spread lat = spread_of(r.commit_to_command_us), pl = spread_of(r.plant_lateness_us),
               fl = spread_of(r.firmware_lateness_us), dec = spread_of(r.decision_us);
  std::printf("%s [%s, real-time, %s frames, node %d]: %d periods of %.0f ms, %d episodes finished\n", c.policy.c_str(),
              c.engine.c_str(), c.fd ? "CAN FD" : "classic CAN", c.node, r.periods, ro.period_s * 1e3,
              r.episodes_finished);
  std::printf(
      "snapshots sent %llu, commands received %llu, answered %zu; firmware: %u missed periods, %u deadline misses, %u "
      "rejected\n",
      static_cast<unsigned long long>(r.snapshots_sent), static_cast<unsigned long long>(r.commands_received),
      r.commit_to_command_us.size(), r.firmware.missed_periods, r.firmware.deadline_misses, r.firmware.rejected);
  std::printf("| figure (us) | median | p99 | max |\n|---|---|---|---|\n");
  std::printf("| snapshot commit -> command sent | %.0f | %.0f | %.0f |\n", lat.median, lat.p99, lat.max);
  std::printf("| decision (firmware-measured) | %.0f | %.0f | %.0f |\n", dec.median, dec.p99, dec.max);
  std::printf("| plant wake-up lateness (period jitter) | %.0f | %.0f | %.0f |\n", pl.median, pl.p99, pl.max);
  std::printf("| firmware wake-up lateness (period jitter) | %.0f | %.0f | %.0f |\n", fl.median, fl.p99, fl.max);
  if (log) {
    log->flush();
    std::printf("wrote %s (%llu frames)\n", c.log.c_str(), static_cast<unsigned long long>(log->frames_written()));
  }
  if (!c.json.empty()) {
    nlohmann::json j;
    j["policy"] = c.policy;
    j["engine"] = c.engine;
    j["periods"] = r.periods;
    j["period_ms"] = ro.period_s * 1e3;
    j["commit_to_command_us"] = {
        {"median", lat.median}, {"p99", lat.p99}, {"max", lat.max}, {"samples", r.commit_to_command_us.size()}};
    j["decision_us"] = {{"median", dec.median}, {"p99", dec.p99}, {"max", dec.max}};
    j["plant_lateness_us"] = {{"median", pl.median}, {"p99", pl.p99}, {"max", pl.max}};
    j["firmware_lateness_us"] = {{"median", fl.median}, {"p99", fl.p99}, {"max", fl.max}};
    tools::write_text_file(c.json, j.dump(2) + "\n");
    std::printf("wrote %s\n", c.json.c_str());
  }
  return 0;
}

namespace {

// Every option but the kernel's own (--engine, --max-humans, --calibration-episodes).
void add_run_options(CLI::App* f, FilCommand* c) {
  c->app = f;
  f->add_option("--phase", c->phase, "case set: test, val or train")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  f->add_option("--first", c->first, "index of the first case")->capture_default_str();
  f->add_option("--cases", c->count, "number of cases")->check(CLI::Range(1u, 1000000u))->capture_default_str();
  f->add_option("--node", c->node, "firmware node ID in the CAN IDs (0..15)")
      ->check(CLI::Range(0, 15))
      ->capture_default_str();
  f->add_flag("--fd", c->fd, "CAN FD framing of snapshots (robot in one 24-byte frame, 8 humans per frame)");
  f->add_option(
      "--fault", c->faults,
      "inject KIND@STEP[+COUNT] in every episode (drop, drop-frame, delay, duplicate, reorder, corrupt, stale, "
      "flood, bus-off, reset); repeatable");
  f->add_option("--decision-budget-us", c->budget_us,
                "firmware: a decision slower than this is answered with a safe stop (measured in host wall time, so "
                "the default is the whole 250 ms period: a loaded host must not change lockstep outcomes)")
      ->check(CLI::Range(1u, 250000u))
      ->capture_default_str();
  f->add_option("--max-age-ms", c->max_age_ms, "firmware: snapshots older than this are stale")
      ->check(CLI::Range(1u, 10000u))
      ->capture_default_str();
  f->add_option("--safe-stop-after", c->safe_stop_periods, "firmware: missed periods before safe-stop")
      ->check(CLI::Range(1u, 100u))
      ->capture_default_str();
  f->add_flag("--no-compare", c->no_compare, "skip the in-process run");
  f->add_option("--log", c->log,
                "write every frame on the bus to this file, candump -L format (interface vcan0, virtual time)");
  f->add_flag("--realtime", c->realtime,
              "real-time mode instead of lockstep: plant and firmware threads on absolute CLOCK_MONOTONIC deadlines; "
              "reports commit-to-command latency and period jitter");
  f->add_option("--periods", c->periods, "real-time mode: control periods to run")
      ->check(CLI::Range(1, 10000000))
      ->capture_default_str();
  f->add_option("--period-ms", c->period_ms, "real-time mode: control period (default: the world's time step)")
      ->check(CLI::Range(1.0, 10000.0));
  f->add_option("--figure", c->figure, "draw the first case, driven over the bus, to this SVG file");
  f->add_option("--json", c->json, "write summaries, mismatches and bus figures to this JSON file");
  f->add_flag("--quiet", c->quiet, "no progress line");
}

}  // namespace

std::shared_ptr<FilCommand> add_fil_command(CLI::App& app) {
  auto c = std::make_shared<FilCommand>();
  CLI::App* f = app.add_subcommand(
      "fil",
      "firmware in the loop: the firmware core and the plant over the in-process CAN bus (lockstep), compared "
      "case by case with the in-process evaluation of the same kernel at the frames' quantization");
  f->add_option("--policy", c->policy, "weights file (weights/NAME.json, SARL or DSARL)")->required();
  f->add_option("--engine", c->engine, "fixed-point kernel, quantized in memory exactly as `dsarl codegen` does")
      ->check(CLI::IsMember({"q16", "q8w16"}))
      ->capture_default_str();
  f->add_option("--max-humans", c->max_humans, "humans the kernel values (nearest first)")
      ->check(CLI::Range(1, q::kObservationCapacity))
      ->capture_default_str();
  f->add_option("--calibration-episodes", c->calibration.episodes, "training episodes to calibrate on")
      ->check(CLI::Range(1u, 10000u))
      ->capture_default_str();
  add_run_options(f, c.get());
  return c;
}

std::shared_ptr<FilCommand> add_fil_options(CLI::App& app, const BuiltInKernel& kernel) {
  auto c = std::make_shared<FilCommand>();
  c->has_built_in = true;
  c->built_in = kernel;
  c->engine = kernel.precision;
  c->max_humans = kernel.max_humans;
  c->calibration.episodes = kernel.calibration_episodes;
  app.add_option("--policy", c->policy,
                 std::string("the weights file the built-in kernel was generated from (fingerprint ") +
                     kernel.fingerprint + "); the in-process reference quantizes it in memory")
      ->required();
  add_run_options(&app, c.get());
  return c;
}

int run_fil_command(const FilCommand& c) {
  FilRunOptions o;
  o.eval.policy = c.policy;
  o.eval.phase = parse_phase(c.phase);
  o.eval.first = c.first;
  o.eval.count = c.count;
  o.eval.progress = !c.quiet;
  validate_case_range(o.eval.phase, c.first, c.count);
  o.fil.firmware.node = static_cast<std::uint8_t>(c.node);
  o.fil.firmware.decision_budget_us = c.budget_us;
  o.fil.firmware.max_snapshot_age_ms = c.max_age_ms;
  o.fil.firmware.safe_stop_after_missed_periods = c.safe_stop_periods;
  o.fil.fd = c.fd;
  for (const std::string& s : c.faults) o.fil.faults.push_back(sim::parse_fault_window(s));
  o.compare = !c.no_compare;

  const std::string bytes = model::read_weights_file(c.policy);  // one read: the model and its fingerprint
  const model::Model m = model::parse_model(bytes, c.policy);
  const sim::WorldConfig& config = m.env;
  o.fil.period_s = config.time_step;
  if (c.has_built_in) require_generated_from(c.built_in, c.policy, bytes);
  // The in-memory tables: the kernel itself, or with a built-in kernel the
  // in-process reference, which only a lockstep comparison needs.
  const bool need_in_memory = !c.has_built_in || (o.compare && !c.realtime);
  std::unique_ptr<codegen::DecisionEngine> engine;
  if (need_in_memory) {
    auto tables = codegen::quantize_in_memory(m, codegen::parse_precision(c.engine), c.calibration, c.max_humans);
    engine = codegen::make_engine(tables, codegen::EngineKind::kHoisted);
    o.reference = {&decide_with_engine, engine.get()};
  }
  const fw::DecisionKernel kernel =
      c.has_built_in ? fw::DecisionKernel{&decide_built_in, const_cast<BuiltInKernel*>(&c.built_in)} : o.reference;
  if (c.has_built_in) {
    std::printf("firmware kernel: dsarl_generated::%s (%s, generated from fingerprint %s, compiled into this program)",
                c.built_in.name, c.built_in.precision, c.built_in.fingerprint);
    if (need_in_memory) std::printf("; in-process reference: %s quantized in memory", c.policy.c_str());
    std::printf("\n");
  }

  if (c.realtime) return run_realtime_command(c, o, config, kernel);
  std::unique_ptr<sim::CandumpLogWriter> log;
  if (!c.log.empty()) {
    log = std::make_unique<sim::CandumpLogWriter>(c.log);
    auto* writer = log.get();
    o.fil.tap = [writer](double t, const can::Frame& frame) { writer->write(t, frame); };
  }
  FilReport r = run_fil(config, o, kernel);
  std::printf("%s [%s, firmware in the loop, %s frames, node %d]: %s cases %u..%u (%u), %.2f s wall\n",
              c.policy.c_str(), c.engine.c_str(), c.fd ? "CAN FD" : "classic CAN", c.node, sim::to_string(o.eval.phase),
              c.first, c.first + c.count - 1, c.count, r.fil.wall_seconds);
  std::printf("%s\n%s\n", table_header().c_str(), table_row("firmware in the loop", r.fil.summary).c_str());
  if (o.compare) {
    std::printf("%s\n", table_row("in-process (frame quantization)", r.in_process.summary).c_str());
    std::printf("case by case: %zu of %zu identical", r.fil.records.size() - r.mismatched_cases.size(),
                r.fil.records.size());
    if (!r.mismatched_cases.empty()) {
      std::printf("; differ:");
      for (std::size_t i = 0; i < r.mismatched_cases.size() && i < 20; ++i) std::printf(" %u", r.mismatched_cases[i]);
    }
    std::printf("\n");
  }
  const fw::FirmwareCounters& f = r.firmware;
  std::printf(
      "bus: %llu frames, %llu snapshots sent, %llu commands received (%llu bad), %llu steps without a command\n",
      static_cast<unsigned long long>(r.stats.frames_on_bus), static_cast<unsigned long long>(r.stats.snapshots_sent),
      static_cast<unsigned long long>(r.stats.commands_received), static_cast<unsigned long long>(r.stats.bad_commands),
      static_cast<unsigned long long>(r.stats.steps_without_command));
  std::printf(
      "firmware: %u snapshots answered, %u rejected (%s), %u safe/idle commands, %u missed periods, %u deadline "
      "misses, "
      "%u error frames\n",
      f.snapshots_accepted, f.rejected, reject_reasons_text(r.rejects).c_str(), f.safe_stop_commands, f.missed_periods,
      f.deadline_misses, f.error_frames);
  std::printf(
      "decision time (host wall clock, measured by the firmware core): median %.0f us, p99 %.0f us, max %.0f us over "
      "%zu decisions\n",
      r.decision_us_median, r.decision_us_p99, r.decision_us_max, r.stats.decision_us.size());
  if (log) {
    log->flush();
    std::printf("wrote %s (%llu frames)\n", c.log.c_str(), static_cast<unsigned long long>(log->frames_written()));
  }
  if (!c.figure.empty()) {
    sim::FilOptions fo = o.fil;
    fo.tap = nullptr;
    sim::FirmwareInTheLoopPolicy policy("DSARL firmware", kernel, host_clock(), fo);
    sim::CrowdWorld world(config);
    std::vector<sim::TrajectoryFrame> frames;
    sim::EpisodeOptions eo;
    eo.trajectory = &frames;
    const sim::EpisodeRecord rec = sim::run_episode(world, policy, o.eval.phase, c.first, eo);
    FigureOptions fig;
    char title[200];
    std::snprintf(title, sizeof title, "%s [%s] over CAN (firmware in the loop), %s case %u: %s at %.2f s",
                  m.arch.kind == model::PolicyKind::kDsarl ? "DSARL" : "SARL", c.engine.c_str(),
                  sim::to_string(o.eval.phase), c.first, sim::to_string(rec.outcome), rec.time);
    fig.title = title;
    write_trajectory_svg(c.figure, frames, fig);
    std::printf("wrote %s\n", c.figure.c_str());
  }
  if (!c.json.empty()) {
    nlohmann::json j;
    j["policy"] = c.policy;
    j["engine"] = c.engine;
    j["cases"] = c.count;
    j["firmware_kernel"] =
        c.has_built_in ? std::string("generated: dsarl_generated::") + c.built_in.name : std::string("in-memory");
    j["fil"] = to_json(r.fil);
    if (o.compare) j["in_process"] = to_json(r.in_process);
    j["mismatched_cases"] = r.mismatched_cases;
    j["rejects"] = rejects_json(r.rejects);
    j["decision_us"] = {{"median", r.decision_us_median}, {"p99", r.decision_us_p99}, {"max", r.decision_us_max}};
    tools::write_text_file(c.json, j.dump(2) + "\n");
    std::printf("wrote %s\n", c.json.c_str());
  }
  return r.mismatched_cases.empty() ? 0 : 1;
}

}  // namespace dsarl::tools
