// Diagnostic (not shipped): where does the q16 network error come from?
// Runs the float policy over test cases like `dsarl compare`, and for every
// (decision, action) evaluates a mirror of value_reference that dequantizes
// every tensor, counts saturations, and compares each tensor with a double
// forward pass of the float network on the same (float) input rows.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/codegen/quantize.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/runtime/lookahead/fixed_lookahead.hpp"
#include "dsarl/runtime/nn/qnet_reference.hpp"

using namespace dsarl;

namespace {

struct Capture final : model::BatchValueFunction {
  explicit Capture(const model::Model& m) : f(m), dim(m.arch.input_dim()) {}
  void values(const float* r, int batch, int h, float* out) override {
    rows.assign(r, r + static_cast<std::size_t>(batch) * h * dim);
    humans = h;
    f.values(r, batch, h, out);
  }
  model::FloatValueFunction f;
  int dim;
  std::vector<float> rows;
  int humans = 0;
};

struct Stat {
  long long n = 0, sat = 0;
  double max_err = 0;      // max |deq(fixed) - float|
  double max_err_rel = 0;  // in units of the channel's scale (LSBs)
  double max_float = 0;
  double max_ratio = 0;  // max |float| / (32767 * scale)
};
std::map<std::string, Stat> g_stats;

struct Tensor {
  std::vector<double> f;   // float
  std::vector<double> fx;  // dequantized fixed
};

const model::Model* g_m = nullptr;
const codegen::QuantizedPolicy* g_qp = nullptr;

std::vector<double> act_scale(const std::string& name) {
  const auto& v = g_qp->calibration.ranges.max_abs.at(name);
  double tm = 0;
  for (double x : v) tm = std::max(tm, x);
  std::vector<double> s;
  for (double x : v) {
    const double mx = std::max(x, tm * g_qp->calibration.options.channel_floor) * g_qp->calibration.options.headroom;
    s.push_back(mx > 0 ? mx / 32767.0 : 1.0 / 32767.0);
  }
  return s;
}
std::map<std::string, std::vector<double>> g_scales;
const std::vector<double>& scale(const std::string& n) {
  auto it = g_scales.find(n);
  if (it == g_scales.end()) it = g_scales.emplace(n, act_scale(n)).first;
  return it->second;
}

void note(const std::string& name, const std::vector<double>& f, const std::int16_t* q, const std::vector<double>& s,
          const std::vector<int>* satv, std::vector<std::pair<std::string, double>>* trace) {
  Stat& st = g_stats[name];
  double worst = 0;
  for (std::size_t k = 0; k < f.size(); ++k) {
    const double d = q[k] * s[k];
    const double e = std::fabs(d - f[k]);
    ++st.n;
    st.max_err = std::max(st.max_err, e);
    st.max_err_rel = std::max(st.max_err_rel, e / s[k]);
    st.max_float = std::max(st.max_float, std::fabs(f[k]));
    st.max_ratio = std::max(st.max_ratio, std::fabs(f[k]) / (32767.0 * s[k]));
    worst = std::max(worst, e / s[k]);
    if (satv && (*satv)[k]) {
      ++st.sat;
      const auto& cm = g_qp->calibration.ranges.max_abs.at(name);
      double tm = 0;
      for (double x : cm) tm = std::max(tm, x);
      static std::map<std::string, int> printed;
      if (printed[name + std::to_string(k)]++ == 0)
        std::printf("SAT %s ch %zu float %.4f range %.4f calmax %.4f tensormax %.4f\n", name.c_str(), k, f[k],
                    32767.0 * s[k], cm[k], tm);
    }
  }
  if (trace) trace->push_back({name, worst});
}

// Double dense layer.
std::vector<double> dense(const std::string& name, const std::vector<double>& x, bool relu) {
  const model::Tensor& w = g_m->tensors.at(name + ".weight");
  const model::Tensor& b = g_m->tensors.at(name + ".bias");
  const int out = w.shape[0], in = w.shape[1];
  std::vector<double> y(static_cast<std::size_t>(out));
  for (int o = 0; o < out; ++o) {
    double a = b.data[static_cast<std::size_t>(o)];
    for (int k = 0; k < in; ++k)
      a += static_cast<double>(w.data[static_cast<std::size_t>(o) * in + k]) * x[static_cast<std::size_t>(k)];
    y[static_cast<std::size_t>(o)] = relu ? std::max(a, 0.0) : a;
  }
  return y;
}

// Fixed layer with saturation flags.
void layer_fixed(const q::DenseLayer& L, const std::int16_t* x, std::int16_t* y, std::vector<int>& sat,
                 std::int32_t* v) {
  sat.assign(static_cast<std::size_t>(L.out), 0);
  for (int o = 0; o < L.out; ++o) {
    std::int64_t acc = L.bias[o];
    for (int k = 0; k < L.in; ++k)
      acc += static_cast<std::int64_t>(L.w16 ? L.w16[o * L.in + k] : L.w8[o * L.in + k]) * x[k];
    const std::int64_t r = q::apply_multiplier(acc, L.requant[o]);
    if (L.output_value) {
      v[o] = q::saturate32(r);
    } else {
      if (r > q::kActMax || (r < q::kActMin && !L.relu)) sat[static_cast<std::size_t>(o)] = 1;
      std::int16_t s = q::saturate16(r);
      y[o] = (L.relu && s < 0) ? 0 : s;
    }
  }
}

// MLP: both paths, noting each layer.
std::vector<double> mlp_both(const std::string& name, const q::Mlp& M, std::vector<double> xf, const std::int16_t* xq,
                             std::int16_t* out_q, bool last_relu, std::int32_t* value,
                             std::vector<std::pair<std::string, double>>* trace) {
  std::int16_t a[256], b[256];
  const std::int16_t* in = xq;
  std::vector<int> sat;
  for (int l = 0; l < M.count; ++l) {
    const bool relu = l + 1 < M.count || last_relu;
    xf = dense(name + "." + std::to_string(2 * l), xf, relu);
    std::int16_t* o = (l % 2 == 0) ? a : b;
    layer_fixed(M.layers[l], in, o, sat, value);
    if (!M.layers[l].output_value)
      note(name + "." + std::to_string(l), xf, o, scale(name + "." + std::to_string(l)), &sat, trace);
    in = o;
  }
  if (out_q && !M.layers[M.count - 1].output_value) std::copy(in, in + M.layers[M.count - 1].out, out_q);
  return xf;
}

struct Worst {
  double err = 0;
  int dec = -1, action = -1;
  std::vector<std::pair<std::string, double>> trace;
  double vf = 0, vq = 0;
};

constexpr const char* kUsage =
    "usage: dsarl_diag_qerr [WEIGHTS [CASES [HEADROOM [FIRST [EXPLORATION [EPISODES [CHANNEL_FLOOR]]]]]]]\n"
    "  defaults: weights/dsarl_invisible.json 500 2.0 0 0.0 20 0.25 (test cases FIRST..FIRST+CASES-1)\n";

// argv[i] as a number in [lo, hi], or the default when absent; anything else
// ends the program with the usage text.
double number_arg(int argc, char** argv, int i, double fallback, double lo, double hi) {
  if (argc <= i) return fallback;
  char* end = nullptr;
  const double v = std::strtod(argv[i], &end);
  if (end == argv[i] || *end != '\0' || !(v >= lo && v <= hi)) {
    std::fprintf(stderr, "dsarl_diag_qerr: argument %d ('%s') must be a number in [%g, %g]\n%s", i, argv[i], lo, hi,
                 kUsage);
    std::exit(2);
  }
  return v;
}

int run(int argc, char** argv);

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dsarl_diag_qerr: error: %s\n", e.what());
    return 2;
  }
}

