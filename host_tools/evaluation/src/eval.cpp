#include "dsarl/evaluation/eval.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "dsarl/evaluation/progress.hpp"
#include "dsarl/model/env_config.hpp"
#include "dsarl/model/value_policy.hpp"

namespace dsarl::tools {

namespace {
bool is_weights_path(const std::string& name) {
  return name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0;
}
}  // namespace

std::unique_ptr<sim::RobotPolicy> make_policy(const std::string& name, const std::string& lookahead) {
  if (name == "orca") {
    if (!lookahead.empty()) throw std::invalid_argument("--lookahead: only learned policies look ahead");
    return std::make_unique<sim::OrcaRobotPolicy>(0.0);
  }
  if (is_weights_path(name)) {
    const model::Model m = model::load_model(name);  // ModelError names the file and field
    auto policy = std::make_unique<model::ValuePolicy>(m, std::make_shared<model::FloatValueFunction>(m));
    if (!lookahead.empty()) policy->set_lookahead(model::parse_lookahead(lookahead, "--lookahead"));
    return policy;
  }
  throw std::invalid_argument("--policy: unknown policy '" + name +
                              "' (allowed: orca, or a weights file such as weights/dsarl_invisible.json)");
}

sim::WorldConfig default_world(const std::string& policy) {
  if (is_weights_path(policy)) return model::load_model(policy).env;
  return sim::WorldConfig{};
}

sim::Phase parse_phase(const std::string& name) {
  if (name == "test") return sim::Phase::kTest;
  if (name == "val") return sim::Phase::kVal;
  if (name == "train") return sim::Phase::kTrain;
  throw std::invalid_argument("--phase: unknown phase '" + name + "' (allowed: test, val, train)");
}

void validate_case_range(sim::Phase phase, std::uint32_t first, std::uint32_t count) {
  const std::uint64_t n = sim::case_count(phase);
  if (count == 0) throw std::invalid_argument("--cases: must be at least 1");
  if (first >= n) {
    throw std::invalid_argument("--first: " + std::to_string(first) + " is past the last " + sim::to_string(phase) +
                                " case (allowed: 0.." + std::to_string(n - 1) + ")");
  }
  if (static_cast<std::uint64_t>(first) + count > n) {
    throw std::invalid_argument("--cases: " + std::to_string(first) + " + " + std::to_string(count) + " exceeds the " +
                                std::to_string(n) + " " + sim::to_string(phase) + " cases");
  }
}

EvalReport run_eval(const sim::WorldConfig& config, const EvalOptions& options) {
  validate_case_range(options.phase, options.first, options.count);
  auto policy = options.policy_factory ? options.policy_factory() : make_policy(options.policy, options.lookahead);
  sim::CrowdWorld world(config);
  EvalReport report;
  report.policy = policy->name();
  report.config = config;
  report.options = options;
  ProgressLine progress("eval " + report.policy, options.count, options.progress);
  unsigned successes = 0;
  const auto start = std::chrono::steady_clock::now();
  sim::EpisodeOptions eo;
  eo.gamma = options.gamma;
  report.records =
      sim::run_cases(world, *policy, options.phase, options.first, options.count, eo,
                     [&](const sim::EpisodeRecord& r, std::uint32_t done, std::uint32_t) {
                       if (r.outcome == sim::EpisodeOutcome::kSuccess) ++successes;
                       char extra[64];
                       std::snprintf(extra, sizeof extra, "success %.3f", static_cast<double>(successes) / done);
                       progress.update(done, extra);
                     });
  progress.finish();
  report.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  report.summary = sim::summarize(report.records, config);
  return report;
}

namespace {
// JSON has no infinity: a run without humans reports null separations.
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
}  // namespace

nlohmann::json to_json(const EvalReport& r) {
  using nlohmann::json;
  json cases = json::array();
  for (const sim::EpisodeRecord& e : r.records) {
    cases.push_back({{"index", e.index},
                     {"seed", e.seed},
                     {"outcome", sim::to_string(e.outcome)},
                     {"time", e.time},
                     {"reward", e.reward},
                     {"reward_crowdnav", e.reward_crowdnav},
                     {"reward_paper", e.reward_paper},
                     {"steps", e.steps},
                     {"danger_steps", e.danger_steps},
                     {"min_separation", finite_or_null(e.min_separation)}});
  }
  const sim::RunSummary& s = r.summary;
  return json{{"policy", r.policy},
              {"policy_source", r.options.policy},
              {"lookahead", r.options.lookahead.empty() ? "model default" : r.options.lookahead},
              {"setting", r.config.robot_visible ? "visible" : "invisible"},
              {"reward_function", model::to_string(r.config.reward.kind)},
              {"phase", sim::to_string(r.options.phase)},
              {"first", r.options.first},
              {"count", r.options.count},
              {"gamma", r.options.gamma},
              {"config", model::world_config_to_json(r.config)},
              {"wall_seconds", r.wall_seconds},
              {"summary",
               {{"success", s.success},
                {"collision", s.collision},
                {"timeout", s.timeout},
                {"nav_time", s.nav_time},
                {"reward", s.reward},
                {"reward_crowdnav", s.reward_crowdnav},
                {"reward_paper", s.reward_paper},
                {"discomfort_frequency", s.discomfort_frequency},
                {"mean_danger_distance", s.mean_danger_dist},
                {"min_separation", finite_or_null(s.min_separation)}}},
              {"cases", cases}};
}

std::vector<sim::EpisodeRecord> records_from_json(const nlohmann::json& report) {
  using nlohmann::json;
  if (!report.is_object() || !report.contains("cases") || !report.at("cases").is_array()) {
    throw std::invalid_argument("not an evaluation report: no \"cases\" array");
  }
  std::vector<sim::EpisodeRecord> records;
  for (const json& c : report.at("cases")) {
    const std::string where = "case " + std::to_string(records.size());
    auto number = [&](const char* key) -> const json& {
      if (!c.is_object() || !c.contains(key) || !c.at(key).is_number())
        throw std::invalid_argument(where + ": \"" + key + "\" must be a number");
      return c.at(key);
    };
    sim::EpisodeRecord r;
    r.index = number("index").get<std::uint32_t>();
    r.seed = number("seed").get<std::uint32_t>();
    const std::string outcome = c.value("outcome", std::string());
    bool known = false;
    for (sim::EpisodeOutcome o :
         {sim::EpisodeOutcome::kSuccess, sim::EpisodeOutcome::kCollision, sim::EpisodeOutcome::kTimeout}) {
      if (outcome == sim::to_string(o)) {
        r.outcome = o;
        known = true;
      }
    }
    if (!known) throw std::invalid_argument(where + ": \"outcome\" must be success, collision or timeout");
    r.time = number("time").get<double>();
    r.reward = number("reward").get<double>();
    r.reward_crowdnav = number("reward_crowdnav").get<double>();
    r.reward_paper = number("reward_paper").get<double>();
    r.steps = number("steps").get<int>();
    r.danger_steps = number("danger_steps").get<int>();
    const json& sep = c.contains("min_separation") ? c.at("min_separation") : json();
    r.min_separation = sep.is_null() ? std::numeric_limits<double>::infinity() : number("min_separation").get<double>();
    records.push_back(r);
  }
  return records;
}

std::string table_header() {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%-12s %8s %10s %9s %8s %8s %11s", "Method", "Success", "Collision", "Time (s)",
                "Reward", "Timeout", "Discomfort");
  return buf;
}

std::string table_row(const std::string& method, const sim::RunSummary& s) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%-12s %8.3f %10.3f %9.2f %8.4f %8.3f %11.4f", method.c_str(), s.success, s.collision,
                s.nav_time, s.reward, s.timeout, s.discomfort_frequency);
  return buf;
}

}  // namespace dsarl::tools
