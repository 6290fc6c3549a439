// The crowd world: CrowdNav's CrowdSim (crowd_sim/envs/crowd_sim.py) with its
// seeding, scenarios, ORCA humans and step() rules.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsarl/runtime/lookahead/step_rules.hpp"
#include "dsarl/world/agent.hpp"
#include "dsarl/world/crowdnav_orca.hpp"
#include "dsarl/world/numpy_random.hpp"
#include "dsarl/world/scenario.hpp"

namespace dsarl::sim {

enum class Phase : std::uint8_t { kTrain, kVal, kTest };

const char* to_string(Phase p);

// Seeds: np.random.seed(offset[phase] + case index) at each reset.
std::uint32_t case_seed(Phase phase, std::uint32_t case_index);
// Number of distinct cases per phase (CrowdNav's case_size).
std::uint32_t case_count(Phase phase);

// Most humans a world may hold (ORCA simulators take at most orca::kMaxAgents).
inline constexpr int kMaxWorldHumans = 100;

struct WorldConfig {
  double time_limit = 25.0;
  double time_step = 0.25;
  Scenario train_val_scenario = Scenario::kCircleCrossing;
  Scenario test_scenario = Scenario::kCircleCrossing;
  int human_num = 5;
  double circle_radius = 4.0;
  double square_width = 10.0;
  double human_radius = 0.3;
  double human_v_pref = 1.0;
  bool randomize_attributes = false;
  double robot_radius = 0.3;
  double robot_v_pref = 1.0;
  bool robot_visible = false;  // visible: humans' ORCA also avoids the robot
  RewardParams reward;
};

class ConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Throws ConfigError("field: what is wrong and the allowed range").
void validate(const WorldConfig& config);

struct StepResult {
  StepOutcome outcome = StepOutcome::kNothing;
  double reward = 0.0;
  double dmin = 0.0;  // smallest robot-human boundary separation this step (inf: no human)
  bool done = false;
};

class CrowdWorld {
 public:
  explicit CrowdWorld(const WorldConfig& config);  // validates

  const WorldConfig& config() const { return config_; }

  // Starts case `case_index` of `phase`; humans from the phase's scenario.
  // human_num < 0 uses the config's count (CADRL trains with 1 human).
  void reset(Phase phase, std::uint32_t case_index, int human_num = -1);

  // CrowdNav's step(action, update=True).
  StepResult step(Vec2d robot_velocity);

  // CrowdNav's onestep_lookahead(action): what step() would return and the
  // humans' next observable states, moving nothing.
  StepResult peek(Vec2d robot_velocity, std::vector<ObservableState>* next_humans) const;

  const FullState& robot() const { return robot_; }
  const std::vector<FullState>& humans() const { return humans_; }
  // What the robot observes: every human's observable state, in order.
  std::vector<ObservableState> observation() const;
  double global_time() const { return global_time_; }
  std::uint32_t seed() const { return seed_; }
  std::uint32_t case_index() const { return case_index_; }  // of the last reset
  // The numpy-compatible stream seeded at reset; policies that draw random
  // numbers (as CrowdNav's do) draw from here, as in CrowdNav's global np.random.
  NumpyRandomState& rng() { return rng_; }

 private:
  void human_actions(std::vector<Vec2d>& out) const;
  StepResult judge(Vec2d robot_velocity) const;

  WorldConfig config_;
  NumpyRandomState rng_;
  FullState robot_;
  std::vector<FullState> humans_;
  double global_time_ = 0.0;
  std::uint32_t seed_ = 0;
  std::uint32_t case_index_ = 0;
  // Per-step scratch buffers, kept to avoid reallocating on every step.
  mutable std::vector<ObservableState> scratch_others_;
  mutable std::vector<HumanKinematics<double>> scratch_kinematics_;
  std::vector<Vec2d> scratch_actions_;
};

}  // namespace dsarl::sim
