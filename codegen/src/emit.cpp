#include "dsarl/codegen/emit.hpp"
#include "dsarl/codegen/int16_choice.hpp"

#include <cxxabi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "dsarl/runtime/lookahead/features.hpp"
#include "dsarl/runtime/lookahead/fixed_lookahead.hpp"
#include "dsarl/runtime/nn/generated_format.hpp"
#include "dsarl/runtime/nn/qnet_hoisted.hpp"

namespace dsarl::codegen {

namespace {

constexpr int kBlock = 4;               // candidate actions per pass of the hoisted engine
constexpr int kTargetPointerBytes = 4;  // Cortex-M: the report's RAM figures

int max_width(const QuantizedPolicy& qp) {
  int w = 1;
  for (const auto& m : qp.mlps) {
    for (const auto& L : m.layers) w = std::max(w, L.view.out);
  }
  return w;
}

int map_size(const QuantizedPolicy& qp) { return qp.policy.net.input_dim - kJointDim; }

// The weight types of all layers, as decide_hoisted's WeightTypes: one
// type only lets the generated kernel leave the other type's code out.
const char* weight_types(const QuantizedPolicy& qp) {
  bool w16 = false, w8 = false;
  for (const auto& m : qp.mlps) {
    for (const auto& L : m.layers) {
      w16 = w16 || !L.w16.empty();
      w8 = w8 || !L.w8.empty();
    }
  }
  if (w16 && !w8) return "kInt16Only";
  if (w8 && !w16) return "kInt8Only";
  return "kAny";
}

// decide_hoisted's UnrolledWidths for this network (nn/kernel_args.hpp):
// the column counts of its layer-kernel calls, by the weight-row alignment
// the Armv7E-M kernels need for each list.
std::string unrolled_widths(const QuantizedPolicy& qp) {
  std::set<int> word, odd_stride, accumulated;
  q::for_each_kernel_call(qp.policy.net, [&](const q::KernelCall& c) {
    const bool aligned = c.w_stride % 2 == 0 && c.col0 % 2 == 0;
    if (c.accumulated) {
      if (aligned) accumulated.insert(c.cols);
    } else if (aligned) {
      word.insert(c.cols);
    } else if (c.relu) {
      odd_stride.insert(c.cols);
    }
  });
  auto cols = [](const std::set<int>& v) {
    std::string s = "dsarl::q::Cols<";
    for (int c : v) s += (s.back() == '<' ? "" : ", ") + std::to_string(c);
    return s + ">";
  };
  return "dsarl::q::UnrolledWidths<" + cols(word) + ", " + cols(odd_stride) + ", " + cols(accumulated) + ">";
}

// The e and p rows' width (HoistedWorkspace's kEmbedWidth): the wider of
// mlp1's and mlp2's outputs, rounded up to even so that the rows stay
// word-aligned for the DSP kernels' LDM.
int embed_width(const QuantizedPolicy& qp) {
  int w = 1;
  for (const char* name : {"mlp1", "mlp2"}) {
    if (const auto* m = qp.find(name)) w = std::max(w, m->layers.back().view.out);
  }
  return std::min((w + 1) / 2 * 2, max_width(qp));
}

}  // namespace

std::string cpp_layer_name(const std::string& layer) {
  std::string s = "k";
  bool up = true;
  for (char c : layer) {
    if (c == '.') {
      s += '_';
      continue;
    }
    s += up ? static_cast<char>(std::toupper(static_cast<unsigned char>(c))) : c;
    up = false;
  }
  return s;
}

const char* reward_kind_name(RewardKind k) { return k == RewardKind::kPaper ? "kPaper" : "kCrowdNav"; }

namespace {

std::string q16(Q16 v) { return "Q16::from_raw(" + std::to_string(v.raw) + ")"; }

template <class T>
void emit_array(std::ostringstream& o, const std::string& type, const std::string& name, const std::vector<T>& v,
                int per_line) {
  o << "const " << type << " " << name << "[" << v.size() << "] = {";
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i % static_cast<std::size_t>(per_line) == 0) o << "\n    ";
    o << static_cast<long long>(v[i]) << (i + 1 < v.size() ? "," : "");
    if (i + 1 < v.size() && (i + 1) % static_cast<std::size_t>(per_line) != 0) o << ' ';
  }
  o << "};\n";
}

std::string multiplier(q::Multiplier m) { return "{" + std::to_string(m.mult) + ", " + std::to_string(m.shift) + "}"; }

// A uint8_t flag of the runtime's tables, as the reader should see it.
const char* flag(std::uint8_t v) { return v != 0 ? "true" : "false"; }

