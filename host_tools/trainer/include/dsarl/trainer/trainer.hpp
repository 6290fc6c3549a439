// The paper's Algorithm 1 with CrowdNav's schedule: imitation learning from
// ORCA demonstrations, then deep V-learning with a target network, epsilon-
// greedy exploration and experience replay. Checkpoints and resumes.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "dsarl/model/model.hpp"

namespace dsarl::trainer {

struct Schedule {
  // Imitation stage (CrowdNav train.config [imitation_learning]).
  int il_episodes = 3000;
  int il_epochs = 50;
  double il_learning_rate = 0.01;
  double il_safety_space = 0.15;  // the ORCA demonstrator's, invisible setting only
  // RL stage ([train]).
  int rl_episodes = 10000;
  double rl_learning_rate = 0.001;
  int train_batches = 100;
  int batch_size = 100;
  int target_update_interval = 50;
  int evaluation_interval = 1000;  // validation on val_cases every this many RL episodes
  int val_cases = 100;
  int capacity = 100000;
  double epsilon_start = 0.5;
  double epsilon_end = 0.1;
  int epsilon_decay = 4000;
  double momentum = 0.9;
  int checkpoint_interval = 100;  // RL episodes between checkpoints
};

nlohmann::json to_json(const Schedule& s);
Schedule schedule_from_json(const nlohmann::json& j, Schedule base = {});  // unknown keys/bad values: ConfigError

// Layer widths of a SARL or DSARL network in place of the paper's
// (model::default_architecture); an empty list keeps the default. A narrow
// network is what fits a microcontroller's control period.
struct LayerWidths {
  std::vector<int> mlp1, mlp2, attention, attention2, mlp3;
  bool any() const {
    return !mlp1.empty() || !mlp2.empty() || !attention.empty() || !attention2.empty() || !mlp3.empty();
  }
};

// `arch` with the given widths in place of its own, checked: a ConfigError
// names the option (--mlp2 ...) that makes no valid network.
model::Architecture with_widths(model::Architecture arch, const LayerWidths& widths);

struct TrainOptions {
  model::PolicyKind policy = model::PolicyKind::kDsarl;
  bool with_local_map = true;  // SARL only
  LayerWidths widths;          // SARL and DSARL only
  sim::WorldConfig env;
  ActionSpaceSpec actions;  // default: the paper's 80 actions
  model::LookaheadMode lookahead = model::LookaheadMode::kConstantVelocity;
  double gamma = 0.9;
  Schedule schedule;
  std::uint64_t seed = 0;
  std::string out_path;         // weights JSON
  std::string checkpoint_path;  // default: out_path + ".ckpt"
  bool resume = false;
  int threads = 1;  // more is slower at these matrix sizes on this 2-core machine
  bool progress = true;
  // Stop (with a checkpoint) after this many seconds of this invocation, 0: no
  // limit. Checked once the demonstrations are collected, after every IL epoch
  // and before every RL episode, so a resumed IL run does at least one epoch.
  double max_seconds = 0.0;
  // Stop (with a checkpoint) once this many RL episodes are done in all, 0: no
  // limit. Lets a run be split at a chosen point (tests, session budgets).
  int stop_at_rl_episode = 0;
  // Write the weights of the best validation (highest validation reward, the
  // earliest on a tie; RL episode 0 is the imitation policy) instead of the
  // last ones. The trainer always keeps the best validation's weights, in
  // its checkpoints too, so this can be chosen when resuming; validations
  // from a checkpoint that predates this have no weights and do not count.
  bool keep_best = false;
  // A fine-tuning stage: start from these trained weights instead of a random
  // network and skip imitation. The model fixes the network and the action
  // space (policy, with_local_map and actions must match it); the schedule's
  // RL keys apply. The replay memory is first filled with episodes of the
  // model's own policy, and every training case comes after the ones the
  // model was trained on (provenance.notes.train_cases_used, or its
  // schedule's IL + RL episodes + refill budget for models from before that key).
  std::shared_ptr<const model::Model> init;
  std::string init_label;  // "PATH (fingerprint F)": provenance, and the checkpoint's options
};

struct TrainResult {
  model::Model model;
  bool finished = false;  // false: stopped at max_seconds, resume to continue
  int il_episodes_done = 0;
  int rl_episodes_done = 0;
  int weights_from_rl_episode = 0;  // the RL episode whose weights were written (keep_best: the best validation's)
  double wall_seconds = 0.0;        // over all invocations
  double first_il_loss = 0.0, last_il_loss = 0.0;  // mean loss of the first and last IL epochs
  // Throughput of this invocation (wall clock): one IL epoch over the
  // demonstrations, and one RL episode including its optimisation batches
  // (validation and checkpoints excluded). 0 when the stage did not run.
  double il_epoch_seconds = 0.0;
  double rl_episode_seconds = 0.0;
};

// Throws sim::ConfigError on a bad configuration.
TrainResult train(const TrainOptions& options);

// A copy of a training checkpoint without its replay memory: megabytes
// instead of up to ~120 MB (100k transitions x 5 humans x 61 floats), small
// enough to keep in the repository when a run spans sessions. Training
// resumes from it with --resume, which first rebuilds the memory (exactly for
// a checkpoint taken during imitation, from the checkpointed policy during RL;
// see the trainer). Throws sim::ConfigError naming the file on a bad input.
struct SlimCheckpoint {
  long long memory_size = 0;  // transitions dropped
  int rl_episode = 0;
  long long bytes_in = 0, bytes_out = 0;
};
SlimCheckpoint slim_checkpoint(const std::string& in_path, const std::string& out_path);

}  // namespace dsarl::trainer
