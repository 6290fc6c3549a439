// World steps per second for 5, 20 and 50 ORCA humans (the robot walks
// straight to its goal and is visible, so every human runs a full ORCA step).
#include <benchmark/benchmark.h>

#include <algorithm>

#include "dsarl/world/world.hpp"

namespace {

void BM_WorldStep(benchmark::State& state) {
  dsarl::sim::WorldConfig cfg;
  cfg.human_num = static_cast<int>(state.range(0));
  cfg.robot_visible = true;
  // Square crossing spreads 20 or 50 humans over 10 m x 10 m; the 4 m circle
  // cannot place that many with CrowdNav's clearance rule.
  cfg.test_scenario = cfg.human_num > 5 ? dsarl::sim::Scenario::kSquareCrossing : dsarl::sim::Scenario::kCircleCrossing;
  cfg.time_limit = 1e3;
  dsarl::sim::CrowdWorld world(cfg);
  unsigned scene = 0;
  world.reset(dsarl::sim::Phase::kTest, scene);
  int steps = 0;
  for (auto _ : state) {
    const double dy = world.robot().gy - world.robot().py;
    const dsarl::sim::StepResult r = world.step({0.0, std::clamp(dy * 4.0, -1.0, 1.0)});
    benchmark::DoNotOptimize(r);
    if (r.done || ++steps == 100) {  // fresh scene every 100 steps keeps the crowd interacting
      world.reset(dsarl::sim::Phase::kTest, ++scene % 500);
      steps = 0;
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["steps/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_WorldStep)->Arg(5)->Arg(20)->Arg(50)->ArgName("humans");

}  // namespace

BENCHMARK_MAIN();
