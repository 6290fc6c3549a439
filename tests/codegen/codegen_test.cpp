// The codegen and the fixed-point engines: generated kernels bit-exact with
// the runtime's reference engine, the in-memory quantization equal to the
// generated tables, agreement with the float policy, defined results for
// bad observations, and clear errors for models the codegen cannot convert.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "dsarl/codegen/compare.hpp"
#include "dsarl/codegen/emit.hpp"
#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/codegen/float_graph.hpp"
#include "dsarl/codegen/int16_choice.hpp"
#include "dsarl/codegen/quantize.hpp"
#include "dsarl/codegen/recorded_observations.hpp"
#include "dsarl/model/random_init.hpp"
#include "dsarl/model/value_net.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/runtime/nn/qnet_hoisted.hpp"
#include "dsarl/runtime/nn/qnet_reference.hpp"
#include "dsarl/world/episode.hpp"
#include "dsarl_invisible_q16.hpp"
#include "dsarl_invisible_q8w16.hpp"
#include "sarl_invisible_q16.hpp"
#include "scene.hpp"

namespace {

using namespace dsarl;
using codegen::recorded_observations;
namespace gen_dsarl = dsarl_generated::dsarl_invisible_q16;
namespace gen_dsarl8 = dsarl_generated::dsarl_invisible_q8w16;
namespace gen_sarl = dsarl_generated::sarl_invisible_q16;

bool same_decision(const q::Decision& a, const q::Decision& b, std::string& why) {
  if (a.status != b.status || a.action != b.action || a.humans_used != b.humans_used || a.vx.raw != b.vx.raw ||
      a.vy.raw != b.vy.raw || a.value_count != b.value_count) {
    why = "status/action/velocity differ: action " + std::to_string(a.action) + " vs " + std::to_string(b.action);
    return false;
  }
  for (int k = 0; k < a.value_count; ++k) {
    if (a.values[k] != b.values[k]) {
      why = "value of action " + std::to_string(k) + ": " + std::to_string(a.values[k]) + " vs " +
            std::to_string(b.values[k]);
      return false;
    }
  }
  return true;
}

template <class Decide>
void expect_bit_exact(Decide decide, const q::Policy& policy, const std::vector<q::Observation>& obs) {
  static q::ReferenceWorkspace<16> ws;
  int ok_decisions = 0;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    q::Decision g{}, r{};
    decide(obs[i], g);
    q::decide_reference(policy, obs[i], r, ws);
    std::string why;
    ASSERT_TRUE(same_decision(g, r, why)) << "observation " << i << ": " << why;
    ok_decisions += g.status == q::DecisionStatus::kOk;
  }
  // The test must exercise the network, not only the early exits.
  EXPECT_GT(ok_decisions, static_cast<int>(obs.size() * 2 / 3));
}

// 10,000 recorded observations in four shards (ctest runs them in parallel).
// Under AddressSanitizer (the CI suite) a quarter of them: the reference
// engine is ~10x slower there; the release build runs all 10,000.
#if defined(__SANITIZE_ADDRESS__)
constexpr std::size_t kObservationsPerShard = 625;
constexpr std::size_t kSmallSet = 300;
#else
constexpr std::size_t kObservationsPerShard = 2500;
constexpr std::size_t kSmallSet = 1000;
#endif
class GeneratedDsarlQ16 : public ::testing::TestWithParam<int> {};
TEST_P(GeneratedDsarlQ16, BitExactWithTheReferenceEngine) {
  const auto obs = recorded_observations(DSARL_WEIGHTS_DIR "/dsarl_invisible.json", kObservationsPerShard,
                                         static_cast<std::uint32_t>(GetParam()) * 60);
  ASSERT_EQ(obs.size(), kObservationsPerShard);
  expect_bit_exact([](const q::Observation& o, q::Decision& d) { gen_dsarl::decide(o, d); }, gen_dsarl::policy(), obs);
}
INSTANTIATE_TEST_SUITE_P(Shards, GeneratedDsarlQ16, ::testing::Values(0, 1, 2, 3));

TEST(GeneratedDsarlQ8w16, BitExactWithTheReferenceEngine) {
  const auto obs = recorded_observations(DSARL_WEIGHTS_DIR "/dsarl_invisible.json", kSmallSet, 300);
  expect_bit_exact([](const q::Observation& o, q::Decision& d) { gen_dsarl8::decide(o, d); }, gen_dsarl8::policy(),
                   obs);
}

