// dsarl eval: a robot policy over CrowdNav's test cases, the table row.
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/evaluation/eval.hpp"
#include "dsarl/model/env_config.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"
#include "options.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {
namespace {

struct EvalArgs {
  WorldArgs world;
  tools::EvalOptions eval;
  std::string phase = "test";
  std::string json;
  bool quiet = false;
  std::string engine = "float";
  int max_humans = 10;
  codegen::CalibrationOptions calibration;
  CalibrationArgs calibration_args;
};

// Lets a shared engine back a FixedRobotPolicy (which owns its engine).
class SharedEngine final : public codegen::DecisionEngine {
 public:
  explicit SharedEngine(std::shared_ptr<codegen::DecisionEngine> e) : e_(std::move(e)) {}
  void decide(const q::Observation& o, q::Decision& d) override { e_->decide(o, d); }
  const q::Policy* fixed_policy() const override { return e_->fixed_policy(); }
  const float* reward_estimates() const override { return e_->reward_estimates(); }

 private:
  std::shared_ptr<codegen::DecisionEngine> e_;
};

// --engine other than float: every case's policy decides with one kernel engine.
void use_kernel_engine(EvalArgs& a) {
  tools::EvalOptions& eo = a.eval;
  if (eo.policy == "orca") throw std::invalid_argument("--engine: only learned policies have kernels");
  if (!eo.lookahead.empty() && eo.lookahead != "constant_velocity") {
    throw std::invalid_argument("--engine " + a.engine + ": the kernel looks ahead with constant velocity only");
  }
  const model::Model m = model::load_model(eo.policy);
  auto engine = kernel_engine(m, a.engine, a.calibration, a.max_humans, a.quiet);
  const std::string name = std::string(model::to_string(m.arch.kind));
  eo.policy_factory = [engine, name]() -> std::unique_ptr<sim::RobotPolicy> {
    return std::make_unique<codegen::FixedRobotPolicy>(name, std::make_unique<SharedEngine>(engine));
  };
}

int run(EvalArgs& a, const CLI::App* cmd) {
  tools::EvalOptions& eo = a.eval;
  apply_int16_options(a.calibration_args, a.engine == "q8w16", "applies to --engine q8w16 only", a.calibration);
  eo.phase = tools::parse_phase(a.phase);
  eo.progress = !a.quiet;
  tools::validate_case_range(eo.phase, eo.first, eo.count);
  const sim::WorldConfig config = build_world(a.world, cmd, tools::default_world(eo.policy));
  if (a.engine != "float") use_kernel_engine(a);
  const tools::EvalReport report = tools::run_eval(config, eo);
  std::printf("%s [%s]: %s setting, %s reward, %s cases %u..%u (%u), %.2f s wall\n", eo.policy.c_str(),
              a.engine.c_str(), config.robot_visible ? "visible" : "invisible", model::to_string(config.reward.kind),
              sim::to_string(eo.phase), eo.first, eo.first + eo.count - 1, eo.count, report.wall_seconds);
  std::printf("%s\n%s\n", tools::table_header().c_str(),
              tools::table_row(method_name(report.policy), report.summary).c_str());
  if (!a.json.empty()) {
    write_json_file(a.json, tools::to_json(report));
    std::printf("wrote %s\n", a.json.c_str());
  }
  return 0;
}

}  // namespace

Subcommand add_eval(CLI::App& dsarl) {
  CLI::App* cmd =
      dsarl.add_subcommand("eval", "evaluate a robot policy over CrowdNav's test cases and print the table row");
  auto a = std::make_shared<EvalArgs>();
  tools::EvalOptions& eo = a->eval;
  cmd->add_option("--policy", eo.policy, kPolicyHelp)->capture_default_str();
  cmd->add_option("--lookahead", eo.lookahead,
                  "learned policies: constant_velocity (what a board runs) or oracle (CrowdNav's query_env) (default: "
                  "the model's)")
      ->check(CLI::IsMember({"constant_velocity", "oracle"}));
  add_world_options(cmd, a->world);
  cmd->add_option("--phase", a->phase, "case set: test (seeds 1000+i, 500 cases), val (seeds i, 100), train (2000+i)")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  cmd->add_option("--cases", eo.count, "number of cases to run")
      ->check(CLI::Range(1u, 1000000u))
      ->capture_default_str();
  cmd->add_option("--first", eo.first, "index of the first case")->capture_default_str();
  cmd->add_option("--gamma", eo.gamma, "discount of the cumulative reward")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--json", a->json, "write the summary and per-case records to this JSON file");
  cmd->add_flag("--quiet", a->quiet, "no progress line");
  cmd->add_option("--engine", a->engine,
                  "learned policies: float (the host's reference: double features, float network), float32 (the "
                  "board's float kernel, `dsarl codegen --precision float`) or q16 / q8w16 (fixed-point kernel, "
                  "quantized in memory exactly as `dsarl codegen` does); the kernels look ahead with constant velocity")
      ->check(CLI::IsMember({"float", "float32", "q16", "q8w16"}))
      ->capture_default_str();
  cmd->add_option("--max-humans", a->max_humans, "fixed-point engines: humans valued (nearest first)")
      ->check(CLI::Range(1, q::kObservationCapacity))
      ->capture_default_str();
  add_calibration_options(cmd, a->calibration_args, a->calibration);
  return {cmd, [a, cmd] { return run(*a, cmd); }};
}

}  // namespace dsarl::cli
