#include "dsarl/codegen/compare.hpp"

#include <cmath>
#include <utility>

#include "dsarl/codegen/int16_choice.hpp"

#include "dsarl/model/value_policy.hpp"
#include "dsarl/runtime/lookahead/fixed_lookahead.hpp"
#include "dsarl/world/episode.hpp"

namespace dsarl::codegen {

std::shared_ptr<const QuantizedPolicy> quantize_in_memory(
    const model::Model& m, Precision precision, const CalibrationOptions& calibration, int max_humans,
    const std::function<void(std::uint32_t, std::uint32_t)>& progress,
    const std::function<void(const Int16Trial&)>& on_trial) {
  check_int16_layers(m, calibration.int16_layers);  // a typo costs no calibration run
  if (precision == Precision::kQ8W16 && calibration.choose_int16_layers && !calibration.int16_layers.empty()) {
    throw CodegenError("q8w16: int16 layers given and to be chosen: give them or choose them (choose_int16_layers)");
  }
  Calibration c = calibrate(m, calibration, progress);
  if (precision == Precision::kQ8W16 && c.options.choose_int16_layers) {
    Int16Choice choice = choose_int16_layers(m, c, max_humans, c.options.int16_target, on_trial);
    c.options.int16_layers = choice.int16_layers;
    c.options.choose_int16_layers = false;
    c.int16_trials = std::move(choice.trials);
  }
  return quantize(m, precision, c, max_humans);
}

namespace {

class ComparingPolicy final : public sim::RobotPolicy {
 public:
  ComparingPolicy(const model::Model& m,
                  const std::vector<std::pair<std::string, std::shared_ptr<DecisionEngine>>>& engines,
                  std::vector<EngineAgreement>& out)
      : float_(m, std::make_shared<model::FloatValueFunction>(m)),
        engines_(engines),
        out_(out),
        sums_(engines.size(), 0.0),
        counts_(engines.size(), 0) {
    float_.set_lookahead(model::LookaheadMode::kConstantVelocity);
  }
  std::string name() const override { return float_.name(); }
  sim::Vec2d act(sim::CrowdWorld& world) override {
    const sim::Vec2d v = float_.act(world);
    const std::vector<float>& fv = float_.action_values();
    if (fv.empty()) return v;  // at goal or nobody around: no valued decision
    if (!to_observation(world.robot(), world.observation(), obs_, nullptr)) return v;
    for (std::size_t e = 0; e < engines_.size(); ++e) {
      engines_[e].second->decide(obs_, decision_);
      EngineAgreement& a = out_[e];
      ++a.decisions;
      if (decision_.status != q::DecisionStatus::kOk || decision_.value_count != static_cast<int>(fv.size())) {
        ++a.status_mismatch;
        continue;
      }
      if (decision_.action == float_.last_action()) ++a.same_action;
      // The fixed engine's reward estimates, from the runtime's own code.
      q::Decision scratch{};
      const q::Policy* fixed = engines_[e].second->fixed_policy();
      const float* float_rewards = engines_[e].second->reward_estimates();
      const bool prepared =
          fixed != nullptr ? q::begin_decision(*fixed, obs_, scratch, *ctx_) : float_rewards != nullptr;
      const std::vector<double>& fr = float_.action_rewards();
      for (std::size_t k = 0; k < fv.size(); ++k) {
        const double fixed_value = std::ldexp(decision_.values[k], -q::kValueFracBits);
        const double err = std::fabs(fixed_value - static_cast<double>(fv[k]));
        a.max_value_error = std::max(a.max_value_error, err);
        sums_[e] += err;
        ++counts_[e];
        ++a.actions;
        if (prepared && k < fr.size()) {
          const double fixed_reward =
              fixed != nullptr ? q::action_features(*fixed, *ctx_, static_cast<int>(k), rows_, 14).to_double()
                               : static_cast<double>(float_rewards[k]);
          if (std::fabs(fixed_reward - fr[k]) > 0.01) {
            if (a.reward_mismatches++ == 0) {
              a.first_mismatch_case = world.case_index();
              a.first_mismatch_time = world.global_time();
              a.first_mismatch_action = static_cast<int>(k);
              a.first_mismatch_fixed_reward = fixed_reward;
              a.first_mismatch_float_reward = fr[k];
            }
          } else {
            const double network_error = std::fabs((fixed_value - fixed_reward) - (static_cast<double>(fv[k]) - fr[k]));
            if (network_error > a.max_network_error || a.worst_action < 0) {
              a.max_network_error = network_error;
              a.worst_case = world.case_index();
              a.worst_time = world.global_time();
              a.worst_action = static_cast<int>(k);
            }
          }
        }
      }
    }
    return v;
  }
  void finish() {
    for (std::size_t e = 0; e < out_.size(); ++e) {
      out_[e].mean_value_error = counts_[e] > 0 ? sums_[e] / static_cast<double>(counts_[e]) : 0.0;
    }
  }

 private:
  model::ValuePolicy float_;
  const std::vector<std::pair<std::string, std::shared_ptr<DecisionEngine>>>& engines_;
  std::vector<EngineAgreement>& out_;
  std::vector<double> sums_;
  std::vector<long long> counts_;
  q::Observation obs_{};
  q::Decision decision_{};
  std::unique_ptr<q::DecisionContext<q::kObservationCapacity>> ctx_ =
      std::make_unique<q::DecisionContext<q::kObservationCapacity>>();
  std::int16_t rows_[q::kObservationCapacity * 14] = {};
};

}  // namespace

std::vector<EngineAgreement> compare_engines(
    const model::Model& m, const std::vector<std::pair<std::string, std::shared_ptr<DecisionEngine>>>& engines,
    const CompareOptions& options, const std::function<void(std::uint32_t, std::uint32_t)>& progress) {
  std::vector<EngineAgreement> out(engines.size());
  for (std::size_t e = 0; e < engines.size(); ++e) out[e].engine = engines[e].first;
  ComparingPolicy policy(m, engines, out);
  run_model_cases(m, policy, options.phase, options.first, options.count, progress);
  policy.finish();
  return out;
}

}  // namespace dsarl::codegen