TEST(GeneratedSarlQ16, BitExactWithTheReferenceEngine) {
  const auto obs = recorded_observations(DSARL_WEIGHTS_DIR "/sarl_invisible.json", kSmallSet, 400);
  expect_bit_exact([](const q::Observation& o, q::Decision& d) { gen_sarl::decide(o, d); }, gen_sarl::policy(), obs);
}

// What `dsarl eval --engine q16` runs: the same calibration in memory gives
// the generated file's tables, so the same decisions.
TEST(InMemoryEngine, EqualsTheGeneratedKernel) {
  const model::Model m = model::load_model(DSARL_WEIGHTS_DIR "/dsarl_invisible.json");
  codegen::CalibrationOptions co;
  co.episodes = DSARL_GENERATED_CALIBRATION_EPISODES;
  auto tables = codegen::quantize_in_memory(m, codegen::Precision::kQ16, co, gen_dsarl::kMaxHumans);
  auto engine = codegen::make_engine(tables, codegen::EngineKind::kHoisted);
  const auto obs = recorded_observations(DSARL_WEIGHTS_DIR "/dsarl_invisible.json", 150, 7);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    q::Decision g{}, e{};
    gen_dsarl::decide(obs[i], g);
    engine->decide(obs[i], e);
    std::string why;
    ASSERT_TRUE(same_decision(g, e, why)) << "observation " << i << ": " << why;
  }
}

// `--int16-layers`: a q8w16 engine keeps the named MLPs and layers in int16
// (a mix the generated code runs with WeightTypes::kAny) and stays bit-exact
// with the reference engine; a name the model lacks is refused, listing its
// layers.
TEST(InMemoryEngine, Q8w16KeepsTheNamedLayersInInt16) {
  const model::Model m = model::load_model(DSARL_WEIGHTS_DIR "/dsarl_invisible.json");
  codegen::CalibrationOptions co;
  co.episodes = 1;
  co.int16_layers = {"mlp2", "mlp3.0"};
  co.choose_int16_layers = false;
  std::shared_ptr<const codegen::QuantizedPolicy> tables =
      codegen::quantize_in_memory(m, codegen::Precision::kQ8W16, co, 10);
  int wide = 0, narrow = 0;
  for (const codegen::LayerReport& r : tables->report) {
    const bool keep = r.name == "mlp2.0" || r.name == "mlp2.2" || r.name == "mlp3.0";
    EXPECT_EQ(r.weight_type, keep ? "int16" : "int8") << r.name;
    (keep ? wide : narrow) += 1;
  }
  EXPECT_EQ(wide, 3);
  EXPECT_GT(narrow, 8);
  auto engine = codegen::make_engine(tables, codegen::EngineKind::kHoisted);
  const auto obs = recorded_observations(DSARL_WEIGHTS_DIR "/dsarl_invisible.json", kSmallSet / 4, 500);
  expect_bit_exact([&](const q::Observation& o, q::Decision& d) { engine->decide(o, d); }, tables->policy, obs);

  try {  // mlp3.1 is a ReLU: no weights (quantize() runs the same check after calibrating)
    codegen::check_int16_layers(m, {"mlp2", "mlp3.1"});
    FAIL() << "expected a CodegenError";
  } catch (const codegen::CodegenError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'mlp3.1'"), std::string::npos) << what;
    EXPECT_NE(what.find("mlp3.0, mlp3.2"), std::string::npos) << what;
  }
}

