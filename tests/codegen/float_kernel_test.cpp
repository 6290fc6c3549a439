// The float32 kernel (`dsarl codegen --precision float`): the generated C++
// against the in-memory float engine, both against the host's float policy,
// the early decisions and bad input, and the report's RAM figure.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "dsarl/codegen/compare.hpp"
#include "dsarl/codegen/float_graph.hpp"
#include "dsarl/codegen/float_kernel.hpp"
#include "dsarl/codegen/recorded_observations.hpp"
#include "dsarl/model/random_init.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/world/world.hpp"
#include "dsarl_invisible_float.hpp"
#include "scene.hpp"

namespace dsarl {
namespace {

namespace gen = dsarl_generated::dsarl_invisible_float;

const model::Model& dsarl_model() {
  static const model::Model m = model::load_model(DSARL_WEIGHTS_DIR "/dsarl_invisible.json");
  return m;
}

std::shared_ptr<const codegen::FloatTables> dsarl_tables() {
  static const std::shared_ptr<const codegen::FloatTables> t = codegen::float_tables(dsarl_model(), gen::kMaxHumans);
  return t;
}

// Everything a board reads from a Decision, bit for bit.
void expect_same(const q::Decision& a, const q::Decision& b, std::size_t i) {
  ASSERT_EQ(a.status, b.status) << "observation " << i;
  ASSERT_EQ(a.action, b.action) << "observation " << i;
  ASSERT_EQ(a.humans_used, b.humans_used) << "observation " << i;
  ASSERT_EQ(a.vx.raw, b.vx.raw) << "observation " << i;
  ASSERT_EQ(a.vy.raw, b.vy.raw) << "observation " << i;
  ASSERT_EQ(a.value_count, b.value_count) << "observation " << i;
  for (int k = 0; k < a.value_count; ++k) ASSERT_EQ(a.values[k], b.values[k]) << "observation " << i << " action " << k;
}

TEST(FloatKernel, GeneratedEqualsTheInMemoryEngine) {
  auto engine = codegen::make_float_engine(dsarl_tables());
  const auto obs = codegen::recorded_observations(DSARL_WEIGHTS_DIR "/dsarl_invisible.json", 300, 11);
  int valued = 0;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    q::Decision g{}, e{};
    gen::decide(obs[i], g);
    engine->decide(obs[i], e);
    expect_same(g, e, i);
    valued += g.status == q::DecisionStatus::kOk;
  }
  EXPECT_GT(valued, 200);  // the recordings mostly need the network
}

// A short `dsarl compare --engines float32` (the README has the 500-case figures).
TEST(FloatKernel, FollowsTheFloatPolicy) {
  std::vector<std::pair<std::string, std::shared_ptr<codegen::DecisionEngine>>> engines = {
      {"float32", codegen::make_float_engine(codegen::float_tables(dsarl_model(), 10))}};
  codegen::CompareOptions opt;
  opt.count = 4;
  const auto r = codegen::compare_engines(dsarl_model(), engines, opt);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_GT(r[0].decisions, 100);
  EXPECT_EQ(r[0].status_mismatch, 0);
  EXPECT_GE(r[0].agreement(), 0.995);
  // Single against double precision features: the network part differs by
  // rounding only (2e-5 seen on 20 cases).
  EXPECT_LE(r[0].max_network_error, 1e-3);
}

TEST(FloatKernel, WorkspaceBytesAreTheReportsFigure) {
  EXPECT_EQ(static_cast<std::int64_t>(gen::workspace_bytes()), codegen::footprint(*dsarl_tables()).workspace_bytes);
}

using test::scene;

TEST(FloatKernel, NoHumansTakesTheActionEndingClosestToTheGoal) {
  q::Decision d{};
  gen::decide(scene(0), d);
  EXPECT_EQ(d.status, q::DecisionStatus::kNoHumans);
  // Goal straight ahead (+y) at full speed: heading 4 of 16 (pi/2), speed 4 of 5.
  EXPECT_EQ(d.action, 4 * 5 + 4);
  EXPECT_EQ(d.vx.raw, 0);
  EXPECT_EQ(d.vy.raw, 65536);
  EXPECT_EQ(d.value_count, 0);
}

TEST(FloatKernel, AtGoalStops) {
  q::Observation o = scene(3);
  o.robot.gx = o.robot.px;
  o.robot.gy = Q16::from_raw(o.robot.py.raw + 100);
  q::Decision d{};
  gen::decide(o, d);
  EXPECT_EQ(d.status, q::DecisionStatus::kAtGoal);
  EXPECT_EQ(d.action, -1);
  EXPECT_EQ(d.vx.raw, 0);
  EXPECT_EQ(d.vy.raw, 0);
}

TEST(FloatKernel, OutOfRangeFieldsAndCountsAreRefusedWithoutMotion) {
  std::vector<q::Observation> bad;
  q::Observation o = scene(3);
  o.robot.px = Q16::from_double(60.0);
  bad.push_back(o);
  o = scene(3);
  o.human_count = -1;
  bad.push_back(o);
  o = scene(3);
  o.human_count = q::kObservationCapacity + 1;
  bad.push_back(o);
  o = scene(3);
  o.humans[2].vx = Q16::from_double(11.0);
  bad.push_back(o);
  o = scene(3);
  o.robot.radius = Q16::from_raw(0);
  bad.push_back(o);
  for (std::size_t i = 0; i < bad.size(); ++i) {
    q::Decision d{};
    d.vx = Q16::from_raw(123);
    gen::decide(bad[i], d);
    EXPECT_EQ(d.status, q::DecisionStatus::kInvalidObservation) << i;
    EXPECT_EQ(d.action, -1) << i;
    EXPECT_EQ(d.vx.raw, 0) << i;
    EXPECT_EQ(d.vy.raw, 0) << i;
    EXPECT_EQ(d.value_count, 0) << i;
  }
}

TEST(FloatKernel, MoreHumansThanTheKernelHoldsUsesTheNearest) {
  // 14 humans, the 4 farthest far away: the kernel values the 10 nearest,
  // exactly as if it had been sent only those (in observation order).
  q::Observation many = scene(10);
  q::Observation nearest = many;
  many.human_count = 14;
  for (int i = 10; i < 14; ++i) {
    many.humans[i] = {Q16::from_double(8.0 + i), Q16::from_double(8.0), Q16(0), Q16(0), Q16::from_double(0.3)};
  }
  std::swap(many.humans[3], many.humans[12]);  // a far one in the middle of the list
  q::Decision a{}, b{};
  gen::decide(many, a);
  gen::decide(nearest, b);
  ASSERT_EQ(a.status, q::DecisionStatus::kOk);
  EXPECT_EQ(a.humans_used, 10);
  // `nearest` in the order `many` keeps them: human 3 moved to slot 12.
  q::Observation ordered = nearest;
  int k = 0;
  for (int i = 0; i < 14; ++i) {
    if (many.humans[i].px.raw < Q16::from_double(8.0).raw) ordered.humans[k++] = many.humans[i];
  }
  ASSERT_EQ(k, 10);
  gen::decide(ordered, b);
  expect_same(a, b, 0);
}

TEST(FloatKernel, UnsupportedArchitecturesAndNonFiniteWeightsAreNamed) {
  const model::Model cadrl =
      model::random_model(model::default_architecture(model::PolicyKind::kCadrl), ActionSpaceSpec{}, sim::WorldConfig{},
                          model::LookaheadMode::kConstantVelocity, 1);
  try {
    codegen::float_tables(cadrl, 5);
    FAIL() << "expected a CodegenError";
  } catch (const codegen::CodegenError& e) {
    EXPECT_NE(std::string(e.what()).find("cadrl"), std::string::npos) << e.what();
  }
  model::Model m = model::random_model(model::default_architecture(model::PolicyKind::kDsarl), ActionSpaceSpec{},
                                       sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity, 2);
  m.tensors.at("attention2.2.weight").data[3] = std::numeric_limits<float>::quiet_NaN();
  try {
    codegen::float_tables(m, 5);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {  // the model's own validation or the codegen's
    EXPECT_NE(std::string(e.what()).find("attention2"), std::string::npos) << e.what();
  }
  const model::Model ok = model::random_model(model::default_architecture(model::PolicyKind::kSarl), ActionSpaceSpec{},
                                              sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity, 3);
  EXPECT_THROW(codegen::float_tables(ok, 0), codegen::CodegenError);
  EXPECT_THROW(codegen::float_tables(ok, q::kObservationCapacity + 1), codegen::CodegenError);
}

// The float engine against the host float policy, decision by decision:
// same action, and every action's value within float rounding of the
// policy's (reward estimate included; these scenes have no threshold case).
void expect_follows_float_policy(const model::Model& m, int observations) {
  auto engine = codegen::make_float_engine(codegen::float_tables(m, 10));
  sim::CrowdWorld world(m.env);
  model::ValuePolicy policy(m, std::make_shared<model::FloatValueFunction>(m));
  policy.set_lookahead(model::LookaheadMode::kConstantVelocity);
  int seen = 0;
  for (std::uint32_t c = 0; seen < observations; ++c) {
    world.reset(sim::Phase::kTest, c);
    for (int t = 0; t < 40 && seen < observations; ++t) {
      const sim::Vec2d v = policy.act(world);
      const std::vector<float>& fv = policy.action_values();
      if (!fv.empty()) {
        ++seen;
        q::Observation o{};
        ASSERT_TRUE(codegen::to_observation(world.robot(), world.observation(), o, nullptr));
        q::Decision d{};
        engine->decide(o, d);
        ASSERT_EQ(d.status, q::DecisionStatus::kOk);
        ASSERT_EQ(d.value_count, m.actions.count());
        EXPECT_EQ(d.action, policy.last_action()) << "case " << c << " step " << t;
        for (int k = 0; k < d.value_count; ++k) {
          EXPECT_NEAR(std::ldexp(d.values[k], -q::kValueFracBits), fv[static_cast<std::size_t>(k)], 1e-4)
              << "case " << c << " step " << t << " action " << k;
        }
      }
      if (world.step(v).done) break;
    }
  }
}

// CrowdNav's plain SARL (no local map, 81 actions with the stop action first),
// as `dsarl import-crowdnav --policy sarl` produces, and SARL without the
// global state in the attention input.
TEST(FloatKernel, PlainSarlWithStopActionAndNoGlobalStateFollowTheFloatPolicy) {
  model::Model m =
      model::random_model(model::default_architecture(model::PolicyKind::kSarl, false), ActionSpaceSpec{5, 16, true},
                          sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity, 11);
  ASSERT_EQ(m.arch.input_dim(), 13);
  expect_follows_float_policy(m, 30);
  model::Architecture no_global = model::default_architecture(model::PolicyKind::kSarl, true);
  no_global.with_global_state = false;
  m = model::random_model(no_global, ActionSpaceSpec{}, sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity,
                          12);
  expect_follows_float_policy(m, 30);
}

// The generated text: float literals that read back as the same floats.
TEST(FloatKernel, GeneratedWeightsReadBackExactly) {
  const auto t = dsarl_tables();
  const f::Policy& p = gen::policy();
  ASSERT_EQ(p.net.mlp3.count, static_cast<int>(t->find("mlp3")->layers.size()));
  for (int l = 0; l < p.net.mlp3.count; ++l) {
    const auto& want = t->find("mlp3")->layers[static_cast<std::size_t>(l)].wt;
    const f::DenseLayer& got = p.net.mlp3.layers[l];
    ASSERT_EQ(static_cast<std::size_t>(got.in) * got.out, want.size());
    EXPECT_EQ(std::memcmp(got.wt, want.data(), want.size() * sizeof(float)), 0) << "mlp3." << l;
  }
  EXPECT_EQ(p.gamma, static_cast<float>(dsarl_model().gamma));
  // Transposed from torch's [out][in]: wt[k][o] = W[o][k].
  const model::Tensor& w0 = dsarl_model().tensors.at("mlp3.0.weight");
  const f::DenseLayer& l0 = p.net.mlp3.layers[0];
  for (int o : {0, 7, l0.out - 1}) {
    for (int k : {0, 5, l0.in - 1}) {
      EXPECT_EQ(l0.wt[k * l0.out + o], w0.data[static_cast<std::size_t>(o) * l0.in + k]) << o << "," << k;
    }
  }
}

}  // namespace
}  // namespace dsarl