// The static workspace, hoisted or compact, and the check that it is the
// size the report gives wherever pointers are 4 bytes (Cortex-M): the
// report computes it from the layout (hoisted_workspace_bytes()), the
// compiler holds it to sizeof.
void emit_workspace(std::ostringstream& o, const Footprint& f, const std::string& name) {
  o << "// The one static arena: " << f.workspace_bytes << " bytes on a 32-bit target; built with\n"
    << "// DSARL_COMPACT_WORKSPACE (boards with little RAM) " << f.compact_workspace_bytes
    << " bytes: one action per pass and the\n// local maps' columns "
    << (f.compact_hoists_maps ? "still once per decision" : "recomputed per action") << ", the same integers.\n"
    << "#if defined(DSARL_COMPACT_WORKSPACE)\n"
    << "dsarl::q::HoistedWorkspace<" << f.max_humans << ", " << f.width << ", " << f.map_size << ", 1, "
    << (f.compact_hoists_maps ? "true" : "false") << ", " << f.embed_width
    << (f.compact_hoists_maps ? ", " + std::to_string(f.map_width) : std::string()) << "> g_workspace;\n"
    << "constexpr unsigned kReportedWorkspaceBytes32 = " << f.compact_workspace_bytes << ";\n"
    << "#else\n"
    << "dsarl::q::HoistedWorkspace<" << f.max_humans << ", " << f.width << ", " << f.map_size << ", " << f.block
    << ", true, " << f.embed_width << "> g_workspace;\n"
    << "constexpr unsigned kReportedWorkspaceBytes32 = " << f.workspace_bytes << ";\n"
    << "#endif\n"
    << "static_assert(sizeof(void*) != 4 || sizeof g_workspace == kReportedWorkspaceBytes32,\n"
    << "              \"" << name << ": the workspace is not the size " << name << "_report.md gives; "
    << "fix hoisted_workspace_bytes() in codegen/src/emit.cpp\");\n\n";
}

}  // namespace

std::string fingerprint_of(const std::string& bytes) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string identifier_from(const std::string& stem) {
  std::string s;
  for (char c : stem) s += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  if (s.empty() || std::isdigit(static_cast<unsigned char>(s[0]))) s = "m_" + s;
  return s;
}

namespace {

// A struct's size as the compiler lays it out: each member at its
// alignment, the whole rounded up to the largest one.
class StructLayout {
 public:
  StructLayout& add(std::int64_t size, std::int64_t align, std::int64_t count = 1) {
    offset_ = round_up(offset_, align) + size * count;
    align_ = std::max(align_, align);
    return *this;
  }
  template <class T>
  StructLayout& add(std::int64_t count = 1) {
    return add(sizeof(T), alignof(T), count);
  }
  StructLayout& add(const StructLayout& member) { return add(member.bytes(), member.align_); }
  std::int64_t bytes() const { return round_up(offset_, align_); }

 private:
  static std::int64_t round_up(std::int64_t n, std::int64_t a) { return (n + a - 1) / a * a; }
  std::int64_t offset_ = 0, align_ = 1;
};

}  // namespace

std::int64_t hoisted_workspace_bytes(const Footprint& f, int block, bool hoist_maps, int pointer_bytes, int map_width) {
  // q::HoistedWorkspace (qnet_hoisted.hpp) member by member, with the
  // runtime's own types; only pointers differ between the host and the board.
  const std::int64_t H = f.max_humans, W = f.width, M = f.map_size, E = f.embed_width, B = block, R = H * B;
  const std::int64_t MW = map_width > 0 ? map_width : W;
  StructLayout ctx;  // DecisionContext<H, M> (fixed_lookahead.hpp)
  ctx.add<int>().add<RobotFeatureState<Q16>>().add<HumanKinematics<Q16>>(H).add<HumanFeatureState<Q16>>(H);
  ctx.add<std::int16_t>(H * M).add<Q16>();
  const std::int64_t feature_stride = hoist_maps ? kJointDim + 1 : (kJointDim + M + 1) / 2 * 2;
  StructLayout ws;
  ws.add(ctx);
  ws.add<std::int64_t>(hoist_maps ? H * MW : 1);                                  // map_acc
  ws.add<std::int64_t>(B * W);                                                    // mean_acc
  ws.add(pointer_bytes, pointer_bytes, R);                                        // init
  ws.add<std::int16_t>(R * feature_stride);                                       // x
  ws.add<std::int16_t>(2 * R * W);                                                // buf_a, buf_b
  ws.add<std::int16_t>(2 * R * E + E);                                            // e, p, mean
  ws.add<std::int16_t>(2 * R);                                                    // alpha, beta
  ws.add<std::int16_t>(B * (W + kSelfDim) + B * W);                               // head_in, head_out
  ws.add<std::int32_t>(H);                                                        // weights
  ws.add<std::int64_t>(2 * E);                                                    // crowd_acc, crowd_acc2
  ws.add<Q16>(q::kMaxDecisionActions).add<std::int32_t>(q::kMaxDecisionActions);  // rewards, v
  return ws.bytes();
}

