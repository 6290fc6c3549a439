// Evaluation runs: a policy over a range of cases, the paper's table row, and
// the JSON report. The CLI's `eval` and `sim` are thin layers over this.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "dsarl/world/episode.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::tools {

// Robot policies: "orca", or a weights file (weights/*.json) evaluated with
// the float reference and the model's lookahead mode (or `lookahead` when set:
// "constant_velocity" | "oracle").
std::unique_ptr<sim::RobotPolicy> make_policy(const std::string& name, const std::string& lookahead = "");

// The world a policy is evaluated in by default: CrowdNav's for "orca", the
// model's training world for a weights file.
sim::WorldConfig default_world(const std::string& policy);

sim::Phase parse_phase(const std::string& name);

struct EvalOptions {
  std::string policy = "orca";
  std::string lookahead;  // empty: the model's own
  sim::Phase phase = sim::Phase::kTest;
  std::uint32_t first = 0;
  std::uint32_t count = 500;
  double gamma = 0.9;
  bool progress = true;
  // When set, builds the policy instead of make_policy(policy, lookahead)
  // (e.g. a fixed-point engine from codegen/, which this library does not link).
  std::function<std::unique_ptr<sim::RobotPolicy>()> policy_factory;
};

// Throws std::invalid_argument naming the option when first/count leave the phase's cases.
void validate_case_range(sim::Phase phase, std::uint32_t first, std::uint32_t count);

struct EvalReport {
  std::string policy;
  sim::WorldConfig config;
  EvalOptions options;
  std::vector<sim::EpisodeRecord> records;
  sim::RunSummary summary;
  double wall_seconds = 0.0;
};

EvalReport run_eval(const sim::WorldConfig& config, const EvalOptions& options);

nlohmann::json to_json(const EvalReport& report);

// The cases of a to_json() report, as records again: exact, since JSON
// numbers round-trip doubles (a null separation is infinity, no human).
// Throws std::invalid_argument naming the case and field that is wrong.
std::vector<sim::EpisodeRecord> records_from_json(const nlohmann::json& report);

// The paper's table: header and one row (Success, Collision, Time (s), Reward)
// plus timeout and discomfort frequency.
std::string table_header();
std::string table_row(const std::string& method, const sim::RunSummary& s);

}  // namespace dsarl::tools
