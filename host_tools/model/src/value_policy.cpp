#include "dsarl/model/value_policy.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "dsarl/model/joint_state.hpp"
#include "dsarl/runtime/lookahead/step_rules.hpp"

namespace dsarl::model {

ValuePolicy::ValuePolicy(const Model& model, std::shared_ptr<BatchValueFunction> value_function)
    : arch_(model.arch),
      actions_(model.actions),
      gamma_(model.gamma),
      lookahead_(model.lookahead),
      value_(std::move(value_function)) {}

sim::Vec2d ValuePolicy::act(sim::CrowdWorld& world) {
  const sim::FullState& robot = world.robot();
  const std::vector<sim::ObservableState> humans = world.observation();
  const double dt = world.config().time_step;
  last_action_ = -1;
  action_values_.clear();

  // Policy.reach_destination: already within its radius of the goal.
  if (std::hypot(robot.px - robot.gx, robot.py - robot.gy) < robot.radius) return {0.0, 0.0};
  if (table_v_pref_ != robot.v_pref) {
    table_.resize(static_cast<std::size_t>(actions_.count()));
    build_action_table(actions_, robot.v_pref, table_.data());
    table_v_pref_ = robot.v_pref;
  }
  const int n_actions = actions_.count();
  const int n = static_cast<int>(humans.size());
  const int dim = arch_.input_dim();

  // The transform() sample for training: the current state.
  if (n > 0) {
    build_local_maps(arch_, humans, maps_);
    last_rows_.resize(static_cast<std::size_t>(n) * dim);
    build_joint_rows(arch_, robot, humans, maps_, last_rows_.data());
  } else {
    last_rows_.clear();
  }
  last_humans_ = n;

  const double probability = world.rng().random();
  if (training_ && probability < epsilon_) {
    last_action_ = static_cast<int>(world.rng().choice(static_cast<std::uint32_t>(n_actions)));
    const ActionVelocity a = table_[static_cast<std::size_t>(last_action_)];
    return {a.vx, a.vy};
  }
  if (n == 0) {
    // No human to value (CrowdNav never has none): the action that ends
    // closest to the goal, first one on ties.
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (int a = 0; a < n_actions; ++a) {
      const ActionVelocity v = table_[static_cast<std::size_t>(a)];
      const double d = std::hypot(robot.px + v.vx * dt - robot.gx, robot.py + v.vy * dt - robot.gy);
      if (d < best_d) {
        best_d = d;
        best = a;
      }
    }
    last_action_ = best;
    return {table_[static_cast<std::size_t>(best)].vx, table_[static_cast<std::size_t>(best)].vy};
  }

  rows_.resize(static_cast<std::size_t>(n_actions) * n * dim);
  rewards_.resize(static_cast<std::size_t>(n_actions));
  std::vector<sim::ObservableState> next_humans(humans.size());
  std::vector<HumanKinematics<double>> kin(humans.size());
  for (std::size_t i = 0; i < humans.size(); ++i) {
    kin[i] = {humans[i].px, humans[i].py, humans[i].vx, humans[i].vy, humans[i].radius};
  }
  const bool cv = lookahead_ == LookaheadMode::kConstantVelocity;
  if (cv) {
    for (std::size_t i = 0; i < humans.size(); ++i) {
      next_humans[i] = {humans[i].px + humans[i].vx * dt, humans[i].py + humans[i].vy * dt, humans[i].vx, humans[i].vy,
                        humans[i].radius};
    }
    build_local_maps(arch_, next_humans, maps_);  // action-independent: once per decision
  }
  for (int a = 0; a < n_actions; ++a) {
    const ActionVelocity v = table_[static_cast<std::size_t>(a)];
    sim::FullState next = robot;
    next.px = robot.px + v.vx * dt;
    next.py = robot.py + v.vy * dt;
    next.vx = v.vx;
    next.vy = v.vy;
    if (cv) {
      // The env's own step rule, with the humans at their current velocity.
      const StepVerdict<double> r =
          evaluate_step<double>(world.config().reward, robot.px, robot.py, robot.radius, robot.gx, robot.gy, v.vx, v.vy,
                                kin.data(), n, dt, false, std::numeric_limits<double>::infinity());
      rewards_[static_cast<std::size_t>(a)] = r.reward;
    } else {
      const sim::StepResult r = world.peek({v.vx, v.vy}, &next_humans);
      rewards_[static_cast<std::size_t>(a)] = r.reward;
      if (a == 0) build_local_maps(arch_, next_humans, maps_);  // CrowdNav: maps from the first action's humans
    }
    build_joint_rows(arch_, next, next_humans, maps_, rows_.data() + static_cast<std::size_t>(a) * n * dim);
  }
  v_.resize(static_cast<std::size_t>(n_actions));
  value_->values(rows_.data(), n_actions, n, v_.data());
  const double discount = std::pow(gamma_, dt * robot.v_pref);
  action_values_.resize(static_cast<std::size_t>(n_actions));
  int best = -1;
  double best_value = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < n_actions; ++a) {
    const double value = rewards_[static_cast<std::size_t>(a)] + discount * v_[static_cast<std::size_t>(a)];
    action_values_[static_cast<std::size_t>(a)] = static_cast<float>(value);
    if (value > best_value) {  // strict: the first maximum wins
      best_value = value;
      best = a;
    }
  }
  if (best < 0) throw std::runtime_error("value network is not well trained: no finite action value");
  last_action_ = best;
  const ActionVelocity a = table_[static_cast<std::size_t>(best)];
  return {a.vx, a.vy};
}

}  // namespace dsarl::model