Footprint footprint(const QuantizedPolicy& qp) {
  Footprint f;
  f.max_humans = qp.policy.max_humans;
  f.width = max_width(qp);
  f.map_size = std::max(1, map_size(qp));
  f.embed_width = embed_width(qp);
  f.block = kBlock;
  for (const auto& m : qp.mlps) {
    for (const auto& L : m.layers) {
      const std::int64_t w = static_cast<std::int64_t>(L.w16.size()) * 2 + static_cast<std::int64_t>(L.w8.size());
      f.weight_bytes += w;
      f.flash_bytes +=
          w + static_cast<std::int64_t>(L.bias.size()) * 8 + static_cast<std::int64_t>(L.requant.size()) * 8 + 28;
    }
  }
  f.flash_bytes +=
      static_cast<std::int64_t>(qp.input_frac_bits.size()) +
      4 * static_cast<std::int64_t>(qp.speed_fraction.size() + qp.heading_cos.size() + qp.heading_sin.size()) +
      160;  // the Policy struct itself
  f.map_width = qp.policy.net.mlp1.layers[0].out;
  f.compact_hoists_maps = static_cast<std::int64_t>(f.max_humans) * f.map_width * 8 <= kCompactMapAccumulatorBytes;
  f.workspace_bytes = hoisted_workspace_bytes(f, kBlock, true, kTargetPointerBytes);
  f.compact_workspace_bytes = hoisted_workspace_bytes(f, 1, f.compact_hoists_maps, kTargetPointerBytes,
                                                      f.compact_hoists_maps ? f.map_width : 0);
  return f;
}

std::vector<std::pair<int, int>>& NetShape::mlp(const std::string& name) {
  if (name == "mlp1") return mlp1;
  if (name == "mlp2") return mlp2;
  if (name == "attention") return attention;
  if (name == "attention2") return attention2;
  if (name == "mlp3") return mlp3;
  throw CodegenError("no MLP named '" + name + "'");
}

NetShape net_shape(const QuantizedPolicy& qp) {
  NetShape s;
  s.actions = qp.policy.actions.count;
  s.map_size = map_size(qp);
  s.global_state = qp.policy.net.with_global_state != 0;
  for (const auto& m : qp.mlps) {
    for (const auto& L : m.layers) s.mlp(m.name).emplace_back(L.view.in, L.view.out);
  }
  return s;
}

MacCount count_macs(const NetShape& s, int n) {
  auto macs = [](const std::vector<std::pair<int, int>>& m) {
    std::int64_t t = 0;
    for (const auto& [in, out] : m) t += static_cast<std::int64_t>(in) * out;
    return t;
  };
  MacCount c;
  c.humans = n;
  const std::int64_t A = s.actions;
  const std::int64_t ed = s.mlp1.back().second;
  const std::int64_t pd = s.mlp2.back().second;
  const bool dsarl = !s.attention2.empty();
  const std::int64_t per_human =
      macs(s.mlp1) + macs(s.mlp2) + macs(s.attention) + macs(s.attention2) + pd + (dsarl ? ed : 0);
  c.naive = A * (n * per_human + macs(s.mlp3));
  const std::int64_t w1 = s.mlp1.front().second;
  const std::int64_t maps = s.map_size;
  const std::int64_t att_mean = s.global_state ? ed * s.attention.front().second : 0;
  const std::int64_t att2_mean = dsarl ? pd * s.attention2.front().second : 0;
  const std::int64_t per_human_hoisted = per_human - maps * w1 - att_mean - att2_mean;
  c.executed = n * maps * w1 + A * (n * per_human_hoisted + att_mean + att2_mean + macs(s.mlp3));
  return c;
}

MacCount count_macs(const QuantizedPolicy& qp, int n) { return count_macs(net_shape(qp), n); }

std::string generated_format_check(const std::string& name) {
  const std::string n = std::to_string(kGeneratedCodeFormat);
  return "static_assert(dsarl::kGeneratedCodeFormat == " + n + ",\n              \"" + name +
         " was generated for generated-code format " + n +
         " and these runtime headers are another format: regenerate it with the dsarl codegen of the same "
         "checkout (dsarl codegen WEIGHTS --out DIR)\");\n\n";
}

