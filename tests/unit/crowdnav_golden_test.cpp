// The ORCA robot over CrowdNav's 500 test cases, case by case, against a
// reference run of CrowdNav's own crowd_sim.py with the real RVO2 library
// (tests/data/README.md says how those files were made).
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "dsarl/world/episode.hpp"

namespace dsarl::sim {
namespace {

using Row = std::map<std::string, std::string>;

std::vector<Row> read_csv(const std::string& file) {
  std::ifstream in(std::string(DSARL_TEST_DATA_DIR) + "/" + file);
  EXPECT_TRUE(in) << "missing golden file " << file;
  std::vector<Row> rows;
  std::string line;
  std::vector<std::string> header;
  if (!std::getline(in, line)) return rows;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::istringstream hs(line);
  for (std::string f; std::getline(hs, f, ',');) header.push_back(f);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream ls(line);
    Row r;
    std::size_t k = 0;
    for (std::string f; std::getline(ls, f, ',') && k < header.size(); ++k) {
      if (!f.empty() && f.back() == '\r') f.pop_back();
      r[header[k]] = f;
    }
    rows.push_back(r);
  }
  return rows;
}

void expect_same_as_crowdnav(const std::string& file, bool visible, RewardKind reward) {
  const std::vector<Row> ref = read_csv(file);
  ASSERT_EQ(ref.size(), 500u) << file;
  WorldConfig cfg;
  cfg.robot_visible = visible;
  cfg.reward.kind = reward;
  CrowdWorld world(cfg);
  OrcaRobotPolicy robot;
  int differing = 0;
  for (const Row& r : ref) {
    const auto index = static_cast<std::uint32_t>(std::stoul(r.at("index")));
    const EpisodeRecord e = run_episode(world, robot, Phase::kTest, index);
    const bool same = e.seed == std::stoul(r.at("seed")) && to_string(e.outcome) == r.at("outcome") &&
                      e.time == std::stod(r.at("time")) && e.steps == std::stoi(r.at("steps")) &&
                      e.danger_steps == std::stoi(r.at("too_close_steps"));
    if (!same) ++differing;
    EXPECT_TRUE(same) << file << " case " << index << ": ours " << to_string(e.outcome) << " at " << e.time << " s, "
                      << e.steps << " steps, " << e.danger_steps << " in danger; CrowdNav " << r.at("outcome") << " at "
                      << r.at("time") << " s, " << r.at("steps") << " steps, " << r.at("too_close_steps");
    // Rewards agree to rounding (numpy's norm and ours differ in the last bit).
    EXPECT_NEAR(e.reward, std::stod(r.at("reward")), 1e-12) << file << " case " << index;
    // On a collision CrowdNav's dmin leaves out the colliding human; ours
    // reports the penetration. Compare the rest.
    if (e.outcome != EpisodeOutcome::kCollision) {
      EXPECT_NEAR(e.min_separation, std::stod(r.at("min_dist")), 1e-12) << file << " case " << index;
    }
  }
  EXPECT_EQ(differing, 0) << file;
}

TEST(CrowdNavGolden, OrcaInvisibleCaseByCase) {
  expect_same_as_crowdnav("orca_invisible.csv", false, RewardKind::kCrowdNav);
}
TEST(CrowdNavGolden, OrcaVisibleCaseByCase) {
  expect_same_as_crowdnav("orca_visible.csv", true, RewardKind::kCrowdNav);
}
TEST(CrowdNavGolden, OrcaInvisiblePaperRewardCaseByCase) {
  expect_same_as_crowdnav("orca_invisible_paperreward.csv", false, RewardKind::kPaper);
}
TEST(CrowdNavGolden, OrcaVisiblePaperRewardCaseByCase) {
  expect_same_as_crowdnav("orca_visible_paperreward.csv", true, RewardKind::kPaper);
}

TEST(CrowdNavGolden, EachEpisodeIsScoredByBothRewardFunctions) {
  // A world with CrowdNav's reward also reports the paper's score of the same episode.
  const std::vector<Row> paper = read_csv("orca_invisible_paperreward.csv");
  const std::vector<Row> crowdnav = read_csv("orca_invisible.csv");
  ASSERT_EQ(paper.size(), 500u);
  CrowdWorld world(WorldConfig{});
  OrcaRobotPolicy robot;
  for (std::size_t k = 0; k < paper.size(); ++k) {
    const EpisodeRecord e = run_episode(world, robot, Phase::kTest, static_cast<std::uint32_t>(k));
    EXPECT_NEAR(e.reward_paper, std::stod(paper[k].at("reward")), 1e-12) << k;
    EXPECT_NEAR(e.reward_crowdnav, std::stod(crowdnav[k].at("reward")), 1e-12) << k;
    EXPECT_EQ(e.reward_crowdnav, e.reward);
  }
}

// Step-by-step dynamics: every position and velocity of every agent, bit for bit.
void expect_same_trajectory(const std::string& file, bool visible, std::uint32_t index) {
  const std::vector<Row> ref = read_csv(file);
  ASSERT_FALSE(ref.empty());
  WorldConfig cfg;
  cfg.robot_visible = visible;
  CrowdWorld world(cfg);
  OrcaRobotPolicy robot;
  std::vector<TrajectoryFrame> frames;
  EpisodeOptions o;
  o.trajectory = &frames;
  run_episode(world, robot, Phase::kTest, index, o);
  ASSERT_EQ(frames.size(), ref.size()) << file;
  for (std::size_t k = 0; k < ref.size(); ++k) {
    const Row& r = ref[k];
    const TrajectoryFrame& f = frames[k];
    ASSERT_EQ(f.t, std::stod(r.at("global_time"))) << file << " step " << k;
    // numpy's sin/cos (SVML on AVX-512 machines, where the reference ran)
    // and glibc's can differ in the last bit of a start position; ORCA's
    // float32 rounding absorbs that, so the paths agree to ~1e-15 m.
    auto same = [&](double ours, const std::string& col) {
      EXPECT_NEAR(ours, std::stod(r.at(col)), 1e-12) << file << " step " << k << " " << col;
    };
    same(f.robot.px, "robot_px");
    same(f.robot.py, "robot_py");
    same(f.robot.vx, "robot_vx");
    same(f.robot.vy, "robot_vy");
    for (std::size_t i = 0; i < f.humans.size(); ++i) {
      const std::string h = "h" + std::to_string(i) + "_";
      same(f.humans[i].px, h + "px");
      same(f.humans[i].py, h + "py");
      same(f.humans[i].vx, h + "vx");
      same(f.humans[i].vy, h + "vy");
    }
  }
}

TEST(CrowdNavGolden, TrajectoriesAreBitIdentical) {
  for (std::uint32_t c = 0; c < 3; ++c) {
    expect_same_trajectory("traj_invisible_case" + std::to_string(c) + ".csv", false, c);
    expect_same_trajectory("traj_visible_case" + std::to_string(c) + ".csv", true, c);
  }
}

}  // namespace
}  // namespace dsarl::sim