// q8w16's default: the int16 MLPs chosen greedily on the calibration
// decisions. Every build with fewer int16 MLPs than the choice fell short of
// the target, the choice reached it (or holds every MLP), the tables keep
// exactly the chosen MLPs in int16, and the recorded agreement is what
// `dsarl compare` measures for those tables on the same cases.
TEST(InMemoryEngine, Q8w16ChoosesItsInt16LayersOnTheCalibrationDecisions) {
  const model::Model m = model::load_model(DSARL_WEIGHTS_DIR "/dsarl_invisible.json");
  codegen::CalibrationOptions co;
  co.episodes = 2;
  co.int16_target = 0.97;
  std::vector<std::string> progress;
  auto tables = codegen::quantize_in_memory(
      m, codegen::Precision::kQ8W16, co, 10, {},
      [&](const codegen::Int16Trial& t) { progress.push_back(std::to_string(t.int16_layers.size())); });
  const codegen::Calibration& c = tables->calibration;
  ASSERT_FALSE(c.int16_trials.empty());
  EXPECT_EQ(progress.size(), c.int16_trials.size());
  const std::vector<std::string>& chosen = c.options.int16_layers;
  const std::vector<std::string> mlps = codegen::weight_mlps(m);
  EXPECT_EQ(mlps, (std::vector<std::string>{"mlp1", "mlp2", "attention", "attention2", "mlp3"}));
  const codegen::Int16Trial* pick = nullptr;
  for (const codegen::Int16Trial& t : c.int16_trials) {
    EXPECT_GT(t.decisions, 50);
    if (t.int16_layers == chosen) pick = &t;
    if (t.int16_layers.size() < chosen.size()) {
      EXPECT_LT(t.agreement, co.int16_target);
    }
  }
  ASSERT_NE(pick, nullptr);
  EXPECT_TRUE(pick->agreement >= co.int16_target || chosen.size() == mlps.size());
  EXPECT_FALSE(chosen.empty());  // all-int8 agrees on about 0.86 of decisions
  for (const codegen::LayerReport& r : tables->report) {
    const std::string mlp = r.name.substr(0, r.name.find('.'));
    const bool kept = std::find(chosen.begin(), chosen.end(), mlp) != chosen.end();
    EXPECT_EQ(r.weight_type, kept ? "int16" : "int8") << r.name;
  }
  std::vector<std::pair<std::string, std::shared_ptr<codegen::DecisionEngine>>> engines = {
      {"q8w16", codegen::make_engine(tables, codegen::EngineKind::kHoisted)}};
  codegen::CompareOptions opt;
  opt.phase = co.phase;
  opt.first = co.first_case;
  opt.count = co.episodes;
  const auto r = codegen::compare_engines(m, engines, opt);
  EXPECT_EQ(r[0].decisions, pick->decisions);
  EXPECT_DOUBLE_EQ(r[0].agreement(), pick->agreement);

  // Given layers are taken as given; both at once, or a target outside [0, 1], are refused.
  codegen::CalibrationOptions both = co;
  both.int16_layers = {"mlp2"};
  EXPECT_THROW(codegen::quantize_in_memory(m, codegen::Precision::kQ8W16, both, 10), codegen::CodegenError);
  codegen::CalibrationOptions bad = co;
  bad.int16_target = 1.5;
  EXPECT_THROW(codegen::quantize_in_memory(m, codegen::Precision::kQ8W16, bad, 10), codegen::CodegenError);
}

TEST(InMemoryEngine, FollowsTheFloatPolicy) {
  // A short version of `dsarl compare` (the README has the 500-case figures).
  const model::Model m = model::load_model(DSARL_WEIGHTS_DIR "/dsarl_invisible.json");
  codegen::CalibrationOptions co;
  co.episodes = 5;
  std::vector<std::pair<std::string, std::shared_ptr<codegen::DecisionEngine>>> engines = {
      {"q16", codegen::make_engine(codegen::quantize_in_memory(m, codegen::Precision::kQ16, co, 10),
                                   codegen::EngineKind::kHoisted)}};
  codegen::CompareOptions opt;
  opt.count = 4;
  const auto r = codegen::compare_engines(m, engines, opt);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_GT(r[0].decisions, 100);
  EXPECT_EQ(r[0].status_mismatch, 0);
  EXPECT_GE(r[0].agreement(), 0.97);
  EXPECT_LE(r[0].max_value_error, 0.01);
}

// The state with q16's largest network error over the 500 test cases
// (`dsarl compare --policy weights/dsarl_invisible.json --cases 500`: test
// case 48, t = 3.75 s, 0.0024, where one local-map cell differs between the
// Q16.16 and the double features; the full-schedule model before it had
// 0.0072 at the same state)
// stays within the 0.01 the README claims. With the short-schedule model,
// the worst state was saturation in the value head (test case 51),
// which the 1/4 channel floor removed (docs/ARCHITECTURE.md, Quantization).
TEST(InMemoryEngine, TheTestSetsWorstStateStaysWithinTheTarget) {
  const model::Model m = model::load_model(DSARL_WEIGHTS_DIR "/dsarl_invisible.json");
  const codegen::CalibrationOptions co;  // what `dsarl codegen` and `dsarl compare` use
  std::vector<std::pair<std::string, std::shared_ptr<codegen::DecisionEngine>>> engines = {
      {"q16", codegen::make_engine(codegen::quantize_in_memory(m, codegen::Precision::kQ16, co, 10),
                                   codegen::EngineKind::kHoisted)}};
  codegen::CompareOptions opt;
  opt.first = 48;
  opt.count = 1;
  const auto r = codegen::compare_engines(m, engines, opt);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_GT(r[0].decisions, 40);
  EXPECT_EQ(r[0].reward_mismatches, 0);
  EXPECT_GT(r[0].max_network_error, 0.001);  // the state is still there
  EXPECT_LE(r[0].max_network_error, 0.01);
  EXPECT_EQ(r[0].worst_case, 48u);
}