std::string generated_header(const QuantizedPolicy& qp, const EmitOptions& opt) {
  std::ostringstream o;
  o << "// Generated by `dsarl codegen` from " << opt.source << " (fingerprint " << opt.fingerprint << ").\n"
    << "// Do not edit: regenerate. Precision " << to_string(qp.precision) << "; see " << opt.name << "_report.md.\n"
    << "#pragma once\n\n#include \"dsarl/runtime/nn/generated_format.hpp\"\n#include "
       "\"dsarl/runtime/nn/kernel_args.hpp\"\n"
    << "#include \"dsarl/runtime/nn/qpolicy.hpp\"\n\n"
    << generated_format_check(opt.name) << "namespace dsarl_generated::" << opt.name << " {\n\n"
    << "inline constexpr const char* kModelFingerprint = \"" << opt.fingerprint << "\";\n"
    << "inline constexpr const char* kPrecision = \"" << to_string(qp.precision) << "\";\n"
    << "inline constexpr int kMaxHumans = " << qp.policy.max_humans << ";  // more seen: the nearest kMaxHumans\n"
    << "inline constexpr unsigned kCalibrationEpisodes = " << qp.calibration.options.episodes
    << ";  // `dsarl codegen --calibration-episodes`\n"
    << "inline constexpr int kActionCount = " << qp.policy.actions.count << ";\n"
    << "inline constexpr int kInputDim = " << qp.policy.net.input_dim << ";\n\n"
    << "// The layer widths decide() has the Armv7E-M kernels unroll (dsarl/runtime/nn/kernel_args.hpp).\n"
    << "using KernelWidths = " << unrolled_widths(qp) << ";\n\n"
    << "// The tables (for tests and tools; the board only needs decide()).\n"
    << "const dsarl::q::Policy& policy();\n"
    << "// Bytes of the static workspace as built (sizeof; on a 32-bit target, the report's RAM figure).\n"
    << "unsigned workspace_bytes();\n\n"
    << "// One control period: the lookahead over every action, the best one\n"
    << "// (first maximum) and every action's value. No heap, no exceptions; not\n"
    << "// reentrant (one static workspace).\n"
    << "void decide(const dsarl::q::Observation& observation, dsarl::q::Decision& decision);\n\n"
    << "}  // namespace dsarl_generated::" << opt.name << "\n";
  return o.str();
}

