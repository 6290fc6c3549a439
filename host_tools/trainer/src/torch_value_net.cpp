#include "dsarl/trainer/torch_value_net.hpp"

namespace dsarl::trainer {

using model::PolicyKind;

TorchValueNet::TorchValueNet(const model::Model& m) : arch_(m.arch) {
  for (const auto& [name, shape] : model::expected_tensors(arch_)) {
    std::vector<int64_t> s(shape.begin(), shape.end());
    params_[name] = torch::zeros(s, torch::kFloat32).set_requires_grad(true);
  }
  load_from(m);
}

void TorchValueNet::load_from(const model::Model& m) {
  torch::NoGradGuard no_grad;
  for (auto& [name, p] : params_) {
    const model::Tensor& t = m.tensors.at(name);
    p.copy_(torch::from_blob(const_cast<float*>(t.data.data()), p.sizes(), torch::kFloat32));
  }
}

void TorchValueNet::store_into(model::Model& m) const {
  for (const auto& [name, p] : params_) {
    model::Tensor& t = m.tensors[name];
    t.shape.assign(p.sizes().begin(), p.sizes().end());
    const torch::Tensor c = p.detach().contiguous();
    t.data.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  }
}

void TorchValueNet::copy_from(const TorchValueNet& other) {
  torch::NoGradGuard no_grad;
  for (auto& [name, p] : params_) p.copy_(other.params_.at(name));
}

std::vector<torch::Tensor> TorchValueNet::parameters() const {
  std::vector<torch::Tensor> out;
  for (const auto& kv : params_) out.push_back(kv.second);
  return out;
}

torch::Tensor TorchValueNet::mlp(const torch::Tensor& x, const std::string& prefix, std::size_t count,
                                 bool last_relu) const {
  torch::Tensor h = x;
  for (std::size_t k = 0; k < count; ++k) {
    const std::string base = prefix + "." + std::to_string(2 * k);
    h = torch::nn::functional::linear(h, params_.at(base + ".weight"), params_.at(base + ".bias"));
    if (k + 1 < count || last_relu) h = torch::relu(h);
  }
  return h;
}

torch::Tensor TorchValueNet::forward(const torch::Tensor& x) const {
  using torch::indexing::Slice;
  const int64_t self_dim = kSelfDim;
  switch (arch_.kind) {
    case PolicyKind::kCadrl: return std::get<0>(mlp(x, "value_network", arch_.mlp.size(), false).squeeze(2).min(1));
    case PolicyKind::kLstmRl: {
      const int64_t b = x.size(0), h = arch_.lstm_hidden;
      torch::Tensor hs = torch::zeros({b, h}), cs = torch::zeros({b, h});
      const auto& wih = params_.at("lstm.weight_ih_l0");
      const auto& whh = params_.at("lstm.weight_hh_l0");
      const auto& bih = params_.at("lstm.bias_ih_l0");
      const auto& bhh = params_.at("lstm.bias_hh_l0");
      for (int64_t t = 0; t < x.size(1); ++t) {
        const torch::Tensor g =
            torch::nn::functional::linear(x.select(1, t), wih, bih) + torch::nn::functional::linear(hs, whh, bhh);
        const auto gates = g.chunk(4, 1);  // input, forget, cell, output
        cs = torch::sigmoid(gates[1]) * cs + torch::sigmoid(gates[0]) * torch::tanh(gates[2]);
        hs = torch::sigmoid(gates[3]) * torch::tanh(cs);
      }
      const torch::Tensor joint = torch::cat({x.index({Slice(), 0, Slice(0, self_dim)}), hs}, 1);
      return mlp(joint, "mlp", arch_.mlp.size(), false).squeeze(1);
    }
    case PolicyKind::kSarl:
    case PolicyKind::kDsarl: break;
  }
  const torch::Tensor e = mlp(x, "mlp1", arch_.mlp1.size(), true);   // [B, N, E]
  const torch::Tensor p = mlp(e, "mlp2", arch_.mlp2.size(), false);  // [B, N, P]
  torch::Tensor a_in = e;
  if (arch_.with_global_state) a_in = torch::cat({e, e.mean(1, true).expand_as(e)}, 2);
  const torch::Tensor alpha = mlp(a_in, "attention", arch_.attention.size(), false).squeeze(2);  // [B, N]
  torch::Tensor crowd = (torch::softmax(alpha, 1).unsqueeze(2) * p).sum(1);                      // c
  if (arch_.kind == PolicyKind::kDsarl) {
    const torch::Tensor b_in = torch::cat({p, p.mean(1, true).expand_as(p)}, 2);
    const torch::Tensor beta = mlp(b_in, "attention2", arch_.attention2.size(), false).squeeze(2);
    const torch::Tensor d = (torch::softmax(beta, 1).unsqueeze(2) * e).sum(1);
    crowd = (crowd + d) / 2.0;
  }
  const torch::Tensor joint = torch::cat({x.index({Slice(), 0, Slice(0, self_dim)}), crowd}, 1);
  return mlp(joint, "mlp3", arch_.mlp3.size(), false).squeeze(1);
}

}  // namespace dsarl::trainer