// The one (decision, action) pair of the 500 test cases whose q16 reward
// estimate lands on the other side of a threshold (README, Agreement): test
// case 105, t = 11 s, action 38, float 0 (the end point 4.9 um outside the
// goal radius), fixed 1.0 (reaching the goal: Q16.16 rounds the radius up by
// 3.05 um; tests/unit,
// StepRulesQ16.TheTestSetsGoalPairIsWithinOneQ16StepOfTheRadius). The reward
// estimate does not depend on the network's formats, so one calibration
// episode will do.
TEST(InMemoryEngine, CompareLocatesTheTestSetsRewardThresholdPair) {
  const model::Model m = model::load_model(DSARL_WEIGHTS_DIR "/dsarl_invisible.json");
  codegen::CalibrationOptions co;
  co.episodes = 1;
  std::vector<std::pair<std::string, std::shared_ptr<codegen::DecisionEngine>>> engines = {
      {"q16", codegen::make_engine(codegen::quantize_in_memory(m, codegen::Precision::kQ16, co, 10),
                                   codegen::EngineKind::kHoisted)}};
  codegen::CompareOptions opt;
  opt.first = 105;
  opt.count = 1;
  const auto r = codegen::compare_engines(m, engines, opt);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].reward_mismatches, 1);
  EXPECT_EQ(r[0].first_mismatch_case, 105u);
  EXPECT_NEAR(r[0].first_mismatch_time, 11.0, 1e-9);
  EXPECT_EQ(r[0].first_mismatch_action, 38);
  EXPECT_DOUBLE_EQ(r[0].first_mismatch_float_reward, 0.0);
  EXPECT_DOUBLE_EQ(r[0].first_mismatch_fixed_reward, 1.0);
}

// ---------------------------------------------------------------- edge cases

using test::scene;

TEST(FixedDecision, NoHumansTakesTheActionEndingClosestToTheGoal) {
  q::Decision d{};
  gen_dsarl::decide(scene(0), d);
  EXPECT_EQ(d.status, q::DecisionStatus::kNoHumans);
  // Goal straight ahead (+y): heading 4 of 16 (pi/2) at full speed, the last
  // speed of that heading.
  EXPECT_EQ(d.action, 4 * 5 + 4);
  EXPECT_NEAR(d.vy.to_double(), 1.0, 1e-4);
  EXPECT_NEAR(d.vx.to_double(), 0.0, 1e-4);
}

TEST(FixedDecision, AtGoalStops) {
  q::Observation o = scene(3);
  o.robot.py = Q16::from_double(3.9);
  q::Decision d{};
  gen_dsarl::decide(o, d);
  EXPECT_EQ(d.status, q::DecisionStatus::kAtGoal);
  EXPECT_EQ(d.action, -1);
  EXPECT_EQ(d.vx.raw, 0);
  EXPECT_EQ(d.vy.raw, 0);
}

TEST(FixedDecision, OutOfRangeFieldsAndCountsAreRefusedWithoutMotion) {
  for (int field = 0; field < 6; ++field) {
    q::Observation o = scene(3);
    switch (field) {
      case 0: o.robot.px = Q16::from_double(51.0); break;
      case 1: o.robot.v_pref = Q16(0); break;
      case 2: o.humans[1].vx = Q16::from_double(-11.0); break;
      case 3: o.humans[2].radius = Q16::from_double(-0.1); break;
      case 4: o.human_count = -1; break;
      case 5: o.human_count = q::kObservationCapacity + 1; break;
    }
    q::Decision d{};
    d.action = 7;
    gen_dsarl::decide(o, d);
    EXPECT_EQ(d.status, q::DecisionStatus::kInvalidObservation) << "field " << field;
    EXPECT_EQ(d.action, -1);
    EXPECT_EQ(d.vx.raw, 0);
    EXPECT_EQ(d.vy.raw, 0);
    EXPECT_EQ(d.value_count, 0);
  }
}

