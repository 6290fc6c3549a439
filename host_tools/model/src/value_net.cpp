#include "dsarl/model/value_net.hpp"

#include <algorithm>
#include <cmath>

#ifdef DSARL_HAVE_EIGEN
#include <Eigen/Core>
#endif

namespace dsarl::model {

void stable_softmax(const float* s, int n, float* out) {
  float m = s[0];
  for (int i = 1; i < n; ++i) m = std::max(m, s[i]);
  float sum = 0.0f;
  for (int i = 0; i < n; ++i) {
    out[i] = std::exp(s[i] - m);
    sum += out[i];
  }
  for (int i = 0; i < n; ++i) out[i] /= sum;
}

ValueNetwork::Mlp ValueNetwork::load_mlp(const Model& m, const std::string& prefix, std::size_t count, bool last_relu) {
  Mlp mlp;
  mlp.last_relu = last_relu;
  for (std::size_t k = 0; k < count; ++k) {
    const std::string base = prefix + "." + std::to_string(2 * k);
    const Tensor& w = m.tensors.at(base + ".weight");
    const Tensor& b = m.tensors.at(base + ".bias");
    Dense d;
    d.out = w.shape[0];
    d.in = w.shape[1];
    d.w = w.data;
    d.b = b.data;
    mlp.layers.push_back(std::move(d));
  }
  return mlp;
}

ValueNetwork::ValueNetwork(const Model& m) : arch_(m.arch) {
  switch (arch_.kind) {
    case PolicyKind::kCadrl: mlp_ = load_mlp(m, "value_network", arch_.mlp.size(), false); break;
    case PolicyKind::kLstmRl: {
      mlp_ = load_mlp(m, "mlp", arch_.mlp.size(), false);
      lstm_hidden_ = arch_.lstm_hidden;
      lstm_wih_ = m.tensors.at("lstm.weight_ih_l0").data;
      lstm_whh_ = m.tensors.at("lstm.weight_hh_l0").data;
      const auto& bi = m.tensors.at("lstm.bias_ih_l0").data;
      const auto& bh = m.tensors.at("lstm.bias_hh_l0").data;
      lstm_b_.resize(bi.size());
      for (std::size_t i = 0; i < bi.size(); ++i) lstm_b_[i] = bi[i] + bh[i];
      break;
    }
    case PolicyKind::kDsarl: attention2_ = load_mlp(m, "attention2", arch_.attention2.size(), false); [[fallthrough]];
    case PolicyKind::kSarl:
      mlp1_ = load_mlp(m, "mlp1", arch_.mlp1.size(), true);  // CrowdNav: mlp1 ends in ReLU
      mlp2_ = load_mlp(m, "mlp2", arch_.mlp2.size(), false);
      attention_ = load_mlp(m, "attention", arch_.attention.size(), false);
      mlp3_ = load_mlp(m, "mlp3", arch_.mlp3.size(), false);
      break;
  }
}

void ValueNetwork::apply(const Mlp& mlp, const std::vector<float>& x, int rows, std::vector<float>& y,
                         std::vector<float>& scratch) {
  // Layers alternate between y and scratch, arranged so the last lands in y
  // and no layer writes to its own input (x, y and scratch are distinct).
  const std::size_t n_layers = mlp.layers.size();
  const float* in = x.data();
  for (std::size_t k = 0; k < n_layers; ++k) {
    const Dense& d = mlp.layers[k];
    const bool relu = k + 1 < n_layers || mlp.last_relu;
    std::vector<float>& dst = ((n_layers - 1 - k) % 2 == 0) ? y : scratch;
    dst.resize(static_cast<std::size_t>(rows) * d.out);
#ifdef DSARL_HAVE_EIGEN
    using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Eigen::Map<const RowMat> X(in, rows, d.in);
    Eigen::Map<const RowMat> W(d.w.data(), d.out, d.in);
    Eigen::Map<const Eigen::RowVectorXf> B(d.b.data(), d.out);
    Eigen::Map<RowMat> Y(dst.data(), rows, d.out);
    Y.noalias() = X * W.transpose();
    Y.rowwise() += B;
    if (relu) Y = Y.cwiseMax(0.0f);
#else
    for (int r = 0; r < rows; ++r) {
      const float* xr = in + static_cast<std::size_t>(r) * d.in;
      float* yr = dst.data() + static_cast<std::size_t>(r) * d.out;
      for (int o = 0; o < d.out; ++o) {
        const float* wo = d.w.data() + static_cast<std::size_t>(o) * d.in;
        float acc = d.b[o];
        for (int i = 0; i < d.in; ++i) acc += wo[i] * xr[i];
        yr[o] = relu ? std::max(acc, 0.0f) : acc;
      }
    }
#endif
    in = dst.data();
  }
}

namespace {
// Rows [batch][humans][dim] -> [batch][humans][dim (+ dim)]: each row, then
// (with `append_mean`) the mean of its batch element's rows.
void with_group_mean(const std::vector<float>& x, int batch, int humans, int dim, bool append_mean,
                     std::vector<float>& out) {
  const int width = append_mean ? 2 * dim : dim;
  out.resize(static_cast<std::size_t>(batch) * humans * width);
  std::vector<float> mean(static_cast<std::size_t>(dim));
  for (int b = 0; b < batch; ++b) {
    const float* group = x.data() + static_cast<std::size_t>(b) * humans * dim;
    std::fill(mean.begin(), mean.end(), 0.0f);
    for (int i = 0; i < humans; ++i) {
      for (int k = 0; k < dim; ++k) mean[static_cast<std::size_t>(k)] += group[static_cast<std::size_t>(i) * dim + k];
    }
    for (float& v : mean) v /= static_cast<float>(humans);
    for (int i = 0; i < humans; ++i) {
      float* dst = out.data() + (static_cast<std::size_t>(b) * humans + i) * width;
      const float* row = group + static_cast<std::size_t>(i) * dim;
      std::copy(row, row + dim, dst);
      if (append_mean) std::copy(mean.begin(), mean.end(), dst + dim);
    }
  }
}
}  // namespace

void ValueNetwork::values(const float* rows, int batch, int humans, float* out, AttentionWeights* att) const {
  const int dim = arch_.input_dim();
  const int total = batch * humans;
  std::vector<float> x(rows, rows + static_cast<std::size_t>(total) * dim);
  std::vector<float> scratch;
  if (att != nullptr) {
    att->alpha.clear();
    att->beta.clear();
  }
  switch (arch_.kind) {
    case PolicyKind::kCadrl: {
      std::vector<float> v;
      apply(mlp_, x, total, v, scratch);
      for (int b = 0; b < batch; ++b) {
        out[b] = *std::min_element(v.begin() + b * humans, v.begin() + (b + 1) * humans);
      }
      return;
    }
    case PolicyKind::kLstmRl: {
      const int h = lstm_hidden_;
      std::vector<float> joint(static_cast<std::size_t>(batch) * (kSelfDim + h));
      std::vector<float> hs(h), cs(h), gates(4 * h);
      for (int b = 0; b < batch; ++b) {
        std::fill(hs.begin(), hs.end(), 0.0f);
        std::fill(cs.begin(), cs.end(), 0.0f);
        for (int t = 0; t < humans; ++t) {
          const float* xt = rows + (static_cast<std::size_t>(b) * humans + t) * dim;
          for (int g = 0; g < 4 * h; ++g) {
            float acc = lstm_b_[g];
            const float* wi = lstm_wih_.data() + static_cast<std::size_t>(g) * dim;
            for (int i = 0; i < dim; ++i) acc += wi[i] * xt[i];
            const float* wh = lstm_whh_.data() + static_cast<std::size_t>(g) * h;
            for (int i = 0; i < h; ++i) acc += wh[i] * hs[i];
            gates[g] = acc;
          }
          // torch gate order: input, forget, cell, output.
          for (int i = 0; i < h; ++i) {
            const float ig = 1.0f / (1.0f + std::exp(-gates[i]));
            const float fg = 1.0f / (1.0f + std::exp(-gates[h + i]));
            const float gg = std::tanh(gates[2 * h + i]);
            const float og = 1.0f / (1.0f + std::exp(-gates[3 * h + i]));
            cs[i] = fg * cs[i] + ig * gg;
            hs[i] = og * std::tanh(cs[i]);
          }
        }
        float* j = joint.data() + static_cast<std::size_t>(b) * (kSelfDim + h);
        std::copy(rows + static_cast<std::size_t>(b) * humans * dim,
                  rows + static_cast<std::size_t>(b) * humans * dim + kSelfDim, j);
        std::copy(hs.begin(), hs.end(), j + kSelfDim);
      }
      std::vector<float> v;
      apply(mlp_, joint, batch, v, scratch);
      std::copy(v.begin(), v.end(), out);
      return;
    }
    case PolicyKind::kSarl:
    case PolicyKind::kDsarl: break;
  }
  // SARL / DSARL.
  std::vector<float> e, p;
  apply(mlp1_, x, total, e, scratch);
  apply(mlp2_, e, total, p, scratch);
  const int ed = mlp1_.out_dim();
  const int pd = mlp2_.out_dim();
  // Attention inputs [e_i, mean e] (or e_i alone without the global state),
  // and for DSARL's second pass [p_i, mean p].
  std::vector<float> a_in, alpha, beta;
  with_group_mean(e, batch, humans, ed, arch_.with_global_state, a_in);
  apply(attention_, a_in, total, alpha, scratch);
  if (arch_.kind == PolicyKind::kDsarl) {
    std::vector<float> b_in;
    with_group_mean(p, batch, humans, pd, true, b_in);
    apply(attention2_, b_in, total, beta, scratch);
  }
  const int jd = kSelfDim + pd;
  std::vector<float> joint(static_cast<std::size_t>(batch) * jd);
  std::vector<float> wa(humans), wb(humans);
  for (int b = 0; b < batch; ++b) {
    float* j = joint.data() + static_cast<std::size_t>(b) * jd;
    std::copy(rows + static_cast<std::size_t>(b) * humans * dim,
              rows + static_cast<std::size_t>(b) * humans * dim + kSelfDim, j);
    float* crowd = j + kSelfDim;
    std::fill(crowd, crowd + pd, 0.0f);
    stable_softmax(alpha.data() + static_cast<std::size_t>(b) * humans, humans, wa.data());
    for (int i = 0; i < humans; ++i) {
      const float* pi = p.data() + (static_cast<std::size_t>(b) * humans + i) * pd;
      for (int k = 0; k < pd; ++k) crowd[k] += wa[i] * pi[k];
    }
    if (arch_.kind == PolicyKind::kDsarl) {
      // d = sum softmax(beta) e_i; k = (c + d) / 2 (eq. 11).
      stable_softmax(beta.data() + static_cast<std::size_t>(b) * humans, humans, wb.data());
      std::vector<float> d(pd, 0.0f);
      for (int i = 0; i < humans; ++i) {
        const float* ei = e.data() + (static_cast<std::size_t>(b) * humans + i) * ed;
        for (int k = 0; k < pd; ++k) d[k] += wb[i] * ei[k];
      }
      for (int k = 0; k < pd; ++k) crowd[k] = (crowd[k] + d[k]) / 2.0f;
    }
    if (att != nullptr) {
      att->alpha.insert(att->alpha.end(), wa.begin(), wa.end());
      if (arch_.kind == PolicyKind::kDsarl) att->beta.insert(att->beta.end(), wb.begin(), wb.end());
    }
  }
  std::vector<float> v;
  apply(mlp3_, joint, batch, v, scratch);
  std::copy(v.begin(), v.end(), out);
}

}  // namespace dsarl::model
