// Which MLPs a q8w16 build keeps in int16, chosen from calibration.
//
// int8 weights do not cost every MLP the same: on the shipped DSARL model the
// attention MLPs barely move the decision, while mlp1, mlp2 and mlp3 change
// most of the 12% of decisions that all-int8 weights change (README,
// Quantization). Greedy selection on the calibration episodes (the model's
// training scenes, never the test cases): start from int8 everywhere; while
// the build takes the float policy's action in fewer than `target` of the
// calibration decisions, move to int16 the one MLP whose move agrees best
// (fewer int16 weights, then model order, on a tie).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "dsarl/codegen/quantize.hpp"
#include "dsarl/model/model.hpp"

namespace dsarl::codegen {

// A list of int16 layers as reports and progress lines print it: the names
// joined by `sep`, or "none".
std::string layer_list(const std::vector<std::string>& layers, const char* sep);

// The model's MLPs a q8w16 build can keep in int16, in model order
// (mlp1, mlp2, attention, [attention2], mlp3).
std::vector<std::string> weight_mlps(const model::Model& m);

struct Int16Choice {
  std::vector<std::string> int16_layers;  // the first build to reach the target, or every MLP if none does
  std::vector<Int16Trial> trials;         // every build measured, in order
};

// `on_trial` after each measurement. Throws CodegenError for a target
// outside [0, 1].
Int16Choice choose_int16_layers(const model::Model& m, const Calibration& calibration, int max_humans, double target,
                                const std::function<void(const Int16Trial&)>& on_trial = {});

}  // namespace dsarl::codegen
