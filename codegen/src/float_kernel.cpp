#include "dsarl/codegen/float_kernel.hpp"

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>

#include "dsarl/codegen/float_graph.hpp"
#include "dsarl/codegen/quantize.hpp"
#include "dsarl/runtime/lookahead/action_space.hpp"
#include "dsarl/runtime/nn/float_engine.hpp"

namespace dsarl::codegen {

namespace {

constexpr int kHostMaxHumans = q::kObservationCapacity;
using HostWorkspace = f::Workspace<kHostMaxHumans, q::kMaxLayerWidth, q::kMaxInputDim - kJointDim>;

class FloatEngine final : public DecisionEngine {
 public:
  explicit FloatEngine(std::shared_ptr<const FloatTables> t)
      : tables_(std::move(t)), ws_(std::make_unique<HostWorkspace>()) {}
  void decide(const q::Observation& obs, q::Decision& out) override { f::decide(tables_->policy, obs, out, *ws_); }
  const q::Policy* fixed_policy() const override { return nullptr; }
  const float* reward_estimates() const override { return ws_->rewards; }

 private:
  std::shared_ptr<const FloatTables> tables_;
  std::unique_ptr<HostWorkspace> ws_;
};

// A float literal that reads back as the same float (9 significant digits).
std::string literal(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  std::string s = buf;
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s + "f";
}

void emit_floats(std::ostringstream& o, const std::string& name, const std::vector<float>& v, int per_line) {
  o << "const float " << name << "[" << v.size() << "] = {";
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i % static_cast<std::size_t>(per_line) == 0) o << "\n    ";
    o << literal(v[i]) << (i + 1 < v.size() ? "," : "");
    if (i + 1 < v.size() && (i + 1) % static_cast<std::size_t>(per_line) != 0) o << ' ';
  }
  o << "};\n";
}

NetShape net_shape(const FloatTables& t) {
  NetShape s;
  s.actions = t.policy.actions.count;
  s.map_size = t.map_size();
  s.global_state = t.policy.net.with_global_state != 0;
  for (const auto& m : t.mlps) {
    for (const auto& L : m.layers) s.mlp(m.name).emplace_back(L.view.in, L.view.out);
  }
  return s;
}

}  // namespace

