#include "dsarl/evaluation/fil.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>

namespace dsarl::tools {

namespace {

std::uint64_t steady_now_us(void* /*context*/) {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
          .count());
}

void add(can::RejectCounters& a, const can::RejectCounters& b) {
  a.crc = static_cast<std::uint8_t>(a.crc + b.crc);
  a.sequence = static_cast<std::uint8_t>(a.sequence + b.sequence);
  a.incomplete = static_cast<std::uint8_t>(a.incomplete + b.incomplete);
  a.stale = static_cast<std::uint8_t>(a.stale + b.stale);
  a.range = static_cast<std::uint8_t>(a.range + b.range);
  a.malformed = static_cast<std::uint8_t>(a.malformed + b.malformed);
  a.overrun = static_cast<std::uint8_t>(a.overrun + b.overrun);
  a.truncated_tracks = static_cast<std::uint8_t>(a.truncated_tracks + b.truncated_tracks);
}

}  // namespace

Spread spread_of(std::vector<double> v) {
  Spread s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
  };
  s.median = at(0.5);
  s.p99 = at(0.99);
  s.max = v.back();
  return s;
}

fw::MicrosecondClock host_clock() { return {&steady_now_us, nullptr}; }

std::string reject_reasons_text(const can::RejectCounters& r) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "crc %u, sequence %u, incomplete %u, stale %u, range %u, malformed %u", r.crc,
                r.sequence, r.incomplete, r.stale, r.range, r.malformed);
  return buf;
}

bool same_episode(const sim::EpisodeRecord& a, const sim::EpisodeRecord& b) {
  return a.index == b.index && a.outcome == b.outcome && a.steps == b.steps && a.time == b.time &&
         a.reward == b.reward && a.reward_crowdnav == b.reward_crowdnav && a.reward_paper == b.reward_paper &&
         a.danger_steps == b.danger_steps && a.min_separation == b.min_separation;
}

FilReport run_fil(const sim::WorldConfig& config, const FilRunOptions& options, fw::DecisionKernel kernel) {
  if (options.fil.firmware.node > can::kMaxNode) {
    throw std::invalid_argument("--node: " + std::to_string(options.fil.firmware.node) +
                                " is beyond the protocol's 0.." + std::to_string(can::kMaxNode));
  }
  if (options.fil.period_s != config.time_step) {
    throw std::invalid_argument("the firmware period must equal the world's time step (" +
                                std::to_string(config.time_step) + " s)");
  }
  FilReport report;
  const std::string label = options.eval.policy;

  // Episode summaries of the firmware are kept per episode (the core is
  // rebuilt for each), so a policy wrapper collects them after each one.
  sim::FilOptions fil_options = options.fil;
  const fw::MicrosecondClock clock = options.clock.now_us ? options.clock : host_clock();
  auto fil_policy = std::make_shared<sim::FirmwareInTheLoopPolicy>(label + " [firmware]", kernel, clock, fil_options);
  struct Collecting final : sim::RobotPolicy {
    std::shared_ptr<sim::FirmwareInTheLoopPolicy> inner;
    FilReport* report = nullptr;
    bool started = false;
    std::string name() const override { return inner->name(); }
    void flush() {
      if (!started) return;
      add(report->rejects, inner->firmware().rejects());
      const fw::FirmwareCounters& c = inner->firmware().counters();
      fw::FirmwareCounters& t = report->firmware;
      t.snapshots_accepted += c.snapshots_accepted;
      t.commands_sent += c.commands_sent;
      t.safe_stop_commands += c.safe_stop_commands;
      t.missed_periods += c.missed_periods;
      t.deadline_misses += c.deadline_misses;
      t.rejected += c.rejected;
      t.truncated_tracks += c.truncated_tracks;
      t.error_frames += c.error_frames;
      t.resets += c.resets;
    }
    void begin_episode(sim::CrowdWorld& w) override {
      flush();
      inner->begin_episode(w);
      started = true;
    }
    sim::Vec2d act(sim::CrowdWorld& w) override { return inner->act(w); }
  };
  auto collecting = std::make_shared<Collecting>();
  collecting->inner = fil_policy;
  collecting->report = &report;

  EvalOptions fil_eval = options.eval;
  fil_eval.policy_factory = [collecting]() -> std::unique_ptr<sim::RobotPolicy> {
    struct Ref final : sim::RobotPolicy {
      std::shared_ptr<Collecting> c;
      std::string name() const override { return c->name(); }
      void begin_episode(sim::CrowdWorld& w) override { c->begin_episode(w); }
      sim::Vec2d act(sim::CrowdWorld& w) override { return c->act(w); }
    };
    auto r = std::make_unique<Ref>();
    r->c = collecting;
    return r;
  };
  report.fil = run_eval(config, fil_eval);
  collecting->flush();
  report.stats = fil_policy->stats();
  const Spread decision = spread_of(report.stats.decision_us);
  report.decision_us_median = decision.median;
  report.decision_us_p99 = decision.p99;
  report.decision_us_max = decision.max;

  if (options.compare) {
    EvalOptions in_eval = options.eval;
    const fw::DecisionKernel reference = options.reference.decide ? options.reference : kernel;
    in_eval.policy_factory = [reference, label]() -> std::unique_ptr<sim::RobotPolicy> {
      return std::make_unique<sim::BusQuantizedPolicy>(label + " [in-process]", reference);
    };
    report.in_process = run_eval(config, in_eval);
    for (std::size_t i = 0; i < report.fil.records.size(); ++i) {
      if (i >= report.in_process.records.size() || !same_episode(report.fil.records[i], report.in_process.records[i])) {
        report.mismatched_cases.push_back(report.fil.records[i].index);
      }
    }
  }
  return report;
}

}  // namespace dsarl::tools
