// Distillation: a narrower student network fitted to a trained teacher's
// values, for boards whose control period the teacher does not fit.
//
// DAgger-style rounds on the world's train cases: round 0 visits states with
// the teacher driving, every later round with the student driving (the
// states the student itself reaches). At every visited state the teacher
// values all actions' constant-velocity lookahead states, the ones a
// decision compares, and the student is fitted to those values (mean squared
// error) over everything gathered so far. After each round the student is
// validated on the validation cases; the best validation's weights are kept.
// Test cases are never used.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "dsarl/model/model.hpp"
#include "dsarl/trainer/trainer.hpp"

namespace dsarl::trainer {

struct DistillSchedule {
  int rounds = 6;                // round 0: the teacher drives; later rounds: the student
  int episodes_per_round = 250;  // train cases visited per round
  int epochs_per_round = 3;      // passes over all states gathered so far, after each round's visits
  int batch_states = 16;         // states per optimisation step (each with all actions' lookahead states)
  double learning_rate = 1e-3;   // Adam
  double drive_epsilon = 0.1;    // student rounds: a random action this often, to visit states off its path
  int val_cases = 100;           // validation cases after each round
  int max_states = 100000;       // a bound on the states kept (the oldest go first)
};

nlohmann::json to_json(const DistillSchedule& s);
DistillSchedule distill_schedule_from_json(const nlohmann::json& j,
                                           DistillSchedule base = {});  // bad keys/values: ConfigError

struct DistillOptions {
  std::shared_ptr<const model::Model> teacher;  // SARL or DSARL, constant-velocity lookahead
  std::string teacher_label;                    // "PATH (fingerprint F)", for the card and the checkpoint
  LayerWidths widths;                           // the student's; empty lists keep the teacher's
  DistillSchedule schedule;
  std::uint64_t seed = 0;
  std::string out_path;
  std::string checkpoint_path;  // default: out_path + ".ckpt"
  bool resume = false;
  int threads = 1;
  bool progress = true;
  double max_seconds = 0.0;  // stop with a checkpoint at the next epoch boundary after this long (0: no limit)
  int stop_after_round = 0;  // stop with a checkpoint once this many rounds are done (0: all)
};

struct DistillResult {
  model::Model model;
  bool finished = false;
  int rounds_done = 0;
  int weights_from_round = 0;  // the round (1-based) whose validation chose the weights; 0: none
  long long states = 0;        // states gathered in all
  double wall_seconds = 0.0;
  double first_loss = 0.0;       // mean loss of the first epoch (the student as initialised, on round 0's states)
  double last_loss = 0.0;        // mean loss of the last epoch
  double teacher_agreement = 0;  // last round: share of its states where the student's greedy action is the teacher's
};

// Throws sim::ConfigError on bad options (a teacher that is not SARL/DSARL
// or not constant-velocity, widths that make no network, ...).
DistillResult distill(const DistillOptions& options);

}  // namespace dsarl::trainer
