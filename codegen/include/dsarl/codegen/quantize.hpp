// Weights -> fixed-point policy tables: calibration by running the float
// policy through simulated episodes, per-layer activation formats and
// per-channel weight formats, and the q::Policy view the engines read.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dsarl/codegen/float_graph.hpp"
#include "dsarl/model/model.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"
#include "dsarl/world/episode.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::codegen {

enum class Precision : std::uint8_t {
  kQ16,    // int16 weights, int16 activations, int64 accumulators
  kQ8W16,  // int8 weights (per channel), int16 activations, int32 accumulators where proven safe
};
const char* to_string(Precision p);
Precision parse_precision(const std::string& name);  // "q16" | "q8w16"; throws CodegenError

struct CalibrationOptions {
  sim::Phase phase = sim::Phase::kTrain;  // the scenarios the model was trained on
  std::uint32_t first_case = 0;
  std::uint32_t episodes = 20;
  // Formats cover headroom x the largest value seen. Activations get more:
  // near-collision states, rare in calibration, drive some channels far
  // beyond their usual range (see docs/ARCHITECTURE.md, Quantization).
  double headroom = 2.0;
  double input_headroom = 1.25;  // input features (bounded by the scene)
  // No channel's format covers less than headroom x this fraction of its
  // tensor's largest value. Channels that calibration barely saw active are
  // the ones that rare states drive hardest: on the 500 test cases, value-head
  // channels (mlp3.1, mlp3.2) calibrated at 0.015..0.087 reached 0.18, 5 to
  // 12 x their calibrated maximum, and saturated at a floor of 1/8 (value
  // error 0.07). 1/4 covers them with 1.9 x to spare.
  double channel_floor = 0.25;
  // The calibrating policy explores with this probability of a random action
  // (as in training), so near-collision states, whose activations reach far
  // beyond the usual range, are in the calibration data.
  double exploration = 0.0;
  // q8w16 only: MLPs ("mlp2") or layers ("mlp3.0") that keep int16 weights.
  // int8 weights everywhere move the DSARL value by 1e-3 on average and
  // change 12% of decisions; mlp1, mlp2 and mlp3 carry that error and the
  // attention MLPs barely any (docs/ARCHITECTURE.md, Quantization).
  std::vector<std::string> int16_layers;
  // q8w16 only: instead of taking int16_layers as given, choose them on the
  // calibration episodes (int16_choice.hpp): MLPs moved to int16 one at a
  // time, greedily, until the build takes the float policy's action in at
  // least int16_target of the calibration decisions. quantize_in_memory()
  // does the choosing.
  bool choose_int16_layers = true;
  double int16_target = 0.99;
};

// One q8w16 build measured while choosing its int16 MLPs.
struct Int16Trial {
  std::vector<std::string> int16_layers;
  long long decisions = 0;
  double agreement = 0.0;         // same action as the float policy
  double mean_value_error = 0.0;  // mean |value| difference over (decision, action) pairs
  long long int8_weights = 0, weights = 0;
};

struct Calibration {
  CalibrationOptions options;
  Ranges ranges;
  std::uint32_t decisions = 0;
  // Every build measured when options.int16_layers was chosen, in the order
  // measured (empty when the layers were given); the chosen one is the trial
  // whose layers equal options.int16_layers.
  std::vector<Int16Trial> int16_trials;
};

// Runs the float policy (constant-velocity lookahead, greedy) through
// `options.episodes` episodes of the model's own world and records every
// tensor's range. `progress(done, total)` after each episode.
Calibration calibrate(const model::Model& m, const CalibrationOptions& options,
                      const std::function<void(std::uint32_t, std::uint32_t)>& progress = {});

struct LayerReport {
  std::string name;  // CrowdNav's name, e.g. "mlp1.0"
  int in = 0, out = 0;
  std::string weight_type;                            // int16 | int8
  double weight_scale_min = 0, weight_scale_max = 0;  // per-channel scales (real per integer step)
  double out_scale_min = 0, out_scale_max = 0;        // per-channel output scales (Q8.24 output: 2^-24)
  std::string out_format;                             // "int16" | "Q8.24"
  bool relu = false;
  bool int32_accumulate = false;
  double accumulator_bound_log2 = 0;  // log2 of max_c (sum |w| * 32767 + |bias|)
  long long saturated_weights = 0;    // weights clipped to the integer range (0 expected)
};

// Owns every table; `policy` points into them (so it is neither copied nor moved).
class QuantizedPolicy {
 public:
  QuantizedPolicy() = default;
  QuantizedPolicy(const QuantizedPolicy&) = delete;
  QuantizedPolicy& operator=(const QuantizedPolicy&) = delete;

  struct Layer {
    std::string name;
    std::vector<std::int16_t> w16;
    std::vector<std::int16_t> w16_blocked;  // w16 for the x86 kernel (kernels.hpp's blocked layout); may be empty
    std::vector<std::int8_t> w8;
    std::vector<std::int64_t> bias;
    std::vector<q::Multiplier> requant;
    q::DenseLayer view{};
  };
  struct MlpTables {
    std::string name;
    std::vector<Layer> layers;
    std::vector<q::DenseLayer> views;
  };

  q::Policy policy{};
  Precision precision = Precision::kQ16;
  model::PolicyKind kind = model::PolicyKind::kDsarl;
  Calibration calibration;
  std::vector<LayerReport> report;
  std::vector<std::int8_t> input_frac_bits;
  std::vector<MlpTables> mlps;  // mlp1, mlp2, attention, [attention2], mlp3
  std::vector<Q16> speed_fraction, heading_cos, heading_sin;
  std::vector<double> input_scale;  // per input feature (2^-frac)
  std::vector<double> crowd_scale;  // per channel of c (SARL) / k (DSARL)
  std::vector<q::Multiplier> crowd_from_p, crowd_from_e;
  double alpha_scale = 0, beta_scale = 0;

  const MlpTables* find(const std::string& name) const;
};

// What every kernel needs of a model (SARL/DSARL, shapes the engines hold,
// 1 <= max_humans <= the observation capacity); throws CodegenError (or the
// model's own validation error) naming what to fix.
void check_supported(const model::Model& m, int max_humans);

// Throws CodegenError unless every name is one of the model's MLPs ("mlp2")
// or layers ("mlp3.0"), listing the layers it has. quantize() checks it too;
// the CLI calls it before calibrating, so a typo costs no calibration run.
void check_int16_layers(const model::Model& m, const std::vector<std::string>& names);

// Throws CodegenError naming the layer for unsupported architectures, shapes
// the engines cannot hold, and out-of-range scales. A q8w16 calibration must
// have its int16 layers given (choose_int16_layers false): quantize_in_memory()
// chooses them.
std::unique_ptr<QuantizedPolicy> quantize(const model::Model& m, Precision precision, const Calibration& calibration,
                                          int max_humans);

// Runs `policy` over cases [first, first + count) of `phase` in the model's
// own world (its env and gamma); `progress(done, total)` after each case.
void run_model_cases(const model::Model& m, sim::RobotPolicy& policy, sim::Phase phase, std::uint32_t first,
                     std::uint32_t count, const std::function<void(std::uint32_t, std::uint32_t)>& progress);

// The 15-bit multiplier of a positive real (q::Multiplier); throws
// CodegenError naming `what` if it cannot be represented (>= 2^14).
q::Multiplier make_multiplier(double real, const std::string& what);

}  // namespace dsarl::codegen