TEST(FixedDecision, HostConversionRejectsNaNAndInfinity) {
  sim::FullState r;
  r.px = 0;
  r.py = -4;
  r.gx = 0;
  r.gy = 4;
  r.radius = 0.3;
  r.v_pref = 1;
  std::vector<sim::ObservableState> humans(2);
  humans[1].px = std::numeric_limits<double>::quiet_NaN();
  q::Observation o{};
  std::string why;
  EXPECT_FALSE(codegen::to_observation(r, humans, o, &why));
  EXPECT_NE(why.find("human px"), std::string::npos) << why;
  humans[1].px = 0;
  r.vy = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(codegen::to_observation(r, humans, o, &why));
  EXPECT_NE(why.find("robot vy"), std::string::npos) << why;
}

TEST(FixedDecision, MoreHumansThanTheKernelHoldsUsesTheNearest) {
  q::Observation many = scene(14);
  q::Decision d_many{};
  gen_dsarl::decide(many, d_many);
  ASSERT_EQ(d_many.status, q::DecisionStatus::kOk);
  EXPECT_EQ(d_many.humans_used, gen_dsarl::kMaxHumans);
  // The same decision as an observation holding only the nearest ten.
  std::vector<std::pair<double, int>> by_distance;
  for (int i = 0; i < 14; ++i) {
    const double dx = many.humans[i].px.to_double() - many.robot.px.to_double();
    const double dy = many.humans[i].py.to_double() - many.robot.py.to_double();
    by_distance.push_back({dx * dx + dy * dy, i});
  }
  std::stable_sort(by_distance.begin(), by_distance.end());
  std::vector<int> keep;
  for (int k = 0; k < gen_dsarl::kMaxHumans; ++k) keep.push_back(by_distance[static_cast<std::size_t>(k)].second);
  std::sort(keep.begin(), keep.end());
  q::Observation nearest = many;
  nearest.human_count = gen_dsarl::kMaxHumans;
  for (std::size_t k = 0; k < keep.size(); ++k) nearest.humans[k] = many.humans[keep[k]];
  q::Decision d_nearest{};
  gen_dsarl::decide(nearest, d_nearest);
  std::string why;
  EXPECT_TRUE(same_decision(d_many, d_nearest, why)) << why;
}

// ---------------------------------------------------------------- footprint

// The report's RAM figures come from hoisted_workspace_bytes(), HoistedWorkspace's
// layout member by member; every generated source static_asserts them on
// 32-bit builds. The same computation with the host's pointers, against
// sizeof: the generated kernels' workspaces (their shapes from the in-memory
// tables) and shapes whose members need padding (odd map sizes and widths).
TEST(Footprint, HostFigureIsSizeofTheWorkspace) {
  constexpr int kPointer = sizeof(void*);
  codegen::CalibrationOptions co;
  co.episodes = 1;  // the shapes do not depend on calibration
  const auto dsarl_tables = codegen::quantize_in_memory(model::load_model(DSARL_WEIGHTS_DIR "/dsarl_invisible.json"),
                                                        codegen::Precision::kQ16, co, gen_dsarl::kMaxHumans);
  const codegen::Footprint fd = codegen::footprint(*dsarl_tables);
  EXPECT_EQ(static_cast<std::int64_t>(gen_dsarl::workspace_bytes()),
            codegen::hoisted_workspace_bytes(fd, 4, true, kPointer));
  EXPECT_EQ(static_cast<std::int64_t>(gen_dsarl8::workspace_bytes()),
            codegen::hoisted_workspace_bytes(fd, 4, true, kPointer));
  const auto sarl_tables = codegen::quantize_in_memory(model::load_model(DSARL_WEIGHTS_DIR "/sarl_invisible.json"),
                                                       codegen::Precision::kQ16, co, gen_sarl::kMaxHumans);
  EXPECT_EQ(static_cast<std::int64_t>(gen_sarl::workspace_bytes()),
            codegen::hoisted_workspace_bytes(codegen::footprint(*sarl_tables), 4, true, kPointer));

  codegen::Footprint f;
  f.max_humans = 5, f.width = 7, f.map_size = 3, f.embed_width = 5;
  EXPECT_EQ(static_cast<std::int64_t>(sizeof(q::HoistedWorkspace<5, 7, 3, 4, true, 5>)),
            codegen::hoisted_workspace_bytes(f, 4, true, kPointer));
  EXPECT_EQ(static_cast<std::int64_t>(sizeof(q::HoistedWorkspace<5, 7, 3, 1, false, 5>)),
            codegen::hoisted_workspace_bytes(f, 1, false, kPointer));
  // A narrow network's compact workspace: maps hoisted, accumulators as wide as mlp1's first layer.
  EXPECT_EQ(static_cast<std::int64_t>(sizeof(q::HoistedWorkspace<5, 7, 3, 1, true, 5, 4>)),
            codegen::hoisted_workspace_bytes(f, 1, true, kPointer, 4));
  f.max_humans = 3, f.width = 150, f.map_size = 1, f.embed_width = 100;
  EXPECT_EQ(static_cast<std::int64_t>(sizeof(q::HoistedWorkspace<3, 150, 1, 3, true, 100>)),
            codegen::hoisted_workspace_bytes(f, 3, true, kPointer));
  EXPECT_EQ(static_cast<std::int64_t>(sizeof(q::HoistedWorkspace<3, 150, 1, 1, false, 100>)),
            codegen::hoisted_workspace_bytes(f, 1, false, kPointer));
}

