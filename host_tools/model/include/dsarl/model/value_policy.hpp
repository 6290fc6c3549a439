// A learned robot policy: the one-step lookahead over the action space,
// value(a) = R(j, a) + gamma^(dt * v_pref) * V(j'), first maximum wins.
#pragma once

#include <memory>
#include <vector>

#include "dsarl/model/model.hpp"
#include "dsarl/model/value_net.hpp"
#include "dsarl/world/episode.hpp"

namespace dsarl::model {

// Something that evaluates V on batches of joint states (the float
// reference here; the trainer plugs in its own).
class BatchValueFunction {
 public:
  virtual ~BatchValueFunction() = default;
  virtual void values(const float* rows, int batch, int humans, float* out) = 0;
};

class FloatValueFunction final : public BatchValueFunction {
 public:
  explicit FloatValueFunction(const Model& m) : net_(m) {}
  void values(const float* rows, int batch, int humans, float* out) override { net_.values(rows, batch, humans, out); }

 private:
  ValueNetwork net_;
};

// The constant-velocity lookahead of one state, CrowdNav's predict() with
// query_env = false: for each action of `table` (velocities at the robot's
// v_pref), the network rows of the state it leads to, rows[a][human][dim],
// humans moved one step at their velocity, and the reward estimate R(j, a) by
// the world's step rule. ValuePolicy::act() values these rows; distillation
// fits a student to a teacher's values of them. `humans` must not be empty.
void constant_velocity_lookahead(const Architecture& arch, const std::vector<ActionVelocity>& table,
                                 const sim::FullState& robot, const std::vector<sim::ObservableState>& humans,
                                 const sim::WorldConfig& config, std::vector<float>& rows,
                                 std::vector<double>& rewards);

class ValuePolicy final : public sim::RobotPolicy {
 public:
  // `model` supplies the architecture, action space, gamma and lookahead mode.
  ValuePolicy(const Model& model, std::shared_ptr<BatchValueFunction> value_function);

  std::string name() const override { return to_string(arch_.kind); }
  sim::Vec2d act(sim::CrowdWorld& world) override;

  void set_lookahead(LookaheadMode m) { lookahead_ = m; }
  LookaheadMode lookahead() const { return lookahead_; }
  // Training: with probability epsilon a uniformly random action (CrowdNav's
  // predict() draws from the world's RNG on every call, as np.random does).
  void set_exploration(bool training, double epsilon) {
    training_ = training;
    epsilon_ = epsilon;
  }
  void set_value_function(std::shared_ptr<BatchValueFunction> f) { value_ = std::move(f); }

  // The state the last act() saw, as network rows (CrowdNav's last_state =
  // transform(state): local maps from the current humans).
  const std::vector<float>& last_state_rows() const { return last_rows_; }
  int last_state_humans() const { return last_humans_; }
  // Per-action values of the last greedy decision (empty after a random one).
  const std::vector<float>& action_values() const { return action_values_; }
  // The reward estimate R(j, a) of each action of the last greedy decision.
  const std::vector<double>& action_rewards() const { return rewards_; }
  int last_action() const { return last_action_; }

 private:
  void oracle_lookahead(sim::CrowdWorld& world, const sim::FullState& robot, double dt);

  Architecture arch_;
  ActionSpaceSpec actions_;
  double gamma_;
  LookaheadMode lookahead_;
  std::shared_ptr<BatchValueFunction> value_;
  bool training_ = false;
  double epsilon_ = 0.0;
  std::vector<ActionVelocity> table_;
  double table_v_pref_ = -1.0;
  std::vector<float> rows_, maps_, v_, last_rows_, action_values_;
  std::vector<double> rewards_;
  int last_humans_ = 0;
  int last_action_ = -1;
};

}  // namespace dsarl::model
