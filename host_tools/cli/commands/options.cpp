#include "options.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "dsarl/codegen/compare.hpp"
#include "dsarl/codegen/float_kernel.hpp"
#include "dsarl/codegen/int16_choice.hpp"
#include "dsarl/evaluation/text_file.hpp"
#include "dsarl/model/env_config.hpp"

namespace dsarl::cli {

void add_width_options(CLI::App* cmd, WidthArgs& w, const std::string& defaults) {
  struct WidthOption {
    const char* name;
    std::vector<int>* field;
    const char* help;
  };
  // A narrow network is what fits a microcontroller's control period.
  const WidthOption widths[] = {
      {"--mlp1", &w.mlp1, "sarl/dsarl: widths of mlp1, comma-separated"},
      {"--mlp2", &w.mlp2, "sarl/dsarl: widths of mlp2, ending like mlp1 for dsarl"},
      {"--attention", &w.attention, "sarl/dsarl: widths of the attention MLP, ending in 1"},
      {"--attention2", &w.attention2, "dsarl: widths of the robot-to-crowd attention MLP, ending in 1"},
      {"--mlp3", &w.mlp3, "sarl/dsarl: widths of the value MLP, ending in 1"}};
  for (const WidthOption& o : widths) {
    cmd->add_option(o.name, *o.field, std::string(o.help) + " (default: " + defaults + ")")
        ->delimiter(',')
        ->check(CLI::Range(1, 4096));
  }
}

void add_world_options(CLI::App* cmd, WorldArgs& w) {
  cmd->add_option(
         "--setting", w.setting,
         "invisible: humans ignore the robot; visible: humans avoid it too (default: invisible, or the model's)")
      ->check(CLI::IsMember({"invisible", "visible"}));
  cmd->add_option("--reward", w.reward,
                  "reward function: crowdnav (env.config) or paper (DSARL eq. 2) (default: crowdnav, or the model's)")
      ->check(CLI::IsMember({"crowdnav", "paper"}));
  cmd->add_option("--scenario", w.scenario, "scenario for every phase (default: the config's, circle_crossing)")
      ->check(CLI::IsMember({"circle_crossing", "square_crossing"}));
  cmd->add_option("--humans", w.humans, "number of humans (default: the config's, 5)")->check(CLI::Range(0, 100));
  cmd->add_option(
         "--config", w.config_path,
         "world config JSON (keys as CrowdNav's env.config; see README); --setting/--reward/--scenario/--humans "
         "given on the command line override it")
      ->check(CLI::ExistingFile);
}

sim::WorldConfig build_world(const WorldArgs& w, const CLI::App* cmd, sim::WorldConfig base) {
  sim::WorldConfig c = base;
  if (!w.config_path.empty()) c = model::load_world_config(w.config_path, base);
  if (cmd->count("--setting") > 0) c.robot_visible = w.setting == "visible";
  if (cmd->count("--reward") > 0) c.reward.kind = model::parse_reward_kind(w.reward, "--reward");
  if (!w.scenario.empty()) {
    c.test_scenario = c.train_val_scenario = model::parse_scenario(w.scenario, "--scenario");
  }
  if (w.humans >= 0) c.human_num = w.humans;
  sim::validate(c);
  return c;
}

void add_calibration_options(CLI::App* cmd, CalibrationArgs& a, codegen::CalibrationOptions& cal) {
  cmd->add_option("--calibration-episodes", cal.episodes,
                  "fixed point: training episodes the float policy runs to record activation ranges")
      ->check(CLI::Range(1u, 10000u))
      ->capture_default_str();
  cmd->add_option("--headroom", cal.headroom,
                  "fixed point: activation formats cover this multiple of the largest value seen")
      ->check(CLI::Range(1.0, 16.0))
      ->capture_default_str();
  cmd->add_option(
         "--channel-floor", cal.channel_floor,
         "fixed point: no channel's format covers less than this fraction of its tensor's largest value (x headroom)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--int16-layers", a.int16_layers,
                  "q8w16: the MLPs (mlp2) or layers (mlp3.0) that keep int16 weights, comma-separated; auto (the "
                  "default): chosen on the calibration episodes, moving one MLP at a time to int16 (the one that "
                  "agrees best) until the build reaches --int16-target; none: int8 weights everywhere (README, "
                  "Quantization)")
      ->delimiter(',');
  a.int16_target =
      cmd->add_option("--int16-target", cal.int16_target,
                      "q8w16 with --int16-layers auto: the share of the calibration decisions in which the "
                      "build must take the float policy's action")
          ->check(CLI::Range(0.0, 1.0))
          ->capture_default_str();
}

void apply_int16_options(const CalibrationArgs& a, bool q8w16, const std::string& only,
                         codegen::CalibrationOptions& cal) {
  const std::vector<std::string>& layers = a.int16_layers;
  if (!q8w16 && !layers.empty()) throw std::invalid_argument("--int16-layers: " + only);
  if (!q8w16 && a.int16_target->count() > 0) throw std::invalid_argument("--int16-target: " + only);
  const bool keyword = layers.size() == 1 && (layers[0] == "auto" || layers[0] == "none");
  for (const std::string& l : layers) {
    if (!keyword && (l == "auto" || l == "none")) {
      throw std::invalid_argument("--int16-layers: '" + l + "' stands alone, not among layer names");
    }
  }
  cal.choose_int16_layers = layers.empty() || layers[0] == "auto";
  cal.int16_layers = keyword ? std::vector<std::string>{} : layers;
  if (!cal.choose_int16_layers && a.int16_target->count() > 0) {
    throw std::invalid_argument("--int16-target: applies to --int16-layers auto only");
  }
}

std::shared_ptr<const codegen::QuantizedPolicy> quantized_tables(const model::Model& m, const std::string& precision,
                                                                 const codegen::CalibrationOptions& cal, int max_humans,
                                                                 bool quiet) {
  return codegen::quantize_in_memory(
      m, codegen::parse_precision(precision), cal, max_humans,
      [&](std::uint32_t d, std::uint32_t t) { print_progress("calibrate", d, t, quiet); },
      [&](const codegen::Int16Trial& t) {
        if (quiet) return;
        std::fprintf(stderr, "[int16 layers] %s: same action as float in %.4f of %lld calibration decisions\n",
                     codegen::layer_list(t.int16_layers, ",").c_str(), t.agreement, t.decisions);
      });
}

std::shared_ptr<codegen::DecisionEngine> kernel_engine(const model::Model& m, const std::string& precision,
                                                       const codegen::CalibrationOptions& cal, int max_humans,
                                                       bool quiet) {
  if (precision == "float32") {  // the float kernel: no calibration
    return codegen::make_float_engine(codegen::float_tables(m, max_humans));
  }
  return codegen::make_engine(quantized_tables(m, precision, cal, max_humans, quiet), codegen::EngineKind::kHoisted);
}

void print_progress(const char* what, std::uint32_t done, std::uint32_t total, bool quiet) {
  if (quiet) return;
  std::fprintf(stderr, "\r[%s] %u/%u", what, done, total);
  if (done == total) std::fprintf(stderr, "\n");
}

nlohmann::json read_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw sim::ConfigError(path + ": cannot open");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw sim::ConfigError(path + ": not valid JSON (" + e.what() + ")");
  }
}

void require_parent_folder(const std::string& path, const char* option) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent)) {
    throw sim::ConfigError(std::string(option) + ": folder " + parent.string() + " does not exist (create it first)");
  }
}

void write_json_file(const std::string& path, const nlohmann::json& j) {
  tools::write_text_file(path, j.dump(2) + "\n");
}

std::string method_name(const std::string& policy) {
  if (policy == "orca") return "ORCA";
  if (policy == "cadrl") return "CADRL";
  if (policy == "lstm_rl") return "LSTM-RL";
  if (policy == "sarl") return "SARL";
  if (policy == "dsarl") return "DSARL";
  return policy;
}

}  // namespace dsarl::cli
