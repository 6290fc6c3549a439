// dsarl: the project's command-line tool. Each subcommand is a thin layer over
// a library function in host_tools/ or firmware_sim/.
#include <sys/personality.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "dsarl/codegen/compare.hpp"
#include "dsarl/codegen/emit.hpp"
#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/codegen/float_kernel.hpp"
#include "dsarl/codegen/int16_choice.hpp"
#include "dsarl/codegen/quantize.hpp"
#include "dsarl/model/model.hpp"
#include "dsarl/model/value_net.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/sim/episode.hpp"
#include "dsarl/tools/decode.hpp"
#include "dsarl/tools/env_config.hpp"
#include "dsarl/tools/eval.hpp"
#include "dsarl/tools/tables.hpp"
#include "dsarl/tools/text_file.hpp"
#include "dsarl/tools/trajectory_figure.hpp"
#include "fil_command.hpp"
#include "program_exit.hpp"
#ifdef DSARL_HAVE_TORCH
#include "dsarl/model/crowdnav_import.hpp"
#include "dsarl/trainer/openblas_core.hpp"
#include "dsarl/trainer/trainer.hpp"
#endif

namespace {

// Exit codes: 0 success, 1 runtime failure (I/O, scene), 2 bad usage, config or weights file.
constexpr int kExitFailure = 1;
using dsarl::tools::kExitUsage;

struct WorldArgs {
  std::string setting = "invisible";
  std::string reward = "crowdnav";
  std::string scenario;  // empty: from config (default circle_crossing)
  std::string config_path;
  int humans = -1;
};

void add_world_options(CLI::App* cmd, WorldArgs& w) {
  cmd->add_option("--setting", w.setting,
                  "invisible: humans ignore the robot; visible: humans avoid it too (default: invisible, or the model's)")
      ->check(CLI::IsMember({"invisible", "visible"}));
  cmd->add_option("--reward", w.reward, "reward function: crowdnav (env.config) or paper (DSARL eq. 2) (default: crowdnav, or the model's)")
      ->check(CLI::IsMember({"crowdnav", "paper"}));
  cmd->add_option("--scenario", w.scenario, "scenario for every phase (default: the config's, circle_crossing)")
      ->check(CLI::IsMember({"circle_crossing", "square_crossing"}));
  cmd->add_option("--humans", w.humans, "number of humans (default: the config's, 5)")->check(CLI::Range(0, 100));
  cmd->add_option("--config", w.config_path,
                  "world config JSON (keys as CrowdNav's env.config; see README); --setting/--reward/--scenario/--humans "
                  "given on the command line override it")
      ->check(CLI::ExistingFile);
}

// The world: `base` (CrowdNav's defaults, or a model's training world), then
// the config file, then explicit options.
dsarl::sim::WorldConfig build_world(const WorldArgs& w, const CLI::App* cmd, dsarl::sim::WorldConfig base = {}) {
  dsarl::sim::WorldConfig c = base;
  if (!w.config_path.empty()) c = dsarl::tools::load_world_config(w.config_path, base);
  if (cmd->count("--setting") > 0) c.robot_visible = w.setting == "visible";
  if (cmd->count("--reward") > 0) c.reward.kind = dsarl::tools::parse_reward_kind(w.reward, "--reward");
  if (!w.scenario.empty()) {
    c.test_scenario = c.train_val_scenario = dsarl::tools::parse_scenario(w.scenario, "--scenario");
  }
  if (w.humans >= 0) c.human_num = w.humans;
  dsarl::sim::validate(c);
  return c;
}

void write_json_file(const std::string& path, const nlohmann::json& j) { dsarl::tools::write_text_file(path, j.dump(2) + "\n"); }

std::string method_name(const std::string& policy) {
  if (policy == "orca") return "ORCA";
  if (policy == "cadrl") return "CADRL";
  if (policy == "lstm_rl") return "LSTM-RL";
  if (policy == "sarl") return "SARL";
  if (policy == "dsarl") return "DSARL";
  return policy;
}

const char* kPolicyHelp = "robot policy: orca, or a weights file (weights/NAME.json)";

// dsarl value: V and attention weights for given rows, to check our networks against another implementation.
int run_value(const std::string& weights, const std::string& input) {
  const dsarl::model::Model m = dsarl::model::load_model(weights);
  std::ifstream in(input);
  if (!in) throw std::invalid_argument("--input: cannot open " + input);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw std::invalid_argument("--input: " + input + " is not valid JSON (" + e.what() + ")");
  }
  const int dim = m.arch.input_dim();
  if (!j.is_array() || j.empty()) throw std::invalid_argument("--input: must be a non-empty array batch x humans x " + std::to_string(dim));
  const std::size_t humans = j[0].is_array() ? j[0].size() : 0;
  if (humans == 0) throw std::invalid_argument("--input: every batch element needs at least one human row");
  std::vector<float> rows;
  for (std::size_t b = 0; b < j.size(); ++b) {
    if (!j[b].is_array() || j[b].size() != humans) {
      throw std::invalid_argument("--input: batch element " + std::to_string(b) + " must have " + std::to_string(humans) + " human rows");
    }
    for (std::size_t h = 0; h < humans; ++h) {
      const auto& row = j[b][h];
      if (!row.is_array() || row.size() != static_cast<std::size_t>(dim)) {
        throw std::invalid_argument("--input: row [" + std::to_string(b) + "][" + std::to_string(h) + "] must have " +
                                    std::to_string(dim) + " numbers (the model's input_dim)");
      }
      for (const auto& v : row) {
        if (!v.is_number()) throw std::invalid_argument("--input: row [" + std::to_string(b) + "][" + std::to_string(h) + "] holds a non-number");
        rows.push_back(v.get<float>());
      }
    }
  }
  dsarl::model::ValueNetwork net(m);
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t b = 0; b < j.size(); ++b) {
    float v = 0.0f;
    dsarl::model::AttentionWeights att;
    net.values(rows.data() + b * humans * dim, 1, static_cast<int>(humans), &v, &att);
    nlohmann::json e = {{"value", v}};
    if (!att.alpha.empty()) e["alpha"] = att.alpha;
    if (!att.beta.empty()) e["beta"] = att.beta;
    out.push_back(e);
  }
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

