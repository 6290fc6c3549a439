// Training throughput (issue: full DSARL training in about 2 hours here):
// seconds per IL epoch over the demonstrations and seconds per RL episode
// including its optimisation batches, measured inside dsarl::trainer::train()
// on a short run of CrowdNav's batch sizes. 1 thread, as the trainer default.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>

#include "dsarl/trainer/trainer.hpp"

namespace {

dsarl::trainer::TrainResult short_run(dsarl::model::PolicyKind kind, int il_episodes, int il_epochs, int rl_episodes) {
  dsarl::trainer::TrainOptions o;
  o.policy = kind;
  o.env.reward.kind = dsarl::RewardKind::kPaper;
  o.schedule.il_episodes = il_episodes;
  o.schedule.il_epochs = il_epochs;
  o.schedule.rl_episodes = rl_episodes;
  o.schedule.evaluation_interval = 1000000;
  o.schedule.val_cases = 0;
  o.schedule.checkpoint_interval = 1000000;
  o.seed = 1;
  o.progress = false;
  const std::string dir = (std::filesystem::temp_directory_path() / "dsarl_train_bench").string();
  std::filesystem::create_directories(dir);
  o.out_path = dir + "/model.json";
  o.checkpoint_path = dir + "/model.ckpt";
  return dsarl::trainer::train(o);
}

// One IL epoch over the demonstrations of 300 ORCA episodes (CrowdNav uses
// 3000: an epoch there is ~10x this).
void BM_IlEpoch(benchmark::State& state) {
  const auto kind = static_cast<dsarl::model::PolicyKind>(state.range(0));
  for (auto _ : state) {
    const auto r = short_run(kind, 300, 2, 0);
    state.SetIterationTime(r.il_epoch_seconds);
  }
}
BENCHMARK(BM_IlEpoch)
    ->Arg(static_cast<int>(dsarl::model::PolicyKind::kSarl))
    ->Arg(static_cast<int>(dsarl::model::PolicyKind::kDsarl))
    ->UseManualTime()
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

// One RL episode with CrowdNav's 100 batches of 100 (epsilon 0.5 at the start).
void BM_RlEpisode(benchmark::State& state) {
  const auto kind = static_cast<dsarl::model::PolicyKind>(state.range(0));
  for (auto _ : state) {
    const auto r = short_run(kind, 100, 1, 20);
    state.SetIterationTime(r.rl_episode_seconds);
  }
}
BENCHMARK(BM_RlEpisode)
    ->Arg(static_cast<int>(dsarl::model::PolicyKind::kSarl))
    ->Arg(static_cast<int>(dsarl::model::PolicyKind::kDsarl))
    ->UseManualTime()
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace

// main(): torch_bench_main.cpp
