// World configuration from a JSON file, with every key checked.
#pragma once

#include <string>

#include <nlohmann/json_fwd.hpp>

#include "dsarl/world/world.hpp"

namespace dsarl::model {

// The documented keys (all optional; defaults are CrowdNav's env.config):
//   time_limit, time_step, human_num, circle_radius, square_width,
//   human_radius, human_v_pref, randomize_attributes, robot_radius,
//   robot_v_pref, robot_visible, train_val_scenario, test_scenario
//   ("circle_crossing" | "square_crossing"),
//   reward: { kind ("crowdnav" | "paper"), success_reward, collision_penalty,
//             discomfort_dist, discomfort_penalty_factor }
// Unknown keys, wrong types and out-of-range values throw sim::ConfigError
// naming the key.
sim::WorldConfig world_config_from_json(const nlohmann::json& j, sim::WorldConfig base = {});
sim::WorldConfig load_world_config(const std::string& path, sim::WorldConfig base = {});
nlohmann::json world_config_to_json(const sim::WorldConfig& c);

sim::Scenario parse_scenario(const std::string& name, const std::string& field);
RewardKind parse_reward_kind(const std::string& name, const std::string& field);
const char* to_string(RewardKind k);

}  // namespace dsarl::model