// ---------------------------------------------------------------- codegen errors

TEST(Codegen, UnsupportedArchitecturesAreNamed) {
  const model::Model cadrl =
      model::random_model(model::default_architecture(model::PolicyKind::kCadrl), ActionSpaceSpec{}, sim::WorldConfig{},
                          model::LookaheadMode::kConstantVelocity, 1);
  try {
    codegen::FloatGraph g(cadrl);
    FAIL() << "expected a CodegenError";
  } catch (const codegen::CodegenError& e) {
    EXPECT_NE(std::string(e.what()).find("cadrl"), std::string::npos) << e.what();
  }
}

TEST(Codegen, NonFiniteWeightsAreNamedByLayer) {
  model::Model m = model::random_model(model::default_architecture(model::PolicyKind::kSarl), ActionSpaceSpec{},
                                       sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity, 2);
  codegen::CalibrationOptions co;
  co.episodes = 1;
  const codegen::Calibration cal = codegen::calibrate(m, co);
  m.tensors.at("mlp2.2.weight").data[7] = std::numeric_limits<float>::infinity();
  try {
    codegen::quantize(m, codegen::Precision::kQ16, cal, 5);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {  // the model's own validation or the codegen's
    EXPECT_NE(std::string(e.what()).find("mlp2.2.weight"), std::string::npos) << e.what();
  }
}

TEST(FloatGraph, EqualsTheFloatReferenceNetwork) {
  for (auto kind : {model::PolicyKind::kSarl, model::PolicyKind::kDsarl}) {
    const model::Model m = model::random_model(model::default_architecture(kind), ActionSpaceSpec{}, sim::WorldConfig{},
                                               model::LookaheadMode::kConstantVelocity, 3);
    codegen::FloatGraph g(m);
    model::ValueNetwork net(m);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-2.0f, 2.0f);
    for (int n = 1; n <= 6; ++n) {
      std::vector<float> rows(static_cast<std::size_t>(n) * m.arch.input_dim());
      for (float& v : rows) v = u(rng);
      float v_net = 0.0f;
      net.values(rows.data(), 1, n, &v_net);
      EXPECT_NEAR(g.value(rows.data(), n, nullptr), v_net, 1e-5)
          << model::to_string(kind) << " with " << n << " humans";
    }
  }
}

}  // namespace

namespace {

// Reference vs hoisted engine over in-memory tables of `m`.
void expect_engines_agree(const model::Model& m, int observations) {
  codegen::CalibrationOptions co;
  co.episodes = 2;
  auto tables = codegen::quantize_in_memory(m, codegen::Precision::kQ16, co, 10);
  auto reference = codegen::make_engine(tables, codegen::EngineKind::kReference);
  auto hoisted = codegen::make_engine(tables, codegen::EngineKind::kHoisted);
  sim::CrowdWorld world(m.env);
  model::ValuePolicy policy(m, std::make_shared<model::FloatValueFunction>(m));
  int seen = 0;
  for (std::uint32_t c = 0; seen < observations; ++c) {
    world.reset(sim::Phase::kTest, c);
    for (int t = 0; t < 40 && seen < observations; ++t, ++seen) {
      q::Observation o{};
      ASSERT_TRUE(codegen::to_observation(world.robot(), world.observation(), o, nullptr));
      q::Decision a{}, b{};
      reference->decide(o, a);
      hoisted->decide(o, b);
      ASSERT_EQ(a.status, q::DecisionStatus::kOk);
      ASSERT_EQ(a.value_count, m.actions.count());
      std::string why;
      ASSERT_TRUE(same_decision(a, b, why)) << why;
      if (world.step(policy.act(world)).done) break;
    }
  }
}

}  // namespace

