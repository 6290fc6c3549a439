#include "dsarl/model/env_config.hpp"

#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

namespace dsarl::model {

using nlohmann::json;
using sim::ConfigError;

namespace {

void check_keys(const json& j, const std::set<std::string>& allowed, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (allowed.count(it.key()) == 0) {
      std::string list;
      for (const std::string& k : allowed) list += (list.empty() ? "" : ", ") + k;
      throw ConfigError(where + it.key() + ": unknown key (allowed: " + list + ")");
    }
  }
}

double get_number(const json& j, const char* key, double fallback, const std::string& where) {
  if (!j.contains(key)) return fallback;
  const json& v = j.at(key);
  if (!v.is_number()) throw ConfigError(where + key + ": must be a number, got " + std::string(v.type_name()));
  return v.get<double>();
}

bool get_bool(const json& j, const char* key, bool fallback, const std::string& where) {
  if (!j.contains(key)) return fallback;
  const json& v = j.at(key);
  if (!v.is_boolean()) throw ConfigError(where + key + ": must be true or false, got " + std::string(v.type_name()));
  return v.get<bool>();
}

std::string get_string(const json& j, const char* key, const std::string& fallback, const std::string& where) {
  if (!j.contains(key)) return fallback;
  const json& v = j.at(key);
  if (!v.is_string()) throw ConfigError(where + key + ": must be a string, got " + std::string(v.type_name()));
  return v.get<std::string>();
}

int get_int(const json& j, const char* key, int fallback, const std::string& where) {
  if (!j.contains(key)) return fallback;
  const json& v = j.at(key);
  if (!v.is_number_integer()) throw ConfigError(where + key + ": must be an integer, got " + v.dump());
  const auto x = v.get<long long>();
  if (x < -1000000 || x > 1000000) throw ConfigError(where + key + ": out of range, got " + v.dump());
  return static_cast<int>(x);
}

}  // namespace

const char* to_string(RewardKind k) { return k == RewardKind::kPaper ? "paper" : "crowdnav"; }

sim::Scenario parse_scenario(const std::string& name, const std::string& field) {
  if (name == "circle_crossing" || name == "circle") return sim::Scenario::kCircleCrossing;
  if (name == "square_crossing" || name == "square") return sim::Scenario::kSquareCrossing;
  throw ConfigError(field + ": unknown scenario '" + name + "' (allowed: circle_crossing, square_crossing)");
}

RewardKind parse_reward_kind(const std::string& name, const std::string& field) {
  if (name == "crowdnav") return RewardKind::kCrowdNav;
  if (name == "paper") return RewardKind::kPaper;
  throw ConfigError(field + ": unknown reward function '" + name + "' (allowed: crowdnav, paper)");
}

sim::WorldConfig world_config_from_json(const json& j, sim::WorldConfig c) {
  if (!j.is_object()) throw ConfigError("config: must be a JSON object");
  check_keys(j,
             {"time_limit", "time_step", "human_num", "circle_radius", "square_width", "human_radius", "human_v_pref",
              "randomize_attributes", "robot_radius", "robot_v_pref", "robot_visible", "train_val_scenario",
              "test_scenario", "reward"},
             "");
  c.time_limit = get_number(j, "time_limit", c.time_limit, "");
  c.time_step = get_number(j, "time_step", c.time_step, "");
  c.human_num = get_int(j, "human_num", c.human_num, "");
  c.circle_radius = get_number(j, "circle_radius", c.circle_radius, "");
  c.square_width = get_number(j, "square_width", c.square_width, "");
  c.human_radius = get_number(j, "human_radius", c.human_radius, "");
  c.human_v_pref = get_number(j, "human_v_pref", c.human_v_pref, "");
  c.randomize_attributes = get_bool(j, "randomize_attributes", c.randomize_attributes, "");
  c.robot_radius = get_number(j, "robot_radius", c.robot_radius, "");
  c.robot_v_pref = get_number(j, "robot_v_pref", c.robot_v_pref, "");
  c.robot_visible = get_bool(j, "robot_visible", c.robot_visible, "");
  c.train_val_scenario = parse_scenario(get_string(j, "train_val_scenario", sim::to_string(c.train_val_scenario), ""),
                                        "train_val_scenario");
  c.test_scenario =
      parse_scenario(get_string(j, "test_scenario", sim::to_string(c.test_scenario), ""), "test_scenario");
  if (j.contains("reward")) {
    const json& r = j.at("reward");
    const std::string w = "reward.";
    if (!r.is_object()) throw ConfigError("reward: must be a JSON object");
    check_keys(r, {"kind", "success_reward", "collision_penalty", "discomfort_dist", "discomfort_penalty_factor"}, w);
    c.reward.kind = parse_reward_kind(get_string(r, "kind", to_string(c.reward.kind), w), "reward.kind");
    c.reward.success_reward = get_number(r, "success_reward", c.reward.success_reward, w);
    c.reward.collision_penalty = get_number(r, "collision_penalty", c.reward.collision_penalty, w);
    c.reward.discomfort_dist = get_number(r, "discomfort_dist", c.reward.discomfort_dist, w);
    c.reward.discomfort_penalty_factor =
        get_number(r, "discomfort_penalty_factor", c.reward.discomfort_penalty_factor, w);
  }
  sim::validate(c);
  return c;
}

sim::WorldConfig load_world_config(const std::string& path, sim::WorldConfig base) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open config file");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    throw ConfigError(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  try {
    return world_config_from_json(j, base);
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

json world_config_to_json(const sim::WorldConfig& c) {
  return json{{"time_limit", c.time_limit},
              {"time_step", c.time_step},
              {"human_num", c.human_num},
              {"circle_radius", c.circle_radius},
              {"square_width", c.square_width},
              {"human_radius", c.human_radius},
              {"human_v_pref", c.human_v_pref},
              {"randomize_attributes", c.randomize_attributes},
              {"robot_radius", c.robot_radius},
              {"robot_v_pref", c.robot_v_pref},
              {"robot_visible", c.robot_visible},
              {"train_val_scenario", sim::to_string(c.train_val_scenario)},
              {"test_scenario", sim::to_string(c.test_scenario)},
              {"reward",
               {{"kind", to_string(c.reward.kind)},
                {"success_reward", c.reward.success_reward},
                {"collision_penalty", c.reward.collision_penalty},
                {"discomfort_dist", c.reward.discomfort_dist},
                {"discomfort_penalty_factor", c.reward.discomfort_penalty_factor}}}};
}

}  // namespace dsarl::model