std::string generated_source(const QuantizedPolicy& qp, const EmitOptions& opt) {
  const q::Policy& p = qp.policy;
  const Footprint f = footprint(qp);
  std::ostringstream o;
  o << "// Generated by `dsarl codegen` from " << opt.source << " (fingerprint " << opt.fingerprint << ").\n"
    << "// Do not edit: regenerate. Formats and calibration: " << opt.name << "_report.md.\n"
    << "//\n// Every integer below follows runtime/include/dsarl/runtime/numeric/qmath.hpp: weights\n"
    << "// w_q = round(w * input_scale / weight_scale[c]), biases in accumulator units,\n"
    << "// requantization multipliers {mult, shift} = mult * 2^-shift.\n"
    << "#include \"" << opt.name << ".hpp\"\n\n#include \"dsarl/runtime/nn/qnet_hoisted.hpp\"\n\n"
    << "namespace dsarl_generated::" << opt.name << " {\nnamespace {\n\n"
    << "using dsarl::Q16;\nusing dsarl::q::DenseLayer;\nusing dsarl::q::Multiplier;\n\n";
  o << "// Input formats: int16 with this many fractional bits, per feature (6 self, 7 human, local map).\n";
  emit_array(o, "std::int8_t", "kInputFracBits", qp.input_frac_bits, 16);
  o << "\n";
  for (const auto& m : qp.mlps) {
    for (std::size_t l = 0; l < m.layers.size(); ++l) {
      const auto& L = m.layers[l];
      const std::string n = cpp_layer_name(L.name);
      o << "// " << L.name << ": " << L.view.in << " -> " << L.view.out << (L.view.relu ? ", ReLU" : "")
        << (L.view.output_value ? ", output V in Q8.24" : ", output int16")
        << (L.view.int32_accumulate ? ", int32 accumulation" : "") << "\n";
      if (!L.w16.empty()) emit_array(o, "std::int16_t", n + "_weight", L.w16, 16);
      if (!L.w16_blocked.empty()) {
        o << "#if defined(__AVX2__)  // the same weights, blocked and split for the x86 kernel (kernels.hpp)\n";
        emit_array(o, "std::int16_t", n + "_weight_blocked", L.w16_blocked, 16);
        o << "#endif\n";
      }
      if (!L.w8.empty()) emit_array(o, "std::int8_t", n + "_weight", L.w8, 24);
      emit_array(o, "std::int64_t", n + "_bias", L.bias, 8);
      o << "const Multiplier " << n << "_requant[" << L.requant.size() << "] = {";
      for (std::size_t c = 0; c < L.requant.size(); ++c) {
        if (c % 8 == 0) o << "\n    ";
        o << multiplier(L.requant[c]) << (c + 1 < L.requant.size() ? ", " : "");
      }
      o << "};\n\n";
    }
    o << "const DenseLayer " << cpp_layer_name(m.name) << "[" << m.layers.size() << "] = {\n";
    for (const auto& L : m.layers) {
      const std::string n = cpp_layer_name(L.name);
      o << "    {/*in=*/" << L.view.in << ", /*out=*/" << L.view.out << ", /*w16=*/"
        << (L.w16.empty() ? "nullptr" : n + "_weight") << ", /*w8=*/" << (L.w8.empty() ? "nullptr" : n + "_weight")
        << ", /*bias=*/" << n << "_bias, /*requant=*/" << n << "_requant,\n     /*relu=*/" << flag(L.view.relu)
        << ", /*output_value=*/" << flag(L.view.output_value) << ", /*int32_accumulate=*/"
        << flag(L.view.int32_accumulate);
      o << "\n#if defined(__AVX2__)\n     , /*w16_blocked=*/"
        << (L.w16_blocked.empty() ? "nullptr" : n + "_weight_blocked") << "\n#endif\n    ";
      o << "},\n";
    }
    o << "};\n\n";
  }
  auto q16_array = [&](const std::string& name, const std::vector<Q16>& v) {
    o << "const Q16 " << name << "[" << v.size() << "] = {";
    for (std::size_t i = 0; i < v.size(); ++i) o << (i % 4 == 0 ? "\n    " : " ") << q16(v[i]) << ",";
    o << "};\n";
  };
  o << "// Action table (action_space.hpp): speed fractions of v_pref, heading cos/sin.\n";
  q16_array("kSpeedFraction", qp.speed_fraction);
  q16_array("kHeadingCos", qp.heading_cos);
  q16_array("kHeadingSin", qp.heading_sin);
  auto multipliers = [&](const std::string& name, const std::vector<q::Multiplier>& v) {
    if (v.empty()) return;
    o << "const Multiplier " << name << "[" << v.size() << "] = {";
    for (std::size_t c = 0; c < v.size(); ++c) o << (c % 8 == 0 ? "\n    " : " ") << multiplier(v[c]) << ",";
    o << "};\n";
  };
  o << "// Weighted sums of the attention pass(es) -> the value head's crowd input, per channel.\n";
  multipliers("kCrowdFromP", qp.crowd_from_p);
  multipliers("kCrowdFromE", qp.crowd_from_e);
  auto mlp_ref = [&](const std::string& name) -> std::string {
    const auto* t = qp.find(name);
    if (t == nullptr) return "/*" + name + "=*/{nullptr, 0}";
    return "/*" + name + "=*/{" + cpp_layer_name(name) + ", " + std::to_string(t->layers.size()) + "}";
  };
  const q::Network& net = p.net;
  o << "\nconst dsarl::q::Policy kPolicy = {\n"
    << "    /*net=*/{/*kind=*/dsarl::q::NetKind::" << (net.kind == q::NetKind::kDsarl ? "kDsarl" : "kSarl")
    << ", /*with_local_map=*/" << flag(net.with_local_map) << ", /*with_global_state=*/" << flag(net.with_global_state)
    << ",\n     /*map_cell_num=*/" << net.map_cell_num << ", /*map_channels=*/" << net.map_channels
    << ", /*map_cell_size=*/" << q16(net.map_cell_size) << ", /*input_dim=*/" << net.input_dim
    << ", /*input_frac_bits=*/kInputFracBits,\n     " << mlp_ref("mlp1") << ", " << mlp_ref("mlp2") << ", "
    << mlp_ref("attention") << ",\n     " << mlp_ref("attention2") << ", " << mlp_ref("mlp3")
    << ",\n     /*alpha_to_q16=*/" << multiplier(net.alpha_to_q16) << ", /*beta_to_q16=*/"
    << multiplier(net.beta_to_q16) << ", /*crowd_from_p=*/kCrowdFromP, /*crowd_from_e=*/"
    << (qp.crowd_from_e.empty() ? "nullptr" : "kCrowdFromE") << "},\n"
    << "    /*actions=*/{/*count=*/" << p.actions.count << ", /*include_stop=*/" << flag(p.actions.include_stop)
    << ", /*speed_samples=*/" << p.actions.speed_samples << ", /*rotation_samples=*/" << p.actions.rotation_samples
    << ",\n     /*speed_fraction=*/kSpeedFraction, /*heading_cos=*/kHeadingCos, /*heading_sin=*/kHeadingSin},\n"
    << "    /*time_step=*/" << q16(p.time_step) << ",\n"
    << "    /*log_gamma=*/" << q16(p.log_gamma) << ",  // ln(gamma)\n"
    << "    /*reward=*/{/*kind=*/dsarl::RewardKind::" << reward_kind_name(p.reward.kind) << ", /*success_reward=*/"
    << q16(p.reward.success_reward) << ",\n     /*collision_penalty=*/" << q16(p.reward.collision_penalty)
    << ", /*discomfort_dist=*/" << q16(p.reward.discomfort_dist) << ",\n     /*discomfort_penalty_factor=*/"
    << q16(p.reward.discomfort_penalty_factor) << "},\n"
    << "    /*max_humans=*/" << p.max_humans << ",\n};\n\n";
  emit_workspace(o, f, opt.name);
  o << "}  // namespace\n\n"
    << "unsigned workspace_bytes() { return sizeof g_workspace; }\n\n"
    << "const dsarl::q::Policy& policy() { return kPolicy; }\n\n"
    << "void decide(const dsarl::q::Observation& observation, dsarl::q::Decision& decision) {\n"
    << "  dsarl::q::decide_hoisted<dsarl::q::WeightTypes::" << weight_types(qp)
    << ", KernelWidths>(kPolicy, observation, decision, g_workspace);\n}\n\n"
    << "}  // namespace dsarl_generated::" << opt.name << "\n";
  return o.str();
}

