// Options and helpers that several `dsarl` subcommands share: the world
// options, the calibration of fixed-point engines, the in-memory kernels.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json_fwd.hpp>

#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/codegen/quantize.hpp"
#include "dsarl/model/model.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::cli {

// Exit codes: 0 success, 1 runtime failure (I/O, scene), 2 bad usage, config
// or weights file (program_exit.hpp's kExitUsage).
inline constexpr int kExitFailure = 1;

inline constexpr const char* kPolicyHelp = "robot policy: orca, or a weights file (weights/NAME.json)";

// --setting, --reward, --scenario, --humans, --config.
struct WorldArgs {
  std::string setting = "invisible";
  std::string reward = "crowdnav";
  std::string scenario;  // empty: from config (default circle_crossing)
  std::string config_path;
  int humans = -1;
};
void add_world_options(CLI::App* cmd, WorldArgs& w);
// The world: `base` (CrowdNav's defaults, or a model's training world), then
// the config file, then explicit options.
sim::WorldConfig build_world(const WorldArgs& w, const CLI::App* cmd, sim::WorldConfig base = {});

// --mlp1, --mlp2, --attention, --attention2, --mlp3: SARL/DSARL layer widths
// (train for a new network, distill for the student). Empty: the default's.
struct WidthArgs {
  std::vector<int> mlp1, mlp2, attention, attention2, mlp3;
};
// `defaults` says what an omitted option keeps (the help's "(default ...)").
void add_width_options(CLI::App* cmd, WidthArgs& w, const std::string& defaults);
inline constexpr const char* kWidthOptionNames[] = {"--mlp1", "--mlp2", "--attention", "--attention2", "--mlp3"};

// --calibration-episodes, --headroom, --channel-floor, --int16-layers and
// --int16-target: the same options, with the same help, for eval, codegen
// and compare.
struct CalibrationArgs {
  std::vector<std::string> int16_layers;
  CLI::Option* int16_target = nullptr;
};
void add_calibration_options(CLI::App* cmd, CalibrationArgs& a, codegen::CalibrationOptions& cal);
// Sets `cal`'s int16 layers from the options; `q8w16` says whether the
// command builds a q8w16 engine, `only` how to say which options need one.
void apply_int16_options(const CalibrationArgs& a, bool q8w16, const std::string& only,
                         codegen::CalibrationOptions& cal);

// Calibrated and quantized exactly as `dsarl codegen` does, with progress on
// stderr: the calibration episodes, then any q8w16 build measured while
// choosing its int16 layers.
std::shared_ptr<const codegen::QuantizedPolicy> quantized_tables(const model::Model& m, const std::string& precision,
                                                                 const codegen::CalibrationOptions& cal, int max_humans,
                                                                 bool quiet);
// The engine a generated kernel of `precision` runs, over in-memory tables:
// q16/q8w16 quantized exactly as `dsarl codegen` would (same calibration),
// running the hoisted engine; float32 the float engine on the tensors.
std::shared_ptr<codegen::DecisionEngine> kernel_engine(const model::Model& m, const std::string& precision,
                                                       const codegen::CalibrationOptions& cal, int max_humans,
                                                       bool quiet);

// "[what] done/total" on stderr, in place; a newline at the end.
void print_progress(const char* what, std::uint32_t done, std::uint32_t total, bool quiet);
void write_json_file(const std::string& path, const nlohmann::json& j);
// A JSON file (a schedule): sim::ConfigError "PATH: cannot open" or "PATH: not valid JSON (...)".
nlohmann::json read_json_file(const std::string& path);
// A run writes its checkpoint minutes in and its output hours in: a missing
// folder is refused before any work (sim::ConfigError naming `option`).
void require_parent_folder(const std::string& path, const char* option);
// The paper's name of a policy (SARL, LSTM-RL, ...), for table rows and titles.
std::string method_name(const std::string& policy);

}  // namespace dsarl::cli
