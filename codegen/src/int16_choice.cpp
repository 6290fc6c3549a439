#include "dsarl/codegen/int16_choice.hpp"

#include <algorithm>
#include <memory>
#include <utility>

#include "dsarl/codegen/compare.hpp"
#include "dsarl/codegen/fixed_engine.hpp"

namespace dsarl::codegen {

namespace {

// Weights of MLP `name` ("mlp2": mlp2.0.weight, mlp2.2.weight, ...).
long long mlp_weights(const model::Model& m, const std::string& name) {
  long long n = 0;
  const std::string prefix = name + ".";
  for (const auto& [t, tensor] : m.tensors) {
    const bool weight = t.size() > 7 && t.compare(t.size() - 7, 7, ".weight") == 0;
    if (weight && t.compare(0, prefix.size(), prefix) == 0) n += static_cast<long long>(tensor.numel());
  }
  return n;
}

}  // namespace

std::string layer_list(const std::vector<std::string>& layers, const char* sep) {
  if (layers.empty()) return "none";
  std::string out;
  for (std::size_t k = 0; k < layers.size(); ++k) out += (k ? sep : "") + layers[k];
  return out;
}

std::vector<std::string> weight_mlps(const model::Model& m) {
  std::vector<std::string> out;
  for (const char* name : {"mlp1", "mlp2", "attention", "attention2", "mlp3"}) {
    if (m.tensors.count(std::string(name) + ".0.weight") != 0) out.emplace_back(name);
  }
  return out;
}

Int16Choice choose_int16_layers(const model::Model& m, const Calibration& calibration, int max_humans, double target,
                                const std::function<void(const Int16Trial&)>& on_trial) {
  if (!(target >= 0.0 && target <= 1.0)) {
    throw CodegenError("int16 target: " + std::to_string(target) + " is not an agreement between 0 and 1");
  }
  const std::vector<std::string> mlps = weight_mlps(m);
  long long total = 0;
  for (const std::string& n : mlps) total += mlp_weights(m, n);

  // The calibration episodes' own decisions, as `dsarl compare` counts them.
  CompareOptions where;
  where.phase = calibration.options.phase;
  where.first = calibration.options.first_case;
  where.count = calibration.options.episodes;
  where.max_humans = max_humans;

  // Measures the builds `sets` in one pass over the episodes.
  std::vector<Int16Trial> trials;
  auto measure = [&](const std::vector<std::vector<std::string>>& sets) {
    std::vector<std::pair<std::string, std::shared_ptr<DecisionEngine>>> engines;
    for (const auto& set : sets) {
      Calibration c = calibration;
      c.options.int16_layers = set;
      c.options.choose_int16_layers = false;
      c.int16_trials.clear();
      std::shared_ptr<const QuantizedPolicy> tables = quantize(m, Precision::kQ8W16, c, max_humans);
      engines.emplace_back("q8w16", make_engine(tables, EngineKind::kHoisted));
    }
    const std::vector<EngineAgreement> r = compare_engines(m, engines, where);
    std::vector<Int16Trial> measured;
    for (std::size_t k = 0; k < sets.size(); ++k) {
      Int16Trial t;
      t.int16_layers = sets[k];
      t.decisions = r[k].decisions;
      t.agreement = r[k].agreement();
      t.mean_value_error = r[k].mean_value_error;
      t.weights = total;
      t.int8_weights = total;
      for (const std::string& n : sets[k]) t.int8_weights -= mlp_weights(m, n);
      trials.push_back(t);
      measured.push_back(t);
      if (on_trial) on_trial(t);
    }
    return measured;
  };

  Int16Trial best = measure({{}}).front();
  while (best.agreement < target && best.int16_layers.size() < mlps.size()) {
    std::vector<std::vector<std::string>> sets;
    for (const std::string& n : mlps) {
      if (std::find(best.int16_layers.begin(), best.int16_layers.end(), n) != best.int16_layers.end()) continue;
      std::vector<std::string> s = best.int16_layers;
      s.push_back(n);
      sets.push_back(s);
    }
    const std::vector<Int16Trial> round = measure(sets);
    const Int16Trial* pick = &round.front();
    for (const Int16Trial& t : round) {
      if (t.agreement > pick->agreement || (t.agreement == pick->agreement && t.int8_weights > pick->int8_weights))
        pick = &t;
    }
    best = *pick;
  }
  return {best.int16_layers, trials};
}

}  // namespace dsarl::codegen
