// Running a quantized policy on the host: the world's state as a board
// Observation, the reference or hoisted engine over in-memory tables, and a
// sim::RobotPolicy so the evaluator can drive it like any other policy.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dsarl/codegen/quantize.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"
#include "dsarl/world/episode.hpp"

namespace dsarl::codegen {

// Converts to Q16.16. Returns false and says why in *error for a NaN or
// infinite field, more humans than an Observation holds, or values beyond
// Q16.16 (the board would then report kInvalidObservation for range).
bool to_observation(const sim::FullState& robot, const std::vector<sim::ObservableState>& humans, q::Observation& out,
                    std::string* error);

enum class EngineKind : std::uint8_t {
  kReference,  // qnet_reference.hpp: per action, per human, no hoisting
  kHoisted,    // qnet_hoisted.hpp: what generated code runs
};

// Any engine that turns an Observation into a Decision.
class DecisionEngine {
 public:
  virtual ~DecisionEngine() = default;
  virtual void decide(const q::Observation& obs, q::Decision& out) = 0;
  // The fixed-point tables, or nullptr for the float engine.
  virtual const q::Policy* fixed_policy() const = 0;
  // The float engine's reward estimate of each action in the last decide()
  // (nullptr for fixed-point engines: their estimates come from the runtime's
  // fixed_lookahead.hpp on fixed_policy()).
  virtual const float* reward_estimates() const { return nullptr; }
};

// An engine over a QuantizedPolicy's in-memory tables (workspaces on the heap:
// host only).
std::unique_ptr<DecisionEngine> make_engine(std::shared_ptr<const QuantizedPolicy> tables, EngineKind kind);

// A robot policy driven by a DecisionEngine. An observation the board would
// refuse stops the robot (zero velocity), as the firmware would.
class FixedRobotPolicy final : public sim::RobotPolicy {
 public:
  FixedRobotPolicy(std::string name, std::unique_ptr<DecisionEngine> engine)
      : name_(std::move(name)), engine_(std::move(engine)) {}
  std::string name() const override { return name_; }
  sim::Vec2d act(sim::CrowdWorld& world) override;
  const q::Decision& last_decision() const { return decision_; }
  long long invalid_observations() const { return invalid_; }

 private:
  std::string name_;
  std::unique_ptr<DecisionEngine> engine_;
  q::Observation obs_{};
  q::Decision decision_{};
  long long invalid_ = 0;
};

}  // namespace dsarl::codegen
