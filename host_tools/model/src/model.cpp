#include "dsarl/model/model.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "dsarl/model/env_config.hpp"

namespace dsarl::model {

using nlohmann::json;

const char* to_string(PolicyKind k) {
  switch (k) {
    case PolicyKind::kCadrl: return "cadrl";
    case PolicyKind::kLstmRl: return "lstm_rl";
    case PolicyKind::kSarl: return "sarl";
    case PolicyKind::kDsarl: return "dsarl";
  }
  return "?";
}

PolicyKind parse_policy_kind(const std::string& name, const std::string& field) {
  if (name == "cadrl") return PolicyKind::kCadrl;
  if (name == "lstm_rl" || name == "lstm-rl") return PolicyKind::kLstmRl;
  if (name == "sarl") return PolicyKind::kSarl;
  if (name == "dsarl") return PolicyKind::kDsarl;
  throw ModelError(field + ": unknown policy '" + name + "' (allowed: cadrl, lstm_rl, sarl, dsarl)");
}

const char* to_string(LookaheadMode m) { return m == LookaheadMode::kOracle ? "oracle" : "constant_velocity"; }

LookaheadMode parse_lookahead(const std::string& name, const std::string& field) {
  if (name == "constant_velocity" || name == "cv") return LookaheadMode::kConstantVelocity;
  if (name == "oracle") return LookaheadMode::kOracle;
  throw ModelError(field + ": unknown lookahead '" + name + "' (allowed: constant_velocity, oracle)");
}

Architecture default_architecture(PolicyKind kind, bool with_local_map) {
  Architecture a;
  a.kind = kind;
  switch (kind) {
    case PolicyKind::kCadrl:
      a.with_local_map = false;
      a.mlp = {150, 100, 100, 1};
      break;
    case PolicyKind::kLstmRl:
      a.with_local_map = false;
      a.lstm_hidden = 50;
      a.mlp = {150, 100, 100, 1};
      break;
    case PolicyKind::kSarl:
      a.with_local_map = with_local_map;
      a.mlp1 = {150, 100};
      a.mlp2 = {100, 50};
      a.attention = {100, 100, 1};
      a.mlp3 = {150, 100, 100, 1};
      break;
    case PolicyKind::kDsarl:
      a.with_local_map = true;
      a.mlp1 = {150, 100};
      a.mlp2 = {100, 100};
      a.attention = {100, 100, 1};
      a.attention2 = {100, 100, 1};
      a.mlp3 = {150, 100, 100, 1};
      break;
  }
  return a;
}

std::size_t Tensor::numel() const {
  std::size_t n = 1;
  for (int d : shape) n *= static_cast<std::size_t>(d);
  return n;
}

namespace {

void add_mlp(std::map<std::string, std::vector<int>>& out, const std::string& prefix, int in,
             const std::vector<int>& dims) {
  for (std::size_t k = 0; k < dims.size(); ++k) {
    const std::string base = prefix + "." + std::to_string(2 * k);
    out[base + ".weight"] = {dims[k], in};
    out[base + ".bias"] = {dims[k]};
    in = dims[k];
  }
}

void check_dims(const std::vector<int>& dims, const std::string& field, bool scalar_out) {
  if (dims.empty()) throw ModelError("architecture." + field + ": must list at least one layer width");
  for (int d : dims) {
    if (d < 1 || d > 4096) throw ModelError("architecture." + field + ": layer widths must be in [1, 4096]");
  }
  if (scalar_out && dims.back() != 1) throw ModelError("architecture." + field + ": the last layer must have width 1");
}

}  // namespace

std::map<std::string, std::vector<int>> expected_tensors(const Architecture& a) {
  std::map<std::string, std::vector<int>> t;
  switch (a.kind) {
    case PolicyKind::kCadrl:
      check_dims(a.mlp, "mlp", true);
      add_mlp(t, "value_network", kJointDim, a.mlp);
      break;
    case PolicyKind::kLstmRl: {
      check_dims(a.mlp, "mlp", true);
      if (a.lstm_hidden < 1 || a.lstm_hidden > 1024) throw ModelError("architecture.lstm_hidden: must be in [1, 1024]");
      const int h = a.lstm_hidden;
      t["lstm.weight_ih_l0"] = {4 * h, kJointDim};
      t["lstm.weight_hh_l0"] = {4 * h, h};
      t["lstm.bias_ih_l0"] = {4 * h};
      t["lstm.bias_hh_l0"] = {4 * h};
      add_mlp(t, "mlp", kSelfDim + h, a.mlp);
      break;
    }
    case PolicyKind::kSarl:
    case PolicyKind::kDsarl: {
      check_dims(a.mlp1, "mlp1", false);
      check_dims(a.mlp2, "mlp2", false);
      check_dims(a.attention, "attention", true);
      check_dims(a.mlp3, "mlp3", true);
      const int e = a.mlp1.back();
      add_mlp(t, "mlp1", a.input_dim(), a.mlp1);
      add_mlp(t, "mlp2", e, a.mlp2);
      add_mlp(t, "attention", a.with_global_state ? 2 * e : e, a.attention);
      if (a.kind == PolicyKind::kDsarl) {
        check_dims(a.attention2, "attention2", true);
        if (a.mlp2.back() != e) {
          throw ModelError("architecture.mlp2: DSARL averages c (from mlp2) and d (from mlp1), so mlp2 must end in " +
                           std::to_string(e) + " like mlp1");
        }
        add_mlp(t, "attention2", 2 * a.mlp2.back(), a.attention2);
      }
      add_mlp(t, "mlp3", kSelfDim + a.mlp2.back(), a.mlp3);
      break;
    }
  }
  return t;
}

namespace {

std::string shape_str(const std::vector<int>& s) {
  std::string out = "[";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

void validate_local_map(const LocalMapSpec& s) {
  if (s.cell_num < 1 || s.cell_num > kMaxCellNum)
    throw ModelError("architecture.local_map.cell_num: must be in [1, 16]");
  if (!(s.cell_size > 0.0 && s.cell_size <= 10.0))
    throw ModelError("architecture.local_map.cell_size: must be in (0, 10]");
  if (s.channels != 1 && s.channels != 3) throw ModelError("architecture.local_map.channels: must be 1 or 3");
}

}  // namespace

void validate(const Model& m) {
  if (!m.actions.valid())
    throw ModelError("action_space: speed_samples must be in [1, 16] and rotation_samples in [1, 64]");
  if (!(m.gamma > 0.0 && m.gamma <= 1.0)) throw ModelError("gamma: must be in (0, 1]");
  if (m.arch.with_local_map) validate_local_map(m.arch.local_map);
  if ((m.arch.kind == PolicyKind::kCadrl || m.arch.kind == PolicyKind::kLstmRl) && m.arch.with_local_map) {
    throw ModelError("architecture.with_local_map: only sarl and dsarl use local maps");
  }
  sim::validate(m.env);
  const auto expected = expected_tensors(m.arch);
  for (const auto& [name, shape] : expected) {
    auto it = m.tensors.find(name);
    if (it == m.tensors.end())
      throw ModelError("tensors." + name + ": missing (expected shape " + shape_str(shape) + ")");
    if (it->second.shape != shape) {
      throw ModelError("tensors." + name + ": shape " + shape_str(it->second.shape) + ", expected " + shape_str(shape));
    }
    if (it->second.data.size() != it->second.numel()) {
      throw ModelError("tensors." + name + ": holds " + std::to_string(it->second.data.size()) + " values, shape " +
                       shape_str(shape) + " needs " + std::to_string(it->second.numel()));
    }
    for (float v : it->second.data) {
      if (!std::isfinite(v)) throw ModelError("tensors." + name + ": contains a non-finite value");
    }
  }
  for (const auto& [name, t] : m.tensors) {
    if (expected.count(name) == 0)
      throw ModelError("tensors." + name + ": not a tensor of a " + std::string(to_string(m.arch.kind)) + " model");
  }
}

namespace {

// float32 -> the shortest decimal that reads back as the same float (<= 9
// significant digits), so files stay small and exact.
double json_float(float f) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(f));
  return std::strtod(buf, nullptr);
}

json dims_json(const std::vector<int>& d) { return json(d); }

const json& field(const json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw ModelError(where + key + ": missing");
  return j.at(key);
}

int int_field(const json& j, const char* key, const std::string& where) {
  const json& v = field(j, key, where);
  if (!v.is_number_integer()) throw ModelError(where + key + ": must be an integer");
  const auto x = v.get<long long>();
  if (x < 0 || x > 1000000) throw ModelError(where + key + ": out of range");
  return static_cast<int>(x);
}

double num_field(const json& j, const char* key, const std::string& where) {
  const json& v = field(j, key, where);
  if (!v.is_number()) throw ModelError(where + key + ": must be a number");
  return v.get<double>();
}

bool bool_field(const json& j, const char* key, const std::string& where) {
  const json& v = field(j, key, where);
  if (!v.is_boolean()) throw ModelError(where + key + ": must be true or false");
  return v.get<bool>();
}

std::string str_field(const json& j, const char* key, const std::string& where) {
  const json& v = field(j, key, where);
  if (!v.is_string()) throw ModelError(where + key + ": must be a string");
  return v.get<std::string>();
}

std::vector<int> dims_field(const json& j, const char* key, const std::string& where) {
  const json& v = field(j, key, where);
  if (!v.is_array()) throw ModelError(where + key + ": must be an array of layer widths");
  std::vector<int> d;
  for (const json& x : v) {
    if (!x.is_number_integer()) throw ModelError(where + key + ": must be an array of integers");
    const auto w = x.get<long long>();
    if (w < 1 || w > 4096) throw ModelError(where + key + ": layer widths must be in [1, 4096]");
    d.push_back(static_cast<int>(w));
  }
  return d;
}

}  // namespace

