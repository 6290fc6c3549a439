// The float reference of every value network (CADRL, LSTM-RL, SARL, DSARL):
// plain C++, with Eigen for the matrix products when it is available. It is
// the evaluator's engine and the oracle the libtorch trainer and the
// fixed-point kernels are tested against.
#pragma once

#include <vector>

#include "dsarl/model/model.hpp"

namespace dsarl::model {

// Attention weights of the last evaluated batch element, per human.
struct AttentionWeights {
  std::vector<float> alpha;  // SARL and DSARL: softmax of psi_alpha scores (weights on h_i / p_i)
  std::vector<float> beta;   // DSARL: softmax of psi_beta scores (weights on e_i)
};

class ValueNetwork {
 public:
  explicit ValueNetwork(const Model& model);  // the model must be valid

  const Architecture& architecture() const { return arch_; }
  int input_dim() const { return arch_.input_dim(); }

  // V for `batch` joint states of `humans` humans each, rows laid out
  // [batch][humans][input_dim] (row 0's first 6 values are the self state).
  // CADRL's value is the minimum over the humans of its per-pair value.
  // humans >= 1. `attention`, when given, receives weights per batch element
  // (attention->alpha[b * humans + i]).
  void values(const float* rows, int batch, int humans, float* out, AttentionWeights* attention = nullptr) const;

 private:
  struct Dense {
    int in = 0, out = 0;
    std::vector<float> w;  // out x in, row-major (torch's nn.Linear layout)
    std::vector<float> b;
  };
  struct Mlp {
    std::vector<Dense> layers;
    bool last_relu = false;
    int out_dim() const { return layers.back().out; }
  };
  static Mlp load_mlp(const Model& m, const std::string& prefix, std::size_t count, bool last_relu);
  // x: rows x in -> y: rows x out (y resized).
  static void apply(const Mlp& mlp, const std::vector<float>& x, int rows, std::vector<float>& y,
                    std::vector<float>& scratch);

  Architecture arch_;
  Mlp mlp_;  // CADRL value_network, LSTM-RL mlp
  Mlp mlp1_, mlp2_, attention_, attention2_, mlp3_;
  std::vector<float> lstm_wih_, lstm_whh_, lstm_b_;  // biases summed
  int lstm_hidden_ = 0;
};

// Softmax without overflow: subtracts the maximum first.
void stable_softmax(const float* scores, int n, float* out);

}  // namespace dsarl::model
