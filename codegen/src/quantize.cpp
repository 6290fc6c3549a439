#include "dsarl/codegen/quantize.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dsarl/model/value_policy.hpp"
#include "dsarl/runtime/lookahead/action_space.hpp"
#include "dsarl/runtime/nn/kernels.hpp"
#include "dsarl/world/episode.hpp"

namespace dsarl::codegen {

const char* to_string(Precision p) {
  switch (p) {
    case Precision::kQ16: return "q16";
    case Precision::kQ8W16: return "q8w16";
  }
  return "?";
}

Precision parse_precision(const std::string& name) {
  if (name == "q16") return Precision::kQ16;
  if (name == "q8w16") return Precision::kQ8W16;
  throw CodegenError("unknown precision '" + name + "': use q16 or q8w16");
}

const QuantizedPolicy::MlpTables* QuantizedPolicy::find(const std::string& name) const {
  for (const MlpTables& m : mlps) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

namespace {

// Feeds the lookahead's batches through the FloatGraph, recording ranges.
class RecordingValueFunction final : public model::BatchValueFunction {
 public:
  RecordingValueFunction(const model::Model& m, Ranges& r) : graph_(m), dim_(m.arch.input_dim()), ranges_(r) {}
  void values(const float* rows, int batch, int humans, float* out) override {
    for (int b = 0; b < batch; ++b) {
      out[b] = graph_.value(rows + static_cast<std::size_t>(b) * humans * dim_, humans, &ranges_);
    }
  }

 private:
  FloatGraph graph_;
  int dim_;
  Ranges& ranges_;
};

// Counts decisions for the report.
class CountingPolicy final : public sim::RobotPolicy {
 public:
  explicit CountingPolicy(sim::RobotPolicy& inner) : inner_(inner) {}
  std::string name() const override { return inner_.name(); }
  sim::Vec2d act(sim::CrowdWorld& w) override {
    ++decisions;
    return inner_.act(w);
  }
  std::uint32_t decisions = 0;

 private:
  sim::RobotPolicy& inner_;
};

double round_half_up(double x) { return std::floor(x + 0.5); }

}  // namespace

void run_model_cases(const model::Model& m, sim::RobotPolicy& policy, sim::Phase phase, std::uint32_t first,
                     std::uint32_t count, const std::function<void(std::uint32_t, std::uint32_t)>& progress) {
  sim::CrowdWorld world(m.env);
  sim::EpisodeOptions eo;
  eo.gamma = m.gamma;
  sim::run_cases(world, policy, phase, first, count, eo,
                 [&](const sim::EpisodeRecord&, std::uint32_t done, std::uint32_t total) {
                   if (progress) progress(done, total);
                 });
}

Calibration calibrate(const model::Model& m, const CalibrationOptions& options,
                      const std::function<void(std::uint32_t, std::uint32_t)>& progress) {
  Calibration c;
  c.options = options;
  auto recorder = std::make_shared<RecordingValueFunction>(m, c.ranges);
  model::ValuePolicy policy(m, recorder);
  policy.set_lookahead(model::LookaheadMode::kConstantVelocity);
  if (options.exploration > 0.0) policy.set_exploration(true, options.exploration);
  CountingPolicy counting(policy);
  run_model_cases(m, counting, options.phase, options.first_case, options.episodes, progress);
  c.decisions = counting.decisions;
  if (c.ranges.actions == 0) throw CodegenError("calibration saw no decision with humans: use more episodes");
  return c;
}

q::Multiplier make_multiplier(double real, const std::string& what) {
  if (!(real > 0.0) || !std::isfinite(real))
    throw CodegenError(what + ": multiplier " + std::to_string(real) + " is not a positive number");
  int e = 0;
  const double frac = std::frexp(real, &e);  // real = frac * 2^e, frac in [0.5, 1)
  std::int64_t mult = static_cast<std::int64_t>(round_half_up(frac * 32768.0));
  if (mult == 32768) {
    mult = 16384;
    ++e;
  }
  const int shift = 15 - e;
  if (shift < 1) throw CodegenError(what + ": multiplier " + std::to_string(real) + " is too large (>= 2^14)");
  if (shift > 62) return {0, 1};  // below 2^-47: every accumulator maps to 0
  return {static_cast<std::int32_t>(mult), shift};
}

namespace {

struct Builder {
  const model::Model& m;
  Precision precision;
  const Calibration& cal;
  QuantizedPolicy& qp;

  // Per-channel activation scales: each channel's format covers headroom x
  // its largest value seen, but no less than channel_floor (1/4) of the
  // tensor's largest, so a channel that calibration barely saw active still
  // has range.
  std::vector<double> activation_scale(const std::string& name) const {
    const auto it = cal.ranges.max_abs.find(name);
    if (it == cal.ranges.max_abs.end()) throw CodegenError("calibration has no range for '" + name + "'");
    double tensor_max = 0.0;
    for (double v : it->second) tensor_max = std::max(tensor_max, v);
    std::vector<double> s;
    for (double v : it->second) {
      const double mx = std::max(v, tensor_max * cal.options.channel_floor) * cal.options.headroom;
      s.push_back(mx > 0.0 ? mx / 32767.0 : 1.0 / 32767.0);
    }
    return s;
  }

  // One layer: fold the input scales into the weights, per-channel weight
  // scales, bias in accumulator units, requantization to out_scale (or Q16.16).
  QuantizedPolicy::Layer layer(const std::string& name, const std::vector<double>& in_scale,
                               const std::vector<double>& out_scale, bool relu, bool out_value) {
    const model::Tensor& w = m.tensors.at(name + ".weight");
    const model::Tensor& b = m.tensors.at(name + ".bias");
    const int out = w.shape[0];
    const int in = w.shape[1];
    if (static_cast<int>(in_scale.size()) != in)
      throw CodegenError(name + ": input width " + std::to_string(in) + " does not match the graph (" +
                         std::to_string(in_scale.size()) + ")");
    if (out > q::kMaxLayerWidth || in > 2 * q::kMaxLayerWidth) {
      throw CodegenError(name + ": " + std::to_string(out) + "x" + std::to_string(in) +
                         " exceeds the engine's width limit " + std::to_string(q::kMaxLayerWidth));
    }
    const bool wide = precision == Precision::kQ16 || keeps_int16(name);
    const double qmax = wide ? 32767.0 : 127.0;
    QuantizedPolicy::Layer L;
    L.name = name;
    LayerReport rep;
    rep.name = name;
    rep.in = in;
    rep.out = out;
    rep.weight_type = wide ? "int16" : "int8";
    rep.relu = relu;
    if (static_cast<int>(out_scale.size()) != out)
      throw CodegenError(name + ": calibration has " + std::to_string(out_scale.size()) + " channels, the layer " +
                         std::to_string(out));
    rep.out_scale_min = *std::min_element(out_scale.begin(), out_scale.end());
    rep.out_scale_max = *std::max_element(out_scale.begin(), out_scale.end());
    rep.out_format = out_value ? "Q8.24" : "int16";
    rep.weight_scale_min = std::numeric_limits<double>::infinity();
    double worst_bound = 0.0;
    for (int c = 0; c < out; ++c) {
      double mx = 0.0;
      for (int k = 0; k < in; ++k) {
        const double v =
            static_cast<double>(w.data[static_cast<std::size_t>(c) * in + k]) * in_scale[static_cast<std::size_t>(k)];
        if (!std::isfinite(v))
          throw CodegenError(name + ".weight[" + std::to_string(c) + "][" + std::to_string(k) + "] is not finite");
        mx = std::max(mx, std::fabs(v));
      }
      const double target = out_scale[static_cast<std::size_t>(c)];
      const double sw = mx > 0.0 ? mx / qmax : target;
      rep.weight_scale_min = std::min(rep.weight_scale_min, sw);
      rep.weight_scale_max = std::max(rep.weight_scale_max, sw);
      double bound = 0.0;
      for (int k = 0; k < in; ++k) {
        const double v =
            static_cast<double>(w.data[static_cast<std::size_t>(c) * in + k]) * in_scale[static_cast<std::size_t>(k)];
        double q = round_half_up(v / sw);
        if (std::fabs(q) > qmax) {
          q = std::clamp(q, -qmax, qmax);
          ++rep.saturated_weights;
        }
        if (wide) {
          L.w16.push_back(static_cast<std::int16_t>(q));
        } else {
          L.w8.push_back(static_cast<std::int8_t>(q));
        }
        bound += std::fabs(q) * 32767.0;
      }
      const double bias = static_cast<double>(b.data[static_cast<std::size_t>(c)]);
      if (!std::isfinite(bias)) throw CodegenError(name + ".bias[" + std::to_string(c) + "] is not finite");
      const double bq = round_half_up(bias / sw);
      if (std::fabs(bq) > std::ldexp(1.0, 46))
        throw CodegenError(name + ".bias[" + std::to_string(c) + "] is out of range for its format (" +
                           std::to_string(bias) + ")");
      L.bias.push_back(static_cast<std::int64_t>(bq));
      bound += std::fabs(bq);
      worst_bound = std::max(worst_bound, bound);
      L.requant.push_back(make_multiplier(sw / target, name + " channel " + std::to_string(c)));
    }
    if (worst_bound >= std::ldexp(1.0, 47))
      throw CodegenError(name + ": accumulator bound 2^" + std::to_string(std::log2(worst_bound)) + " exceeds 2^47");
    rep.accumulator_bound_log2 = std::log2(std::max(worst_bound, 1.0));
    rep.int32_accumulate = !wide && worst_bound < std::ldexp(1.0, 31);
    L.view = q::DenseLayer{};  // the tables' pointers are set once the vectors stop moving
    L.view.in = in;
    L.view.out = out;
    L.view.relu = static_cast<std::uint8_t>(relu ? 1 : 0);
    L.view.output_value = static_cast<std::uint8_t>(out_value ? 1 : 0);
    L.view.int32_accumulate = static_cast<std::uint8_t>(rep.int32_accumulate ? 1 : 0);
    out_report().push_back(rep);
    return L;
  }

  // Whether layer `name` ("mlp3.0") is named in int16_layers, itself or by its MLP.
  bool keeps_int16(const std::string& name) const {
    const std::string mlp = name.substr(0, name.find('.'));
    for (const std::string& n : cal.options.int16_layers) {
      if (n == name || n == mlp) return true;
    }
    return false;
  }

  std::vector<LayerReport>& out_report() { return qp.report; }

  // An MLP whose input has per-column scales `in_scale`; returns its output's
  // per-channel scales.
  std::vector<double> mlp(const std::string& name, std::size_t count, std::vector<double> in_scale, bool last_relu,
                          bool value_head) {
    QuantizedPolicy::MlpTables t;
    t.name = name;
    for (std::size_t k = 0; k < count; ++k) {
      const std::string lname = name + "." + std::to_string(2 * k);
      const bool last = k + 1 == count;
      const bool relu = !last || last_relu;
      const bool value_out = last && value_head;
      const int width = m.tensors.at(lname + ".weight").shape[0];
      std::vector<double> s_out =
          value_out ? std::vector<double>(static_cast<std::size_t>(width), std::ldexp(1.0, -q::kValueFracBits))
                    : activation_scale(name + "." + std::to_string(k));
      t.layers.push_back(layer(lname, in_scale, s_out, relu, value_out));
      in_scale = s_out;
    }
    qp.mlps.push_back(std::move(t));
    return in_scale;
  }
};

// The x86 output-stationary kernel's copy of an int16 layer's weights
// (kernels.hpp, blocked and split), built whatever the host CPU: the codegen
// emits it for AVX2 builds of the generated code. None for layers narrower
// than one output block, where most of every vector would be padding.
void add_blocked_weights(QuantizedPolicy& qp) {
  for (QuantizedPolicy::MlpTables& t : qp.mlps) {
    for (QuantizedPolicy::Layer& L : t.layers) {
      const int in = L.view.in, out = L.view.out;
      L.w16_blocked.clear();
      if (L.w16.empty() || out < q::kBlockOutputs) continue;
      L.w16_blocked.assign(static_cast<std::size_t>(q::blocked_weight_count(in, out)), 0);
      for (int o = 0; o < out; ++o) {
        for (int k = 0; k < in; ++k) {
          q::set_blocked_weight(L.w16_blocked.data(), o, k, in, L.w16[static_cast<std::size_t>(o) * in + k]);
        }
      }
    }
  }
}

void point_views(QuantizedPolicy& qp) {
  for (QuantizedPolicy::MlpTables& t : qp.mlps) {
    t.views.clear();
    for (QuantizedPolicy::Layer& L : t.layers) {
      L.view.w16 = L.w16.empty() ? nullptr : L.w16.data();
      L.view.w8 = L.w8.empty() ? nullptr : L.w8.data();
      L.view.bias = L.bias.data();
      L.view.requant = L.requant.data();
#if defined(__AVX2__)
      L.view.w16_blocked = L.w16_blocked.empty() ? nullptr : L.w16_blocked.data();
#endif
      t.views.push_back(L.view);
    }
  }
  auto view = [&](const std::string& name) -> q::Mlp {
    const QuantizedPolicy::MlpTables* t = qp.find(name);
    if (t == nullptr) return {nullptr, 0};
    return {t->views.data(), static_cast<std::int32_t>(t->views.size())};
  };
  q::Network& net = qp.policy.net;
  net.input_frac_bits = qp.input_frac_bits.data();
  net.crowd_from_p = qp.crowd_from_p.data();
  net.crowd_from_e = qp.crowd_from_e.empty() ? nullptr : qp.crowd_from_e.data();
  net.mlp1 = view("mlp1");
  net.mlp2 = view("mlp2");
  net.attention = view("attention");
  net.attention2 = view("attention2");
  net.mlp3 = view("mlp3");
  qp.policy.actions.speed_fraction = qp.speed_fraction.data();
  qp.policy.actions.heading_cos = qp.heading_cos.data();
  qp.policy.actions.heading_sin = qp.heading_sin.data();
}

}  // namespace

void check_supported(const model::Model& m, int max_humans) {
  model::validate(m);
  FloatGraph check(m);  // throws for unsupported architectures
  const model::Architecture& a = m.arch;
  if (max_humans < 1 || max_humans > q::kObservationCapacity) {
    throw CodegenError("max humans " + std::to_string(max_humans) + " is outside 1.." +
                       std::to_string(q::kObservationCapacity));
  }
  if (m.actions.count() > q::kMaxDecisionActions) {
    throw CodegenError("action space of " + std::to_string(m.actions.count()) + " actions exceeds the engine's " +
                       std::to_string(q::kMaxDecisionActions));
  }
  if (a.input_dim() > q::kMaxInputDim)
    throw CodegenError("input width " + std::to_string(a.input_dim()) + " exceeds " + std::to_string(q::kMaxInputDim));
  // A model trained with the oracle lookahead is not an error: a board can
  // only run constant velocity; the reports say so.
  const int ed = a.mlp1.back();
  const int pd = a.mlp2.back();
  if (a.kind == model::PolicyKind::kDsarl && ed != pd) {
    throw CodegenError("mlp1 output (" + std::to_string(ed) + ") and mlp2 output (" + std::to_string(pd) +
                       ") must be equal for DSARL's (c + d) / 2");
  }
  if (a.attention.back() != 1 || a.mlp3.back() != 1 ||
      (a.kind == model::PolicyKind::kDsarl && a.attention2.back() != 1)) {
    throw CodegenError("attention and mlp3 must end in one output");
  }
}

void check_int16_layers(const model::Model& m, const std::vector<std::string>& names) {
  for (const std::string& n : names) {
    if (m.tensors.count(n + ".weight") != 0 || m.tensors.count(n + ".0.weight") != 0) continue;
    std::string layers;
    for (const auto& entry : m.tensors) {
      const std::string& t = entry.first;
      if (t.size() > 7 && t.compare(t.size() - 7, 7, ".weight") == 0)
        layers += (layers.empty() ? "" : ", ") + t.substr(0, t.size() - 7);
    }
    throw CodegenError("int16 layers: the model has no MLP or layer '" + n + "' (its layers: " + layers + ")");
  }
}

std::unique_ptr<QuantizedPolicy> quantize(const model::Model& m, Precision precision, const Calibration& cal,
                                          int max_humans) {
  check_supported(m, max_humans);
  const model::Architecture& a = m.arch;
  const int pd = a.mlp2.back();
  if (cal.ranges.input_max.size() != static_cast<std::size_t>(a.input_dim())) {
    throw CodegenError("calibration was made for another input width");
  }

  check_int16_layers(m, cal.options.int16_layers);
  if (precision == Precision::kQ8W16 && cal.options.choose_int16_layers) {
    throw CodegenError("q8w16: the int16 layers are to be chosen from calibration first (quantize_in_memory)");
  }
  auto qp = std::make_unique<QuantizedPolicy>();
  qp->precision = precision;
  qp->kind = a.kind;
  qp->calibration = cal;
  Builder b{m, precision, cal, *qp};

  // Input formats: a power of two per feature, the most fractional bits that
  // still hold headroom x the largest value seen (0..16).
  const int dim = a.input_dim();
  for (int k = 0; k < dim; ++k) {
    const double mx = cal.ranges.input_max[static_cast<std::size_t>(k)] * cal.options.input_headroom;
    int frac = 16;
    if (mx > 0.0) frac = std::clamp(static_cast<int>(std::floor(std::log2(32767.0 / mx))), 0, 16);
    qp->input_frac_bits.push_back(static_cast<std::int8_t>(frac));
    qp->input_scale.push_back(std::ldexp(1.0, -frac));
  }

  const std::vector<double> s_e = b.mlp("mlp1", a.mlp1.size(), qp->input_scale, true, false);
  const std::vector<double> s_p = b.mlp("mlp2", a.mlp2.size(), s_e, false, false);
  // [x_i, mean x]: the mean has its rows' per-channel formats.
  auto twice = [](const std::vector<double>& v) {
    std::vector<double> r = v;
    r.insert(r.end(), v.begin(), v.end());
    return r;
  };
  qp->alpha_scale = b.mlp("attention", a.attention.size(), a.with_global_state ? twice(s_e) : s_e, false, false)[0];
  if (a.kind == model::PolicyKind::kDsarl) {
    qp->beta_scale = b.mlp("attention2", a.attention2.size(), twice(s_p), false, false)[0];
  }
  qp->crowd_scale = b.activation_scale("crowd");
  std::vector<double> head_scale(qp->input_scale.begin(), qp->input_scale.begin() + kSelfDim);
  head_scale.insert(head_scale.end(), qp->crowd_scale.begin(), qp->crowd_scale.end());
  b.mlp("mlp3", a.mlp3.size(), head_scale, false, true);

  q::Policy& p = qp->policy;
  q::Network& net = p.net;
  const bool dsarl = a.kind == model::PolicyKind::kDsarl;
  net.kind = dsarl ? q::NetKind::kDsarl : q::NetKind::kSarl;
  net.with_local_map = a.with_local_map ? 1 : 0;
  net.with_global_state = a.with_global_state ? 1 : 0;
  net.map_cell_num = a.with_local_map ? a.local_map.cell_num : 0;
  net.map_channels = a.with_local_map ? a.local_map.channels : 0;
  net.map_cell_size = Q16::from_double(a.with_local_map ? a.local_map.cell_size : 1.0);
  net.input_dim = dim;
  net.alpha_to_q16 = make_multiplier(qp->alpha_scale * 65536.0, "attention logits");
  net.beta_to_q16 = dsarl ? make_multiplier(qp->beta_scale * 65536.0, "attention2 logits") : q::Multiplier{0, 1};
  const double half = dsarl ? 0.5 : 1.0;  // k = (c + d) / 2
  for (int k = 0; k < pd; ++k) {
    const std::size_t c = static_cast<std::size_t>(k);
    qp->crowd_from_p.push_back(
        make_multiplier(s_p[c] / 32768.0 * half / qp->crowd_scale[c], "crowd (c) channel " + std::to_string(k)));
    if (dsarl)
      qp->crowd_from_e.push_back(
          make_multiplier(s_e[c] / 32768.0 * half / qp->crowd_scale[c], "crowd (d) channel " + std::to_string(k)));
  }

  q::ActionTable& t = p.actions;
  t.count = m.actions.count();
  t.include_stop = m.actions.include_stop ? 1 : 0;
  t.speed_samples = m.actions.speed_samples;
  t.rotation_samples = m.actions.rotation_samples;
  for (int i = 0; i < m.actions.speed_samples; ++i) {
    qp->speed_fraction.push_back(Q16::from_double(action_speed(i, m.actions.speed_samples, 1.0)));
  }
  for (int k = 0; k < m.actions.rotation_samples; ++k) {
    const double th = action_heading(k, m.actions.rotation_samples);
    qp->heading_cos.push_back(Q16::from_double(std::cos(th)));
    qp->heading_sin.push_back(Q16::from_double(std::sin(th)));
  }
  p.time_step = Q16::from_double(m.env.time_step);
  p.log_gamma = Q16::from_double(std::log(m.gamma));
  p.reward = reward_constants<Q16>(m.env.reward);
  p.max_humans = max_humans;
  add_blocked_weights(*qp);
  point_views(*qp);
  return qp;
}

}  // namespace dsarl::codegen