json to_json(const Model& m) {
  json arch = {{"policy", to_string(m.arch.kind)},
               {"self_dim", kSelfDim},
               {"human_dim", kHumanDim},
               {"input_dim", m.arch.input_dim()},
               {"with_local_map", m.arch.with_local_map}};
  if (m.arch.with_local_map) {
    arch["local_map"] = {{"cell_num", m.arch.local_map.cell_num},
                         {"cell_size", m.arch.local_map.cell_size},
                         {"channels", m.arch.local_map.channels}};
  }
  switch (m.arch.kind) {
    case PolicyKind::kCadrl: arch["mlp"] = dims_json(m.arch.mlp); break;
    case PolicyKind::kLstmRl:
      arch["lstm_hidden"] = m.arch.lstm_hidden;
      arch["mlp"] = dims_json(m.arch.mlp);
      break;
    case PolicyKind::kDsarl: arch["attention2"] = dims_json(m.arch.attention2); [[fallthrough]];
    case PolicyKind::kSarl:
      arch["with_global_state"] = m.arch.with_global_state;
      arch["mlp1"] = dims_json(m.arch.mlp1);
      arch["mlp2"] = dims_json(m.arch.mlp2);
      arch["attention"] = dims_json(m.arch.attention);
      arch["mlp3"] = dims_json(m.arch.mlp3);
      break;
  }
  json tensors = json::object();
  for (const auto& [name, t] : m.tensors) {
    json data = json::array();
    for (float v : t.data) data.push_back(json_float(v));
    tensors[name] = {{"shape", t.shape}, {"data", std::move(data)}};
  }
  json schedule = m.provenance.schedule.empty() ? json::object() : json::parse(m.provenance.schedule);
  return json{{"format", kWeightsFormatName},
              {"version", kWeightsFormatVersion},
              {"architecture", arch},
              {"action_space",
               {{"kinematics", "holonomic"},
                {"speed_samples", m.actions.speed_samples},
                {"rotation_samples", m.actions.rotation_samples},
                {"include_stop", m.actions.include_stop},
                {"count", m.actions.count()},
                {"order", "stop first if included, then heading-major, speed-minor"},
                {"speeds", "exponential: (exp((i+1)/n) - 1)/(e - 1) * v_pref"}}},
              {"lookahead", to_string(m.lookahead)},
              {"gamma", m.gamma},
              {"env", world_config_to_json(m.env)},
              {"provenance",
               {{"source", m.provenance.source},
                {"trainer_version", m.provenance.trainer_version},
                {"seed", m.provenance.seed},
                {"schedule", schedule},
                {"wall_seconds", m.provenance.wall_seconds},
                {"created", m.provenance.created},
                {"notes", m.provenance.notes}}},
              {"tensors", tensors}};
}

