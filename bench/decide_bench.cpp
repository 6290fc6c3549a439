// Per-decision latency of DSARL's 80-action lookahead (5 humans, 1 thread),
// every engine in one process on the same observation:
//   generated q16 / q8w16 / float32 kernels (hoisted)  vs  reference fixed point without hoisting
//   vs  the float reference (features + network)  vs  libtorch's forward pass
//   of the same 80 x 5 batch (network only, OpenBLAS).
// Quote medians of --benchmark_repetitions and ratios from one run.
#include <benchmark/benchmark.h>

#include <memory>

#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/model/joint_state.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/runtime/nn/qnet_reference.hpp"
#include "dsarl_invisible_float.hpp"
#include "dsarl_invisible_q16.hpp"
#include "dsarl_invisible_q8w16.hpp"
#ifdef DSARL_HAVE_TORCH
#include "dsarl/trainer/openblas_core.hpp"
#include "dsarl/trainer/torch_value_net.hpp"
#endif

namespace {

namespace gen = dsarl_generated::dsarl_invisible_q16;

struct Scene {
  dsarl::model::Model model;
  std::unique_ptr<dsarl::sim::CrowdWorld> world;
  dsarl::q::Observation obs{};
};

// Test case 0, a few steps in (humans moving), with the float policy driving.
Scene& scene() {
  static Scene s = [] {
    Scene sc;
    sc.model = dsarl::model::load_model(DSARL_BENCH_WEIGHTS);
    sc.world = std::make_unique<dsarl::sim::CrowdWorld>(sc.model.env);
    sc.world->reset(dsarl::sim::Phase::kTest, 0);
    dsarl::model::ValuePolicy p(sc.model, std::make_shared<dsarl::model::FloatValueFunction>(sc.model));
    for (int t = 0; t < 4; ++t) sc.world->step(p.act(*sc.world));
    dsarl::codegen::to_observation(sc.world->robot(), sc.world->observation(), sc.obs, nullptr);
    return sc;
  }();
  return s;
}

void BM_Decide_GeneratedQ16(benchmark::State& state) {
  Scene& s = scene();
  dsarl::q::Decision d{};
  for (auto _ : state) {
    gen::decide(s.obs, d);
    benchmark::DoNotOptimize(d);
  }
  state.counters["humans"] = d.humans_used;
}
BENCHMARK(BM_Decide_GeneratedQ16)->Unit(benchmark::kMicrosecond);

void BM_Decide_GeneratedQ8w16(benchmark::State& state) {
  Scene& s = scene();
  dsarl::q::Decision d{};
  for (auto _ : state) {
    dsarl_generated::dsarl_invisible_q8w16::decide(s.obs, d);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_Decide_GeneratedQ8w16)->Unit(benchmark::kMicrosecond);

void BM_Decide_GeneratedFloat32(benchmark::State& state) {
  Scene& s = scene();
  dsarl::q::Decision d{};
  for (auto _ : state) {
    dsarl_generated::dsarl_invisible_float::decide(s.obs, d);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_Decide_GeneratedFloat32)->Unit(benchmark::kMicrosecond);

void BM_Decide_ReferenceNoHoisting(benchmark::State& state) {
  Scene& s = scene();
  static dsarl::q::ReferenceWorkspace<gen::kMaxHumans> ws;
  dsarl::q::Decision d{};
  for (auto _ : state) {
    dsarl::q::decide_reference(gen::policy(), s.obs, d, ws);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_Decide_ReferenceNoHoisting)->Unit(benchmark::kMicrosecond);

void BM_Decide_FloatReference(benchmark::State& state) {
  Scene& s = scene();
  dsarl::model::ValuePolicy p(s.model, std::make_shared<dsarl::model::FloatValueFunction>(s.model));
  for (auto _ : state) {
    benchmark::DoNotOptimize(p.act(*s.world));
  }
}
BENCHMARK(BM_Decide_FloatReference)->Unit(benchmark::kMicrosecond);

#ifdef DSARL_HAVE_TORCH
void BM_Network_Libtorch80x5(benchmark::State& state) {
  Scene& s = scene();
  torch::set_num_threads(1);
  dsarl::trainer::set_openblas_threads(1);  // and OpenBLAS's own pool: one thread, as every other row
  torch::NoGradGuard no_grad;
  dsarl::trainer::TorchValueNet net(s.model);
  // The 80 candidate states' rows, built as the float policy builds them.
  dsarl::model::ValuePolicy p(s.model, std::make_shared<dsarl::model::FloatValueFunction>(s.model));
  struct Capture final : dsarl::model::BatchValueFunction {
    std::vector<float> rows;
    int batch = 0, humans = 0;
    void values(const float* r, int b, int h, float* out) override {
      rows.assign(r, r + static_cast<std::size_t>(b) * h * 61);
      batch = b;
      humans = h;
      for (int i = 0; i < b; ++i) out[i] = 0.0f;
    }
  };
  auto cap = std::make_shared<Capture>();
  p.set_value_function(cap);
  p.act(*s.world);
  const torch::Tensor x = torch::from_blob(cap->rows.data(), {cap->batch, cap->humans, 61}).clone();
  for (auto _ : state) {
    torch::Tensor v = net.forward(x);
    benchmark::DoNotOptimize(v.data_ptr<float>());
  }
  state.counters["batch"] = cap->batch;
}
BENCHMARK(BM_Network_Libtorch80x5)->Unit(benchmark::kMicrosecond);
#endif

}  // namespace

#ifndef DSARL_HAVE_TORCH
BENCHMARK_MAIN();  // with libtorch: torch_bench_main.cpp
#endif
