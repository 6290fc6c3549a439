// Instruction counts under QEMU (`-icount shift=0`, SysTick: 40 instructions
// a tick): whole decisions of the generated (hoisted) kernel and of the
// runtime's per-action reference engine on the benchmark's observations (5
// and 16 humans), and each kind of layer on its own with the kernel's
// tables. Lines: "decide <engine> <humans> <instructions>" and
// "layer <kind> <rows> <macs> <instructions>". bench/mcu/instruction_counts.sh
// runs it and makes the table.
#include <cstdint>

#include DSARL_KERNEL_HEADER
#include "decision_text.hpp"
#include "dsarl/runtime/nn/qnet_hoisted.hpp"
#include "dsarl/runtime/nn/qnet_reference.hpp"
#include "entry.hpp"
#include "observation_bundle.hpp"
#include "semihosting.hpp"
#include "systick.hpp"

namespace dsarl_target {
extern const ObservationBundle kBenchObservations;
}

namespace {

using namespace dsarl_target;
namespace q = dsarl::q;
using Widths = DSARL_KERNEL::KernelWidths;  // the layer widths the kernel's decide() unrolls

constexpr int kHumans = 16;
constexpr int kMapSize = DSARL_KERNEL::kInputDim - dsarl::kJointDim;
constexpr int kRows = 4 * 5;  // one block of candidate actions x 5 humans
constexpr int kWidth = 256;

q::Observation g_obs[2];
q::Decision g_decision;
q::ReferenceWorkspace<kHumans> g_reference;
q::DecisionContext<kHumans, kMapSize> g_ctx;
LineBuffer g_line;
std::int16_t g_x[kRows][kWidth], g_y[kRows][kWidth];
std::int64_t g_acc[kRows][kWidth];
const std::int64_t* g_init[kRows];
std::int32_t g_weights[kRows];
std::int16_t g_features[kHumans][dsarl::kJointDim + 1];

template <class F>
std::int64_t instructions(F f) {
  const std::uint64_t t0 = SysTick::now();
  f();
  const std::uint64_t t1 = SysTick::now();
  return static_cast<std::int64_t>(t1 - t0) * kInstructionsPerTick;
}

void report(const char* what, const char* name, int rows, std::int64_t macs, std::int64_t count) {
  g_line.clear();
  g_line.text(what);
  g_line.text(" ");
  g_line.text(name);
  g_line.field(rows);
  g_line.field(macs);
  g_line.field(count);
  g_line.text("\n");
  write(g_line.c_str());
}

// A dense layer of the kernel on kRows rows of made-up activations (the
// count does not depend on the values).
void dense(const char* name, const q::DenseLayer& L, int rows) {
  for (int r = 0; r < rows; ++r) g_init[r] = L.bias;
  const std::int64_t n = instructions([&] {
    q::layer_rows<q::WeightTypes::kAny, Widths>(L, &g_x[0][0], kWidth, rows, 0, L.in, g_init, &g_y[0][0], kWidth);
  });
  report("layer", name, rows, static_cast<std::int64_t>(rows) * L.in * L.out, n);
}

// The Q16.16 primitives of the features, the reward and the softmax, each
// the mean of kOpCalls calls on varied arguments: "op <name> <calls> 0 <instructions per call>".
constexpr int kOpCalls = 64;
volatile std::int32_t g_sink;

template <class F>
void op(const char* name, F f) {
  const std::int64_t n = instructions([&] {
    for (int i = 0; i < kOpCalls; ++i) g_sink = f(i);
  });
  report("op", name, kOpCalls, 0, n / kOpCalls);
}

void measure_primitives() {
  using dsarl::Q16;
  auto arg = [](int i) {
    return Q16::from_raw(static_cast<std::int32_t>(40503u * static_cast<unsigned>(i + 1)) & 0x7ffff);
  };
  op("q16_sqrt", [&](int i) { return sqrt(arg(i)).raw; });
  op("q16_exp", [&](int i) { return exp(Q16::from_raw(-arg(i).raw)).raw; });
  op("q16_atan2", [&](int i) { return atan2(arg(i), arg(i + 7) - Q16(4)).raw; });
  op("q16_sin_cos", [&](int i) { return sin(arg(i)).raw + cos(arg(i)).raw; });
  op("q16_div", [&](int i) { return (arg(i) / (arg(i + 3) + Q16(1))).raw; });
  op("point_to_segment_dist", [&](int i) {
    return dsarl::point_to_segment_dist(arg(i), arg(i + 1), arg(i + 2), arg(i + 3), arg(i + 4), arg(i + 5)).raw;
  });
}

}  // namespace