// "dsarl::q::decide_hoisted" from a mangled symbol: demangled, without
// template arguments and parameters; the symbol itself if it is no C++ name.
std::string short_symbol_name(const std::string& symbol) {
  int status = 0;
  char* demangled = abi::__cxa_demangle(symbol.c_str(), nullptr, nullptr, &status);
  if (status != 0 || demangled == nullptr) return symbol;
  const std::string full = demangled;
  std::free(demangled);
  std::string out;
  int depth = 0;
  for (char c : full) {
    if (c == '<' || c == '(') ++depth;
    if (depth == 0) out += c;
    if ((c == '>' || c == ')') && depth > 0) --depth;
  }
  // A return type ("void dsarl::q::f") goes; so does a clone suffix's gap.
  if (const std::size_t space = out.rfind(' '); space != std::string::npos) out = out.substr(space + 1);
  return out;
}

std::string stack_report_text(const TargetStack& stack, std::int64_t board_workspace_bytes,
                              const char* workspace_name) {
  if (!stack.computed)
    return "not computed (" +
           (stack.not_computed_why.empty() ? std::string("no bound asked for") : stack.not_computed_why) + ").";
  std::ostringstream o;
  o << "**" << stack.bound.bytes << " bytes**, a call-graph bound: every function's frame from GCC's\n"
    << "  `-fcallgraph-info=su`";
  if (!stack.bound.disassembled.empty()) {
    o << ", the library routines' (";
    for (std::size_t i = 0; i < stack.bound.disassembled.size(); ++i)
      o << (i ? ", " : "") << stack.bound.disassembled[i];
    o << ") from their disassembly";
  }
  o << ", the deepest chain of calls summed. Compiled by " << stack.compiler << " with\n  `" << stack.flags << "`.\n"
    << "  Deepest chain: ";
  for (std::size_t i = 0; i < stack.bound.path.size(); ++i)
    o << (i ? " -> " : "") << short_symbol_name(stack.bound.path[i]);
  o << ".\n  RAM for decide() on a board: the " << workspace_name << " " << board_workspace_bytes << " + the stack "
    << stack.bound.bytes << " = " << board_workspace_bytes + stack.bound.bytes
    << " bytes (the caller's own frames and interrupts come on top).";
  return o.str();
}

