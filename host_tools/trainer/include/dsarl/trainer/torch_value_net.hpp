// The value networks in libtorch, for training: the same named tensors as
// the weights file (CrowdNav's state_dict names) and the same forward pass as
// the float reference (model/value_net.cpp), batched as [batch, humans, dim].
#pragma once

#include <map>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "dsarl/model/model.hpp"

namespace dsarl::trainer {

class TorchValueNet {
 public:
  explicit TorchValueNet(const model::Model& m);  // copies m's tensors

  torch::Tensor forward(const torch::Tensor& x) const;  // [B, N, D] -> [B]
  std::vector<torch::Tensor> parameters() const;
  std::map<std::string, torch::Tensor>& named_parameters() { return params_; }
  const std::map<std::string, torch::Tensor>& named_parameters() const { return params_; }

  void load_from(const model::Model& m);       // m's tensors -> parameters
  void store_into(model::Model& m) const;      // parameters -> m's tensors
  void copy_from(const TorchValueNet& other);  // target-network update

 private:
  torch::Tensor mlp(const torch::Tensor& x, const std::string& prefix, std::size_t count, bool last_relu) const;

  model::Architecture arch_;
  std::map<std::string, torch::Tensor> params_;
};

}  // namespace dsarl::trainer