const FloatTables::MlpTables* FloatTables::find(const std::string& name) const {
  for (const auto& m : mlps) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

int FloatTables::max_width() const {
  int w = 1;
  for (const auto& m : mlps) {
    for (const auto& L : m.layers) w = std::max(w, L.view.out);
  }
  return w;
}

std::unique_ptr<FloatTables> float_tables(const model::Model& m, int max_humans) {
  check_supported(m, max_humans);
  const model::Architecture& a = m.arch;

  auto t = std::make_unique<FloatTables>();
  t->kind = a.kind;
  t->oracle_model = m.lookahead != model::LookaheadMode::kConstantVelocity;
  auto load = [&](const std::string& prefix, std::size_t count, bool last_relu) {
    FloatTables::MlpTables mt;
    mt.name = prefix;
    for (std::size_t k = 0; k < count; ++k) {
      const std::string base = prefix + "." + std::to_string(2 * k);
      const model::Tensor& w = m.tensors.at(base + ".weight");
      const model::Tensor& b = m.tensors.at(base + ".bias");
      FloatTables::Layer L;
      L.name = prefix + "." + std::to_string(k);
      L.b = b.data;
      for (float v : w.data) {
        if (!std::isfinite(v)) throw CodegenError("layer " + L.name + ": non-finite weight");
      }
      for (float v : L.b) {
        if (!std::isfinite(v)) throw CodegenError("layer " + L.name + ": non-finite bias");
      }
      L.view.out = static_cast<std::int32_t>(w.shape[0]);
      L.view.in = static_cast<std::int32_t>(w.shape[1]);
      L.wt.resize(w.data.size());
      for (int o = 0; o < L.view.out; ++o) {
        for (int c = 0; c < L.view.in; ++c) {
          L.wt[static_cast<std::size_t>(c) * L.view.out + o] = w.data[static_cast<std::size_t>(o) * L.view.in + c];
        }
      }
      if (L.view.out > q::kMaxLayerWidth) {
        throw CodegenError("layer " + L.name + ": " + std::to_string(L.view.out) + " outputs exceed the engine's " +
                           std::to_string(q::kMaxLayerWidth));
      }
      L.view.relu = (k + 1 < count || last_relu) ? 1 : 0;
      mt.layers.push_back(std::move(L));
    }
    t->mlps.push_back(std::move(mt));
  };
  load("mlp1", a.mlp1.size(), true);
  load("mlp2", a.mlp2.size(), false);
  load("attention", a.attention.size(), false);
  if (a.kind == model::PolicyKind::kDsarl) load("attention2", a.attention2.size(), false);
  load("mlp3", a.mlp3.size(), false);

  for (int i = 0; i < m.actions.speed_samples; ++i) {
    t->speed_fraction.push_back(static_cast<float>(action_speed(i, m.actions.speed_samples, 1.0)));
  }
  for (int k = 0; k < m.actions.rotation_samples; ++k) {
    const double th = action_heading(k, m.actions.rotation_samples);
    t->heading_cos.push_back(static_cast<float>(std::cos(th)));
    t->heading_sin.push_back(static_cast<float>(std::sin(th)));
  }

  f::Policy& p = t->policy;
  f::Network& net = p.net;
  net.kind = a.kind == model::PolicyKind::kDsarl ? q::NetKind::kDsarl : q::NetKind::kSarl;
  net.with_local_map = a.with_local_map ? 1 : 0;
  net.with_global_state = a.with_global_state ? 1 : 0;
  net.map_cell_num = a.with_local_map ? a.local_map.cell_num : 0;
  net.map_channels = a.with_local_map ? a.local_map.channels : 0;
  net.map_cell_size = static_cast<float>(a.with_local_map ? a.local_map.cell_size : 1.0);
  net.input_dim = a.input_dim();
  p.actions.count = m.actions.count();
  p.actions.include_stop = m.actions.include_stop ? 1 : 0;
  p.actions.speed_samples = m.actions.speed_samples;
  p.actions.rotation_samples = m.actions.rotation_samples;
  p.time_step = static_cast<float>(m.env.time_step);
  p.gamma = static_cast<float>(m.gamma);
  p.reward = reward_constants<float>(m.env.reward);
  p.max_humans = max_humans;

  // Views into the tables (after every vector has its final address).
  for (auto& mt : t->mlps) {
    for (auto& L : mt.layers) {
      L.view.wt = L.wt.data();
      L.view.b = L.b.data();
      mt.views.push_back(L.view);
    }
  }
  auto view = [&](const std::string& name) -> f::Mlp {
    const FloatTables::MlpTables* mt = t->find(name);
    if (mt == nullptr) return {nullptr, 0};
    return {mt->views.data(), static_cast<std::int32_t>(mt->views.size())};
  };
  net.mlp1 = view("mlp1");
  net.mlp2 = view("mlp2");
  net.attention = view("attention");
  net.attention2 = view("attention2");
  net.mlp3 = view("mlp3");
  p.actions.speed_fraction = t->speed_fraction.data();
  p.actions.heading_cos = t->heading_cos.data();
  p.actions.heading_sin = t->heading_sin.data();
  return t;
}

std::unique_ptr<DecisionEngine> make_float_engine(std::shared_ptr<const FloatTables> tables) {
  return std::make_unique<FloatEngine>(std::move(tables));
}

Footprint footprint(const FloatTables& t) {
  Footprint f;
  f.max_humans = t.policy.max_humans;
  f.width = t.max_width();
  f.map_size = std::max(1, t.map_size());
  f.embed_width = f.width;
  f.block = 1;
  for (const auto& m : t.mlps) {
    for (const auto& L : m.layers) {
      const std::int64_t w = static_cast<std::int64_t>(L.wt.size()) * 4;
      f.weight_bytes += w;
      f.flash_bytes += w + static_cast<std::int64_t>(L.b.size()) * 4 + 20;  // + the DenseLayer entry
    }
  }
  f.flash_bytes +=
      4 * static_cast<std::int64_t>(t.speed_fraction.size() + t.heading_cos.size() + t.heading_sin.size()) +
      120;  // the Policy struct itself
  // f::Workspace field by field (float_engine.hpp): floats and ints only, so
  // the same on a 32-bit target and on the host (the generated header's
  // kWorkspaceBytes is its sizeof; a test holds the two equal).
  const std::int64_t H = f.max_humans, W = f.width, M = f.map_size;
  f.workspace_bytes = 4 + 36 + H * 20 + H * 20 + M * 4 + H * W * 4 + W * 4 + H * kJointDim * 4 + 4 * H * W * 4 + W * 4 +
                      3 * H * 4 + (W + kSelfDim) * 4 + 2 * W * 4 + 2 * q::kMaxDecisionActions * 4 + 4;
  f.compact_workspace_bytes = f.workspace_bytes;
  return f;
}

MacCount count_macs(const FloatTables& t, int humans) { return count_macs(net_shape(t), humans); }

namespace {

// A uint8_t flag of the runtime's tables, as the reader should see it.
const char* flag(std::uint8_t v) { return v != 0 ? "true" : "false"; }

}  // namespace

std::string generated_header(const FloatTables& t, const EmitOptions& opt) {
  std::ostringstream o;
  o << "// Generated by `dsarl codegen` from " << opt.source << " (fingerprint " << opt.fingerprint << ").\n"
    << "// Do not edit: regenerate. Precision float (float32 weights and arithmetic); see " << opt.name
    << "_report.md.\n"
    << "#pragma once\n\n#include \"dsarl/runtime/nn/float_policy.hpp\"\n#include "
       "\"dsarl/runtime/nn/generated_format.hpp\"\n#include \"dsarl/runtime/nn/qpolicy.hpp\"\n\n"
    << generated_format_check(opt.name) << "namespace dsarl_generated::" << opt.name << " {\n\n"
    << "inline constexpr const char* kModelFingerprint = \"" << opt.fingerprint << "\";\n"
    << "inline constexpr const char* kPrecision = \"float\";\n"
    << "inline constexpr int kMaxHumans = " << t.policy.max_humans << ";  // more seen: the nearest kMaxHumans\n"
    << "inline constexpr int kActionCount = " << t.policy.actions.count << ";\n"
    << "inline constexpr int kInputDim = " << t.policy.net.input_dim << ";\n\n"
    << "// The tables (for tests and tools; the board only needs decide()).\n"
    << "const dsarl::f::Policy& policy();\n"
    << "// Bytes of the static workspace (sizeof; the report's RAM figure).\n"
    << "unsigned workspace_bytes();\n\n"
    << "// One control period: the lookahead over every action, the best one\n"
    << "// (first maximum) and every action's value (Q8.24 in the Decision). No\n"
    << "// heap, no exceptions; not reentrant (one static workspace).\n"
    << "void decide(const dsarl::q::Observation& observation, dsarl::q::Decision& decision);\n\n"
    << "}  // namespace dsarl_generated::" << opt.name << "\n";
  return o.str();
}

std::string generated_source(const FloatTables& t, const EmitOptions& opt) {
  const f::Policy& p = t.policy;
  const Footprint fp = footprint(t);
  std::ostringstream o;
  o << "// Generated by `dsarl codegen --precision float` from " << opt.source << " (fingerprint " << opt.fingerprint
    << ").\n// Do not edit: regenerate. The weights are the model's float32 tensors, transposed ([in][out]);\n"
    << "// the engine is runtime/include/dsarl/runtime/nn/float_engine.hpp.\n"
    << "#include \"" << opt.name << ".hpp\"\n\n#include \"dsarl/runtime/nn/float_engine.hpp\"\n\n"
    << "namespace dsarl_generated::" << opt.name << " {\nnamespace {\n\nusing dsarl::f::DenseLayer;\n\n";
  for (const auto& m : t.mlps) {
    for (const auto& L : m.layers) {
      const std::string n = cpp_layer_name(L.name);
      o << "// " << L.name << ": " << L.view.in << " -> " << L.view.out << (L.view.relu ? ", ReLU" : "") << "\n";
      o << "// Weights transposed: [" << L.view.in << "][" << L.view.out
        << "], row k = input k's weight to every output.\n";
      emit_floats(o, n + "_weight", L.wt, 8);
      emit_floats(o, n + "_bias", L.b, 8);
      o << "\n";
    }
    o << "const DenseLayer " << cpp_layer_name(m.name) << "[" << m.layers.size() << "] = {\n";
    for (const auto& L : m.layers) {
      const std::string n = cpp_layer_name(L.name);
      o << "    {/*in=*/" << L.view.in << ", /*out=*/" << L.view.out << ", /*wt=*/" << n << "_weight, /*b=*/" << n
        << "_bias, /*relu=*/" << (L.view.relu != 0 ? "true" : "false") << "},\n";
    }
    o << "};\n\n";
  }
  o << "// Action table (action_space.hpp): speed fractions of v_pref, heading cos/sin.\n";
  emit_floats(o, "kSpeedFraction", t.speed_fraction, 8);
  emit_floats(o, "kHeadingCos", t.heading_cos, 8);
  emit_floats(o, "kHeadingSin", t.heading_sin, 8);
  auto mlp_ref = [&](const std::string& name) -> std::string {
    const auto* mt = t.find(name);
    if (mt == nullptr) return "/*" + name + "=*/{nullptr, 0}";
    return "/*" + name + "=*/{" + cpp_layer_name(name) + ", " + std::to_string(mt->layers.size()) + "}";
  };
  const f::Network& net = p.net;
  o << "\nconst dsarl::f::Policy kPolicy = {\n"
    << "    /*net=*/{/*kind=*/dsarl::q::NetKind::" << (net.kind == q::NetKind::kDsarl ? "kDsarl" : "kSarl")
    << ", /*with_local_map=*/" << flag(net.with_local_map) << ", /*with_global_state=*/" << flag(net.with_global_state)
    << ",\n     /*map_cell_num=*/" << net.map_cell_num << ", /*map_channels=*/" << net.map_channels
    << ", /*map_cell_size=*/" << literal(net.map_cell_size) << ", /*input_dim=*/" << net.input_dim << ",\n     "
    << mlp_ref("mlp1") << ", " << mlp_ref("mlp2") << ", " << mlp_ref("attention") << ",\n     " << mlp_ref("attention2")
    << ", " << mlp_ref("mlp3") << "},\n"
    << "    /*actions=*/{/*count=*/" << p.actions.count << ", /*include_stop=*/" << flag(p.actions.include_stop)
    << ", /*speed_samples=*/" << p.actions.speed_samples << ", /*rotation_samples=*/" << p.actions.rotation_samples
    << ",\n     /*speed_fraction=*/kSpeedFraction, /*heading_cos=*/kHeadingCos, /*heading_sin=*/kHeadingSin},\n"
    << "    /*time_step=*/" << literal(p.time_step) << ",\n"
    << "    /*gamma=*/" << literal(p.gamma) << ",\n"
    << "    /*reward=*/{/*kind=*/dsarl::RewardKind::" << reward_kind_name(p.reward.kind) << ", /*success_reward=*/"
    << literal(p.reward.success_reward) << ",\n     /*collision_penalty=*/" << literal(p.reward.collision_penalty)
    << ", /*discomfort_dist=*/" << literal(p.reward.discomfort_dist) << ",\n     /*discomfort_penalty_factor=*/"
    << literal(p.reward.discomfort_penalty_factor) << "},\n"
    << "    /*max_humans=*/" << p.max_humans << ",\n};\n\n"
    << "// The one static arena: " << fp.workspace_bytes << " bytes, on the host and on a 32-bit target alike\n"
    << "// (floats and ints only); the report's figure, held to sizeof here.\n"
    << "dsarl::f::Workspace<" << fp.max_humans << ", " << fp.width << ", " << fp.map_size << "> g_workspace;\n"
    << "static_assert(sizeof g_workspace == " << fp.workspace_bytes << ", \"" << opt.name
    << ": the workspace is not the size " << opt.name
    << "_report.md gives; fix footprint() in codegen/src/float_kernel.cpp\");\n\n"
    << "}  // namespace\n\n"
    << "const dsarl::f::Policy& policy() { return kPolicy; }\n\n"
    << "unsigned workspace_bytes() { return sizeof g_workspace; }\n\n"
    << "void decide(const dsarl::q::Observation& observation, dsarl::q::Decision& decision) {\n"
    << "  dsarl::f::decide(kPolicy, observation, decision, g_workspace);\n}\n\n"
    << "}  // namespace dsarl_generated::" << opt.name << "\n";
  return o.str();
}

std::string report_markdown(const FloatTables& t, const EmitOptions& opt) {
  const Footprint f = footprint(t);
  std::ostringstream o;
  o << "# Generated kernel `" << opt.name << "` (float)\n\n"
    << "- Source: `" << opt.source << "` (fingerprint " << opt.fingerprint << "), " << model::to_string(t.kind) << ", "
    << t.policy.actions.count << " actions, input " << t.policy.net.input_dim << ", up to " << t.policy.max_humans
    << " humans (nearest first beyond).\n"
    << "- Arithmetic: float32 (IEEE single precision) for the features, the reward estimate and the network;\n"
    << "  weights are the model's tensors as they are (no calibration). Every dot product sums in column\n"
    << "  order from the bias; build without -ffast-math and with -ffp-contract=off for results that do not\n"
    << "  depend on the compiler (runtime/include/dsarl/runtime/nn/float_engine.hpp).\n";
  if (t.oracle_model) {
    o << "- The model was trained with the oracle lookahead; this kernel looks ahead with constant velocity,\n"
      << "  the only mode a board can run.\n";
  }
  o << "\n## Layers\n\n| Layer | Shape | Weights | Output |\n|---|---|---|---|\n";
  for (const auto& m : t.mlps) {
    for (const auto& L : m.layers) {
      o << "| " << L.name << " | " << L.view.out << "x" << L.view.in << " | float32 | float32"
        << (L.view.relu ? " ReLU" : "") << " |\n";
    }
  }
  o << "\n## Work per decision (multiply-accumulates)\n\n| Humans | Naive | Executed (hoisted) | Ratio "
       "|\n|---|---|---|---|\n";
  for (int n : {1, 5, t.policy.max_humans}) {
    const MacCount mc = count_macs(t, n);
    o << "| " << n << " | " << mc.naive << " | " << mc.executed << " | " << std::setprecision(3)
      << static_cast<double>(mc.naive) / static_cast<double>(mc.executed) << " |\n";
  }
  o << "\n## Footprint (32-bit target)\n\n"
    << "- Flash (const tables): " << f.flash_bytes << " bytes, of which weights " << f.weight_bytes << ".\n"
    << "- RAM: one static workspace of " << f.workspace_bytes << " bytes (" << f.max_humans << " humans, width "
    << f.width << ", one action at a time).\n"
    << "- Worst-case stack of decide() on Cortex-M4: " << stack_report_text(opt.stack, f.workspace_bytes, "workspace")
    << "\n";
  return o.str();
}

std::string report_json(const FloatTables& t, const EmitOptions& opt) {
  nlohmann::json j;
  j["name"] = opt.name;
  j["source"] = opt.source;
  j["fingerprint"] = opt.fingerprint;
  j["precision"] = "float";
  j["policy"] = model::to_string(t.kind);
  for (const auto& m : t.mlps) {
    for (const auto& L : m.layers) {
      j["layers"].push_back({{"name", L.name},
                             {"in", L.view.in},
                             {"out", L.view.out},
                             {"weight_type", "float32"},
                             {"out_format", "float32"},
                             {"relu", L.view.relu != 0}});
    }
  }
  for (int n : {1, 5, t.policy.max_humans}) {
    const MacCount mc = count_macs(t, n);
    j["macs"].push_back({{"humans", n}, {"naive", mc.naive}, {"executed", mc.executed}});
  }
  const Footprint f = footprint(t);
  j["footprint"] = {{"flash_bytes", f.flash_bytes},
                    {"weight_bytes", f.weight_bytes},
                    {"workspace_bytes", f.workspace_bytes},
                    {"max_humans", f.max_humans},
                    {"width", f.width}};
  add_stack_json(opt.stack, j["footprint"]);
  return j.dump(2) + "\n";
}

EmittedFiles emit(const FloatTables& t, const EmitOptions& opt, const std::string& dir) {
  return write_kernel_files(dir, opt.name, generated_header(t, opt), generated_source(t, opt), report_markdown(t, opt),
                            report_json(t, opt));
}

}  // namespace dsarl::codegen
