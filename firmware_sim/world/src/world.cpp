#include "dsarl/world/world.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace dsarl::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

// crowd_sim.py case_capacity / case_size / counter_offset.
constexpr std::uint32_t kTrainCases = 4294967295u - 2000u;

void require(bool ok, const std::string& field, const std::string& message) {
  if (!ok) throw ConfigError(field + ": " + message);
}

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

const char* to_string(Phase p) {
  switch (p) {
    case Phase::kTrain: return "train";
    case Phase::kVal: return "val";
    case Phase::kTest: return "test";
  }
  return "?";
}

std::uint32_t case_seed(Phase phase, std::uint32_t case_index) {
  switch (phase) {
    case Phase::kTrain: return 2000u + case_index % kTrainCases;
    case Phase::kVal: return case_index % 100u;
    case Phase::kTest: return 1000u + case_index % 500u;
  }
  return 0;
}

std::uint32_t case_count(Phase phase) {
  switch (phase) {
    case Phase::kTrain: return kTrainCases;
    case Phase::kVal: return 100u;
    case Phase::kTest: return 500u;
  }
  return 0;
}

void validate(const WorldConfig& c) {
  require(finite_positive(c.time_step) && c.time_step <= 5.0, "time_step",
          "must be in (0, 5] seconds, got " + std::to_string(c.time_step));
  require(std::isfinite(c.time_limit) && c.time_limit > 1.0 + c.time_step && c.time_limit <= 3600.0, "time_limit",
          "must be in (1 + time_step, 3600] seconds, got " + std::to_string(c.time_limit));
  require(c.human_num >= 0 && c.human_num <= kMaxWorldHumans, "human_num",
          "must be in [0, " + std::to_string(kMaxWorldHumans) + "], got " + std::to_string(c.human_num));
  require(finite_positive(c.circle_radius) && c.circle_radius <= 1000.0, "circle_radius",
          "must be in (0, 1000] m, got " + std::to_string(c.circle_radius));
  require(finite_positive(c.square_width) && c.square_width <= 1000.0, "square_width",
          "must be in (0, 1000] m, got " + std::to_string(c.square_width));
  require(finite_positive(c.human_radius) && c.human_radius <= 5.0, "human_radius",
          "must be in (0, 5] m, got " + std::to_string(c.human_radius));
  require(finite_positive(c.human_v_pref) && c.human_v_pref <= 10.0, "human_v_pref",
          "must be in (0, 10] m/s, got " + std::to_string(c.human_v_pref));
  require(finite_positive(c.robot_radius) && c.robot_radius <= 5.0, "robot_radius",
          "must be in (0, 5] m, got " + std::to_string(c.robot_radius));
  require(finite_positive(c.robot_v_pref) && c.robot_v_pref <= 10.0, "robot_v_pref",
          "must be in (0, 10] m/s, got " + std::to_string(c.robot_v_pref));
  const RewardParams& r = c.reward;
  require(std::isfinite(r.success_reward), "reward.success_reward", "must be finite");
  require(std::isfinite(r.collision_penalty), "reward.collision_penalty", "must be finite");
  require(std::isfinite(r.discomfort_dist) && r.discomfort_dist >= 0.0 && r.discomfort_dist <= 10.0,
          "reward.discomfort_dist", "must be in [0, 10] m, got " + std::to_string(r.discomfort_dist));
  require(std::isfinite(r.discomfort_penalty_factor), "reward.discomfort_penalty_factor", "must be finite");
}

CrowdWorld::CrowdWorld(const WorldConfig& config) : config_(config) {
  validate(config_);
  humans_.reserve(static_cast<std::size_t>(config_.human_num));
}

