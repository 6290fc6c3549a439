// dsarl compare: the kernels' action agreement and value error against the
// float policy, decision by decision.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsarl/codegen/compare.hpp"
#include "dsarl/codegen/int16_choice.hpp"
#include "dsarl/evaluation/eval.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"
#include "options.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {
namespace {

struct CompareArgs {
  std::string weights, json, phase = "test";
  std::vector<std::string> engines = {"q16", "q8w16"};
  codegen::CompareOptions compare;
  CalibrationArgs calibration_args;
  bool quiet = false;
};

using NamedEngines = std::vector<std::pair<std::string, std::shared_ptr<codegen::DecisionEngine>>>;

// The engines of --engines; q8w16's label names the layers it keeps in int16.
NamedEngines build_engines(const CompareArgs& a, const model::Model& m) {
  const codegen::CompareOptions& cmp = a.compare;
  NamedEngines engines;
  for (const std::string& e : a.engines) {
    if (e == "float32") {
      engines.emplace_back(e, kernel_engine(m, e, cmp.calibration, cmp.max_humans, a.quiet));
      continue;
    }
    const auto tables = quantized_tables(m, e, cmp.calibration, cmp.max_humans, a.quiet);
    std::string label = e;
    const codegen::CalibrationOptions& used = tables->calibration.options;
    if (e == "q8w16") {
      label += " (int16: " + codegen::layer_list(used.int16_layers, ",") +
               (tables->calibration.int16_trials.empty() ? ")" : ", chosen)");
    }
    engines.emplace_back(label, codegen::make_engine(tables, codegen::EngineKind::kHoisted));
  }
  return engines;
}

nlohmann::json agreement_json(const codegen::EngineAgreement& r) {
  nlohmann::json j = {
      {"engine", r.engine},
      {"decisions", r.decisions},
      {"same_action", r.same_action},
      {"agreement", r.agreement()},
      {"max_value_error", r.max_value_error},
      {"mean_value_error", r.mean_value_error},
      {"max_network_error", r.max_network_error},
      {"reward_mismatches", r.reward_mismatches},
      {"actions", r.actions},
      {"status_mismatch", r.status_mismatch},
      {"max_network_error_at", {{"case", r.worst_case}, {"time", r.worst_time}, {"action", r.worst_action}}}};
  if (r.first_mismatch_action >= 0) {
    j["first_reward_mismatch"] = {{"case", r.first_mismatch_case},
                                  {"time", r.first_mismatch_time},
                                  {"action", r.first_mismatch_action},
                                  {"fixed_reward", r.first_mismatch_fixed_reward},
                                  {"float_reward", r.first_mismatch_float_reward}};
  }
  return j;
}

// Where each engine was worst, and its first reward estimate across a threshold.
void print_worst_decisions(const std::vector<codegen::EngineAgreement>& results, sim::Phase phase) {
  for (const auto& r : results) {
    if (r.worst_action >= 0) {
      std::printf(
          "%s: largest error of discount*V at %s case %u, t = %.2f s, action %d (rerun: --first %u --cases 1)\n",
          r.engine.c_str(), sim::to_string(phase), r.worst_case, r.worst_time, r.worst_action, r.worst_case);
    }
    if (r.first_mismatch_action >= 0) {
      std::printf(
          "%s: first reward estimate on the other side of a threshold at %s case %u, t = %.2f s, action %d: "
          "fixed %.5f, float %.5f\n",
          r.engine.c_str(), sim::to_string(phase), r.first_mismatch_case, r.first_mismatch_time,
          r.first_mismatch_action, r.first_mismatch_fixed_reward, r.first_mismatch_float_reward);
    }
  }
}

int run(CompareArgs& a) {
  codegen::CompareOptions& cmp = a.compare;
  const bool q8w16 = std::find(a.engines.begin(), a.engines.end(), "q8w16") != a.engines.end();
  apply_int16_options(a.calibration_args, q8w16, "applies to the q8w16 engine, which --engines leaves out",
                      cmp.calibration);
  cmp.phase = tools::parse_phase(a.phase);
  tools::validate_case_range(cmp.phase, cmp.first, cmp.count);
  const model::Model m = model::load_model(a.weights);
  const NamedEngines engines = build_engines(a, m);
  const auto results = codegen::compare_engines(
      m, engines, cmp, [&](std::uint32_t d, std::uint32_t t) { print_progress("compare", d, t, a.quiet); });
  std::printf("%s: %s cases %u..%u, float policy's decisions (constant-velocity lookahead)\n", a.weights.c_str(),
              sim::to_string(cmp.phase), cmp.first, cmp.first + cmp.count - 1);
  std::printf(
      "| Engine | Decisions | Same action | Max abs value error | Mean abs value error | Max abs error of discount*V | "
      "Reward estimates differing | Not ok |\n|---|---|---|---|---|---|---|---|\n");
  nlohmann::json j = nlohmann::json::array();
  for (const auto& r : results) {
    std::printf("| %s | %lld | %.4f | %.5f | %.6f | %.5f | %lld of %lld | %lld |\n", r.engine.c_str(), r.decisions,
                r.agreement(), r.max_value_error, r.mean_value_error, r.max_network_error, r.reward_mismatches,
                r.actions, r.status_mismatch);
    j.push_back(agreement_json(r));
  }
  print_worst_decisions(results, cmp.phase);
  if (!a.json.empty()) {
    write_json_file(a.json, j);
    std::printf("wrote %s\n", a.json.c_str());
  }
  return 0;
}

}  // namespace

Subcommand add_compare(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand("compare",
                                       "action agreement and value error of the kernels (fixed point, float32) against "
                                       "the float policy, decision by decision");
  auto a = std::make_shared<CompareArgs>();
  codegen::CompareOptions& cmp = a->compare;
  cmd->add_option("--policy", a->weights, "weights file (SARL or DSARL)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--engines", a->engines, "kernels to compare: q16, q8w16 (fixed point), float32 (the float kernel)")
      ->check(CLI::IsMember({"q16", "q8w16", "float32"}))
      ->capture_default_str();
  cmd->add_option("--phase", a->phase, "case set the float policy runs: test, val or train")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  cmd->add_option("--cases", cmp.count, "number of cases")->check(CLI::Range(1u, 1000000u))->capture_default_str();
  cmd->add_option("--first", cmp.first, "index of the first case")->capture_default_str();
  cmd->add_option("--max-humans", cmp.max_humans, "humans the engines value")
      ->check(CLI::Range(1, q::kObservationCapacity))
      ->capture_default_str();
  add_calibration_options(cmd, a->calibration_args, cmp.calibration);
  cmd->add_option("--exploration", cmp.calibration.exploration, "calibration: probability of a random action")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--json", a->json, "write the figures to this JSON file");
  cmd->add_flag("--quiet", a->quiet, "no progress line");
  return {cmd, [a] { return run(*a); }};
}

}  // namespace dsarl::cli
