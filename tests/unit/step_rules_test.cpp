// CrowdNav's step() rules: swept-segment collision, timeout priority, goal test, rewards.
#include "dsarl/runtime/lookahead/step_rules.hpp"

#include <limits>

#include <gtest/gtest.h>

#include "dsarl/world/world.hpp"

namespace dsarl {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

StepVerdict<double> one_human(double hx, double hy, double hvx, double hvy, double cmd_vx, double cmd_vy,
                              bool timed_out = false, RewardParams p = {}) {
  HumanKinematics<double> h{hx, hy, hvx, hvy, 0.3};
  return evaluate_step<double>(p, 0.0, 0.0, 0.3, 0.0, 10.0, cmd_vx, cmd_vy, &h, 1, 0.25, timed_out, kInf);
}

TEST(StepRules, PointToSegmentDistance) {
  EXPECT_DOUBLE_EQ(point_to_segment_dist(-1.0, 1.0, 1.0, 1.0, 0.0, 0.0), 1.0);  // closest inside
  EXPECT_DOUBLE_EQ(point_to_segment_dist(1.0, 0.0, 2.0, 0.0, 0.0, 0.0), 1.0);   // clamped to start
  EXPECT_DOUBLE_EQ(point_to_segment_dist(3.0, 4.0, 3.0, 4.0, 0.0, 0.0), 5.0);   // degenerate segment
}

TEST(StepRules, CollisionOnTheSweptSegmentEvenIfBothEndsAreClear) {
  // Human passes right across the robot within the step: start 1.0 m to the
  // left, end 1.0 m to the right (relative motion 8 m/s * 0.25 s). Both ends
  // are clear (1.0 > 0.6), the middle is not.
  const StepVerdict<double> v = one_human(-1.0, 0.0, 8.0, 0.0, 0.0, 0.0);
  EXPECT_EQ(v.outcome, StepOutcome::kCollision);
  EXPECT_DOUBLE_EQ(v.reward, -0.25);
  // Same start, human standing still: no collision, 0.4 m of clearance.
  const StepVerdict<double> w = one_human(-1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
  EXPECT_EQ(w.outcome, StepOutcome::kNothing);
  EXPECT_NEAR(w.dmin, 0.4, 1e-12);
}

TEST(StepRules, CollisionUsesTheCommandedRobotVelocity) {
  // The robot drives into a still human 0.8 m ahead at 1 m/s: the boundary gap
  // of 0.2 m closes in 0.2 s < 0.25 s.
  EXPECT_EQ(one_human(0.0, 0.8, 0.0, 0.0, 0.0, 1.0).outcome, StepOutcome::kCollision);
  // Driving away from one 0.9 m ahead: the closest point is the start, 0.3 m clear.
  const StepVerdict<double> away = one_human(0.0, 0.9, 0.0, 0.0, 0.0, -1.0);
  EXPECT_EQ(away.outcome, StepOutcome::kNothing);
  EXPECT_NEAR(away.dmin, 0.3, 1e-12);
}

TEST(StepRules, TimeoutTakesPriorityOverCollisionAndGoal) {
  const StepVerdict<double> v = one_human(-1.0, 0.0, 8.0, 0.0, 0.0, 0.0, /*timed_out=*/true);
  EXPECT_EQ(v.outcome, StepOutcome::kTimeout);
  EXPECT_EQ(v.reward, 0.0);
  EXPECT_TRUE(is_terminal(v.outcome));
}

TEST(StepRules, GoalTestedAtTheRobotsEndPosition) {
  RewardParams p;
  // Start 0.5 m from the goal (outside the 0.3 m radius); moving 0.25 m toward it ends 0.25 m away.
  auto v = evaluate_step<double>(p, 0.0, 0.0, 0.3, 0.0, 0.5, 0.0, 1.0, nullptr, 0, 0.25, false, kInf);
  EXPECT_EQ(v.outcome, StepOutcome::kReachGoal);
  EXPECT_EQ(v.reward, 1.0);
  // Already within the radius but moving away past it: not reached.
  auto w = evaluate_step<double>(p, 0.0, 0.0, 0.3, 0.0, 0.2, 0.0, -1.0, nullptr, 0, 0.25, false, kInf);
  EXPECT_EQ(w.outcome, StepOutcome::kNothing);
  EXPECT_EQ(w.dmin, kInf);
}

TEST(StepRules, CollisionBeatsGoal) {
  RewardParams p;
  HumanKinematics<double> h{0.0, 0.5, 0.0, 0.0, 0.3};  // overlapping already
  auto v = evaluate_step<double>(p, 0.0, 0.0, 0.3, 0.0, 0.2, 0.0, 0.0, &h, 1, 0.25, false, kInf);
  EXPECT_EQ(v.outcome, StepOutcome::kCollision);
}

TEST(StepRules, DiscomfortRewardsOfBothKinds) {
  // Still human 0.7 m away: separation 0.1 m.
  RewardParams crowdnav;
  const auto a = one_human(0.7, 0.0, 0.0, 0.0, 0.0, 0.0, false, crowdnav);
  EXPECT_EQ(a.outcome, StepOutcome::kDanger);
  EXPECT_NEAR(a.reward, (0.1 - 0.2) * 0.5 * 0.25, 1e-12);
  RewardParams paper;
  paper.kind = RewardKind::kPaper;
  const auto b = one_human(0.7, 0.0, 0.0, 0.0, 0.0, 0.0, false, paper);
  EXPECT_EQ(b.outcome, StepOutcome::kDanger);
  EXPECT_NEAR(b.reward, -0.01 + 0.1 / 20.0, 1e-12);
  EXPECT_FALSE(is_terminal(b.outcome));
}

TEST(StepRules, WorldTimesOutAtTimeLimitMinusOne) {
  // A robot that never moves in an empty world: the step taken at t = 24 s
  // (time_limit 25 - 1) is the timeout, so the episode ends at 24.25 s.
  sim::WorldConfig cfg;
  cfg.human_num = 0;
  sim::CrowdWorld world(cfg);
  world.reset(sim::Phase::kTest, 0);
  int steps = 0;
  sim::StepResult r;
  do {
    r = world.step({0.0, 0.0});
    ++steps;
  } while (!r.done);
  EXPECT_EQ(r.outcome, StepOutcome::kTimeout);
  EXPECT_EQ(steps, 97);
  EXPECT_DOUBLE_EQ(world.global_time(), 24.25);
}

TEST(StepRules, WorldStepMovesAgentsAfterJudging) {
  sim::WorldConfig cfg;
  cfg.human_num = 0;
  sim::CrowdWorld world(cfg);
  world.reset(sim::Phase::kTest, 0);
  const sim::StepResult r = world.step({0.0, 1.0});
  EXPECT_EQ(r.outcome, StepOutcome::kNothing);
  EXPECT_DOUBLE_EQ(world.robot().py, -3.75);
  EXPECT_DOUBLE_EQ(world.robot().vy, 1.0);
  EXPECT_DOUBLE_EQ(world.global_time(), 0.25);
}

TEST(StepRules, PeekMatchesStepWithoutMoving) {
  sim::CrowdWorld world(sim::WorldConfig{});
  world.reset(sim::Phase::kTest, 5);
  for (int k = 0; k < 5; ++k) world.step({0.0, 0.5});
  std::vector<sim::ObservableState> next;
  const sim::FullState before = world.robot();
  const sim::StepResult peeked = world.peek({0.1, 0.9}, &next);
  EXPECT_EQ(world.robot().py, before.py);
  const sim::StepResult stepped = world.step({0.1, 0.9});
  EXPECT_EQ(peeked.outcome, stepped.outcome);
  EXPECT_EQ(peeked.reward, stepped.reward);
  ASSERT_EQ(next.size(), world.humans().size());
  for (std::size_t i = 0; i < next.size(); ++i) {
    EXPECT_EQ(next[i].px, world.humans()[i].px);
    EXPECT_EQ(next[i].py, world.humans()[i].py);
  }
}

}  // namespace
}  // namespace dsarl
