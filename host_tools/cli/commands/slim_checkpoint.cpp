// dsarl slim-checkpoint: a training checkpoint without its replay memory (libtorch).
#include <cstdio>
#include <memory>
#include <string>

#include "program_exit.hpp"
#include "subcommand.hpp"
#ifdef DSARL_HAVE_TORCH
#include "dsarl/trainer/trainer.hpp"
#endif

namespace dsarl::cli {
namespace {

struct SlimArgs {
  std::string in, out;
};

int run(const SlimArgs& a) {
#ifdef DSARL_HAVE_TORCH
  const trainer::SlimCheckpoint r = trainer::slim_checkpoint(a.in, a.out);
  std::printf("wrote %s: %lld bytes instead of %lld (replay memory of %lld transitions dropped; RL episode %d)\n",
              a.out.c_str(), r.bytes_out, r.bytes_in, r.memory_size, r.rl_episode);
  return 0;
#else
  (void)a;
  std::fprintf(
      stderr,
      "dsarl: error: slim-checkpoint: this build has no libtorch (apt-get install libtorch-dev, then rebuild)\n");
  return tools::kExitUsage;
#endif
}

}  // namespace

Subcommand add_slim_checkpoint(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand(
      "slim-checkpoint",
      "copy a training checkpoint without its replay memory (small enough to commit; --resume rebuilds the memory)");
  auto a = std::make_shared<SlimArgs>();
  cmd->add_option("CHECKPOINT", a->in, "checkpoint written by dsarl train (OUT.ckpt or --checkpoint)")->required();
  cmd->add_option("--out", a->out, "slim checkpoint to write")->required();
  cmd->footer(
      "Resume with the run's own options: dsarl train ... --checkpoint SLIM --resume. A checkpoint from the "
      "imitation stage resumes bit-identically (the demonstrations are collected again); one from RL refills the "
      "memory to its saved size with episodes of the checkpointed policy at the current epsilon, so the run goes on "
      "close to, not identical with, the uninterrupted one.");
  return {cmd, [a] { return run(*a); }};
}

}  // namespace dsarl::cli