void print_progress(const char* what, std::uint32_t done, std::uint32_t total, bool quiet) {
  if (quiet) return;
  std::fprintf(stderr, "\r[%s] %u/%u", what, done, total);
  if (done == total) std::fprintf(stderr, "\n");
}

// --int16-layers and --int16-target, the same for eval, codegen and compare.
struct Int16Args {
  std::vector<std::string> layers;
  CLI::Option* target = nullptr;
};

void add_int16_options(CLI::App* app, Int16Args& a, dsarl::codegen::CalibrationOptions& cal) {
  app->add_option("--int16-layers", a.layers,
                  "q8w16: the MLPs (mlp2) or layers (mlp3.0) that keep int16 weights, comma-separated; auto (the "
                  "default): chosen on the calibration episodes, moving one MLP at a time to int16 (the one that "
                  "agrees best) until the build reaches --int16-target; none: int8 weights everywhere (README, "
                  "Quantization)")
      ->delimiter(',');
  a.target = app->add_option("--int16-target", cal.int16_target,
                             "q8w16 with --int16-layers auto: the share of the calibration decisions in which the "
                             "build must take the float policy's action")
                 ->check(CLI::Range(0.0, 1.0))
                 ->capture_default_str();
}

// Sets `cal` from the options; `q8w16` says whether the command builds a
// q8w16 engine, `only` how to say which options need one.
void apply_int16_options(const Int16Args& a, bool q8w16, const std::string& only, dsarl::codegen::CalibrationOptions& cal) {
  if (!q8w16 && !a.layers.empty()) throw std::invalid_argument("--int16-layers: " + only);
  if (!q8w16 && a.target->count() > 0) throw std::invalid_argument("--int16-target: " + only);
  const bool keyword = a.layers.size() == 1 && (a.layers[0] == "auto" || a.layers[0] == "none");
  for (const std::string& l : a.layers) {
    if (!keyword && (l == "auto" || l == "none")) {
      throw std::invalid_argument("--int16-layers: '" + l + "' stands alone, not among layer names");
    }
  }
  cal.choose_int16_layers = a.layers.empty() || a.layers[0] == "auto";
  cal.int16_layers = keyword ? std::vector<std::string>{} : a.layers;
  if (!cal.choose_int16_layers && a.target->count() > 0) {
    throw std::invalid_argument("--int16-target: applies to --int16-layers auto only");
  }
}

// Calibrated and quantized exactly as `dsarl codegen` does, with progress on
// stderr: the calibration episodes, then any q8w16 build measured while
// choosing its int16 layers.
std::shared_ptr<const dsarl::codegen::QuantizedPolicy> quantized_tables(const dsarl::model::Model& m,
                                                                       const std::string& precision,
                                                                       const dsarl::codegen::CalibrationOptions& cal,
                                                                       int max_humans, bool quiet) {
  return dsarl::codegen::quantize_in_memory(
      m, dsarl::codegen::parse_precision(precision), cal, max_humans,
      [&](std::uint32_t d, std::uint32_t t) { print_progress("calibrate", d, t, quiet); },
      [&](const dsarl::codegen::Int16Trial& t) {
        if (quiet) return;
        std::fprintf(stderr, "[int16 layers] %s: same action as float in %.4f of %lld calibration decisions\n",
                     dsarl::codegen::layer_list(t.int16_layers, ",").c_str(), t.agreement, t.decisions);
      });
}

// The engine a generated kernel of `precision` runs, over in-memory tables:
// q16/q8w16 quantized exactly as `dsarl codegen` would (same calibration),
// running the hoisted engine; float32 the float engine on the tensors.
std::shared_ptr<dsarl::codegen::DecisionEngine> kernel_engine(const dsarl::model::Model& m, const std::string& precision,
                                                            const dsarl::codegen::CalibrationOptions& cal, int max_humans,
                                                            bool quiet) {
  if (precision == "float32") {  // the float kernel: no calibration
    return dsarl::codegen::make_float_engine(dsarl::codegen::float_tables(m, max_humans));
  }
  return dsarl::codegen::make_engine(quantized_tables(m, precision, cal, max_humans, quiet), dsarl::codegen::EngineKind::kHoisted);
}

// Lets a shared engine back a FixedRobotPolicy (which owns its engine).
class SharedEngine final : public dsarl::codegen::DecisionEngine {
 public:
  explicit SharedEngine(std::shared_ptr<dsarl::codegen::DecisionEngine> e) : e_(std::move(e)) {}
  void decide(const dsarl::q::Observation& o, dsarl::q::Decision& d) override { e_->decide(o, d); }
  const dsarl::q::Policy* fixed_policy() const override { return e_->fixed_policy(); }
  const float* reward_estimates() const override { return e_->reward_estimates(); }

 private:
  std::shared_ptr<dsarl::codegen::DecisionEngine> e_;
};

}  // namespace

// Training is bit-for-bit reproducible only without address-space layout
// randomisation: OpenBLAS's kernels sum in an order that depends on where
// their stack buffers land. `dsarl train` therefore re-executes itself once
// with ASLR off for its own process (Linux personality, like `setarch -R`).
// The same exec carries OPENBLAS_CORETYPE when OpenBLAS mistook the CPU
// (openblas_core.hpp), for every command: eval and compare run libtorch too.
void reexec_for_training(int argc, char** argv) {
  bool exec = false;
#ifdef DSARL_HAVE_TORCH
  exec = dsarl::trainer::choose_openblas_core_for_this_cpu();
#endif
  bool aslr_off = false;
  if (argc >= 2 && std::string(argv[1]) == "train" && std::getenv("DSARL_KEEP_ASLR") == nullptr) {
    const int current = personality(0xffffffff);
    if (current != -1 && (current & ADDR_NO_RANDOMIZE) == 0 &&
        personality(static_cast<unsigned long>(current | ADDR_NO_RANDOMIZE)) != -1) {
      aslr_off = true;
    }
  }
  if (!exec && !aslr_off) return;
  execv("/proc/self/exe", argv);
  // Exec failed: carry on, reproducible only up to rounding (and maybe slower).
  std::fprintf(stderr, "dsarl: note: could not re-execute%s; training is reproducible only up to float rounding\n",
               aslr_off ? " without ASLR" : " with OPENBLAS_CORETYPE");
}

