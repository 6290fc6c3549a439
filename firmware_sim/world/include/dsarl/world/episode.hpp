// Running episodes and the test metrics of CrowdNav's explorer.run_k_episodes.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dsarl/world/agent.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::sim {

// The interface a robot controller implements: ORCA here, learned policies later.
class RobotPolicy {
 public:
  virtual ~RobotPolicy() = default;
  virtual std::string name() const = 0;
  // Called once at the start of each episode, after world.reset().
  virtual void begin_episode(CrowdWorld& /*world*/) {}
  // The robot's velocity command for the current state of `world`. A policy
  // may draw from world.rng(), as CrowdNav's policies draw from np.random.
  virtual Vec2d act(CrowdWorld& world) = 0;
};

// CrowdNav's ORCA robot: the robot runs ORCA on the humans it observes.
class OrcaRobotPolicy final : public RobotPolicy {
 public:
  explicit OrcaRobotPolicy(double safety_space = 0.0) : safety_space_(safety_space) {}
  std::string name() const override { return "orca"; }
  Vec2d act(CrowdWorld& world) override;

 private:
  double safety_space_;
  std::vector<ObservableState> ob_;
};

enum class EpisodeOutcome : std::uint8_t { kSuccess, kCollision, kTimeout };
const char* to_string(EpisodeOutcome o);

struct EpisodeRecord {
  std::uint32_t index = 0;
  std::uint32_t seed = 0;
  EpisodeOutcome outcome = EpisodeOutcome::kTimeout;
  double time = 0.0;    // env.global_time at the end (includes the last step)
  double reward = 0.0;  // sum_t gamma^(t * dt * v_pref) * r_t, with the world's reward function
  // The same episode scored by each reward function (the world's is one of them).
  double reward_crowdnav = 0.0;
  double reward_paper = 0.0;
  int steps = 0;
  int danger_steps = 0;          // steps whose outcome was Danger (too close)
  double danger_dist_sum = 0.0;  // sum of dmin over danger steps
  double min_separation = 0.0;   // smallest robot-human boundary distance seen (inf: no human)
};

// One recorded moment: the state before the step taken at time t.
struct TrajectoryFrame {
  double t = 0.0;
  FullState robot;
  std::vector<FullState> humans;
};

struct EpisodeOptions {
  double gamma = 0.9;
  std::vector<TrajectoryFrame>* trajectory = nullptr;  // records every state, including the last
};

EpisodeRecord run_episode(CrowdWorld& world, RobotPolicy& policy, Phase phase, std::uint32_t case_index,
                          const EpisodeOptions& options = {});

struct RunSummary {
  int cases = 0;
  double success = 0.0, collision = 0.0, timeout = 0.0;  // rates
  double nav_time = 0.0;                                 // mean time over successes (time_limit if none)
  double reward = 0.0;                               // mean discounted cumulative reward (the world's reward function)
  double reward_crowdnav = 0.0, reward_paper = 0.0;  // the same, scored by each function
  // CrowdNav's "frequency of being in danger": danger steps over all steps,
  // timeouts counted at time_limit.
  double discomfort_frequency = 0.0;
  double mean_danger_dist = 0.0;  // mean dmin over danger steps (0 if none)
  double min_separation = 0.0;    // smallest separation over the run
};

RunSummary summarize(const std::vector<EpisodeRecord>& records, const WorldConfig& config);

// Runs cases [first, first + count) of `phase`; `progress(record, done, total)`
// is called after each case.
std::vector<EpisodeRecord> run_cases(
    CrowdWorld& world, RobotPolicy& policy, Phase phase, std::uint32_t first, std::uint32_t count,
    const EpisodeOptions& options,
    const std::function<void(const EpisodeRecord&, std::uint32_t, std::uint32_t)>& progress = {});

}  // namespace dsarl::sim