std::string report_markdown(const QuantizedPolicy& qp, const EmitOptions& opt) {
  const Footprint f = footprint(qp);
  const Calibration& c = qp.calibration;
  std::ostringstream o;
  o << "# Generated kernel `" << opt.name << "` (" << to_string(qp.precision) << ")\n\n"
    << "- Source: `" << opt.source << "` (fingerprint " << opt.fingerprint << "), " << model::to_string(qp.kind) << ", "
    << qp.policy.actions.count << " actions, input " << qp.policy.net.input_dim << ", up to " << qp.policy.max_humans
    << " humans (nearest first beyond).\n"
    << "- Calibration: float policy (constant-velocity lookahead, greedy) on " << sim::to_string(c.options.phase)
    << " cases " << c.options.first_case << ".." << (c.options.first_case + c.options.episodes - 1)
    << " (world seed = CrowdNav's phase offset + case), " << c.decisions << " decisions, " << c.ranges.actions
    << " candidate actions, " << c.ranges.rows << " human rows; activation formats cover " << c.options.headroom
    << " x the largest value seen per channel (at least " << c.options.channel_floor
    << " of the tensor's), input formats " << c.options.input_headroom << " x.\n";
  if (qp.precision == Precision::kQ8W16 && !c.int16_trials.empty()) {
    double chosen_agreement = 0.0;
    for (const Int16Trial& t : c.int16_trials) {
      if (t.int16_layers == c.options.int16_layers) chosen_agreement = t.agreement;
    }
    o << "- int16 weights kept in: " << layer_list(c.options.int16_layers, ", ")
      << ", chosen on the calibration decisions: MLPs moved to int16 one at a time, the one agreeing best first, until "
         "the build takes "
         "the float policy's action in at least "
      << c.options.int16_target << " of them (`--int16-layers auto`, `--int16-target`; table below)"
      << (chosen_agreement < c.options.int16_target ? ", which even every MLP in int16 does not reach" : "") << ". "
      << (std::any_of(qp.report.begin(), qp.report.end(), [](const LayerReport& r) { return r.weight_type == "int8"; })
              ? "Every other layer has int8 weights."
              : "No layer has int8 weights.")
      << "\n";
  } else if (qp.precision == Precision::kQ8W16) {
    o << "- int16 weights kept in: " << layer_list(c.options.int16_layers, ", ")
      << " (`--int16-layers`, as given); every other layer has int8 weights.\n";
  }
  o << "- Rounding: round half up everywhere (qmath.hpp); int16 activations saturate to [-32767, 32767].\n\n"
    << "## Layers\n\n| Layer | Shape | Weights | Weight scale (per channel) | Output | Output scale (per channel) | "
       "Accumulator bound | Saturated weights |\n"
    << "|---|---|---|---|---|---|---|---|\n";
  for (const LayerReport& r : qp.report) {
    o << "| " << r.name << " | " << r.out << "x" << r.in << " | " << r.weight_type << " | " << std::setprecision(3)
      << r.weight_scale_min << " .. " << r.weight_scale_max << " | " << r.out_format << (r.relu ? " ReLU" : "") << " | "
      << r.out_scale_min << " .. " << r.out_scale_max << " | 2^" << std::fixed << std::setprecision(1)
      << r.accumulator_bound_log2 << std::defaultfloat << (r.int32_accumulate ? " (int32)" : " (int64)") << " | "
      << r.saturated_weights << " |\n";
  }
  if (!c.int16_trials.empty()) {
    o << "\n## int16 layers: the builds measured on the calibration decisions\n\n"
      << "| int16 weights in | Decisions | Same action as float | Mean \\|value error\\| | Weights in int8 "
         "|\n|---|---|---|---|---|\n";
    for (const Int16Trial& t : c.int16_trials) {
      const bool chosen = t.int16_layers == c.options.int16_layers;
      o << "| " << layer_list(t.int16_layers, ", ") << (chosen ? " (chosen)" : "") << " | " << t.decisions << " | "
        << std::fixed << std::setprecision(4) << t.agreement << " | " << std::setprecision(6) << t.mean_value_error
        << " | " << std::setprecision(1)
        << 100.0 * static_cast<double>(t.int8_weights) / static_cast<double>(std::max(t.weights, 1LL)) << "% |\n"
        << std::defaultfloat;
    }
  }
  o << "\nAttention logit scale " << qp.alpha_scale;
  if (qp.beta_scale > 0) o << ", attention2 logit scale " << qp.beta_scale;
  o << ".\n\nInput formats (fractional bits per feature): ";
  for (std::size_t k = 0; k < qp.input_frac_bits.size(); ++k) o << (k ? " " : "") << int{qp.input_frac_bits[k]};
  o << "\n\n## Work per decision (multiply-accumulates)\n\n| Humans | Naive | Executed (hoisted) | Ratio "
       "|\n|---|---|---|---|\n";
  for (int n : {1, 5, qp.policy.max_humans}) {
    const MacCount m = count_macs(qp, n);
    o << "| " << n << " | " << m.naive << " | " << m.executed << " | " << std::setprecision(3)
      << static_cast<double>(m.naive) / static_cast<double>(m.executed) << " |\n";
  }
  o << "\n## Footprint (32-bit target)\n\n"
    << "- Flash (const tables): " << f.flash_bytes << " bytes, of which weights " << f.weight_bytes << ".\n"
    << "- RAM: one static workspace of " << f.workspace_bytes << " bytes (" << f.max_humans << " humans, width "
    << f.width << ", " << f.block << " actions per pass); " << f.compact_workspace_bytes
    << " bytes built with DSARL_COMPACT_WORKSPACE (one action per pass, "
    << (f.compact_hoists_maps ? "local maps still hoisted: their accumulators fit "
                              : "local maps not hoisted: their accumulators would exceed ")
    << kCompactMapAccumulatorBytes << " bytes), as the\n"
    << "  Cortex-M images are.\n"
    << "- Worst-case stack of decide() on Cortex-M4: "
    << stack_report_text(opt.stack, f.compact_workspace_bytes, "compact workspace") << "\n"
    << "- Measured on Cortex-M4 (QEMU): image flash and RAM from `arm-none-eabi-size`, the stack seen by\n"
    << "  stack painting: `bench/mcu/mcu_report.py` (README, section Cortex-M4 / M7 on QEMU).\n";
  return o.str();
}

