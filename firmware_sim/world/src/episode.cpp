#include "dsarl/world/episode.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dsarl::sim {

const char* to_string(EpisodeOutcome o) {
  switch (o) {
    case EpisodeOutcome::kSuccess: return "success";
    case EpisodeOutcome::kCollision: return "collision";
    case EpisodeOutcome::kTimeout: return "timeout";
  }
  return "?";
}

Vec2d OrcaRobotPolicy::act(CrowdWorld& world) {
  ob_ = world.observation();
  CrowdNavOrcaParams params;
  params.time_step = world.config().time_step;
  params.safety_space = safety_space_;
  return crowdnav_orca_velocity(world.robot(), ob_.data(), ob_.size(), params);
}

EpisodeRecord run_episode(CrowdWorld& world, RobotPolicy& policy, Phase phase, std::uint32_t case_index,
                          const EpisodeOptions& options) {
  world.reset(phase, case_index);
  policy.begin_episode(world);
  EpisodeRecord rec;
  rec.index = case_index;
  rec.seed = world.seed();
  rec.min_separation = std::numeric_limits<double>::infinity();
  const double dt = world.config().time_step;
  const double v_pref = world.robot().v_pref;
  auto record = [&]() {
    if (options.trajectory != nullptr) {
      options.trajectory->push_back({world.global_time(), world.robot(), world.humans()});
    }
  };
  if (options.trajectory != nullptr) options.trajectory->clear();
  RewardParams crowdnav = world.config().reward, paper = world.config().reward;
  crowdnav.kind = RewardKind::kCrowdNav;
  paper.kind = RewardKind::kPaper;
  StepResult r;
  do {
    record();
    const Vec2d v = policy.act(world);
    r = world.step(v);
    // explorer.py: pow(gamma, t * time_step * v_pref) * reward, same order.
    const double discount = std::pow(options.gamma, rec.steps * dt * v_pref);
    rec.reward += discount * r.reward;
    rec.reward_crowdnav += discount * reward_for(crowdnav, r.outcome, r.dmin, dt);
    rec.reward_paper += discount * reward_for(paper, r.outcome, r.dmin, dt);
    rec.min_separation = std::min(rec.min_separation, r.dmin);
    if (r.outcome == StepOutcome::kDanger) {
      ++rec.danger_steps;
      rec.danger_dist_sum += r.dmin;
    }
    ++rec.steps;
  } while (!r.done);
  record();
  rec.time = world.global_time();
  rec.outcome = r.outcome == StepOutcome::kReachGoal   ? EpisodeOutcome::kSuccess
                : r.outcome == StepOutcome::kCollision ? EpisodeOutcome::kCollision
                                                       : EpisodeOutcome::kTimeout;
  return rec;
}

RunSummary summarize(const std::vector<EpisodeRecord>& records, const WorldConfig& config) {
  RunSummary s;
  s.cases = static_cast<int>(records.size());
  s.min_separation = std::numeric_limits<double>::infinity();
  if (records.empty()) {
    s.nav_time = config.time_limit;
    return s;
  }
  int success = 0, collision = 0, timeout = 0, danger = 0;
  double success_time = 0.0, reward = 0.0, total_time = 0.0, danger_dist = 0.0;
  for (const EpisodeRecord& r : records) {
    switch (r.outcome) {
      case EpisodeOutcome::kSuccess:
        ++success;
        success_time += r.time;
        total_time += r.time;
        break;
      case EpisodeOutcome::kCollision:
        ++collision;
        total_time += r.time;
        break;
      case EpisodeOutcome::kTimeout:
        ++timeout;
        total_time += config.time_limit;
        break;
    }
    reward += r.reward;
    s.reward_crowdnav += r.reward_crowdnav;
    s.reward_paper += r.reward_paper;
    danger += r.danger_steps;
    danger_dist += r.danger_dist_sum;
    s.min_separation = std::min(s.min_separation, r.min_separation);
  }
  const double n = static_cast<double>(records.size());
  s.success = success / n;
  s.collision = collision / n;
  s.timeout = timeout / n;
  s.nav_time = success > 0 ? success_time / success : config.time_limit;
  s.reward = reward / n;
  s.reward_crowdnav /= n;
  s.reward_paper /= n;
  const double num_steps = total_time / config.time_step;
  s.discomfort_frequency = num_steps > 0.0 ? danger / num_steps : 0.0;
  s.mean_danger_dist = danger > 0 ? danger_dist / danger : 0.0;
  return s;
}

std::vector<EpisodeRecord> run_cases(
    CrowdWorld& world, RobotPolicy& policy, Phase phase, std::uint32_t first, std::uint32_t count,
    const EpisodeOptions& options,
    const std::function<void(const EpisodeRecord&, std::uint32_t, std::uint32_t)>& progress) {
  std::vector<EpisodeRecord> out;
  out.reserve(count);
  for (std::uint32_t k = 0; k < count; ++k) {
    out.push_back(run_episode(world, policy, phase, first + k, options));
    if (progress) progress(out.back(), k + 1, count);
  }
  return out;
}

}  // namespace dsarl::sim
