// A plain-C++ float evaluation of SARL/DSARL laid out exactly like the
// fixed-point graph (same tensors, same order of operations as
// runtime/qnet_reference.hpp). It is the calibration engine: every tensor
// the quantizer gives a format is recorded here. It is also a second,
// independent float reference (tests hold it equal to model::ValueNetwork).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "dsarl/model/model.hpp"

namespace dsarl::codegen {

// Largest |value| seen per tensor and channel. Keys: "mlp1.0" ... (outputs
// of each MLP's k-th layer), "attention.2" (the logits), "crowd" (c, or k for
// DSARL); the input features are in input_max.
struct Ranges {
  std::vector<double> input_max;
  std::map<std::string, std::vector<double>> max_abs;
  long long rows = 0;     // human rows seen
  long long actions = 0;  // candidate actions evaluated
  void merge(const Ranges& other);
};

class FloatGraph {
 public:
  explicit FloatGraph(const model::Model& m);  // SARL or DSARL; throws CodegenError otherwise

  // V of one candidate action from its n >= 1 rows [n][input_dim]; records
  // every tensor's range in *ranges when given.
  float value(const float* rows, int n, Ranges* ranges) const;

 private:
  struct Layer {
    int in = 0, out = 0;
    std::vector<float> w, b;
    bool relu = false;
  };
  using Mlp = std::vector<Layer>;
  const float* run(const Mlp& mlp, const std::string& name, const float* x, std::vector<float>& a,
                   std::vector<float>& b, Ranges* ranges) const;

  model::Architecture arch_;
  Mlp mlp1_, mlp2_, attention_, attention2_, mlp3_;
};

class CodegenError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace dsarl::codegen
