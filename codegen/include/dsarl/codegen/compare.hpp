// `dsarl compare`: how closely fixed-point engines follow the float policy,
// decision by decision, on the float policy's own episodes.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/codegen/quantize.hpp"
#include "dsarl/model/model.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::codegen {

// Calibrates and quantizes `m`: what `dsarl codegen` does, in memory. For
// q8w16 with calibration.choose_int16_layers, chooses the int16 MLPs first
// (int16_choice.hpp; the result's calibration records every build measured).
// `progress(done, total)` after each calibration episode, `on_trial` after
// each build measured.
std::shared_ptr<const QuantizedPolicy> quantize_in_memory(
    const model::Model& m, Precision precision, const CalibrationOptions& calibration, int max_humans,
    const std::function<void(std::uint32_t, std::uint32_t)>& progress = {},
    const std::function<void(const Int16Trial&)>& on_trial = {});

struct EngineAgreement {
  std::string engine;
  long long decisions = 0;  // greedy float decisions with humans, compared
  long long same_action = 0;
  double max_value_error = 0.0;   // max over decisions and actions of |value_fixed - value_float|
  double mean_value_error = 0.0;  // mean over decisions and actions
  // The same without the reward estimate: |discount * V| fixed vs float. The
  // reward is a step function (goal +1, collision -0.25); where the two
  // estimates land on different sides of a threshold the value jumps.
  double max_network_error = 0.0;
  // Where max_network_error happened: the test case, the simulated time of
  // the decision and the action (-1 until a network error was measured), so
  // that the worst state can be rerun (`dsarl compare --first C --cases 1`).
  std::uint32_t worst_case = 0;
  double worst_time = 0.0;
  int worst_action = -1;
  long long reward_mismatches = 0;  // actions whose reward estimates differ by more than 0.01
  // The first of them: case, simulated time, action and both estimates
  // (first_mismatch_action -1 while there is none).
  std::uint32_t first_mismatch_case = 0;
  double first_mismatch_time = 0.0;
  int first_mismatch_action = -1;
  double first_mismatch_fixed_reward = 0.0, first_mismatch_float_reward = 0.0;
  long long status_mismatch = 0;  // fixed engine did not return kOk where float valued actions
  long long actions = 0;          // (decision, action) pairs compared
  double agreement() const {
    return decisions > 0 ? static_cast<double>(same_action) / static_cast<double>(decisions) : 0.0;
  }
};

struct CompareOptions {
  sim::Phase phase = sim::Phase::kTest;
  std::uint32_t first = 0;
  std::uint32_t count = 500;
  int max_humans = 10;
  CalibrationOptions calibration;
};

// Runs the float policy on the cases; at every decision each engine decides
// from the same observation. `progress(done, total)` after each case.
std::vector<EngineAgreement> compare_engines(
    const model::Model& m, const std::vector<std::pair<std::string, std::shared_ptr<DecisionEngine>>>& engines,
    const CompareOptions& options, const std::function<void(std::uint32_t, std::uint32_t)>& progress = {});

}  // namespace dsarl::codegen
