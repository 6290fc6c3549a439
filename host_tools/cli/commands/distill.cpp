// dsarl distill: a narrower student fitted to a trained teacher (libtorch).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "dsarl/codegen/emit.hpp"
#include "dsarl/model/model.hpp"
#include "options.hpp"
#include "program_exit.hpp"
#include "subcommand.hpp"
#ifdef DSARL_HAVE_TORCH
#include "dsarl/trainer/distill.hpp"
#endif

namespace dsarl::cli {
namespace {

struct DistillArgs {
  std::string teacher, out, schedule, checkpoint;
  WidthArgs widths;
  std::uint64_t seed = 0;
  bool resume = false, quiet = false;
  int threads = 1, stop_after_round = 0;
  double max_minutes = 0.0;
};

#ifdef DSARL_HAVE_TORCH
trainer::DistillOptions distill_options(const DistillArgs& a) {
  trainer::DistillOptions o;
  const std::string bytes = model::read_weights_file(a.teacher);
  o.teacher = std::make_shared<model::Model>(model::parse_model(bytes, a.teacher));
  o.teacher_label = a.teacher + " (fingerprint " + codegen::fingerprint_of(bytes) + ")";
  o.widths = {a.widths.mlp1, a.widths.mlp2, a.widths.attention, a.widths.attention2, a.widths.mlp3};
  if (!a.schedule.empty()) o.schedule = trainer::distill_schedule_from_json(read_json_file(a.schedule));
  o.seed = a.seed;
  o.out_path = a.out;
  o.checkpoint_path = a.checkpoint;
  o.resume = a.resume;
  o.threads = a.threads;
  o.progress = !a.quiet;
  o.max_seconds = a.max_minutes * 60.0;
  o.stop_after_round = a.stop_after_round;
  return o;
}

int run(const DistillArgs& a) {
  require_parent_folder(a.out, "--out");
  require_parent_folder(a.checkpoint, "--checkpoint");
  const trainer::DistillOptions o = distill_options(a);
  const trainer::DistillResult r = trainer::distill(o);
  model::save_model(a.out, r.model);
  std::printf(
      "%s student %s: %d rounds, %lld states, loss %.3g -> %.3g, teacher agreement %.4f, %.0f s in all; wrote %s "
      "(weights of round %d, the best validation)%s\n",
      model::to_string(r.model.arch.kind), r.finished ? "finished" : "stopped early", r.rounds_done, r.states,
      r.first_loss, r.last_loss, r.teacher_agreement, r.wall_seconds, a.out.c_str(), r.weights_from_round,
      r.finished ? "" : " (partial: rerun with --resume)");
  return 0;
}
#else
int run(const DistillArgs&) {
  std::fprintf(stderr,
               "dsarl: error: distill: this build has no libtorch (apt-get install libtorch-dev, then rebuild)\n");
  return tools::kExitUsage;
}
#endif

}  // namespace

Subcommand add_distill(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand(
      "distill",
      "fit a narrower student network to a trained SARL/DSARL teacher's values (DAgger rounds on train cases, "
      "the best validation kept)");
  auto a = std::make_shared<DistillArgs>();
  cmd->add_option("--teacher", a->teacher, "trained sarl or dsarl weights file (e.g. weights/dsarl_invisible.json)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "student weights file to write")->required();
  add_width_options(cmd, a->widths, "the teacher's");
  cmd->add_option("--schedule", a->schedule,
                  "JSON file overriding distillation keys: rounds, episodes_per_round, epochs_per_round, "
                  "batch_states, learning_rate, drive_epsilon, val_cases, max_states (see docs/training.md)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--seed", a->seed, "seed for the student's initialisation and the shuffling")->capture_default_str();
  cmd->add_option("--checkpoint", a->checkpoint, "checkpoint file (default: OUT.ckpt)");
  cmd->add_flag("--resume", a->resume, "continue from the checkpoint");
  cmd->add_option("--threads", a->threads, "libtorch threads")->check(CLI::Range(1, 64))->capture_default_str();
  cmd->add_option("--max-minutes", a->max_minutes,
                  "stop with a checkpoint at the first epoch boundary after this long (0: no limit)")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_option("--stop-after-round", a->stop_after_round,
                  "stop with a checkpoint once this many rounds are done (0: all)")
      ->check(CLI::Range(0, 1000));
  cmd->add_flag("--quiet", a->quiet, "no progress line");
  return {cmd, [a] { return run(*a); }};
}

}  // namespace dsarl::cli
