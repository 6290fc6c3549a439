// Scenario generation against CrowdNav's numpy seeding.
#include "dsarl/world/scenario.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "dsarl/world/world.hpp"

namespace dsarl::sim {
namespace {

struct Golden {
  Phase phase;
  unsigned index;
  double xy[5][2];
};

// From ../shared/reference/crowdnav.md §9.3 (an independent numpy
// re-implementation of crowd_sim.py, 6 decimals).
const Golden kGolden[] = {
    {Phase::kTest,
     0,
     {{-2.662556, -2.837985},
      {-3.602511, 0.158978},
      {3.767053, 0.745156},
      {1.887199, -3.111199},
      {-3.434023, 2.751288}}},
    {Phase::kTest,
     1,
     {{-1.618984, 3.44898},
      {-4.101756, 1.387031},
      {-2.68457, 3.307648},
      {-3.14611, -2.395944},
      {-3.568137, -0.093963}}},
    {Phase::kTest,
     2,
     {{2.717825, 2.814564},
      {-3.512284, -2.488272},
      {-2.860817, 2.848451},
      {-2.444593, 3.660516},
      {-1.780409, -3.871627}}},
    {Phase::kVal,
     0,
     {{-3.598146, -1.10491},
      {-3.304583, 1.992371},
      {-2.682673, 2.703396},
      {-3.214363, -2.087485},
      {1.073983, -3.458948}}},
};

TEST(Scenario, CircleCrossingMatchesCrowdNavGoldenStarts) {
  CrowdWorld world(WorldConfig{});
  for (const Golden& g : kGolden) {
    world.reset(g.phase, g.index);
    ASSERT_EQ(world.humans().size(), 5u);
    for (int i = 0; i < 5; ++i) {
      const FullState& h = world.humans()[static_cast<std::size_t>(i)];
      EXPECT_NEAR(h.px, g.xy[i][0], 5e-7) << to_string(g.phase) << " case " << g.index << " human " << i;
      EXPECT_NEAR(h.py, g.xy[i][1], 5e-7) << to_string(g.phase) << " case " << g.index << " human " << i;
      // Goal is the point reflection of the start, noise included.
      EXPECT_EQ(h.gx, -h.px);
      EXPECT_EQ(h.gy, -h.py);
      EXPECT_EQ(h.vx, 0.0);
      EXPECT_EQ(h.vy, 0.0);
    }
  }
}

TEST(Scenario, SeedsFollowCrowdNavOffsets) {
  EXPECT_EQ(case_seed(Phase::kTest, 0), 1000u);
  EXPECT_EQ(case_seed(Phase::kTest, 499), 1499u);
  EXPECT_EQ(case_seed(Phase::kVal, 0), 0u);
  EXPECT_EQ(case_seed(Phase::kVal, 99), 99u);
  EXPECT_EQ(case_seed(Phase::kTrain, 0), 2000u);
  EXPECT_EQ(case_seed(Phase::kTrain, 3000), 5000u);
  EXPECT_EQ(case_count(Phase::kTest), 500u);
  EXPECT_EQ(case_count(Phase::kVal), 100u);
}

TEST(Scenario, RobotStartsBelowAndHeadsUp) {
  CrowdWorld world(WorldConfig{});
  world.reset(Phase::kTest, 3);
  EXPECT_EQ(world.robot().px, 0.0);
  EXPECT_EQ(world.robot().py, -4.0);
  EXPECT_EQ(world.robot().gx, 0.0);
  EXPECT_EQ(world.robot().gy, 4.0);
  EXPECT_DOUBLE_EQ(world.robot().theta, M_PI / 2);
}

TEST(Scenario, CircleCrossingHonoursTheClearanceRules) {
  CrowdWorld world(WorldConfig{});
  for (unsigned c = 0; c < 500; ++c) {
    world.reset(Phase::kTest, c);
    std::vector<FullState> placed = {world.robot()};
    for (const FullState& h : world.humans()) {
      const double r = std::hypot(h.px, h.py);
      EXPECT_GT(r, 4.0 - 0.5 * std::sqrt(2.0) - 1e-9);
      EXPECT_LT(r, 4.0 + 0.5 * std::sqrt(2.0) + 1e-9);
      for (const FullState& a : placed) {
        EXPECT_GE(std::hypot(h.px - a.px, h.py - a.py), 0.8);
        EXPECT_GE(std::hypot(h.px - a.gx, h.py - a.gy), 0.8);
      }
      placed.push_back(h);
    }
  }
}

TEST(Scenario, SquareCrossingPutsGoalsOnTheOtherSide) {
  WorldConfig cfg;
  cfg.test_scenario = Scenario::kSquareCrossing;
  CrowdWorld world(cfg);
  for (unsigned c = 0; c < 200; ++c) {
    world.reset(Phase::kTest, c);
    for (const FullState& h : world.humans()) {
      EXPECT_LE(h.px * h.gx, 0.0);
      EXPECT_LE(std::fabs(h.px), 5.0);
      EXPECT_LE(std::fabs(h.py), 5.0);
      EXPECT_LE(std::fabs(h.gx), 5.0);
      EXPECT_LE(std::fabs(h.gy), 5.0);
    }
  }
}

TEST(Scenario, OvercrowdedSceneIsAClearErrorNotAHang) {
  WorldConfig cfg;
  cfg.human_num = 60;  // cannot fit with 0.8 m clearance on a 4 m circle
  ScenarioParams sp;
  sp.max_attempts_per_human = 2000;
  NumpyRandomState rng(1000);
  FullState robot;
  robot.py = -4;
  robot.gy = 4;
  robot.radius = 0.3;
  std::vector<FullState> humans;
  try {
    generate_humans(Scenario::kCircleCrossing, sp, robot, 60, rng, humans);
    FAIL() << "expected SceneError";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("too crowded"), std::string::npos);
  }
}

// Full golden tables written by a reference run of CrowdNav's own crowd_sim.py
// (see tests/data/README.md): every human start and goal of every case.
void check_golden_file(const std::string& file, Phase phase, Scenario scenario) {
  const std::string path = std::string(DSARL_TEST_DATA_DIR) + "/" + file;
  std::ifstream in(path);
  ASSERT_TRUE(in) << "missing golden file " << path;
  WorldConfig cfg;
  cfg.test_scenario = scenario;
  cfg.train_val_scenario = scenario;
  CrowdWorld world(cfg);
  std::string line;
  std::getline(in, line);  // header: case,seed,human,px,py,gx,gy
  int rows = 0;
  int current = -1;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream ls(line);
    std::string f[7];
    for (auto& x : f) std::getline(ls, x, ',');
    const int c = std::stoi(f[0]);
    const unsigned human = static_cast<unsigned>(std::stoi(f[2]));
    if (c != current) {
      world.reset(phase, static_cast<unsigned>(c));
      current = c;
      ASSERT_EQ(world.seed(), static_cast<unsigned>(std::stoul(f[1])));
    }
    ASSERT_LT(human, world.humans().size());
    const FullState& h = world.humans()[human];
    // Bit-exact in practice; 1e-12 allows numpy's own cos/sin to differ from
    // glibc in the last place.
    EXPECT_NEAR(h.px, std::stod(f[3]), 1e-12) << file << " case " << c << " human " << human;
    EXPECT_NEAR(h.py, std::stod(f[4]), 1e-12) << file << " case " << c << " human " << human;
    EXPECT_NEAR(h.gx, std::stod(f[5]), 1e-12) << file << " case " << c << " human " << human;
    EXPECT_NEAR(h.gy, std::stod(f[6]), 1e-12) << file << " case " << c << " human " << human;
    ++rows;
  }
  EXPECT_GT(rows, 0);
}

TEST(ScenarioGolden, AllCircleTestCasesMatchCrowdNav) {
  check_golden_file("scenarios_circle_test.csv", Phase::kTest, Scenario::kCircleCrossing);
}
TEST(ScenarioGolden, AllCircleValCasesMatchCrowdNav) {
  check_golden_file("scenarios_circle_val.csv", Phase::kVal, Scenario::kCircleCrossing);
}
TEST(ScenarioGolden, AllSquareTestCasesMatchCrowdNav) {
  check_golden_file("scenarios_square_test.csv", Phase::kTest, Scenario::kSquareCrossing);
}

}  // namespace
}  // namespace dsarl::sim