std::string report_json(const QuantizedPolicy& qp, const EmitOptions& opt) {
  nlohmann::json j;
  j["name"] = opt.name;
  j["source"] = opt.source;
  j["fingerprint"] = opt.fingerprint;
  j["precision"] = to_string(qp.precision);
  j["policy"] = model::to_string(qp.kind);
  const Calibration& c = qp.calibration;
  j["calibration"] = {{"phase", sim::to_string(c.options.phase)},
                      {"first_case", c.options.first_case},
                      {"episodes", c.options.episodes},
                      {"headroom", c.options.headroom},
                      {"channel_floor", c.options.channel_floor},
                      {"input_headroom", c.options.input_headroom},
                      {"int16_layers", c.options.int16_layers},
                      {"decisions", c.decisions},
                      {"actions", c.ranges.actions},
                      {"rows", c.ranges.rows},
                      {"input_max", c.ranges.input_max},
                      {"tensor_max", c.ranges.max_abs}};
  if (!c.int16_trials.empty()) {
    nlohmann::json trials = nlohmann::json::array();
    for (const Int16Trial& t : c.int16_trials) {
      trials.push_back({{"int16_layers", t.int16_layers},
                        {"decisions", t.decisions},
                        {"agreement", t.agreement},
                        {"mean_value_error", t.mean_value_error},
                        {"int8_weights", t.int8_weights},
                        {"weights", t.weights}});
    }
    j["calibration"]["int16_choice"] = {{"target", c.options.int16_target}, {"trials", trials}};
  }
  for (const LayerReport& r : qp.report) {
    j["layers"].push_back({{"name", r.name},
                           {"in", r.in},
                           {"out", r.out},
                           {"weight_type", r.weight_type},
                           {"weight_scale_min", r.weight_scale_min},
                           {"weight_scale_max", r.weight_scale_max},
                           {"out_scale_min", r.out_scale_min},
                           {"out_scale_max", r.out_scale_max},
                           {"out_format", r.out_format},
                           {"relu", r.relu},
                           {"int32_accumulate", r.int32_accumulate},
                           {"accumulator_bound_log2", r.accumulator_bound_log2},
                           {"saturated_weights", r.saturated_weights}});
  }
  j["input_frac_bits"] = qp.input_frac_bits;
  for (int n : {1, 5, qp.policy.max_humans}) {
    const MacCount m = count_macs(qp, n);
    j["macs"].push_back({{"humans", n}, {"naive", m.naive}, {"executed", m.executed}});
  }
  const Footprint f = footprint(qp);
  j["footprint"] = {{"flash_bytes", f.flash_bytes},
                    {"weight_bytes", f.weight_bytes},
                    {"workspace_bytes", f.workspace_bytes},
                    {"compact_workspace_bytes", f.compact_workspace_bytes},
                    {"compact_workspace_hoists_maps", f.compact_hoists_maps},
                    {"max_humans", f.max_humans},
                    {"width", f.width},
                    {"block", f.block}};
  add_stack_json(opt.stack, j["footprint"]);
  return j.dump(2) + "\n";
}

void add_stack_json(const TargetStack& stack, nlohmann::json& footprint) {
  if (stack.computed) {
    std::vector<std::string> path;
    for (const std::string& s : stack.bound.path) path.push_back(short_symbol_name(s));
    footprint["stack_bytes"] = stack.bound.bytes;
    footprint["stack_path"] = path;
    footprint["stack_compiler"] = stack.compiler;
    footprint["stack_flags"] = stack.flags;
  } else {
    footprint["stack_bytes"] = nullptr;
    footprint["stack_not_computed"] = stack.not_computed_why;
  }
}

EmittedFiles write_kernel_files(const std::string& dir, const std::string& name, const std::string& header,
                                const std::string& source, const std::string& md, const std::string& json) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw CodegenError("cannot create output directory '" + dir + "': " + ec.message());
  EmittedFiles files;
  files.header = (fs::path(dir) / (name + ".hpp")).string();
  files.source = (fs::path(dir) / (name + ".cpp")).string();
  files.report_md = (fs::path(dir) / (name + "_report.md")).string();
  files.report_json = (fs::path(dir) / (name + "_report.json")).string();
  const std::vector<std::pair<std::string, std::string>> out = {
      {files.header, header}, {files.source, source}, {files.report_md, md}, {files.report_json, json}};
  std::vector<std::string> temps;
  for (const auto& [path, text] : out) {
    const std::string tmp = path + ".tmp";
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    f.close();
    if (!f) {
      for (const auto& t : temps) fs::remove(t, ec);
      fs::remove(tmp, ec);
      throw CodegenError("cannot write '" + tmp + "'");
    }
    temps.push_back(tmp);
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    fs::rename(temps[i], out[i].first, ec);
    if (ec) throw CodegenError("cannot rename '" + temps[i] + "': " + ec.message());
  }
  return files;
}

EmittedFiles emit(const QuantizedPolicy& qp, const EmitOptions& opt, const std::string& dir) {
  return write_kernel_files(dir, opt.name, generated_header(qp, opt), generated_source(qp, opt),
                            report_markdown(qp, opt), report_json(qp, opt));
}

}  // namespace dsarl::codegen
