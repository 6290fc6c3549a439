// Freshly initialised models, deterministic from a seed, with PyTorch's
// default initialisation (nn.Linear and nn.LSTM: uniform in +-1/sqrt(fan)).
#pragma once

#include <cstdint>

#include "dsarl/model/model.hpp"

namespace dsarl::model {

Model random_model(const Architecture& arch, const ActionSpaceSpec& actions, const sim::WorldConfig& env,
                   LookaheadMode lookahead, std::uint64_t seed);

}  // namespace dsarl::model
