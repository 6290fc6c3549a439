#include "dsarl/model/random_init.hpp"

#include <cmath>
#include <random>

namespace dsarl::model {

Model random_model(const Architecture& arch, const ActionSpaceSpec& actions, const sim::WorldConfig& env,
                   LookaheadMode lookahead, std::uint64_t seed) {
  Model m;
  m.arch = arch;
  m.actions = actions;
  m.env = env;
  m.lookahead = lookahead;
  m.provenance.source = "random-init";
  m.provenance.seed = seed;
  std::mt19937_64 gen(seed);
  const auto expected = expected_tensors(arch);
  for (const auto& [name, shape] : expected) {  // std::map: name order, so deterministic
    Tensor t;
    t.shape = shape;
    // Linear: fan_in = weight's second dim (bias shares its layer's). LSTM: 1/sqrt(hidden).
    double bound = 0.0;
    if (name.rfind("lstm.", 0) == 0) {
      bound = 1.0 / std::sqrt(static_cast<double>(arch.lstm_hidden));
    } else {
      const std::string layer = name.substr(0, name.rfind('.'));
      const auto& w = expected.at(layer + ".weight");
      bound = 1.0 / std::sqrt(static_cast<double>(w[1]));
    }
    std::uniform_real_distribution<double> u(-bound, bound);
    t.data.resize(t.numel());
    for (float& v : t.data) v = static_cast<float>(u(gen));
    m.tensors[name] = std::move(t);
  }
  validate(m);
  return m;
}

}  // namespace dsarl::model
