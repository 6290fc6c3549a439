// A fresh, tiny training run end to end: the loss falls and the weights file
// loads. (Checkpoint/resume equality runs the real program: cli_test.cpp.)
#include <filesystem>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include "dsarl/model/model.hpp"
#include "dsarl/trainer/openblas_core.hpp"
#include "dsarl/trainer/trainer.hpp"

namespace dsarl::trainer {
namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dsarl_trainer_test_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

TrainOptions tiny(model::PolicyKind kind, const std::string& out) {
  TrainOptions o;
  o.policy = kind;
  o.out_path = out;
  o.seed = 7;
  o.progress = false;
  // Narrow SARL/DSARL networks: the same training path, a fraction of the
  // MACs (this test runs under ASan). CLI tests train the paper's widths.
  if (kind == model::PolicyKind::kSarl || kind == model::PolicyKind::kDsarl) {
    o.widths.mlp1 = {64, 32};
    o.widths.mlp2 = {32, 32};
    o.widths.attention = {32, 1};
    if (kind == model::PolicyKind::kDsarl) o.widths.attention2 = {32, 1};
    o.widths.mlp3 = {64, 1};
  }
  Schedule& s = o.schedule;
  s.il_episodes = 40;
  s.il_epochs = 60;  // SARL sits on a plateau for ~30 epochs at lr 0.01 before it drops
  s.rl_episodes = 6;
  s.train_batches = 4;
  s.batch_size = 50;
  s.val_cases = 3;
  s.evaluation_interval = 3;
  s.target_update_interval = 2;
  s.checkpoint_interval = 2;
  s.capacity = 4000;
  s.epsilon_decay = 6;
  return o;
}

TEST(Trainer, TinyRunLearnsAndWritesALoadableModel) {
  for (model::PolicyKind k :
       {model::PolicyKind::kDsarl, model::PolicyKind::kSarl, model::PolicyKind::kCadrl, model::PolicyKind::kLstmRl}) {
    const std::string out = temp_path(std::string(model::to_string(k)) + ".json");
    const TrainResult r = train(tiny(k, out));
    EXPECT_TRUE(r.finished);
    EXPECT_EQ(r.rl_episodes_done, 6);
    // Imitation must actually fit the demonstrations, not just run.
    EXPECT_LT(r.last_il_loss, 0.8 * r.first_il_loss) << model::to_string(k);
    model::save_model(out, r.model);
    const model::Model m = model::load_model(out);
    EXPECT_EQ(m.arch.kind, k);
    EXPECT_EQ(m.provenance.source, "trained");
    EXPECT_EQ(m.provenance.seed, 7u);
    std::filesystem::remove(out);
    std::filesystem::remove(out + ".ckpt");
  }
}

bool same_tensors(const model::Model& a, const model::Model& b) {
  if (a.tensors.size() != b.tensors.size()) return false;
  for (const auto& [name, t] : a.tensors) {
    const auto it = b.tensors.find(name);
    if (it == b.tensors.end() || it->second.shape != t.shape || it->second.data != t.data) return false;
  }
  return true;
}

// keep_best: the weights written are those of the validation with the highest
// reward (the earliest on a tie), exactly: the same run stopped at that
// episode writes the same parameters. The best validation's weights live in
// the checkpoint, so a run split by a resume keeps them too.
TEST(Trainer, KeepBestWritesTheBestValidationsWeights) {
  const std::string out = temp_path("best.json");
  TrainOptions o = tiny(model::PolicyKind::kCadrl, out);
  o.schedule.rl_episodes = 8;
  o.schedule.evaluation_interval = 2;
  o.schedule.val_cases = 6;
  o.keep_best = true;
  TrainOptions first = o;
  first.stop_at_rl_episode = 3;
  EXPECT_FALSE(train(first).finished);
  TrainOptions second = o;
  second.resume = true;
  const TrainResult best = train(second);
  ASSERT_TRUE(best.finished);

  const nlohmann::json notes = nlohmann::json::parse(best.model.provenance.notes);
  const nlohmann::json& history = notes.at("validation");
  ASSERT_EQ(history.size(), 5u);  // RL episodes 0, 2, 4, 6 and 8
  int expected = -1;
  double top = 0.0;
  for (const auto& v : history) {
    if (expected < 0 || v.at("reward").get<double>() > top) {
      expected = v.at("rl_episode").get<int>();
      top = v.at("reward").get<double>();
    }
  }
  EXPECT_EQ(best.weights_from_rl_episode, expected);
  EXPECT_EQ(notes.at("weights_from").at("validation").at("rl_episode").get<int>(), expected);

  // stop_at_rl_episode 0 means no limit: the imitation policy is a run with no RL.
  TrainOptions plain = tiny(model::PolicyKind::kCadrl, temp_path("plain.json"));
  plain.schedule = o.schedule;
  if (expected == 0) {
    plain.schedule.rl_episodes = 0;
  } else {
    plain.stop_at_rl_episode = expected;
  }
  const TrainResult at = train(plain);
  EXPECT_EQ(at.weights_from_rl_episode, expected);
  EXPECT_TRUE(same_tensors(best.model, at.model)) << "weights of RL episode " << expected;
  if (expected != 8) {  // and they are not the last weights
    TrainOptions last = tiny(model::PolicyKind::kCadrl, temp_path("last.json"));
    last.schedule = o.schedule;
    const TrainResult end = train(last);
    EXPECT_EQ(end.weights_from_rl_episode, 8);
    EXPECT_FALSE(same_tensors(best.model, end.model));
  }
  for (const std::string& f : {out, temp_path("plain.json"), temp_path("last.json")}) {
    std::filesystem::remove(f);
    std::filesystem::remove(f + ".ckpt");
  }
}

// A run stopped at a validation episode validates it before stopping (so
// --keep-best can pick it), and the resumed run does not validate it again.
TEST(Trainer, AStopAtAValidationEpisodeValidatesItOnce) {
  const std::string out = temp_path("stop_at_validation.json");
  TrainOptions o = tiny(model::PolicyKind::kCadrl, out);
  o.schedule.rl_episodes = 4;
  o.schedule.evaluation_interval = 2;
  o.schedule.val_cases = 3;
  TrainOptions first = o;
  first.stop_at_rl_episode = 2;
  const TrainResult stopped = train(first);
  EXPECT_FALSE(stopped.finished);
  auto episodes = [](const TrainResult& r) {
    const nlohmann::json notes = nlohmann::json::parse(r.model.provenance.notes);
    std::vector<int> e;
    for (const auto& v : notes.at("validation")) e.push_back(v.at("rl_episode").get<int>());
    return e;
  };
  EXPECT_EQ(episodes(stopped), (std::vector<int>{0, 2}));
  TrainOptions second = o;
  second.resume = true;
  const TrainResult resumed = train(second);
  ASSERT_TRUE(resumed.finished);
  EXPECT_EQ(episodes(resumed), (std::vector<int>{0, 2, 4}));
  std::filesystem::remove(out);
  std::filesystem::remove(out + ".ckpt");
}

TEST(Trainer, BadConfigsAreClearErrors) {
  TrainOptions o = tiny(model::PolicyKind::kSarl, "");
  EXPECT_THROW(train(o), sim::ConfigError);
  o.out_path = temp_path("x.json");
  o.resume = true;
  try {
    train(o);
    FAIL();
  } catch (const sim::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--resume: no checkpoint"), std::string::npos);
  }
  EXPECT_THROW(schedule_from_json(nlohmann::json{{"il_epocs", 3}}), sim::ConfigError);
  EXPECT_THROW(schedule_from_json(nlohmann::json{{"batch_size", 0}}), sim::ConfigError);
}

// The note about a narrow OPENBLAS_CORETYPE compares these tiers.
TEST(OpenBlasCore, CoreNamesMapToTheirInstructionSets) {
  EXPECT_EQ(openblas_core_vector_tier("Cooperlake"), 3);
  EXPECT_EQ(openblas_core_vector_tier("SkylakeX"), 3);
  EXPECT_EQ(openblas_core_vector_tier("Haswell"), 2);
  EXPECT_EQ(openblas_core_vector_tier("Zen"), 2);
  EXPECT_EQ(openblas_core_vector_tier("Sandybridge"), 1);
  EXPECT_EQ(openblas_core_vector_tier("Prescott"), 0);
  EXPECT_EQ(openblas_core_vector_tier(""), 0);
  __builtin_cpu_init();
  EXPECT_EQ(cpu_vector_tier() >= 2, __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"));
}

}  // namespace
}  // namespace dsarl::trainer
