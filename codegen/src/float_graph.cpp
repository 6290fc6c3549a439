#include "dsarl/codegen/float_graph.hpp"

#include <algorithm>
#include <cmath>

#include "dsarl/model/value_net.hpp"

namespace dsarl::codegen {

void Ranges::merge(const Ranges& o) {
  if (input_max.size() < o.input_max.size()) input_max.resize(o.input_max.size(), 0.0);
  for (std::size_t k = 0; k < o.input_max.size(); ++k) input_max[k] = std::max(input_max[k], o.input_max[k]);
  for (const auto& [name, v] : o.max_abs) {
    std::vector<double>& mine = max_abs[name];
    if (mine.size() < v.size()) mine.resize(v.size(), 0.0);
    for (std::size_t k = 0; k < v.size(); ++k) mine[k] = std::max(mine[k], v[k]);
  }
  rows += o.rows;
  actions += o.actions;
}

namespace {
void record(Ranges* r, const std::string& name, const float* x, int n) {
  if (r == nullptr) return;
  std::vector<double>& m = r->max_abs[name];
  if (m.size() < static_cast<std::size_t>(n)) m.resize(static_cast<std::size_t>(n), 0.0);
  for (int k = 0; k < n; ++k)
    m[static_cast<std::size_t>(k)] = std::max(m[static_cast<std::size_t>(k)], static_cast<double>(std::fabs(x[k])));
}
}  // namespace

FloatGraph::FloatGraph(const model::Model& m) : arch_(m.arch) {
  if (arch_.kind != model::PolicyKind::kSarl && arch_.kind != model::PolicyKind::kDsarl) {
    throw CodegenError(std::string("unsupported architecture '") + model::to_string(arch_.kind) +
                       "': the codegen supports sarl and dsarl");
  }
  auto load = [&](const std::string& prefix, std::size_t count, bool last_relu) {
    Mlp mlp;
    for (std::size_t k = 0; k < count; ++k) {
      const std::string base = prefix + "." + std::to_string(2 * k);
      const model::Tensor& w = m.tensors.at(base + ".weight");
      Layer l;
      l.out = w.shape[0];
      l.in = w.shape[1];
      l.w = w.data;
      l.b = m.tensors.at(base + ".bias").data;
      l.relu = k + 1 < count || last_relu;
      mlp.push_back(std::move(l));
    }
    return mlp;
  };
  mlp1_ = load("mlp1", arch_.mlp1.size(), true);
  mlp2_ = load("mlp2", arch_.mlp2.size(), false);
  attention_ = load("attention", arch_.attention.size(), false);
  if (arch_.kind == model::PolicyKind::kDsarl) attention2_ = load("attention2", arch_.attention2.size(), false);
  mlp3_ = load("mlp3", arch_.mlp3.size(), false);
}

const float* FloatGraph::run(const Mlp& mlp, const std::string& name, const float* x, std::vector<float>& a,
                             std::vector<float>& b, Ranges* ranges) const {
  const float* in = x;
  for (std::size_t l = 0; l < mlp.size(); ++l) {
    const Layer& L = mlp[l];
    std::vector<float>& y = (l % 2 == 0) ? a : b;
    y.resize(static_cast<std::size_t>(L.out));
    for (int o = 0; o < L.out; ++o) {
      const float* w = L.w.data() + static_cast<std::size_t>(o) * L.in;
      float acc = L.b[static_cast<std::size_t>(o)];
      for (int k = 0; k < L.in; ++k) acc += w[k] * in[k];
      y[static_cast<std::size_t>(o)] = L.relu ? std::max(acc, 0.0f) : acc;
    }
    record(ranges, name + "." + std::to_string(l), y.data(), L.out);
    in = y.data();
  }
  return in;
}

float FloatGraph::value(const float* rows, int n, Ranges* ranges) const {
  const int dim = arch_.input_dim();
  const int ed = mlp1_.back().out;
  const int pd = mlp2_.back().out;
  if (ranges != nullptr) {
    if (ranges->input_max.size() < static_cast<std::size_t>(dim))
      ranges->input_max.resize(static_cast<std::size_t>(dim), 0.0);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < dim; ++k) {
        double& m = ranges->input_max[static_cast<std::size_t>(k)];
        m = std::max(m, static_cast<double>(std::fabs(rows[i * dim + k])));
      }
    }
    ranges->rows += n;
    ranges->actions += 1;
  }
  std::vector<float> a, b;
  std::vector<float> e(static_cast<std::size_t>(n) * ed), p(static_cast<std::size_t>(n) * pd);
  for (int i = 0; i < n; ++i) {
    const float* ei = run(mlp1_, "mlp1", rows + static_cast<std::size_t>(i) * dim, a, b, ranges);
    std::copy(ei, ei + ed, e.begin() + static_cast<std::ptrdiff_t>(i) * ed);
    const float* pi = run(mlp2_, "mlp2", e.data() + static_cast<std::size_t>(i) * ed, a, b, ranges);
    std::copy(pi, pi + pd, p.begin() + static_cast<std::ptrdiff_t>(i) * pd);
  }
  auto scores = [&](const Mlp& mlp, const std::string& name, const std::vector<float>& x, int width, bool global,
                    std::vector<float>& out) {
    std::vector<float> mean(static_cast<std::size_t>(width), 0.0f), concat(static_cast<std::size_t>(2 * width));
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < width; ++k) mean[static_cast<std::size_t>(k)] += x[static_cast<std::size_t>(i * width + k)];
    }
    for (float& v : mean) v /= static_cast<float>(n);
    out.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      std::copy(x.begin() + i * width, x.begin() + (i + 1) * width, concat.begin());
      if (global) std::copy(mean.begin(), mean.end(), concat.begin() + width);
      out[static_cast<std::size_t>(i)] = *run(mlp, name, concat.data(), a, b, ranges);
    }
  };
  std::vector<float> alpha, beta, wa(static_cast<std::size_t>(n)), wb(static_cast<std::size_t>(n));
  scores(attention_, "attention", e, ed, arch_.with_global_state, alpha);
  model::stable_softmax(alpha.data(), n, wa.data());
  std::vector<float> head(static_cast<std::size_t>(kSelfDim + pd), 0.0f);
  std::copy(rows, rows + kSelfDim, head.begin());
  float* crowd = head.data() + kSelfDim;
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < pd; ++k) crowd[k] += wa[static_cast<std::size_t>(i)] * p[static_cast<std::size_t>(i * pd + k)];
  }
  if (arch_.kind == model::PolicyKind::kDsarl) {
    scores(attention2_, "attention2", p, pd, true, beta);
    model::stable_softmax(beta.data(), n, wb.data());
    std::vector<float> d(static_cast<std::size_t>(pd), 0.0f);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < pd; ++k)
        d[static_cast<std::size_t>(k)] += wb[static_cast<std::size_t>(i)] * e[static_cast<std::size_t>(i * ed + k)];
    }
    for (int k = 0; k < pd; ++k) crowd[k] = (crowd[k] + d[static_cast<std::size_t>(k)]) / 2.0f;
  }
  record(ranges, "crowd", crowd, pd);
  return *run(mlp3_, "mlp3", head.data(), a, b, ranges);
}

}  // namespace dsarl::codegen