namespace {

int run(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  if (argc > 8 || (argc > 1 && std::string(argv[1]) == "--help")) {
    std::fputs(kUsage, argc > 8 ? stderr : stdout);
    return argc > 8 ? 2 : 0;
  }
  const std::string weights = argc > 1 ? argv[1] : "weights/dsarl_invisible.json";
  const int cases = static_cast<int>(number_arg(argc, argv, 2, 500, 0, 500));
  const double headroom = number_arg(argc, argv, 3, 2.0, 1.0, 16.0);
  const int first = static_cast<int>(number_arg(argc, argv, 4, 0, 0, 499));
  if (first + cases > 500) {
    std::fprintf(stderr, "dsarl_diag_qerr: FIRST + CASES must be at most 500 (the test cases)\n%s", kUsage);
    return 2;
  }
  const model::Model m = model::load_model(weights);
  g_m = &m;
  codegen::CalibrationOptions co;
  co.headroom = headroom;
  co.exploration = number_arg(argc, argv, 5, 0.0, 0.0, 1.0);
  co.episodes = static_cast<std::uint32_t>(number_arg(argc, argv, 6, co.episodes, 1, 10000));
  co.channel_floor = number_arg(argc, argv, 7, co.channel_floor, 0.0, 1.0);
  std::printf("exploration %.3f headroom %.2f\n", co.exploration, co.headroom);
  const codegen::Calibration cal = codegen::calibrate(m, co);
  auto qp = codegen::quantize(m, codegen::Precision::kQ16, cal, 10);
  g_qp = qp.get();
  for (const auto& t : qp->mlps) {
    for (const auto& L : t.layers) {
      int lo = 99, hi = 0;
      for (const auto& r : L.requant) {
        lo = std::min(lo, static_cast<int>(r.shift));
        hi = std::max(hi, static_cast<int>(r.shift));
      }
      std::printf("shift %s %d..%d\n", L.name.c_str(), lo, hi);
    }
  }
  {
    int lo = 99, hi = 0;
    for (const auto& r : qp->crowd_from_p) {
      lo = std::min(lo, static_cast<int>(r.shift));
      hi = std::max(hi, static_cast<int>(r.shift));
    }
    for (const auto& r : qp->crowd_from_e) {
      lo = std::min(lo, static_cast<int>(r.shift));
      hi = std::max(hi, static_cast<int>(r.shift));
    }
    std::printf("shift crowd %d..%d\n", lo, hi);
  }
  if (cases == 0) return 0;
  for (const char* t : {"mlp3.0", "mlp3.1", "mlp3.2", "crowd", "mlp1.0", "mlp1.1"}) {
    const auto& v = cal.ranges.max_abs.at(t);
    double tm = 0;
    for (double x : v) tm = std::max(tm, x);
    int floored = 0;
    for (double x : v) floored += x < tm * co.channel_floor;
    std::printf("cal %s tensormax %.4f channels below the floor (%.3f): %d of %zu\n", t, tm, co.channel_floor, floored,
                v.size());
  }
  const q::Policy& P = qp->policy;
  const q::Network& net = P.net;
  auto cap = std::make_shared<Capture>(m);
  model::ValuePolicy fp(m, cap);
  fp.set_lookahead(model::LookaheadMode::kConstantVelocity);
  auto ctx = std::make_unique<q::DecisionContext<q::kObservationCapacity>>();
  auto ws = std::make_unique<q::ReferenceWorkspace<q::kObservationCapacity>>();
  const int dim = m.arch.input_dim();
  const int ed = 100, pd = 100;
  std::vector<Worst> worst;  // top list by network error
  long long decisions = 0, mismatched_ref = 0;
  double max_net_err = 0, max_input_err = 0;
  struct P2 final : sim::RobotPolicy {
    std::function<sim::Vec2d(sim::CrowdWorld&)> f;
    std::string name() const override { return "diag"; }
    sim::Vec2d act(sim::CrowdWorld& w) override { return f(w); }
  } pol;
  std::vector<std::pair<std::string, double>> trace;
  pol.f = [&](sim::CrowdWorld& world) -> sim::Vec2d {
    const sim::Vec2d v = fp.act(world);
    const std::vector<float>& fv = fp.action_values();
    if (fv.empty()) return v;
    q::Observation obs{};
    if (!codegen::to_observation(world.robot(), world.observation(), obs, nullptr)) return v;
    q::Decision scratch{};
    if (!q::begin_decision(P, obs, scratch, *ctx)) return v;
    const int n = ctx->n;
    if (n != cap->humans) {
      std::fprintf(stderr, "humans differ %d %d\n", n, cap->humans);
      return v;
    }
    ++decisions;
    const double disc = ctx->discount.to_double();
    const std::vector<double>& fr = fp.action_rewards();
    for (int a = 0; a < P.actions.count; ++a) {
      std::int16_t x[q::kObservationCapacity][64];
      const Q16 rq = q::action_features(P, *ctx, a, &x[0][0], 64);
      for (int i = 0; i < n; ++i)
        for (int k = kJointDim; k < dim; ++k) x[i][k] = ctx->maps[i][k - kJointDim];
      const float* rows = cap->rows.data() + static_cast<std::size_t>(a) * n * dim;
      trace.clear();
      // inputs
      std::int16_t e_q[q::kObservationCapacity][256], p_q[q::kObservationCapacity][256];
      std::vector<std::vector<double>> e_f(n), p_f(n);
      for (int i = 0; i < n; ++i) {
        std::vector<double> xf(rows + i * dim, rows + (i + 1) * dim);
        note("input", xf, x[i], qp->input_scale, nullptr, &trace);
        for (int k = 0; k < dim; ++k)
          max_input_err = std::max(max_input_err, std::fabs(x[i][k] * qp->input_scale[k] - xf[k]));
        e_f[i] = mlp_both("mlp1", net.mlp1, xf, x[i], e_q[i], true, nullptr, &trace);
        p_f[i] = mlp_both("mlp2", net.mlp2, e_f[i], e_q[i], p_q[i], false, nullptr, &trace);
      }
      // attention
      auto scores = [&](const std::string& name, const q::Mlp& M, std::int16_t(*xq)[256],
                        std::vector<std::vector<double>>& xf, int width, std::vector<double>& lf,
                        std::vector<std::int16_t>& lq) {
        std::vector<double> meanf(width, 0.0);
        for (int i = 0; i < n; ++i)
          for (int k = 0; k < width; ++k) meanf[k] += xf[i][k] / n;
        std::int16_t meanq[256];
        q::mean_rows_ref(&xq[0][0], n, width, 256, meanq);
        for (int i = 0; i < n; ++i) {
          std::vector<double> cf(xf[i]);
          cf.insert(cf.end(), meanf.begin(), meanf.end());
          std::int16_t cq[512];
          std::copy(xq[i], xq[i] + width, cq);
          std::copy(meanq, meanq + width, cq + width);
          std::int16_t o[256];
          std::vector<double> y = mlp_both(name, M, cf, cq, o, false, nullptr, &trace);
          lf.push_back(y[0]);
          lq.push_back(o[0]);
        }
      };
      std::vector<double> af, bf;
      std::vector<std::int16_t> aq, bq;
      scores("attention", net.attention, e_q, e_f, ed, af, aq);
      scores("attention2", net.attention2, p_q, p_f, pd, bf, bq);
      auto softmax = [&](const std::vector<double>& l) {
        double mx = *std::max_element(l.begin(), l.end()), s = 0;
        std::vector<double> w(l.size());
        for (std::size_t i = 0; i < l.size(); ++i) s += (w[i] = std::exp(l[i] - mx));
        for (double& wi : w) wi /= s;
        return w;
      };
      const std::vector<double> waf = softmax(af), wbf = softmax(bf);
      std::int32_t wa[32], wb[32];
      q::softmax_q15_ref(aq.data(), n, net.alpha_to_q16, wa);
      q::softmax_q15_ref(bq.data(), n, net.beta_to_q16, wb);
      {
        std::vector<double> wad(n), wbd(n);
        std::vector<std::int16_t> dummy(n, 0);
        // softmax weights: error in absolute terms
        Stat& sa = g_stats["softmax_alpha"];
        Stat& sb = g_stats["softmax_beta"];
        double wsa = 0, wsb = 0;
        for (int i = 0; i < n; ++i) {
          wsa = std::max(wsa, std::fabs(wa[i] / 32768.0 - waf[i]));
          wsb = std::max(wsb, std::fabs(wb[i] / 32768.0 - wbf[i]));
        }
        sa.n++;
        sb.n++;
        sa.max_err = std::max(sa.max_err, wsa);
        sb.max_err = std::max(sb.max_err, wsb);
        trace.push_back({"softmax_alpha(abs)", wsa});
        trace.push_back({"softmax_beta(abs)", wsb});
      }
      std::int64_t c1[256], c2[256];
      q::weighted_sum_ref(wa, &p_q[0][0], n, pd, 256, c1);
      q::weighted_sum_ref(wb, &e_q[0][0], n, ed, 256, c2);
      std::vector<double> head(rows, rows + kSelfDim);
      std::int16_t hq[256];
      for (int k = 0; k < kSelfDim; ++k) hq[k] = x[0][k];
      std::vector<double> crowdf(pd);
      std::vector<int> csat(pd, 0);
      for (int k = 0; k < pd; ++k) {
        double c = 0, d = 0;
        for (int i = 0; i < n; ++i) {
          c += waf[i] * p_f[i][k];
          d += wbf[i] * e_f[i][k];
        }
        crowdf[k] = (c + d) / 2;
        std::int64_t cr =
            q::apply_multiplier(c1[k], net.crowd_from_p[k]) + q::apply_multiplier(c2[k], net.crowd_from_e[k]);
        if (cr > q::kActMax || cr < q::kActMin) csat[k] = 1;
        hq[kSelfDim + k] = q::saturate16(cr);
      }
      note("crowd", crowdf, hq + kSelfDim, qp->crowd_scale, &csat, &trace);
      head.insert(head.end(), crowdf.begin(), crowdf.end());
      std::int32_t vq = 0;
      const std::vector<double> vf = mlp_both("mlp3", net.mlp3, head, hq, nullptr, false, &vq, &trace);
      // Check against the reference engine.
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < dim; ++k) ws->x[i][k] = x[i][k];
      const std::int32_t vref = q::value_reference(net, n, *ws);
      if (vref != vq) ++mismatched_ref;
      const double fixed_value = std::ldexp(static_cast<double>(vq), -24);
      const double net_err = std::fabs(fixed_value - vf[0]) * disc;
      // the compare's figure
      const double fval = static_cast<double>(fv[a]);
      (void)fval;
      (void)rq;
      (void)fr;
      max_net_err = std::max(max_net_err, net_err);
      if (worst.size() < 12 || net_err > worst.back().err) {
        Worst w{net_err, static_cast<int>(decisions), a, trace, vf[0], fixed_value};
        worst.push_back(w);
        std::sort(worst.begin(), worst.end(), [](const Worst& p, const Worst& q2) { return p.err > q2.err; });
        if (worst.size() > 12) worst.pop_back();
      }
    }
    return v;
  };
  codegen::run_model_cases(m, pol, sim::Phase::kTest, static_cast<std::uint32_t>(first),
                           static_cast<std::uint32_t>(cases), {});
  std::printf("decisions %lld, mirror!=reference %lld, max |disc*(Vq - Vf)| %.5f, max input err %.6f\n", decisions,
              mismatched_ref, max_net_err, max_input_err);
  std::printf("%-22s %10s %8s %12s %12s %10s %10s\n", "tensor", "n", "sat", "max_err", "max_errLSB", "max|f|",
              "max f/range");
  for (const auto& [k, s] : g_stats) {
    std::printf("%-22s %10lld %8lld %12.6f %12.1f %10.4f %10.3f\n", k.c_str(), s.n, s.sat, s.max_err, s.max_err_rel,
                s.max_float, s.max_ratio);
  }
  for (const Worst& w : worst) {
    std::printf("\nworst: err %.5f decision %d action %d Vf %.5f Vq %.5f\n  ", w.err, w.dec, w.action, w.vf, w.vq);
    std::map<std::string, double> agg;
    for (const auto& [k, e] : w.trace) agg[k] = std::max(agg[k], e);
    for (const auto& [k, e] : agg) std::printf("%s=%.3g ", k.c_str(), e);
    std::printf("\n");
  }
  return 0;
}

}  // namespace
