// The libtorch networks (trainer) against the float reference (evaluator):
// the same model gives the same values.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "dsarl/model/random_init.hpp"
#include "dsarl/model/value_net.hpp"
#include "dsarl/trainer/torch_value_net.hpp"
#include "dsarl/world/numpy_random.hpp"

namespace dsarl::trainer {
namespace {

TEST(TorchValueNet, EqualsTheFloatReferenceForEveryPolicy) {
  for (model::PolicyKind k :
       {model::PolicyKind::kCadrl, model::PolicyKind::kLstmRl, model::PolicyKind::kSarl, model::PolicyKind::kDsarl}) {
    const model::Model m = model::random_model(model::default_architecture(k), ActionSpaceSpec{}, sim::WorldConfig{},
                                               model::LookaheadMode::kConstantVelocity, 11);
    TorchValueNet tnet(m);
    model::ValueNetwork fnet(m);
    const int dim = m.arch.input_dim(), batch = 7, humans = 5;
    sim::NumpyRandomState rng(4);
    std::vector<float> rows(static_cast<std::size_t>(batch * humans * dim));
    for (float& v : rows) v = static_cast<float>(rng.uniform(-2, 2));
    std::vector<float> ref(batch);
    fnet.values(rows.data(), batch, humans, ref.data());
    const torch::Tensor x = torch::from_blob(rows.data(), {batch, humans, dim}, torch::kFloat32).clone();
    const torch::Tensor y = tnet.forward(x).detach();
    ASSERT_EQ(y.size(0), batch);
    for (int b = 0; b < batch; ++b)
      EXPECT_NEAR(y[b].item<float>(), ref[static_cast<std::size_t>(b)], 1e-5) << model::to_string(k);
  }
}

}  // namespace
}  // namespace dsarl::trainer