int target_main() {
  const int first = unpack_observation(kBenchObservations.words, g_obs[0]);
  if (first == 0 || unpack_observation(kBenchObservations.words + first, g_obs[1]) == 0) return 1;
  std::uint32_t lcg = 12345;
  for (auto& row : g_x) {
    for (auto& v : row) {
      lcg = lcg * 1664525u + 1013904223u;
      v = static_cast<std::int16_t>(static_cast<std::int32_t>(lcg >> 17) - 16384);
    }
  }
  g_line.text("dsarl-measure kernel ");
  g_line.text(DSARL_KERNEL_NAME);
  g_line.text("\n");
  write(g_line.c_str());
  SysTick::start();

  const q::Policy& p = DSARL_KERNEL::policy();
  for (const q::Observation& o : g_obs) {
    const std::int64_t hoisted = instructions([&] { DSARL_KERNEL::decide(o, g_decision); });
    report("decide", "generated", g_decision.humans_used, 0, hoisted);
    const std::int64_t naive = instructions([&] { q::decide_reference(p, o, g_decision, g_reference); });
    report("decide", "reference_per_action", g_decision.humans_used, 0, naive);
  }

  // Layer kinds, as the hoisted engine runs them for 5 humans.
  const q::Network& net = p.net;
  for (int r = 0; r < kRows; ++r) g_init[r] = net.mlp1.layers[0].bias;
  report("layer", "mlp1_action_columns", kRows,
         static_cast<std::int64_t>(kRows) * dsarl::kJointDim * net.mlp1.layers[0].out, instructions([&] {
           q::layer_rows<q::WeightTypes::kAny, Widths>(net.mlp1.layers[0], &g_x[0][0], kWidth, kRows, 0,
                                                       dsarl::kJointDim, g_init, &g_y[0][0], kWidth);
         }));
  report("layer", "mlp1_map_columns_per_decision", 5, static_cast<std::int64_t>(5) * kMapSize * net.mlp1.layers[0].out,
         instructions([&] {
           q::layer_accumulate_rows<q::WeightTypes::kAny, Widths>(net.mlp1.layers[0], &g_x[0][0], kWidth, 5,
                                                                  dsarl::kJointDim, kMapSize, &g_acc[0][0], kWidth);
         }));
  dense("mlp1_hidden", net.mlp1.layers[1], kRows);
  dense("mlp2_hidden", net.mlp2.layers[0], kRows);
  dense("attention_hidden", net.attention.layers[1], kRows);
  dense("attention_score", net.attention.layers[net.attention.count - 1], kRows);
  dense("mlp3_hidden_4_rows", net.mlp3.layers[1], 4);
  const int pd = net.mlp2.layers[net.mlp2.count - 1].out;
  report("layer", "mean_5x100", 5, 0, instructions([&] { q::mean_rows_ref(&g_x[0][0], 5, pd, kWidth, g_y[0]); }));
  report("layer", "softmax_5", 5, 0, instructions([&] { q::softmax_q15_ref(g_x[0], 5, net.alpha_to_q16, g_weights); }));
  report("layer", "weighted_sum_5x100", 5, 5 * pd,
         instructions([&] { q::weighted_sum_ref(g_weights, &g_x[0][0], 5, pd, kWidth, g_acc[0]); }));
  bool ok = false;
  report("layer", "begin_decision_maps", 5, 0,
         instructions([&] { ok = q::begin_decision(p, g_obs[0], g_decision, g_ctx); }));
  if (!ok) return 1;
  report("layer", "action_features_and_reward", 5, 0,
         instructions([&] { q::action_features(p, g_ctx, 7, &g_features[0][0], dsarl::kJointDim + 1); }));
  // The same per-decision and per-action work at 16 humans, and the softmax
  // and mean of 16 rows: what grows with the crowd besides the MACs.
  const int n16 = g_obs[1].human_count < p.max_humans ? g_obs[1].human_count : p.max_humans;
  report("layer", "begin_decision_maps", n16, 0,
         instructions([&] { ok = q::begin_decision(p, g_obs[1], g_decision, g_ctx); }));
  if (!ok) return 1;
  report("layer", "action_features_and_reward", n16, 0,
         instructions([&] { q::action_features(p, g_ctx, 7, &g_features[0][0], dsarl::kJointDim + 1); }));
  report("layer", "mean_16", 16, 0, instructions([&] { q::mean_rows_ref(&g_x[0][0], 16, pd, kWidth, g_y[0]); }));
  report("layer", "softmax_16", 16, 0,
         instructions([&] { q::softmax_q15_ref(g_x[0], 16, net.alpha_to_q16, g_weights); }));
  measure_primitives();
  write("end\n");
  return 0;
}
