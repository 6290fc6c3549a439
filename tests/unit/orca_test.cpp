// ORCA unit tests: the linear programs and two-agent encounters.
#include "dsarl/world/orca.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "dsarl/world/crowdnav_orca.hpp"
#include "dsarl/world/numpy_random.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::sim::orca {
namespace {

Agent make_agent(float px, float py, float vx, float vy, float pvx, float pvy, float radius = 0.31f,
                 float max_speed = 1.0f) {
  Agent a;
  a.position = {px, py};
  a.velocity = {vx, vy};
  a.pref_velocity = {pvx, pvy};
  a.radius = radius;
  a.max_speed = max_speed;
  return a;
}

// Advances every agent by one ORCA step (all decide, then all move), as RVO2's doStep().
void step_all(std::vector<Agent>& agents, const Params& p) {
  std::vector<Vec2f> v(agents.size());
  for (std::size_t i = 0; i < agents.size(); ++i) v[i] = compute_new_velocity(agents.data(), agents.size(), i, p);
  for (std::size_t i = 0; i < agents.size(); ++i) {
    agents[i].velocity = v[i];
    agents[i].position = agents[i].position + v[i] * p.time_step;
  }
}

TEST(OrcaLinearProgram, NoLinesGivesPreferredVelocityClippedToSpeed) {
  Vec2f r;
  EXPECT_EQ(linear_program2(nullptr, 0, 1.0f, Vec2f{0.3f, 0.4f}, false, r), 0u);
  EXPECT_FLOAT_EQ(r.x, 0.3f);
  EXPECT_FLOAT_EQ(r.y, 0.4f);
  EXPECT_EQ(linear_program2(nullptr, 0, 1.0f, Vec2f{3.0f, 4.0f}, false, r), 0u);
  EXPECT_NEAR(r.x, 0.6f, 1e-6);
  EXPECT_NEAR(r.y, 0.8f, 1e-6);
}

TEST(OrcaLinearProgram, SingleLineProjectsOntoIt) {
  // Permitted: y >= 0.5, the left of direction (1, 0) through (0, 0.5).
  Line l{{0.0f, 0.5f}, {1.0f, 0.0f}};
  Vec2f r;
  EXPECT_EQ(linear_program2(&l, 1, 2.0f, Vec2f{0.2f, 0.0f}, false, r), 1u);
  EXPECT_FLOAT_EQ(r.x, 0.2f);
  EXPECT_FLOAT_EQ(r.y, 0.5f);
}

TEST(OrcaLinearProgram, InfeasibleProgramFailsAndProgram3MinimisesViolation) {
  // y >= 0.5 and y <= -0.5 cannot both hold: LP2 fails on the second line,
  // LP3 must return the velocity whose worst violation is smallest: y = 0.
  Line lines[2] = {{{0.0f, 0.5f}, {1.0f, 0.0f}}, {{0.0f, -0.5f}, {-1.0f, 0.0f}}};
  Vec2f r;
  const std::size_t fail = linear_program2(lines, 2, 1.0f, Vec2f{0.0f, 0.0f}, false, r);
  ASSERT_EQ(fail, 1u);
  linear_program3(lines, 2, fail, 1.0f, r);
  EXPECT_NEAR(r.y, 0.0f, 1e-6);
  EXPECT_LE(std::sqrt(r.x * r.x + r.y * r.y), 1.0f + 1e-6f);
  // Both violations equal: 0.5 each.
  EXPECT_NEAR(det(lines[0].direction, lines[0].point - r), 0.5f, 1e-6);
  EXPECT_NEAR(det(lines[1].direction, lines[1].point - r), 0.5f, 1e-6);
}

TEST(OrcaLinearProgram, LineOutsideSpeedCircleIsInfeasibleIn1D) {
  Line l{{0.0f, 3.0f}, {1.0f, 0.0f}};  // y >= 3, speed limit 1
  Vec2f r{0.0f, 0.0f};
  EXPECT_FALSE(linear_program1(&l, 0, 1.0f, Vec2f{0.0f, 0.0f}, false, r));
}

TEST(Orca, ExactHeadOnPairNeverCollides) {
  // Perfect symmetry is ORCA's known deadlock (CrowdNav disabled the
  // perturbation that breaks it): the pair stops short, but never overlaps.
  Params p;
  std::vector<Agent> a = {make_agent(-3.0f, 0.0f, 0, 0, 1, 0), make_agent(3.0f, 0.0f, 0, 0, -1, 0)};
  float min_dist = 1e9f;
  for (int t = 0; t < 40; ++t) {
    step_all(a, p);
    min_dist = std::min(min_dist, length(a[0].position - a[1].position));
  }
  EXPECT_GT(min_dist, 0.62f - 1e-3f);
  EXPECT_FLOAT_EQ(a[0].position.x, -a[1].position.x);  // still mirror images
}

TEST(Orca, HeadOnPairPassesWithoutCollision) {
  Params p;
  std::vector<Agent> a = {make_agent(-3.0f, 0.0f, 0, 0, 1, 0), make_agent(3.0f, 0.05f, 0, 0, -1, 0)};
  float min_dist = 1e9f;
  for (int t = 0; t < 40; ++t) {
    // Agents keep wanting to reach the far side.
    a[0].pref_velocity = {1.0f, 0.0f};
    a[1].pref_velocity = {-1.0f, 0.0f};
    step_all(a, p);
    min_dist = std::min(min_dist, length(a[0].position - a[1].position));
  }
  EXPECT_GT(min_dist, 0.62f - 1e-3f);  // never closer than the combined radius
  EXPECT_GT(a[0].position.x, 2.0f);    // both got past each other
  EXPECT_LT(a[1].position.x, -2.0f);
}

TEST(Orca, SymmetricCrossingStaysSymmetric) {
  // Two agents crossing at right angles, mirror images about the diagonal y = x.
  Params p;
  std::vector<Agent> a = {make_agent(-3.0f, 0.0f, 0, 0, 1, 0), make_agent(0.0f, -3.0f, 0, 0, 0, 1)};
  float min_dist = 1e9f;
  for (int t = 0; t < 40; ++t) {
    step_all(a, p);
    EXPECT_NEAR(a[0].position.x, a[1].position.y, 1e-4);
    EXPECT_NEAR(a[0].position.y, a[1].position.x, 1e-4);
    min_dist = std::min(min_dist, length(a[0].position - a[1].position));
  }
  EXPECT_GT(min_dist, 0.62f - 1e-3f);
}

TEST(Orca, OverlappingAgentsPushApart) {
  Params p;
  std::vector<Agent> a = {make_agent(0.0f, 0.0f, 0, 0, 0, 0), make_agent(0.3f, 0.0f, 0, 0, 0, 0)};
  const Vec2f v0 = compute_new_velocity(a.data(), 2, 0, p);
  EXPECT_LT(v0.x, 0.0f);  // agent 0 moves away from agent 1
}

// Worst |v| / max_speed over random crowded configurations (overlaps and
// infeasible programs included, so LP3 runs often).
double worst_speed_ratio(bool strict) {
  dsarl::sim::NumpyRandomState rng(42);
  Params p;
  p.strict_speed_limit = strict;
  double worst = 0.0;
  for (int trial = 0; trial < 5000; ++trial) {
    const int n = 2 + static_cast<int>(rng.choice(10));
    std::vector<Agent> a;
    for (int i = 0; i < n; ++i) {
      const float max_speed = static_cast<float>(rng.uniform(0.2, 1.5));
      a.push_back(make_agent(static_cast<float>(rng.uniform(-2, 2)), static_cast<float>(rng.uniform(-2, 2)),
                             static_cast<float>(rng.uniform(-1, 1)), static_cast<float>(rng.uniform(-1, 1)),
                             static_cast<float>(rng.uniform(-2, 2)), static_cast<float>(rng.uniform(-2, 2)),
                             static_cast<float>(rng.uniform(0.1, 0.5)), max_speed));
    }
    for (int i = 0; i < n; ++i) {
      const Vec2f v = compute_new_velocity(a.data(), a.size(), static_cast<std::size_t>(i), p);
      EXPECT_TRUE(std::isfinite(v.x) && std::isfinite(v.y));
      worst = std::max(worst, static_cast<double>(length(v)) / a[static_cast<std::size_t>(i)].max_speed);
    }
  }
  return worst;
}

TEST(Orca, StrictSpeedLimitHoldsEverywhere) { EXPECT_LE(worst_speed_ratio(true), 1.0 + 1e-6); }

TEST(Orca, RvoCompatibleModeOvershootsOnlyInDegenerateCases) {
  // Documents RVO2's float32 behaviour that CrowdNav inherits (see
  // Params::strict_speed_limit): the compatible mode does overshoot here.
  EXPECT_GT(worst_speed_ratio(false), 1.01);
}

TEST(Orca, SpeedLimitInCrowdNavScenes) {
  // In CrowdNav's own scenes the compatible mode stays within 0.1% of v_pref.
  for (const bool visible : {false, true}) {
    WorldConfig cfg;
    cfg.robot_visible = visible;
    CrowdWorld world(cfg);
    double worst = 0.0;
    for (unsigned c = 0; c < 500; ++c) {
      world.reset(Phase::kTest, c);
      for (int t = 0; t < 96; ++t) {
        const double dy = world.robot().gy - world.robot().py;
        if (world.step({0.0, std::min(1.0, dy * 4.0)}).done) break;
        for (const FullState& h : world.humans()) worst = std::max(worst, std::hypot(h.vx, h.vy) / h.v_pref);
      }
    }
    EXPECT_LT(worst, 1.001) << (visible ? "visible" : "invisible");
    EXPECT_GT(worst, 0.99);  // humans do walk at their preferred speed
  }
}

TEST(Orca, NeighboursAreTheClosestWithinRange) {
  Params p;
  p.max_neighbors = 2;
  p.neighbor_dist = 5.0f;
  std::vector<Agent> a = {make_agent(0, 0, 0, 0, 0, 0), make_agent(3, 0, 0, 0, 0, 0), make_agent(1, 0, 0, 0, 0, 0),
                          make_agent(6, 0, 0, 0, 0, 0), make_agent(0, 2, 0, 0, 0, 0)};
  std::array<std::size_t, kMaxLines> out{};
  ASSERT_EQ(select_neighbors(a.data(), a.size(), 0, p, out), 2u);
  EXPECT_EQ(out[0], 2u);  // distance 1
  EXPECT_EQ(out[1], 4u);  // distance 2; agent 1 (3 m) is pushed out, agent 3 (6 m) out of range
}

TEST(CrowdNavOrca, AgentAloneWalksToGoalAtUnitSpeedCappedByVpref) {
  FullState s;
  s.px = 0;
  s.py = 0;
  s.gx = 3;
  s.gy = 4;
  s.radius = 0.3;
  s.v_pref = 0.5;
  const Vec2d v = crowdnav_orca_velocity(s, nullptr, 0, CrowdNavOrcaParams{});
  EXPECT_NEAR(v.x, 0.3, 1e-6);  // unit direction (0.6, 0.8) clipped to v_pref 0.5
  EXPECT_NEAR(v.y, 0.4, 1e-6);
  s.gx = 0.3;  // closer than 1 m: preferred velocity is the residual itself
  s.gy = 0.0;
  s.v_pref = 1.0;
  const Vec2d w = crowdnav_orca_velocity(s, nullptr, 0, CrowdNavOrcaParams{});
  EXPECT_NEAR(w.x, 0.3, 1e-6);
  EXPECT_NEAR(w.y, 0.0, 1e-7);
}

}  // namespace
}  // namespace dsarl::sim::orca
