// A value-network model: its architecture, action space, environment,
// lookahead mode and float32 tensors, as stored in weights/*.json
// (documented in weights/SCHEMA.md).
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "dsarl/runtime/lookahead/action_space.hpp"
#include "dsarl/runtime/lookahead/features.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::model {

inline constexpr int kWeightsFormatVersion = 1;
inline constexpr const char* kWeightsFormatName = "dsarl-weights";

enum class PolicyKind : std::uint8_t { kCadrl, kLstmRl, kSarl, kDsarl };
const char* to_string(PolicyKind k);
PolicyKind parse_policy_kind(const std::string& name, const std::string& field);

enum class LookaheadMode : std::uint8_t {
  kConstantVelocity,  // humans keep their velocity; the only mode a robot board can run
  kOracle,            // the true ORCA step (CrowdNav's query_env = true)
};
const char* to_string(LookaheadMode m);
LookaheadMode parse_lookahead(const std::string& name, const std::string& field);

struct Architecture {
  PolicyKind kind = PolicyKind::kDsarl;
  bool with_local_map = true;  // SARL: OM-SARL/LM-SARL when true; DSARL always
  LocalMapSpec local_map;
  bool with_global_state = true;  // SARL attention input [e_i, mean e]
  // Layer widths, CrowdNav's names. CADRL uses mlp ("value_network");
  // LSTM-RL uses lstm_hidden + mlp; SARL/DSARL use mlp1, mlp2, attention,
  // (DSARL) attention2, mlp3.
  std::vector<int> mlp;
  int lstm_hidden = 50;
  std::vector<int> mlp1, mlp2, attention, attention2, mlp3;

  int input_dim() const { return kJointDim + (with_local_map ? local_map.size() : 0); }
};

// The paper's / CrowdNav's layer sizes for each policy (the DSARL decision:
// SARL's sizes with mlp2 = 100,100 so c and d can be averaged, psi_beta 200-100-100-1, mlp3 106-...).
Architecture default_architecture(PolicyKind kind, bool with_local_map = true);

struct Tensor {
  std::vector<int> shape;
  std::vector<float> data;
  std::size_t numel() const;
};

struct Provenance {
  std::string source = "trained";  // trained | distilled | imported-crowdnav | random-init
  std::string trainer_version;
  std::uint64_t seed = 0;
  std::string schedule;  // JSON text of the training schedule
  double wall_seconds = 0.0;
  std::string created;  // ISO date
  std::string notes;
};

struct Model {
  Architecture arch;
  ActionSpaceSpec actions;
  LookaheadMode lookahead = LookaheadMode::kConstantVelocity;
  double gamma = 0.9;
  sim::WorldConfig env;  // the world the model was trained for (reward, time step, visibility)
  Provenance provenance;
  std::map<std::string, Tensor> tensors;
};

class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The tensors a policy needs, with their shapes (CrowdNav's state_dict names).
std::map<std::string, std::vector<int>> expected_tensors(const Architecture& arch);

// Throws ModelError naming the field (missing or wrong-shape tensors, bad dims).
void validate(const Model& m);

nlohmann::json to_json(const Model& m);
Model from_json(const nlohmann::json& j);                  // validates
void save_model(const std::string& path, const Model& m);  // writes atomically (temp file + rename)
Model load_model(const std::string& path);                 // one-line ModelError naming the file and field
// A weights file's bytes (for parse_model and a fingerprint of the same read);
// ModelError naming the file when it cannot be read.
std::string read_weights_file(const std::string& path);
// The one parser of weights files (load_model reads the file and calls it; the
// fuzz target feeds it bytes): any bad input is a ModelError "origin: field: why".
Model parse_model(std::string_view text, const std::string& origin);

}  // namespace dsarl::model