void CrowdWorld::reset(Phase phase, std::uint32_t case_index, int human_num) {
  const int count = human_num < 0 ? config_.human_num : human_num;
  if (count > kMaxWorldHumans) {
    throw ConfigError("human_num: must be in [0, " + std::to_string(kMaxWorldHumans) + "], got " +
                      std::to_string(count));
  }
  seed_ = case_seed(phase, case_index);
  case_index_ = case_index;
  rng_.seed(seed_);
  global_time_ = 0.0;
  // robot.set(0, -R, 0, R, 0, 0, pi/2): every scenario starts the robot here.
  robot_ = FullState{};
  robot_.px = 0.0;
  robot_.py = -config_.circle_radius;
  robot_.gx = 0.0;
  robot_.gy = config_.circle_radius;
  robot_.radius = config_.robot_radius;
  robot_.v_pref = config_.robot_v_pref;
  robot_.theta = kPi / 2.0;
  humans_.clear();
  ScenarioParams sp;
  sp.circle_radius = config_.circle_radius;
  sp.square_width = config_.square_width;
  sp.discomfort_dist = config_.reward.discomfort_dist;
  sp.human_radius = config_.human_radius;
  sp.human_v_pref = config_.human_v_pref;
  sp.randomize_attributes = config_.randomize_attributes;
  const Scenario scenario = phase == Phase::kTest ? config_.test_scenario : config_.train_val_scenario;
  generate_humans(scenario, sp, robot_, count, rng_, humans_);
}

std::vector<ObservableState> CrowdWorld::observation() const {
  std::vector<ObservableState> ob;
  ob.reserve(humans_.size());
  for (const FullState& h : humans_) ob.push_back(h.observable());
  return ob;
}

void CrowdWorld::human_actions(std::vector<Vec2d>& out) const {
  // Each human sees the other humans in order, then the robot if visible.
  CrowdNavOrcaParams params;
  params.time_step = config_.time_step;
  out.clear();
  for (std::size_t i = 0; i < humans_.size(); ++i) {
    scratch_others_.clear();
    for (std::size_t j = 0; j < humans_.size(); ++j) {
      if (j != i) scratch_others_.push_back(humans_[j].observable());
    }
    if (config_.robot_visible) scratch_others_.push_back(robot_.observable());
    out.push_back(crowdnav_orca_velocity(humans_[i], scratch_others_.data(), scratch_others_.size(), params));
  }
}

StepResult CrowdWorld::judge(Vec2d v) const {
  std::vector<HumanKinematics<double>>& hk = scratch_kinematics_;
  hk.clear();
  for (const FullState& h : humans_) hk.push_back({h.px, h.py, h.vx, h.vy, h.radius});
  const bool timed_out = global_time_ >= config_.time_limit - 1.0;
  const StepVerdict<double> verdict = evaluate_step<double>(
      config_.reward, robot_.px, robot_.py, robot_.radius, robot_.gx, robot_.gy, v.x, v.y, hk.data(),
      static_cast<int>(hk.size()), config_.time_step, timed_out, std::numeric_limits<double>::infinity());
  StepResult r;
  r.outcome = verdict.outcome;
  r.reward = verdict.reward;
  r.dmin = verdict.dmin;
  r.done = is_terminal(verdict.outcome);
  return r;
}

StepResult CrowdWorld::step(Vec2d v) {
  human_actions(scratch_actions_);  // all humans decide on the current state, simultaneously
  const StepResult r = judge(v);
  step_holonomic(robot_, v, config_.time_step);
  for (std::size_t i = 0; i < humans_.size(); ++i) {
    step_holonomic(humans_[i], scratch_actions_[i], config_.time_step);
  }
  global_time_ += config_.time_step;
  return r;
}

StepResult CrowdWorld::peek(Vec2d v, std::vector<ObservableState>* next_humans) const {
  std::vector<Vec2d> actions;
  human_actions(actions);
  if (next_humans != nullptr) {
    next_humans->clear();
    for (std::size_t i = 0; i < humans_.size(); ++i) {
      const FullState& h = humans_[i];
      // get_next_observable_state(): p + v_h * dt, velocity v_h.
      next_humans->push_back({h.px + actions[i].x * config_.time_step, h.py + actions[i].y * config_.time_step,
                              actions[i].x, actions[i].y, h.radius});
    }
  }
  return judge(v);
}

}  // namespace dsarl::sim
