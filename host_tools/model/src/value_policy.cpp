#include "dsarl/model/value_policy.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "dsarl/model/joint_state.hpp"
#include "dsarl/runtime/lookahead/step_rules.hpp"

namespace dsarl::model {

namespace {

// The robot after one step at velocity v (holonomic).
sim::FullState moved(const sim::FullState& robot, ActionVelocity v, double dt) {
  sim::FullState next = robot;
  next.px = robot.px + v.vx * dt;
  next.py = robot.py + v.vy * dt;
  next.vx = v.vx;
  next.vy = v.vy;
  return next;
}

}  // namespace

void constant_velocity_lookahead(const Architecture& arch, const std::vector<ActionVelocity>& table,
                                 const sim::FullState& robot, const std::vector<sim::ObservableState>& humans,
                                 const sim::WorldConfig& config, std::vector<float>& rows,
                                 std::vector<double>& rewards) {
  const int n_actions = static_cast<int>(table.size());
  const int n = static_cast<int>(humans.size());
  const std::size_t block = static_cast<std::size_t>(n) * static_cast<std::size_t>(arch.input_dim());
  const double dt = config.time_step;
  rows.resize(static_cast<std::size_t>(n_actions) * block);
  rewards.resize(static_cast<std::size_t>(n_actions));
  std::vector<sim::ObservableState> next_humans(humans.size());
  std::vector<HumanKinematics<double>> kin(humans.size());
  for (std::size_t i = 0; i < humans.size(); ++i) {
    const sim::ObservableState& h = humans[i];
    kin[i] = {h.px, h.py, h.vx, h.vy, h.radius};
    next_humans[i] = {h.px + h.vx * dt, h.py + h.vy * dt, h.vx, h.vy, h.radius};
  }
  std::vector<float> maps;
  build_local_maps(arch, next_humans, maps);  // action-independent: once per decision
  for (int a = 0; a < n_actions; ++a) {
    const ActionVelocity v = table[static_cast<std::size_t>(a)];
    const sim::FullState next = moved(robot, v, dt);
    // The env's own step rule, with the humans at their current velocity.
    const StepVerdict<double> r =
        evaluate_step<double>(config.reward, robot.px, robot.py, robot.radius, robot.gx, robot.gy, v.vx, v.vy,
                              kin.data(), n, dt, false, std::numeric_limits<double>::infinity());
    rewards[static_cast<std::size_t>(a)] = r.reward;
    build_joint_rows(arch, next, next_humans, maps, rows.data() + static_cast<std::size_t>(a) * block);
  }
}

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

  if (lookahead_ == LookaheadMode::kConstantVelocity) {
    constant_velocity_lookahead(arch_, table_, robot, humans, world.config(), rows_, rewards_);
  } else {
    oracle_lookahead(world, robot, dt);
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

// The oracle lookahead: the true next state of each action from the world
// (CrowdNav's query_env = true), maps from the first action's humans.
void ValuePolicy::oracle_lookahead(sim::CrowdWorld& world, const sim::FullState& robot, double dt) {
  const int n_actions = actions_.count();
  const std::size_t block = world.observation().size() * static_cast<std::size_t>(arch_.input_dim());
  rows_.resize(static_cast<std::size_t>(n_actions) * block);
  rewards_.resize(static_cast<std::size_t>(n_actions));
  std::vector<sim::ObservableState> next_humans;
  for (int a = 0; a < n_actions; ++a) {
    const ActionVelocity v = table_[static_cast<std::size_t>(a)];
    const sim::FullState next = moved(robot, v, dt);
    const sim::StepResult r = world.peek({v.vx, v.vy}, &next_humans);
    rewards_[static_cast<std::size_t>(a)] = r.reward;
    if (a == 0) build_local_maps(arch_, next_humans, maps_);
    build_joint_rows(arch_, next, next_humans, maps_, rows_.data() + static_cast<std::size_t>(a) * block);
  }
}

}  // namespace dsarl::model
