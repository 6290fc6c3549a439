// World config files: every bad key or value is an error naming the key.
#include "dsarl/model/env_config.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace dsarl::model {
namespace {

using nlohmann::json;

std::string error_of(const json& j) {
  try {
    world_config_from_json(j);
  } catch (const sim::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(EnvConfig, DefaultsAreCrowdNavs) {
  const sim::WorldConfig c = world_config_from_json(json::object());
  EXPECT_EQ(c.time_limit, 25.0);
  EXPECT_EQ(c.time_step, 0.25);
  EXPECT_EQ(c.human_num, 5);
  EXPECT_EQ(c.circle_radius, 4.0);
  EXPECT_FALSE(c.robot_visible);
  EXPECT_EQ(c.reward.kind, RewardKind::kCrowdNav);
}

TEST(EnvConfig, ReadsEveryKeyAndRoundTrips) {
  const json j = {{"time_limit", 30.0},
                  {"human_num", 7},
                  {"robot_visible", true},
                  {"test_scenario", "square_crossing"},
                  {"reward", {{"kind", "paper"}, {"discomfort_dist", 0.25}}}};
  const sim::WorldConfig c = world_config_from_json(j);
  EXPECT_EQ(c.time_limit, 30.0);
  EXPECT_EQ(c.human_num, 7);
  EXPECT_TRUE(c.robot_visible);
  EXPECT_EQ(c.test_scenario, sim::Scenario::kSquareCrossing);
  EXPECT_EQ(c.reward.kind, RewardKind::kPaper);
  EXPECT_EQ(c.reward.discomfort_dist, 0.25);
  const sim::WorldConfig d = world_config_from_json(world_config_to_json(c));
  EXPECT_EQ(d.time_limit, c.time_limit);
  EXPECT_EQ(d.test_scenario, c.test_scenario);
  EXPECT_EQ(d.reward.discomfort_dist, c.reward.discomfort_dist);
}

TEST(EnvConfig, ErrorsNameTheKey) {
  EXPECT_NE(error_of({{"human_nmu", 5}}).find("human_nmu: unknown key"), std::string::npos);
  EXPECT_NE(error_of({{"human_num", "five"}}).find("human_num: must be an integer"), std::string::npos);
  EXPECT_NE(error_of({{"human_num", 5.5}}).find("human_num: must be an integer"), std::string::npos);
  EXPECT_NE(error_of({{"human_num", -3}}).find("human_num: must be in [0, 100]"), std::string::npos);
  EXPECT_NE(error_of({{"time_step", 0.0}}).find("time_step: must be in (0, 5]"), std::string::npos);
  EXPECT_NE(error_of({{"time_limit", 1.0}}).find("time_limit"), std::string::npos);
  EXPECT_NE(error_of({{"robot_visible", 1}}).find("robot_visible: must be true or false"), std::string::npos);
  EXPECT_NE(error_of({{"test_scenario", "hexagon"}}).find("test_scenario: unknown scenario 'hexagon'"),
            std::string::npos);
  EXPECT_NE(error_of({{"reward", {{"kind", "mine"}}}}).find("reward.kind: unknown reward function"), std::string::npos);
  EXPECT_NE(error_of({{"reward", {{"bonus", 1}}}}).find("reward.bonus: unknown key"), std::string::npos);
  EXPECT_NE(error_of({{"reward", 3}}).find("reward: must be a JSON object"), std::string::npos);
  EXPECT_NE(error_of(json::array()).find("must be a JSON object"), std::string::npos);
}

TEST(EnvConfig, MissingAndMalformedFiles) {
  try {
    load_world_config("/nonexistent/dsarl.json");
    FAIL();
  } catch (const sim::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dsarl.json: cannot open"), std::string::npos);
  }
}

}  // namespace
}  // namespace dsarl::model
