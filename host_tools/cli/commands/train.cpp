// dsarl train: a value network, imitation then RL, to a weights file (libtorch).
#include <sys/personality.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsarl/codegen/emit.hpp"
#include "dsarl/model/model.hpp"
#include "options.hpp"
#include "program_exit.hpp"
#include "subcommand.hpp"
#ifdef DSARL_HAVE_TORCH
#include "dsarl/trainer/openblas_core.hpp"
#include "dsarl/trainer/trainer.hpp"
#endif

namespace dsarl::cli {
namespace {

struct TrainArgs {
  WorldArgs world;
  std::string policy = "dsarl", out, schedule, checkpoint, lookahead = "constant_velocity", init;
  std::uint64_t seed = 0;
  bool resume = false, stop = false, quiet = false, no_map = false, keep_best = false;
  int threads = 1, stop_at = 0;
  double max_minutes = 0.0;
  WidthArgs widths;
};

#ifdef DSARL_HAVE_TORCH
// --init-weights: the network, actions and (unless given) lookahead and world are the file's.
void start_from_weights(const TrainArgs& a, const CLI::App* cmd, trainer::TrainOptions& to) {
  std::vector<const char*> fixed_options = {"--policy", "--stop-action", "--no-local-map"};
  for (const char* w : kWidthOptionNames) fixed_options.push_back(w);
  for (const char* fixed : fixed_options) {
    if (cmd->count(fixed) > 0) {
      throw std::invalid_argument(std::string("--init-weights: the network and actions come from ") + a.init +
                                  "; drop " + fixed);
    }
  }
  const std::string bytes = model::read_weights_file(a.init);
  auto init = std::make_shared<model::Model>(model::parse_model(bytes, a.init));
  to.policy = init->arch.kind;
  to.with_local_map = init->arch.with_local_map;
  to.actions = init->actions;
  if (cmd->count("--lookahead") == 0) to.lookahead = init->lookahead;
  to.env = build_world(a.world, cmd, init->env);
  to.gamma = init->gamma;
  to.init_label = a.init + " (fingerprint " + codegen::fingerprint_of(bytes) + ")";
  to.init = std::move(init);
}

trainer::TrainOptions train_options(const TrainArgs& a, const CLI::App* cmd) {
  trainer::TrainOptions to;
  to.policy = model::parse_policy_kind(a.policy, "--policy");
  to.with_local_map = !a.no_map;
  to.env = build_world(a.world, cmd);
  to.actions.include_stop = a.stop;
  to.lookahead = model::parse_lookahead(a.lookahead, "--lookahead");
  to.widths = {a.widths.mlp1, a.widths.mlp2, a.widths.attention, a.widths.attention2, a.widths.mlp3};
  if (!a.init.empty()) start_from_weights(a, cmd, to);
  if (!a.schedule.empty()) to.schedule = trainer::schedule_from_json(read_json_file(a.schedule));
  to.seed = a.seed;
  to.out_path = a.out;
  to.checkpoint_path = a.checkpoint;
  to.resume = a.resume;
  to.threads = a.threads;
  to.progress = !a.quiet;
  to.max_seconds = a.max_minutes * 60.0;
  to.stop_at_rl_episode = a.stop_at;
  to.keep_best = a.keep_best;
  return to;
}

int run(const TrainArgs& a, const CLI::App* cmd) {
  require_parent_folder(a.out, "--out");
  require_parent_folder(a.checkpoint, "--checkpoint");
  const trainer::TrainOptions to = train_options(a, cmd);
  const trainer::TrainResult r = trainer::train(to);
  model::save_model(a.out, r.model);
  std::string from;
  if (r.weights_from_rl_episode != r.rl_episodes_done) {
    from = " (weights of RL episode " + std::to_string(r.weights_from_rl_episode) + ", the best validation)";
  }
  char il[64];
  std::snprintf(il, sizeof il, "IL loss %.5f -> %.5f", r.first_il_loss, r.last_il_loss);
  const std::string start = to.init ? "from " + a.init + " (no IL)" : il;
  std::printf("%s %s: %s, RL episodes %d, %.0f s in all; wrote %s%s%s\n", model::to_string(to.policy),
              r.finished ? "finished" : "stopped early", start.c_str(), r.rl_episodes_done, r.wall_seconds,
              a.out.c_str(), from.c_str(), r.finished ? "" : " (partial: rerun with --resume)");
  return 0;
}
#else
int run(const TrainArgs&, const CLI::App*) {
  std::fprintf(stderr,
               "dsarl: error: train: this build has no libtorch (apt-get install libtorch-dev, then rebuild)\n");
  return tools::kExitUsage;
}
#endif

}  // namespace

Subcommand add_train(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand("train", "train a value network (imitation, then RL) and write a weights file");
  auto a = std::make_shared<TrainArgs>();
  cmd->add_option("--policy", a->policy, "value network: cadrl, lstm_rl, sarl, dsarl")
      ->check(CLI::IsMember({"cadrl", "lstm_rl", "sarl", "dsarl"}))
      ->capture_default_str();
  add_world_options(cmd, a->world);
  cmd->add_option("--out", a->out, "weights file to write (e.g. weights/dsarl_invisible.json)")->required();
  cmd->add_option("--schedule", a->schedule,
                  "JSON file overriding schedule keys (see weights/SCHEMA.md); default CrowdNav's")
      ->check(CLI::ExistingFile);
  cmd->add_option("--seed", a->seed, "seed for initialisation and replay sampling")->capture_default_str();
  cmd->add_option("--lookahead", a->lookahead, "constant_velocity or oracle")
      ->check(CLI::IsMember({"constant_velocity", "oracle"}))
      ->capture_default_str();
  cmd->add_flag("--stop-action", a->stop, "add CrowdNav's zero action (81 actions instead of the paper's 80)");
  cmd->add_flag("--no-local-map", a->no_map, "SARL without the human-human local map (CrowdNav's plain SARL)");
  add_width_options(cmd, a->widths,
                    "the paper's: mlp1 150,100; mlp2 100,50 (dsarl 100,100); attention and attention2 100,100,1; "
                    "mlp3 150,100,100,1");
  cmd->add_option("--checkpoint", a->checkpoint, "checkpoint file (default: OUT.ckpt)");
  cmd->add_flag("--resume", a->resume, "continue from the checkpoint");
  cmd->add_option("--threads", a->threads, "libtorch threads (1 is fastest at these matrix sizes on a 2-core machine)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--max-minutes", a->max_minutes,
                  "stop with a checkpoint at the first IL epoch or RL episode boundary after this long (0: no limit)")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_flag("--quiet", a->quiet, "no progress line");
  cmd->add_flag("--keep-best", a->keep_best,
                "write the weights of the validation with the highest reward (RL episode 0: the imitation policy), "
                "not the last; may be given when resuming");
  cmd->add_option("--init-weights", a->init,
                  "fine-tune: start RL from this trained weights file instead of a random network, no imitation stage; "
                  "the network, actions and (unless given) lookahead and world are the file's; the replay memory is "
                  "first filled with its policy's episodes, on train cases after the ones it was trained on")
      ->check(CLI::ExistingFile);
  cmd->add_option("--stop-at-episode", a->stop_at,
                  "stop with a checkpoint once this many RL episodes are done (0: run to the end)")
      ->check(CLI::Range(0, 100000000));
  return {cmd, [a, cmd] { return run(*a, cmd); }};
}

// Training is bit-for-bit reproducible only without address-space layout
// randomisation (`dsarl distill` likewise): OpenBLAS's kernels sum in an order that depends on where
// their stack buffers land. `dsarl train` therefore re-executes itself once
// with ASLR off for its own process (Linux personality, like `setarch -R`).
// The same exec carries OPENBLAS_CORETYPE when OpenBLAS mistook the CPU
// (openblas_core.hpp), for every command: eval and compare run libtorch too.
void reexec_for_training(int argc, char** argv) {
  bool exec = false;
#ifdef DSARL_HAVE_TORCH
  exec = trainer::choose_openblas_core_for_this_cpu();
#endif
  bool aslr_off = false;
  const bool trains = argc >= 2 && (std::string(argv[1]) == "train" || std::string(argv[1]) == "distill");
  if (trains && std::getenv("DSARL_KEEP_ASLR") == nullptr) {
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

}  // namespace dsarl::cli
