// `dsarl codegen --precision float`: the float32 kernel for boards with a
// single-precision FPU. The weights go to flash as they are (float32, no
// calibration); the runtime's float engine (runtime/float_engine.hpp) runs
// the lookahead. Tables, the in-memory engine the evaluator links, the
// generated C++ and its report.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dsarl/codegen/emit.hpp"
#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/model/model.hpp"
#include "dsarl/runtime/nn/float_policy.hpp"

namespace dsarl::codegen {

// Owns every table; `policy` points into them (neither copied nor moved).
class FloatTables {
 public:
  FloatTables() = default;
  FloatTables(const FloatTables&) = delete;
  FloatTables& operator=(const FloatTables&) = delete;

  struct Layer {
    std::string name;          // CrowdNav's, e.g. "mlp1.0"
    std::vector<float> wt, b;  // wt: transposed, [in][out] (f::DenseLayer)
    f::DenseLayer view{};
  };
  struct MlpTables {
    std::string name;
    std::vector<Layer> layers;
    std::vector<f::DenseLayer> views;
  };

  f::Policy policy{};
  model::PolicyKind kind = model::PolicyKind::kDsarl;
  bool oracle_model = false;    // trained with the oracle lookahead; the kernel looks ahead with constant velocity
  std::vector<MlpTables> mlps;  // mlp1, mlp2, attention, [attention2], mlp3
  std::vector<float> speed_fraction, heading_cos, heading_sin;

  const MlpTables* find(const std::string& name) const;
  int max_width() const;  // the widest layer output (the workspace rows)
  int map_size() const { return policy.net.input_dim - kJointDim; }
};

// Throws CodegenError naming the layer for unsupported architectures and
// shapes the engine cannot hold (model::validate has checked the tensors).
std::unique_ptr<FloatTables> float_tables(const model::Model& m, int max_humans);

// The float engine over in-memory tables (workspace on the heap: host only).
std::unique_ptr<DecisionEngine> make_float_engine(std::shared_ptr<const FloatTables> tables);

Footprint footprint(const FloatTables& t);
MacCount count_macs(const FloatTables& t, int humans);

std::string generated_header(const FloatTables& t, const EmitOptions& options);
std::string generated_source(const FloatTables& t, const EmitOptions& options);
std::string report_markdown(const FloatTables& t, const EmitOptions& options);
std::string report_json(const FloatTables& t, const EmitOptions& options);
EmittedFiles emit(const FloatTables& t, const EmitOptions& options, const std::string& dir);

}  // namespace dsarl::codegen
