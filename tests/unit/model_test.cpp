// Weights files and the float reference networks.
#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dsarl/model/joint_state.hpp"
#include "dsarl/model/model.hpp"
#include "dsarl/model/random_init.hpp"
#include "dsarl/model/value_net.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/world/numpy_random.hpp"

namespace dsarl::model {
namespace {

Model make(PolicyKind k, std::uint64_t seed = 3) {
  return random_model(default_architecture(k), ActionSpaceSpec{}, sim::WorldConfig{}, LookaheadMode::kConstantVelocity,
                      seed);
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dsarl_model_test_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

std::string load_error(const std::string& text) {
  const std::string p = temp_path("bad.json");
  std::ofstream(p) << text;
  try {
    load_model(p);
  } catch (const ModelError& e) {
    return e.what();
  }
  return "";
}

TEST(Model, DsarlShapesFollowTheIssueDecision) {
  const auto t = expected_tensors(default_architecture(PolicyKind::kDsarl));
  EXPECT_EQ(t.at("mlp1.0.weight"), (std::vector<int>{150, 61}));
  EXPECT_EQ(t.at("mlp2.2.weight"), (std::vector<int>{100, 100}));        // mlp2 ends in 100
  EXPECT_EQ(t.at("attention2.0.weight"), (std::vector<int>{100, 200}));  // psi_beta on [p_i, mean p]
  EXPECT_EQ(t.at("mlp3.0.weight"), (std::vector<int>{150, 106}));        // [s (6), k (100)]
  const auto s = expected_tensors(default_architecture(PolicyKind::kSarl));
  EXPECT_EQ(s.at("mlp3.0.weight"), (std::vector<int>{150, 56}));
  EXPECT_EQ(s.at("attention.0.weight"), (std::vector<int>{100, 200}));
  const auto l = expected_tensors(default_architecture(PolicyKind::kLstmRl));
  EXPECT_EQ(l.at("lstm.weight_ih_l0"), (std::vector<int>{200, 13}));
  EXPECT_EQ(l.at("mlp.0.weight"), (std::vector<int>{150, 56}));
  EXPECT_EQ(expected_tensors(default_architecture(PolicyKind::kCadrl)).at("value_network.0.weight"),
            (std::vector<int>{150, 13}));
}

TEST(Model, SaveLoadRoundTripsEveryFloatExactly) {
  for (PolicyKind k : {PolicyKind::kCadrl, PolicyKind::kLstmRl, PolicyKind::kSarl, PolicyKind::kDsarl}) {
    const Model m = make(k);
    const std::string p = temp_path("roundtrip.json");
    save_model(p, m);
    const Model r = load_model(p);
    EXPECT_EQ(r.arch.kind, k);
    EXPECT_EQ(r.actions.count(), 80);
    ASSERT_EQ(r.tensors.size(), m.tensors.size());
    for (const auto& [name, t] : m.tensors) EXPECT_EQ(r.tensors.at(name).data, t.data) << name;
  }
}

TEST(Model, BadFilesGiveOneLineErrorsNamingTheField) {
  const Model m = make(PolicyKind::kDsarl);
  const std::string good = to_json(m).dump();
  // Truncated.
  std::string e = load_error(good.substr(0, good.size() / 2));
  EXPECT_NE(e.find("not valid JSON"), std::string::npos) << e;
  // Wrong version.
  nlohmann::json j = to_json(m);
  j["version"] = 99;
  e = load_error(j.dump());
  EXPECT_NE(e.find("version: 99 is not supported"), std::string::npos) << e;
  // Wrong shape.
  j = to_json(m);
  j["tensors"]["mlp2.2.weight"]["shape"] = {50, 100};
  e = load_error(j.dump());
  EXPECT_NE(e.find("tensors.mlp2.2.weight: shape [50, 100], expected [100, 100]"), std::string::npos) << e;
  // Data that does not fill its shape.
  j = to_json(m);
  j["tensors"]["mlp3.6.bias"]["data"] = nlohmann::json::array();
  e = load_error(j.dump());
  EXPECT_NE(e.find("tensors.mlp3.6.bias: holds 0 values"), std::string::npos) << e;
  // Missing tensor.
  j = to_json(m);
  j["tensors"].erase("attention2.4.bias");
  e = load_error(j.dump());
  EXPECT_NE(e.find("tensors.attention2.4.bias: missing"), std::string::npos) << e;
  // Unknown architecture.
  j = to_json(m);
  j["architecture"]["policy"] = "transformer";
  e = load_error(j.dump());
  EXPECT_NE(e.find("architecture.policy: unknown policy 'transformer'"), std::string::npos) << e;
  // Bad env.
  j = to_json(m);
  j["env"]["time_step"] = -1;
  e = load_error(j.dump());
  EXPECT_NE(e.find("env.time_step"), std::string::npos) << e;
  // Action count that does not match the samples.
  j = to_json(m);
  j["action_space"]["count"] = 81;
  e = load_error(j.dump());
  EXPECT_NE(e.find("action_space.count: must be 80"), std::string::npos) << e;
  for (const std::string& msg : {e}) EXPECT_EQ(msg.find('\n'), std::string::npos);
}

std::string parse_error(const nlohmann::json& j) {
  try {
    parse_model(j.dump(), "bytes");
  } catch (const ModelError& e) {
    return e.what();
  }
  return "";
}

// Inputs the loader once turned into undefined behaviour (found reading it
// for the libFuzzer target): now each is a ModelError naming the field.
TEST(Model, ParseModelRejectsWhatWasUndefinedBehaviour) {
  const nlohmann::json good = to_json(make(PolicyKind::kDsarl));
  nlohmann::json j = good;
  j["architecture"]["local_map"]["cell_num"] = 1000000;  // cell_num^2 * channels overflowed int in input_dim()
  EXPECT_NE(parse_error(j).find("bytes: architecture.local_map.cell_num: must be in [1, 16]"), std::string::npos);
  j = good;
  j["provenance"]["seed"] = 1e300;  // a double to uint64_t out of range
  EXPECT_NE(parse_error(j).find("bytes: provenance.seed: must be a non-negative integer"), std::string::npos);
  j = good;
  j["tensors"]["mlp3.6.bias"]["data"] = {1e300};  // a double to float out of range
  EXPECT_NE(parse_error(j).find("tensors.mlp3.6.bias.data: values must be finite"), std::string::npos)
      << parse_error(j);
  EXPECT_NE(parse_error(nlohmann::json::array()).find("bytes: weights file: must be a JSON object"), std::string::npos);
  // A number beyond double: nlohmann throws out_of_range, not parse_error (the fuzzer's first finding).
  std::string text = good.dump();
  text.replace(text.find("\"gamma\":0.9"), 11, "\"gamma\":1e400");
  try {
    parse_model(text, "bytes");
    ADD_FAILURE() << "1e400 loaded";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("bytes: not valid JSON ([json.exception.out_of_range.406]"), std::string::npos)
        << e.what();
  }
}

// The libFuzzer target's seeds (tests/fuzz/corpus/weights): the valid ones
// load through the same parser as load_model, so the fuzzer starts deep.
TEST(Model, FuzzSeedCorpusLoads) {
  for (const char* name : {"cadrl", "lstm_rl", "sarl", "dsarl"}) {
    const std::string path = std::string(DSARL_TEST_DATA_DIR "/../fuzz/corpus/weights/") + name + ".json";
    EXPECT_EQ(to_string(load_model(path).arch.kind), std::string(name)) << path;
  }
  EXPECT_THROW(load_model(DSARL_TEST_DATA_DIR "/../fuzz/corpus/weights/bad_shape.json"), ModelError);
}

TEST(ValueNetwork, AttentionWeightsAreADistribution) {
  const Model m = make(PolicyKind::kDsarl);
  ValueNetwork net(m);
  sim::NumpyRandomState rng(5);
  std::vector<float> rows(5 * 61);
  for (float& v : rows) v = static_cast<float>(rng.uniform(-2, 2));
  float v = 0;
  AttentionWeights att;
  net.values(rows.data(), 1, 5, &v, &att);
  ASSERT_EQ(att.alpha.size(), 5u);
  ASSERT_EQ(att.beta.size(), 5u);
  float sa = 0, sb = 0;
  for (int i = 0; i < 5; ++i) {
    sa += att.alpha[static_cast<std::size_t>(i)];
    sb += att.beta[static_cast<std::size_t>(i)];
  }
  EXPECT_NEAR(sa, 1.0f, 1e-6);
  EXPECT_NEAR(sb, 1.0f, 1e-6);
  EXPECT_TRUE(std::isfinite(v));
}

TEST(ValueNetwork, BatchEqualsOneByOneAndHumanOrderDoesNotMatterForAttention) {
  for (PolicyKind k : {PolicyKind::kSarl, PolicyKind::kDsarl, PolicyKind::kCadrl}) {
    const Model m = make(k);
    ValueNetwork net(m);
    const int dim = m.arch.input_dim();
    sim::NumpyRandomState rng(9);
    std::vector<float> rows(static_cast<std::size_t>(3 * 4 * dim));
    for (float& x : rows) x = static_cast<float>(rng.uniform(-1, 1));
    float batch[3];
    net.values(rows.data(), 3, 4, batch);
    for (int b = 0; b < 3; ++b) {
      float one = 0;
      net.values(rows.data() + b * 4 * dim, 1, 4, &one);
      EXPECT_NEAR(one, batch[b], 1e-5) << to_string(k);
      // Swap humans 1 and 2 (row 0 keeps the self state in front).
      std::vector<float> sw(rows.begin() + b * 4 * dim, rows.begin() + (b + 1) * 4 * dim);
      std::swap_ranges(sw.begin() + dim, sw.begin() + 2 * dim, sw.begin() + 2 * dim);
      float swapped = 0;
      net.values(sw.data(), 1, 4, &swapped);
      EXPECT_NEAR(swapped, batch[b], 1e-5) << to_string(k);
    }
  }
}

TEST(ValueNetwork, StableSoftmaxSurvivesHugeScores) {
  const float s[3] = {1000.0f, 999.0f, -1e30f};
  float w[3];
  stable_softmax(s, 3, w);
  EXPECT_NEAR(w[0], 1.0f / (1.0f + std::exp(-1.0f)), 1e-6);
  EXPECT_NEAR(w[2], 0.0f, 1e-12);
  EXPECT_TRUE(std::isfinite(w[1]));
}

// A value function that is zero everywhere: then value(a) = R(a).
class ZeroValue final : public BatchValueFunction {
 public:
  void values(const float*, int batch, int, float* out) override { std::fill(out, out + batch, 0.0f); }
};

TEST(ValuePolicy, FirstMaximumWinsTies) {
  // All rewards 0 (humans far), all values 0: every action ties, index 0 wins.
  Model m = make(PolicyKind::kSarl);
  ValuePolicy policy(m, std::make_shared<ZeroValue>());
  sim::CrowdWorld world(sim::WorldConfig{});
  world.reset(sim::Phase::kTest, 0);
  policy.act(world);
  EXPECT_EQ(policy.last_action(), 0);
  ASSERT_EQ(policy.action_values().size(), 80u);
  for (float v : policy.action_values()) EXPECT_EQ(v, 0.0f);
}

TEST(ValuePolicy, LookaheadRewardIsTheWorldsStepReward) {
  // One definition: with a zero value function the action values are the
  // constant-velocity reward estimates, which must equal what the world's
  // step() pays for that action (the humans' next move does not change the
  // swept-segment rule, which uses their current velocity).
  Model m = make(PolicyKind::kDsarl);
  ValuePolicy policy(m, std::make_shared<ZeroValue>());
  sim::CrowdWorld world(sim::WorldConfig{});
  std::vector<ActionVelocity> table(80);
  build_action_table(m.actions, 1.0, table.data());
  int compared = 0, nonzero = 0;
  for (unsigned c = 0; c < 40; ++c) {
    world.reset(sim::Phase::kTest, c);
    for (int t = 0; t < 30; ++t) {
      policy.act(world);
      const std::vector<float> values = policy.action_values();
      if (values.empty()) break;
      for (int a = 0; a < 80; a += 7) {
        const sim::StepResult r =
            world.peek({table[static_cast<std::size_t>(a)].vx, table[static_cast<std::size_t>(a)].vy}, nullptr);
        EXPECT_FLOAT_EQ(values[static_cast<std::size_t>(a)], static_cast<float>(r.reward))
            << "case " << c << " t " << t << " a " << a;
        ++compared;
        nonzero += r.reward != 0.0;
      }
      if (world.step({0.0, 0.5}).done) break;
    }
  }
  EXPECT_GT(compared, 1000);
  EXPECT_GT(nonzero, 50);  // the comparison covered danger and collision rewards too
}

TEST(ValuePolicy, RandomModelRunsAnEpisodeInBothLookaheadModes) {
  Model m = make(PolicyKind::kDsarl);
  for (LookaheadMode mode : {LookaheadMode::kConstantVelocity, LookaheadMode::kOracle}) {
    ValuePolicy policy(m, std::make_shared<FloatValueFunction>(m));
    policy.set_lookahead(mode);
    sim::CrowdWorld world(sim::WorldConfig{});
    const sim::EpisodeRecord r = sim::run_episode(world, policy, sim::Phase::kTest, 1);
    EXPECT_GT(r.steps, 0);
  }
}

TEST(JointState, LstmRowsPutTheClosestHumanLast) {
  const Architecture arch = default_architecture(PolicyKind::kLstmRl);
  sim::FullState robot;
  robot.py = -4;
  robot.gy = 4;
  robot.radius = 0.3;
  robot.v_pref = 1;
  std::vector<sim::ObservableState> humans = {{0, -3, 0, 0, 0.3}, {0, 2, 0, 0, 0.3}, {0, 0, 0, 0, 0.3}};
  std::vector<float> rows(3 * 13);
  build_joint_rows(arch, robot, humans, {}, rows.data());
  EXPECT_NEAR(rows[0 * 13 + 11], 6.0f, 1e-6);  // da of the farthest first
  EXPECT_NEAR(rows[1 * 13 + 11], 4.0f, 1e-6);
  EXPECT_NEAR(rows[2 * 13 + 11], 1.0f, 1e-6);
}

}  // namespace
}  // namespace dsarl::model