// CrowdNav's plain SARL (no local map, 81 actions with the stop action first),
// as `dsarl import-crowdnav --policy sarl` produces, and SARL without the
// global state in the attention input.
TEST(InMemoryEngine, PlainSarlWithStopActionIsBitExactAcrossEngines) {
  model::Model m =
      model::random_model(model::default_architecture(model::PolicyKind::kSarl, false), ActionSpaceSpec{5, 16, true},
                          sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity, 11);
  ASSERT_EQ(m.arch.input_dim(), 13);
  expect_engines_agree(m, 40);
  model::Architecture no_global = model::default_architecture(model::PolicyKind::kSarl, true);
  no_global.with_global_state = false;
  m = model::random_model(no_global, ActionSpaceSpec{}, sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity,
                          12);
  expect_engines_agree(m, 40);
}

// A model of other widths than the shipped one (the small DSARL of issue 26:
// mlp1 61-48-32, attention 64-32-32-1, value head 38-48-48-48-1) through the
// hoisted engine, whose fast paths are chosen by properties of the layers, not
// by this model's widths: bit-exact with the reference engine.
TEST(InMemoryEngine, OtherWidthsThroughTheFastPathsAreBitExact) {
  model::Architecture a = model::default_architecture(model::PolicyKind::kDsarl);
  a.mlp1 = {48, 32};
  a.mlp2 = {32, 32};
  a.attention = {32, 32, 1};
  a.attention2 = {32, 32, 1};
  a.mlp3 = {48, 48, 48, 1};
  expect_engines_agree(
      model::random_model(a, ActionSpaceSpec{}, sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity, 31), 60);
  a.mlp1 = {37, 13};  // odd widths and strides
  a.mlp2 = {17, 13};
  a.attention = {7, 1};
  a.attention2 = {7, 1};
  a.mlp3 = {37, 1};
  expect_engines_agree(
      model::random_model(a, ActionSpaceSpec{}, sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity, 32), 60);
}

// The generated kernels size the e and p rows to mlp1's and mlp2's outputs
// (HoistedWorkspace's kEmbedWidth), narrower than the widest layer. A
// one-layer mlp1 writes e directly: at that narrower width too (a static
// workspace, so ASan sees an overrun).
TEST(HoistedKernel, NarrowEmbedRowsWithAOneLayerMlp1EqualTheReference) {
  model::Architecture a = model::default_architecture(model::PolicyKind::kDsarl);
  a.mlp1 = {100};
  const model::Model m =
      model::random_model(a, ActionSpaceSpec{}, sim::WorldConfig{}, model::LookaheadMode::kConstantVelocity, 21);
  codegen::CalibrationOptions co;
  co.episodes = 2;
  auto tables = codegen::quantize_in_memory(m, codegen::Precision::kQ16, co, 10);
  auto reference = codegen::make_engine(tables, codegen::EngineKind::kReference);
  static q::HoistedWorkspace<10, 150, 48, 4, true, 100> narrow;
  sim::CrowdWorld world(m.env);
  model::ValuePolicy policy(m, std::make_shared<model::FloatValueFunction>(m));
  int seen = 0;
  for (std::uint32_t c = 0; seen < 40; ++c) {
    world.reset(sim::Phase::kTest, c);
    for (int t = 0; t < 20 && seen < 40; ++t, ++seen) {
      q::Observation o{};
      ASSERT_TRUE(codegen::to_observation(world.robot(), world.observation(), o, nullptr));
      q::Decision r{}, h{};
      reference->decide(o, r);
      q::decide_hoisted(*reference->fixed_policy(), o, h, narrow);
      ASSERT_EQ(r.status, q::DecisionStatus::kOk);
      std::string why;
      ASSERT_TRUE(same_decision(r, h, why)) << "observation " << seen << ": " << why;
      if (world.step(policy.act(world)).done) break;
    }
  }
}
