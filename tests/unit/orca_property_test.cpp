// Property: over many seeded scenes, ORCA humans never overlap one another by
// more than a small tolerance (ORCA itself guarantees no overlap up to its
// discrete step and float rounding).
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "dsarl/world/world.hpp"

namespace dsarl::sim {
namespace {

double worst_human_overlap(const WorldConfig& cfg, Phase phase, unsigned first, unsigned count, int steps) {
  CrowdWorld world(cfg);
  double worst = 0.0;  // largest penetration depth seen, metres
  for (unsigned c = first; c < first + count; ++c) {
    world.reset(phase, c);
    for (int t = 0; t < steps; ++t) {
      // The robot walks straight to its goal; invisible or visible per config.
      const double dy = world.robot().gy - world.robot().py;
      world.step({0.0, std::clamp(dy / world.config().time_step, -1.0, 1.0)});
      const auto& h = world.humans();
      for (std::size_t i = 0; i < h.size(); ++i) {
        for (std::size_t j = i + 1; j < h.size(); ++j) {
          const double gap = std::hypot(h[i].px - h[j].px, h[i].py - h[j].py) - h[i].radius - h[j].radius;
          worst = std::max(worst, -gap);
        }
      }
    }
  }
  return worst;
}

TEST(OrcaProperty, HumansNeverOverlapInCircleCrossing) {
  WorldConfig cfg;
  EXPECT_LT(worst_human_overlap(cfg, Phase::kTrain, 0, 300, 80), 0.01);
}

TEST(OrcaProperty, HumansNeverOverlapWithAVisibleRobot) {
  WorldConfig cfg;
  cfg.robot_visible = true;
  EXPECT_LT(worst_human_overlap(cfg, Phase::kTrain, 300, 200, 80), 0.01);
}

TEST(OrcaProperty, HumansBarelyOverlapInDenseSquareCrossing) {
  // 20 humans in 10 m x 10 m: some steps have no feasible ORCA velocity and
  // LP3 minimises the violation instead, so a few centimetres of penetration
  // occur (2.8 cm worst measured over these scenes); never more than 5 cm.
  WorldConfig cfg;
  cfg.test_scenario = Scenario::kSquareCrossing;
  cfg.human_num = 20;
  EXPECT_LT(worst_human_overlap(cfg, Phase::kTest, 0, 60, 80), 0.05);
}

TEST(OrcaProperty, WorldIsDeterministic) {
  WorldConfig cfg;
  CrowdWorld a(cfg), b(cfg);
  a.reset(Phase::kTest, 17);
  b.reset(Phase::kTest, 17);
  for (int t = 0; t < 60; ++t) {
    a.step({0.0, 0.7});
    b.step({0.0, 0.7});
  }
  for (std::size_t i = 0; i < a.humans().size(); ++i) {
    EXPECT_EQ(a.humans()[i].px, b.humans()[i].px);
    EXPECT_EQ(a.humans()[i].py, b.humans()[i].py);
  }
}

}  // namespace
}  // namespace dsarl::sim