int main(int argc, char** argv) {
  reexec_for_training(argc, argv);
  CLI::App app{"dsarl: DSARL crowd navigation, from the crowd world to microcontroller kernels"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("dsarl ") + "0.1.0");

  // eval
  CLI::App* eval = app.add_subcommand("eval", "evaluate a robot policy over CrowdNav's test cases and print the table row");
  WorldArgs eval_world;
  dsarl::tools::EvalOptions eo;
  std::string eval_phase = "test";
  std::string eval_json;
  bool eval_quiet = false;
  eval->add_option("--policy", eo.policy, kPolicyHelp)->capture_default_str();
  eval->add_option("--lookahead", eo.lookahead, "learned policies: constant_velocity (what a board runs) or oracle (CrowdNav's query_env) (default: the model's)")
      ->check(CLI::IsMember({"constant_velocity", "oracle"}));
  add_world_options(eval, eval_world);
  eval->add_option("--phase", eval_phase, "case set: test (seeds 1000+i, 500 cases), val (seeds i, 100), train (2000+i)")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  eval->add_option("--cases", eo.count, "number of cases to run")->check(CLI::Range(1u, 1000000u))->capture_default_str();
  eval->add_option("--first", eo.first, "index of the first case")->capture_default_str();
  eval->add_option("--gamma", eo.gamma, "discount of the cumulative reward")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  eval->add_option("--json", eval_json, "write the summary and per-case records to this JSON file");
  eval->add_flag("--quiet", eval_quiet, "no progress line");
  std::string eval_engine = "float";
  int eval_max_humans = 10;
  dsarl::codegen::CalibrationOptions eval_cal;
  eval->add_option("--engine", eval_engine,
                   "learned policies: float (the host's reference: double features, float network), float32 (the "
                   "board's float kernel, `dsarl codegen --precision float`) or q16 / q8w16 (fixed-point kernel, "
                   "quantized in memory exactly as `dsarl codegen` does); the kernels look ahead with constant velocity")
      ->check(CLI::IsMember({"float", "float32", "q16", "q8w16"}))
      ->capture_default_str();
  eval->add_option("--max-humans", eval_max_humans, "fixed-point engines: humans valued (nearest first)")
      ->check(CLI::Range(1, dsarl::q::kObservationCapacity))
      ->capture_default_str();
  eval->add_option("--calibration-episodes", eval_cal.episodes, "fixed-point engines: training episodes to calibrate on")
      ->check(CLI::Range(1u, 10000u))
      ->capture_default_str();
  eval->add_option("--headroom", eval_cal.headroom, "fixed-point engines: activation formats cover this multiple of the largest value seen")
      ->check(CLI::Range(1.0, 16.0))
      ->capture_default_str();
  eval->add_option("--channel-floor", eval_cal.channel_floor, "fixed-point engines: no channel's format covers less than this fraction of its tensor's largest value (x headroom)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  Int16Args eval_int16;
  add_int16_options(eval, eval_int16, eval_cal);

  // fil
  const auto filc = dsarl::tools::add_fil_command(app);

  // sim
  CLI::App* simc = app.add_subcommand("sim", "run one case, write its trajectory (CSV) and a figure (SVG)");
  WorldArgs sim_world;
  std::string sim_policy = "orca";
  std::string sim_lookahead;
  std::string sim_phase = "test";
  std::uint32_t sim_case = 0;
  std::string sim_csv, sim_svg;
  simc->add_option("--policy", sim_policy, kPolicyHelp)->capture_default_str();
  simc->add_option("--lookahead", sim_lookahead, "learned policies: constant_velocity or oracle (default: the model's)")
      ->check(CLI::IsMember({"constant_velocity", "oracle"}));
  add_world_options(simc, sim_world);
  simc->add_option("--phase", sim_phase, "case set: test, val or train")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  simc->add_option("--case", sim_case, "case index within the phase")->required();
  simc->add_option("--trajectory", sim_csv, "write per-step positions and velocities to this CSV file");
  simc->add_option("--figure", sim_svg, "draw the episode (circles with time stamps, robot in yellow) to this SVG file");

  // codegen
  CLI::App* codegenc = app.add_subcommand(
      "codegen", "convert a weights file into generated fixed-point (or float32) C++ (decide() over every action) plus a report");
  std::string cg_weights, cg_out, cg_precision = "q16", cg_name;
  int cg_max_humans = 10;
  bool cg_quiet = false, cg_no_stack_bound = false;
  dsarl::codegen::CalibrationOptions cg_cal;
  codegenc->add_option("weights", cg_weights, "weights file (SARL or DSARL)")->required()->check(CLI::ExistingFile);
  codegenc->add_option("--out", cg_out, "output directory for NAME.hpp, NAME.cpp, NAME_report.md and NAME_report.json")->required();
  codegenc->add_option("--precision", cg_precision,
                       "q16 (int16 weights), q8w16 (int8 weights where calibration allows, see --int16-layers; int16 activations) or float (float32 weights and "
                       "arithmetic, for boards with an FPU; no calibration)")
      ->check(CLI::IsMember({"q16", "q8w16", "float"}))
      ->capture_default_str();
  codegenc->add_option("--name", cg_name, "C++ name of the kernel (default: weights file stem + _ + precision)");
  codegenc->add_option("--max-humans", cg_max_humans, "humans the kernel values; with more in view it takes the nearest")
      ->check(CLI::Range(1, dsarl::q::kObservationCapacity))
      ->capture_default_str();
  codegenc->add_option("--calibration-episodes", cg_cal.episodes, "fixed point: training episodes the float policy runs to record activation ranges")
      ->check(CLI::Range(1u, 10000u))
      ->capture_default_str();
  codegenc->add_option("--headroom", cg_cal.headroom, "fixed point: formats cover this multiple of the largest activation seen")
      ->check(CLI::Range(1.0, 16.0))
      ->capture_default_str();
  codegenc->add_option("--channel-floor", cg_cal.channel_floor, "fixed point: no channel's format covers less than this fraction of its tensor's largest value (x headroom)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  Int16Args cg_int16;
  add_int16_options(codegenc, cg_int16, cg_cal);
  codegenc->add_flag("--no-stack-bound", cg_no_stack_bound,
                     "skip the report's worst-case stack of decide() on Cortex-M4 (by default the kernel is compiled "
                     "with arm-none-eabi-g++, when installed, and its call graph bounded)");
  codegenc->add_flag("--quiet", cg_quiet, "no progress line");

  // compare
  CLI::App* comparec = app.add_subcommand(
      "compare", "action agreement and value error of the kernels (fixed point, float32) against the float policy, decision by decision");
  std::string cmp_weights, cmp_json, cmp_phase = "test";
  std::vector<std::string> cmp_engines = {"q16", "q8w16"};
  dsarl::codegen::CompareOptions cmp;
  bool cmp_quiet = false;
  comparec->add_option("--policy", cmp_weights, "weights file (SARL or DSARL)")->required()->check(CLI::ExistingFile);
  comparec->add_option("--engines", cmp_engines, "kernels to compare: q16, q8w16 (fixed point), float32 (the float kernel)")
      ->check(CLI::IsMember({"q16", "q8w16", "float32"}))
      ->capture_default_str();
  comparec->add_option("--phase", cmp_phase, "case set the float policy runs: test, val or train")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  comparec->add_option("--cases", cmp.count, "number of cases")->check(CLI::Range(1u, 1000000u))->capture_default_str();
  comparec->add_option("--first", cmp.first, "index of the first case")->capture_default_str();
  comparec->add_option("--max-humans", cmp.max_humans, "humans the engines value")
      ->check(CLI::Range(1, dsarl::q::kObservationCapacity))
      ->capture_default_str();
  comparec->add_option("--calibration-episodes", cmp.calibration.episodes, "training episodes to calibrate on")
      ->check(CLI::Range(1u, 10000u))
      ->capture_default_str();
  comparec->add_option("--headroom", cmp.calibration.headroom, "activation formats cover this multiple of the largest value seen")
      ->check(CLI::Range(1.0, 16.0))
      ->capture_default_str();
  comparec->add_option("--channel-floor", cmp.calibration.channel_floor, "no channel's format covers less than this fraction of its tensor's largest value (x headroom)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  Int16Args cmp_int16;
  add_int16_options(comparec, cmp_int16, cmp.calibration);
  comparec->add_option("--exploration", cmp.calibration.exploration, "calibration: probability of a random action")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  comparec->add_option("--json", cmp_json, "write the figures to this JSON file");
  comparec->add_flag("--quiet", cmp_quiet, "no progress line");

  // value
  CLI::App* valuec = app.add_subcommand("value", "print V and attention weights of a model for given feature rows (batch x humans x features, JSON)");
  std::string value_weights, value_input;
  valuec->add_option("--policy", value_weights, "weights file")->required();
  valuec->add_option("--input", value_input, "JSON array [batch][humans][input_dim] of joint-state rows")->required();

  // tables
  CLI::App* tablesc = app.add_subcommand("tables", "the paper's Tables 1 and 2: ORCA and every trained model over the test cases, beside the paper's numbers");
  dsarl::tools::TablesOptions tables_opts;
  bool tables_no_oracle = false, tables_quiet = false;
  tablesc->add_option("--weights", tables_opts.weights_dir, "folder with {cadrl,lstm_rl,sarl,dsarl}_{invisible,visible}.json")
      ->check(CLI::ExistingDirectory)
      ->capture_default_str();
  tablesc->add_option("--markdown", tables_opts.markdown_out, "also write the tables as Markdown to this file");
  tablesc->add_option("--cases", tables_opts.cases, "test cases per row")->check(CLI::Range(1u, 500u))->capture_default_str();
  tablesc->add_flag("--no-oracle", tables_no_oracle, "skip the oracle-lookahead rows of SARL and DSARL");
  tablesc->add_flag("--cards", tables_opts.write_cards, "refresh the generated part of each model card (weights/NAME.md) with its rows; the hand-written rest is kept");
  tablesc->add_flag("--quiet", tables_quiet, "no progress line");

  // train
  CLI::App* trainc = app.add_subcommand("train", "train a value network (imitation, then RL) and write a weights file");
  WorldArgs train_world;
  std::string train_policy = "dsarl", train_out, train_schedule, train_checkpoint, train_lookahead = "constant_velocity";
  std::uint64_t train_seed = 0;
  bool train_resume = false, train_stop = false, train_quiet = false, train_no_map = false, train_keep_best = false;
  int train_threads = 1;
  double train_max_minutes = 0.0;
  trainc->add_option("--policy", train_policy, "value network: cadrl, lstm_rl, sarl, dsarl")
      ->check(CLI::IsMember({"cadrl", "lstm_rl", "sarl", "dsarl"}))
      ->capture_default_str();
  add_world_options(trainc, train_world);
  trainc->add_option("--out", train_out, "weights file to write (e.g. weights/dsarl_invisible.json)")->required();
  trainc->add_option("--schedule", train_schedule, "JSON file overriding schedule keys (see weights/SCHEMA.md); default CrowdNav's")
      ->check(CLI::ExistingFile);
  trainc->add_option("--seed", train_seed, "seed for initialisation and replay sampling")->capture_default_str();
  trainc->add_option("--lookahead", train_lookahead, "constant_velocity or oracle")
      ->check(CLI::IsMember({"constant_velocity", "oracle"}))
      ->capture_default_str();
  trainc->add_flag("--stop-action", train_stop, "add CrowdNav's zero action (81 actions instead of the paper's 80)");
  trainc->add_flag("--no-local-map", train_no_map, "SARL without the human-human local map (CrowdNav's plain SARL)");
  trainc->add_option("--checkpoint", train_checkpoint, "checkpoint file (default: OUT.ckpt)");
  trainc->add_flag("--resume", train_resume, "continue from the checkpoint");
  trainc->add_option("--threads", train_threads, "libtorch threads (1 is fastest at these matrix sizes on a 2-core machine)")->check(CLI::Range(1, 64))->capture_default_str();
  trainc->add_option("--max-minutes", train_max_minutes, "stop with a checkpoint at the first IL epoch or RL episode boundary after this long (0: no limit)")
      ->check(CLI::Range(0.0, 1e6));
  trainc->add_flag("--quiet", train_quiet, "no progress line");
  trainc->add_flag("--keep-best", train_keep_best,
                   "write the weights of the validation with the highest reward (RL episode 0: the imitation policy), "
                   "not the last; may be given when resuming");
  std::string train_init;
  trainc->add_option("--init-weights", train_init,
                     "fine-tune: start RL from this trained weights file instead of a random network, no imitation stage; "
                     "the network, actions and (unless given) lookahead and world are the file's; the replay memory is "
                     "first filled with its policy's episodes, on train cases after the ones it was trained on")
      ->check(CLI::ExistingFile);
  int train_stop_at = 0;
  trainc->add_option("--stop-at-episode", train_stop_at, "stop with a checkpoint once this many RL episodes are done (0: run to the end)")
      ->check(CLI::Range(0, 100000000));

  // slim-checkpoint
  CLI::App* slimc = app.add_subcommand(
      "slim-checkpoint", "copy a training checkpoint without its replay memory (small enough to commit; --resume rebuilds the memory)");
  std::string slim_in, slim_out;
  slimc->add_option("CHECKPOINT", slim_in, "checkpoint written by dsarl train (OUT.ckpt or --checkpoint)")->required();
  slimc->add_option("--out", slim_out, "slim checkpoint to write")->required();
  slimc->footer(
      "Resume with the run's own options: dsarl train ... --checkpoint SLIM --resume. A checkpoint from the "
      "imitation stage resumes bit-identically (the demonstrations are collected again); one from RL refills the "
      "memory to its saved size with episodes of the checkpointed policy at the current epsilon, so the run goes on "
      "close to, not identical with, the uninterrupted one.");

  // import-crowdnav
  CLI::App* importc = app.add_subcommand(
      "import-crowdnav", "convert a CrowdNav SARL / OM-SARL model (torch.save'd state_dict, e.g. rl_model.pth) to a weights file");
  std::string import_pth, import_policy, import_out;
  importc->add_option("MODEL.pth", import_pth, "CrowdNav's saved value network (torch.save(model.state_dict()), zip format, PyTorch >= 1.6)")
      ->required()
      ->check(CLI::ExistingFile);
  importc->add_option("--policy", import_policy,
                      "sarl: plain SARL (input 13); om-sarl: SARL with the occupancy map, with_om = true (input 61)")
      ->required()
      ->check(CLI::IsMember({"sarl", "om-sarl"}));
  importc->add_option("--out", import_out, "weights file to write (e.g. weights/sarl_crowdnav.json)")->required();
  importc->footer(
      "The weights file gets CrowdNav's 81 actions (stop included), oracle lookahead (query_env = true), gamma 0.9 "
      "and CrowdNav's default world. CrowdNav's attention softmax masks exact-zero scores and does not subtract the "
      "maximum; ours subtracts it (the same values for non-zero scores).");

  // decode
  CLI::App* decodec = app.add_subcommand(
      "decode", "print a candump -L bus log frame by frame (message, node, signals with units, CRC checks) and a summary");
  std::string decode_path;
  dsarl::tools::DecodeOptions decode_opts;
  decodec->add_option("LOG", decode_path, "candump -L log, e.g. from the simulated bus or `candump -L can0 > LOG`")
      ->required()
      ->check(CLI::ExistingFile);
  decodec->add_option("--node", decode_opts.node, "only this node's frames (0..15; error frames are always shown)")
      ->check(CLI::Range(0, static_cast<int>(dsarl::can::kMaxNode)));

  std::string names;
  bool known = false;
  for (const CLI::App* sub : app.get_subcommands({})) {
    names += (names.empty() ? "" : ", ") + sub->get_name();
    known = known || (argc > 1 && sub->get_name() == argv[1]);
  }
  // CLI11 would only say "A subcommand is required" for a mistyped one.
  if (argc > 1 && argv[1][0] != '-' && !known) {
    std::fprintf(stderr, "dsarl: error: unknown command '%s' (allowed: %s)\nRun 'dsarl --help' for usage.\n", argv[1],
                 names.c_str());
    return kExitUsage;
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "dsarl: error: %s\nRun 'dsarl %s--help' for the allowed options.\n", e.what(),
                 app.get_subcommands().empty() ? "" : (app.get_subcommands().front()->get_name() + " ").c_str());
    return kExitUsage;
  }

  try {
    if (dsarl::tools::fil_command_parsed(*filc)) return dsarl::tools::run_fil_command(*filc);
    if (eval->parsed()) {
      apply_int16_options(eval_int16, eval_engine == "q8w16", "applies to --engine q8w16 only", eval_cal);
      eo.phase = dsarl::tools::parse_phase(eval_phase);
      eo.progress = !eval_quiet;
      dsarl::tools::validate_case_range(eo.phase, eo.first, eo.count);
      const dsarl::sim::WorldConfig config = build_world(eval_world, eval, dsarl::tools::default_world(eo.policy));
      if (eval_engine != "float") {
        if (eo.policy == "orca") throw std::invalid_argument("--engine: only learned policies have kernels");
        if (!eo.lookahead.empty() && eo.lookahead != "constant_velocity") {
          throw std::invalid_argument("--engine " + eval_engine + ": the kernel looks ahead with constant velocity only");
        }
        const dsarl::model::Model m = dsarl::model::load_model(eo.policy);
        auto engine = kernel_engine(m, eval_engine, eval_cal, eval_max_humans, eval_quiet);
        const std::string name = std::string(dsarl::model::to_string(m.arch.kind));
        eo.policy_factory = [engine, name]() -> std::unique_ptr<dsarl::sim::RobotPolicy> {
          return std::make_unique<dsarl::codegen::FixedRobotPolicy>(name, std::make_unique<SharedEngine>(engine));
        };
      }
      const dsarl::tools::EvalReport report = dsarl::tools::run_eval(config, eo);
      std::printf("%s [%s]: %s setting, %s reward, %s cases %u..%u (%u), %.2f s wall\n", eo.policy.c_str(), eval_engine.c_str(),
                  config.robot_visible ? "visible" : "invisible", dsarl::tools::to_string(config.reward.kind),
                  dsarl::sim::to_string(eo.phase), eo.first, eo.first + eo.count - 1, eo.count, report.wall_seconds);
      std::printf("%s\n%s\n", dsarl::tools::table_header().c_str(),
                  dsarl::tools::table_row(method_name(report.policy), report.summary).c_str());
      if (!eval_json.empty()) {
        write_json_file(eval_json, dsarl::tools::to_json(report));
        std::printf("wrote %s\n", eval_json.c_str());
      }
      return 0;
    }
    if (simc->parsed()) {
      const dsarl::sim::Phase phase = dsarl::tools::parse_phase(sim_phase);
      dsarl::tools::validate_case_range(phase, sim_case, 1);
      const dsarl::sim::WorldConfig config = build_world(sim_world, simc, dsarl::tools::default_world(sim_policy));
      auto policy = dsarl::tools::make_policy(sim_policy, sim_lookahead);
      dsarl::sim::CrowdWorld world(config);
      std::vector<dsarl::sim::TrajectoryFrame> frames;
      dsarl::sim::EpisodeOptions opts;
      opts.trajectory = &frames;
      const dsarl::sim::EpisodeRecord rec = dsarl::sim::run_episode(world, *policy, phase, sim_case, opts);
      std::printf("%s case %u (seed %u), %s: %s after %.2f s, reward %.4f, min separation %.3f m\n",
                  dsarl::sim::to_string(phase), rec.index, rec.seed, config.robot_visible ? "visible" : "invisible",
                  dsarl::sim::to_string(rec.outcome), rec.time, rec.reward, rec.min_separation);
      if (!sim_csv.empty()) {
        dsarl::tools::write_trajectory_csv(sim_csv, frames);
        std::printf("wrote %s (%zu steps)\n", sim_csv.c_str(), frames.size());
      }
      if (!sim_svg.empty()) {
        dsarl::tools::FigureOptions fo;
        char title[200];
        std::snprintf(title, sizeof title, "%s, %s case %u, %s robot: %s at %.2f s", method_name(policy->name()).c_str(),
                      dsarl::sim::to_string(phase), rec.index, config.robot_visible ? "visible" : "invisible",
                      dsarl::sim::to_string(rec.outcome), rec.time);
        fo.title = title;
        dsarl::tools::write_trajectory_svg(sim_svg, frames, fo);
        std::printf("wrote %s\n", sim_svg.c_str());
      }
      return 0;
    }
    if (decodec->parsed()) {
      dsarl::tools::decode_log(decode_path, std::cout, decode_opts);
      return 0;
    }
    if (valuec->parsed()) return run_value(value_weights, value_input);
    if (tablesc->parsed()) {
      tables_opts.oracle_rows = !tables_no_oracle;
      tables_opts.progress = !tables_quiet;
      dsarl::tools::make_tables(tables_opts);
      return 0;
    }
    if (trainc->parsed()) {
#ifdef DSARL_HAVE_TORCH
      dsarl::trainer::TrainOptions to;
      to.policy = dsarl::model::parse_policy_kind(train_policy, "--policy");
      to.with_local_map = !train_no_map;
      to.env = build_world(train_world, trainc);
      to.actions.include_stop = train_stop;
      to.lookahead = dsarl::model::parse_lookahead(train_lookahead, "--lookahead");
      if (!train_init.empty()) {
        for (const char* fixed : {"--policy", "--stop-action", "--no-local-map"}) {
          if (trainc->count(fixed) > 0) {
            throw std::invalid_argument(std::string("--init-weights: the network and actions come from ") + train_init +
                                        "; drop " + fixed);
          }
        }
        const std::string bytes = dsarl::model::read_weights_file(train_init);
        auto init = std::make_shared<dsarl::model::Model>(dsarl::model::parse_model(bytes, train_init));
        to.policy = init->arch.kind;
        to.with_local_map = init->arch.with_local_map;
        to.actions = init->actions;
        if (trainc->count("--lookahead") == 0) to.lookahead = init->lookahead;
        to.env = build_world(train_world, trainc, init->env);
        to.gamma = init->gamma;
        to.init_label = train_init + " (fingerprint " + dsarl::codegen::fingerprint_of(bytes) + ")";
        to.init = std::move(init);
      }
      if (!train_schedule.empty()) {
        std::ifstream in(train_schedule);
        nlohmann::json j;
        try {
          j = nlohmann::json::parse(in);
        } catch (const nlohmann::json::parse_error& e) {
          throw dsarl::sim::ConfigError(train_schedule + ": not valid JSON (" + e.what() + ")");
        }
        to.schedule = dsarl::trainer::schedule_from_json(j);
      }
      to.seed = train_seed;
      to.out_path = train_out;
      to.checkpoint_path = train_checkpoint;
      to.resume = train_resume;
      to.threads = train_threads;
      to.progress = !train_quiet;
      to.max_seconds = train_max_minutes * 60.0;
      to.stop_at_rl_episode = train_stop_at;
      to.keep_best = train_keep_best;
      const dsarl::trainer::TrainResult r = dsarl::trainer::train(to);
      dsarl::model::save_model(train_out, r.model);
      std::string from;
      if (r.weights_from_rl_episode != r.rl_episodes_done) {
        from = " (weights of RL episode " + std::to_string(r.weights_from_rl_episode) + ", the best validation)";
      }
      char il[64];
      std::snprintf(il, sizeof il, "IL loss %.5f -> %.5f", r.first_il_loss, r.last_il_loss);
      const std::string start = to.init ? "from " + train_init + " (no IL)" : il;
      std::printf("%s %s: %s, RL episodes %d, %.0f s in all; wrote %s%s%s\n", dsarl::model::to_string(to.policy),
                  r.finished ? "finished" : "stopped early", start.c_str(), r.rl_episodes_done, r.wall_seconds,
                  train_out.c_str(), from.c_str(), r.finished ? "" : " (partial: rerun with --resume)");
      return 0;
#else
      std::fprintf(stderr, "dsarl: error: train: this build has no libtorch (apt-get install libtorch-dev, then rebuild)\n");
      return kExitUsage;
#endif
    }
    if (slimc->parsed()) {
#ifdef DSARL_HAVE_TORCH
      const dsarl::trainer::SlimCheckpoint r = dsarl::trainer::slim_checkpoint(slim_in, slim_out);
      std::printf("wrote %s: %lld bytes instead of %lld (replay memory of %lld transitions dropped; RL episode %d)\n",
                  slim_out.c_str(), r.bytes_out, r.bytes_in, r.memory_size, r.rl_episode);
      return 0;
#else
      std::fprintf(stderr, "dsarl: error: slim-checkpoint: this build has no libtorch (apt-get install libtorch-dev, then rebuild)\n");
      return kExitUsage;
#endif
    }
    if (codegenc->parsed()) {
      apply_int16_options(cg_int16, cg_precision == "q8w16", "applies to --precision q8w16 only", cg_cal);
      const std::string bytes = dsarl::model::read_weights_file(cg_weights);  // one read: the model and its fingerprint
      const dsarl::model::Model m = dsarl::model::parse_model(bytes, cg_weights);
      dsarl::codegen::EmitOptions eopt;
      eopt.source = cg_weights;
      eopt.fingerprint = dsarl::codegen::fingerprint_of(bytes);
      eopt.name = dsarl::codegen::identifier_from(
          cg_name.empty() ? std::filesystem::path(cg_weights).stem().string() + "_" + cg_precision : cg_name);
      // The worst-case stack of decide() on Cortex-M4, from the texts about to be written.
      auto bound_stack = [&](const std::string& header, const std::string& source) {
        if (cg_no_stack_bound) {
          eopt.stack.not_computed_why = "--no-stack-bound";
          return;
        }
        if (!cg_quiet) std::fprintf(stderr, "codegen: bounding decide()'s stack on Cortex-M4 (arm-none-eabi-g++, a few seconds)\n");
        eopt.stack = dsarl::codegen::target_stack_bound(eopt.name, header, source, dsarl::codegen::cortex_m4_toolchain());
      };
      dsarl::codegen::EmittedFiles files;
      dsarl::codegen::MacCount macs;
      dsarl::codegen::Footprint fp;
      if (cg_precision == "float") {
        const auto ft = dsarl::codegen::float_tables(m, cg_max_humans);
        bound_stack(dsarl::codegen::generated_header(*ft, eopt), dsarl::codegen::generated_source(*ft, eopt));
        files = dsarl::codegen::emit(*ft, eopt, cg_out);
        macs = dsarl::codegen::count_macs(*ft, 5);
        fp = dsarl::codegen::footprint(*ft);
        std::printf("%s: %s float32, %d actions, no calibration\n", eopt.name.c_str(), dsarl::model::to_string(ft->kind),
                    ft->policy.actions.count);
      } else {
        const auto qp = quantized_tables(m, cg_precision, cg_cal, cg_max_humans, cg_quiet);
        const dsarl::codegen::Calibration& cal = qp->calibration;
        bound_stack(dsarl::codegen::generated_header(*qp, eopt), dsarl::codegen::generated_source(*qp, eopt));
        files = dsarl::codegen::emit(*qp, eopt, cg_out);
        macs = dsarl::codegen::count_macs(*qp, 5);
        fp = dsarl::codegen::footprint(*qp);
        std::printf("%s: %s %s, %d actions, %u calibration decisions\n", eopt.name.c_str(), dsarl::model::to_string(qp->kind),
                    cg_precision.c_str(), qp->policy.actions.count, cal.decisions);
        if (qp->precision == dsarl::codegen::Precision::kQ8W16) {
          std::printf("int16 weights in: %s (%s)\n", dsarl::codegen::layer_list(cal.options.int16_layers, ", ").c_str(),
                      cal.int16_trials.empty() ? "as given" : "chosen on the calibration decisions; the report lists the builds measured");
        }
      }
      std::printf("MACs per decision with 5 humans: %lld naive, %lld executed (%.2fx fewer)\n",
                  static_cast<long long>(macs.naive), static_cast<long long>(macs.executed),
                  static_cast<double>(macs.naive) / static_cast<double>(macs.executed));
      std::printf("flash %lld bytes (weights %lld), static RAM %lld bytes\n", static_cast<long long>(fp.flash_bytes),
                  static_cast<long long>(fp.weight_bytes), static_cast<long long>(fp.workspace_bytes));
      if (eopt.stack.computed) {
        std::printf("worst-case stack of decide() on Cortex-M4: %lld bytes (call-graph bound, %s)\n",
                    static_cast<long long>(eopt.stack.bound.bytes), eopt.stack.compiler.c_str());
      } else {
        std::printf("worst-case stack of decide() on Cortex-M4: not computed (%s)\n", eopt.stack.not_computed_why.c_str());
      }
      std::printf("wrote %s\nwrote %s\nwrote %s\nwrote %s\n", files.header.c_str(), files.source.c_str(),
                  files.report_md.c_str(), files.report_json.c_str());
      return 0;
    }
    if (comparec->parsed()) {
      apply_int16_options(cmp_int16, std::find(cmp_engines.begin(), cmp_engines.end(), "q8w16") != cmp_engines.end(),
                          "applies to the q8w16 engine, which --engines leaves out", cmp.calibration);
      cmp.phase = dsarl::tools::parse_phase(cmp_phase);
      dsarl::tools::validate_case_range(cmp.phase, cmp.first, cmp.count);
      const dsarl::model::Model m = dsarl::model::load_model(cmp_weights);
      std::vector<std::pair<std::string, std::shared_ptr<dsarl::codegen::DecisionEngine>>> engines;
      for (const std::string& e : cmp_engines) {
        if (e == "float32") {
          engines.emplace_back(e, kernel_engine(m, e, cmp.calibration, cmp.max_humans, cmp_quiet));
          continue;
        }
        const auto tables = quantized_tables(m, e, cmp.calibration, cmp.max_humans, cmp_quiet);
        std::string label = e;  // q8w16 names the layers it keeps in int16
        const dsarl::codegen::CalibrationOptions& used = tables->calibration.options;
        if (e == "q8w16") {
          label += " (int16: " + dsarl::codegen::layer_list(used.int16_layers, ",") +
                   (tables->calibration.int16_trials.empty() ? ")" : ", chosen)");
        }
        engines.emplace_back(label, dsarl::codegen::make_engine(tables, dsarl::codegen::EngineKind::kHoisted));
      }
      const auto results = dsarl::codegen::compare_engines(
          m, engines, cmp, [&](std::uint32_t d, std::uint32_t t) { print_progress("compare", d, t, cmp_quiet); });
      std::printf("%s: %s cases %u..%u, float policy's decisions (constant-velocity lookahead)\n", cmp_weights.c_str(),
                  dsarl::sim::to_string(cmp.phase), cmp.first, cmp.first + cmp.count - 1);
      std::printf("| Engine | Decisions | Same action | Max abs value error | Mean abs value error | Max abs error of discount*V | Reward estimates differing | Not ok |\n|---|---|---|---|---|---|---|---|\n");
      nlohmann::json j = nlohmann::json::array();
      for (const auto& r : results) {
        std::printf("| %s | %lld | %.4f | %.5f | %.6f | %.5f | %lld of %lld | %lld |\n", r.engine.c_str(), r.decisions,
                    r.agreement(), r.max_value_error, r.mean_value_error, r.max_network_error, r.reward_mismatches,
                    r.actions, r.status_mismatch);
        j.push_back({{"engine", r.engine}, {"decisions", r.decisions}, {"same_action", r.same_action},
                     {"agreement", r.agreement()}, {"max_value_error", r.max_value_error},
                     {"mean_value_error", r.mean_value_error}, {"max_network_error", r.max_network_error},
                     {"reward_mismatches", r.reward_mismatches}, {"actions", r.actions},
                     {"status_mismatch", r.status_mismatch},
                     {"max_network_error_at", {{"case", r.worst_case}, {"time", r.worst_time}, {"action", r.worst_action}}}});
        if (r.first_mismatch_action >= 0) {
          j.back()["first_reward_mismatch"] = {{"case", r.first_mismatch_case}, {"time", r.first_mismatch_time},
                                               {"action", r.first_mismatch_action},
                                               {"fixed_reward", r.first_mismatch_fixed_reward},
                                               {"float_reward", r.first_mismatch_float_reward}};
        }
      }
      for (const auto& r : results) {
        if (r.worst_action >= 0) {
          std::printf("%s: largest error of discount*V at %s case %u, t = %.2f s, action %d (rerun: --first %u --cases 1)\n",
                      r.engine.c_str(), dsarl::sim::to_string(cmp.phase), r.worst_case, r.worst_time, r.worst_action, r.worst_case);
        }
        if (r.first_mismatch_action >= 0) {
          std::printf("%s: first reward estimate on the other side of a threshold at %s case %u, t = %.2f s, action %d: "
                      "fixed %.5f, float %.5f\n",
                      r.engine.c_str(), dsarl::sim::to_string(cmp.phase), r.first_mismatch_case, r.first_mismatch_time,
                      r.first_mismatch_action, r.first_mismatch_fixed_reward, r.first_mismatch_float_reward);
        }
      }
      if (!cmp_json.empty()) {
        write_json_file(cmp_json, j);
        std::printf("wrote %s\n", cmp_json.c_str());
      }
      return 0;
    }
    if (importc->parsed()) {
#ifdef DSARL_HAVE_TORCH
      const dsarl::model::Model m = dsarl::model::import_crowdnav_sarl(import_pth, import_policy == "om-sarl");
      dsarl::model::save_model(import_out, m);
      std::printf("imported %s (%s, input %d, %zu tensors); wrote %s\n", import_pth.c_str(), import_policy.c_str(),
                  m.arch.input_dim(), m.tensors.size(), import_out.c_str());
      return 0;
#else
      std::fprintf(stderr, "dsarl: error: import-crowdnav: this build has no libtorch (apt-get install libtorch-dev, then rebuild)\n");
      return kExitUsage;
#endif
    }
  } catch (const std::exception& e) {  // usage: a bad option value, config, weights file (naming the field) or an unconvertible model
    std::fprintf(stderr, "dsarl: error: %s\n", e.what());
    return dsarl::tools::is_usage_error(e) ? kExitUsage : kExitFailure;
  }
  return kExitFailure;
}