Model from_json(const json& j) {
  if (!j.is_object()) throw ModelError("weights file: must be a JSON object");
  if (str_field(j, "format", "") != kWeightsFormatName)
    throw ModelError(std::string("format: must be \"") + kWeightsFormatName + "\"");
  const int version = int_field(j, "version", "");
  if (version != kWeightsFormatVersion) {
    throw ModelError("version: " + std::to_string(version) + " is not supported (this build reads version " +
                     std::to_string(kWeightsFormatVersion) + ")");
  }
  Model m;
  const json& a = field(j, "architecture", "");
  const std::string w = "architecture.";
  m.arch = default_architecture(parse_policy_kind(str_field(a, "policy", w), w + "policy"));
  m.arch.with_local_map = bool_field(a, "with_local_map", w);
  if (m.arch.with_local_map) {
    const json& lm = field(a, "local_map", w);
    m.arch.local_map.cell_num = int_field(lm, "cell_num", w + "local_map.");
    m.arch.local_map.cell_size = num_field(lm, "cell_size", w + "local_map.");
    m.arch.local_map.channels = int_field(lm, "channels", w + "local_map.");
    validate_local_map(m.arch.local_map);  // before input_dim(), whose cell_num^2 * channels must not overflow
  }
  switch (m.arch.kind) {
    case PolicyKind::kCadrl: m.arch.mlp = dims_field(a, "mlp", w); break;
    case PolicyKind::kLstmRl:
      m.arch.lstm_hidden = int_field(a, "lstm_hidden", w);
      m.arch.mlp = dims_field(a, "mlp", w);
      break;
    case PolicyKind::kDsarl: m.arch.attention2 = dims_field(a, "attention2", w); [[fallthrough]];
    case PolicyKind::kSarl:
      m.arch.with_global_state = bool_field(a, "with_global_state", w);
      m.arch.mlp1 = dims_field(a, "mlp1", w);
      m.arch.mlp2 = dims_field(a, "mlp2", w);
      m.arch.attention = dims_field(a, "attention", w);
      m.arch.mlp3 = dims_field(a, "mlp3", w);
      break;
  }
  if (int_field(a, "self_dim", w) != kSelfDim) throw ModelError(w + "self_dim: must be " + std::to_string(kSelfDim));
  if (int_field(a, "human_dim", w) != kHumanDim)
    throw ModelError(w + "human_dim: must be " + std::to_string(kHumanDim));
  if (int_field(a, "input_dim", w) != m.arch.input_dim()) {
    throw ModelError(w + "input_dim: must be " + std::to_string(m.arch.input_dim()) + " for this architecture");
  }
  const json& s = field(j, "action_space", "");
  if (str_field(s, "kinematics", "action_space.") != "holonomic")
    throw ModelError("action_space.kinematics: only holonomic is supported");
  m.actions.speed_samples = int_field(s, "speed_samples", "action_space.");
  m.actions.rotation_samples = int_field(s, "rotation_samples", "action_space.");
  m.actions.include_stop = bool_field(s, "include_stop", "action_space.");
  if (!m.actions.valid())
    throw ModelError("action_space: speed_samples must be in [1, 16] and rotation_samples in [1, 64]");
  if (int_field(s, "count", "action_space.") != m.actions.count()) {
    throw ModelError("action_space.count: must be " + std::to_string(m.actions.count()) + " for these samples");
  }
  m.lookahead = parse_lookahead(str_field(j, "lookahead", ""), "lookahead");
  m.gamma = num_field(j, "gamma", "");
  try {
    m.env = world_config_from_json(field(j, "env", ""));
  } catch (const sim::ConfigError& e) {
    throw ModelError(std::string("env.") + e.what());
  }
  if (j.contains("provenance")) {
    const json& p = j.at("provenance");
    if (!p.is_object()) throw ModelError("provenance: must be an object");
    m.provenance.source = p.value("source", "");
    m.provenance.trainer_version = p.value("trainer_version", "");
    if (p.contains("seed")) {  // get<uint64_t> of a float or negative number would be a bad (even undefined) cast
      if (!p.at("seed").is_number_unsigned()) throw ModelError("provenance.seed: must be a non-negative integer");
      m.provenance.seed = p.at("seed").get<std::uint64_t>();
    }
    if (p.contains("schedule")) m.provenance.schedule = p.at("schedule").dump();
    m.provenance.wall_seconds = p.value("wall_seconds", 0.0);
    m.provenance.created = p.value("created", "");
    m.provenance.notes = p.value("notes", "");
  }
  const json& t = field(j, "tensors", "");
  if (!t.is_object()) throw ModelError("tensors: must be an object of named tensors");
  for (auto it = t.begin(); it != t.end(); ++it) {
    const std::string where = "tensors." + it.key() + ".";
    Tensor x;
    const json& shape = field(it.value(), "shape", where);
    if (!shape.is_array()) throw ModelError(where + "shape: must be an array");
    for (const json& d : shape) {
      if (!d.is_number_integer() || d.get<long long>() < 1 || d.get<long long>() > 100000) {
        throw ModelError(where + "shape: dimensions must be integers in [1, 100000]");
      }
      x.shape.push_back(d.get<int>());
    }
    const json& data = field(it.value(), "data", where);
    if (!data.is_array()) throw ModelError(where + "data: must be an array of numbers");
    x.data.reserve(data.size());
    for (const json& v : data) {
      if (!v.is_number()) throw ModelError(where + "data: must be an array of numbers");
      const double d = v.get<double>();
      if (!(std::fabs(d) <= static_cast<double>(std::numeric_limits<float>::max()))) {
        throw ModelError(where + "data: values must be finite and within float32 range");
      }
      x.data.push_back(static_cast<float>(d));
    }
    m.tensors[it.key()] = std::move(x);
  }
  validate(m);
  return m;
}

void save_model(const std::string& path, const Model& m) {
  validate(m);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) throw ModelError(path + ": cannot open for writing");
    out << to_json(m).dump() << "\n";
    if (!out) throw ModelError(path + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw ModelError(path + ": cannot move the finished file into place: " + ec.message());
}

std::string read_weights_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path + ": cannot open weights file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ModelError(path + ": read failed");
  return text.str();
}

Model load_model(const std::string& path) { return parse_model(read_weights_file(path), path); }

Model parse_model(std::string_view text, const std::string& origin) {
  json j;
  try {
    j = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    throw ModelError(origin + ": not valid JSON, the file may be truncated (" + std::string(e.what()) + ")");
  } catch (const json::exception& e) {  // out_of_range.406: a number beyond double, e.g. 1e400 (found by the fuzzer)
    throw ModelError(origin + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  try {
    return from_json(j);
  } catch (const ModelError& e) {
    throw ModelError(origin + ": " + e.what());
  } catch (const json::exception& e) {
    throw ModelError(origin + ": " + e.what());
  }
}

}  // namespace dsarl::model
