// A fresh, tiny training run end to end: the loss falls and the weights file
// loads. (Checkpoint/resume equality runs the real program: cli_test.cpp.)
#include <filesystem>

#include <gtest/gtest.h>
#include <unistd.h>

#include "dsarl/model/model.hpp"
#include "dsarl/trainer/trainer.hpp"
#include <nlohmann/json.hpp>

namespace dsarl::trainer {
namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dsarl_trainer_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

TrainOptions tiny(model::PolicyKind kind, const std::string& out) {
  TrainOptions o;
  o.policy = kind;
  o.out_path = out;
  o.seed = 7;
  o.progress = false;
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
  for (model::PolicyKind k : {model::PolicyKind::kDsarl, model::PolicyKind::kSarl, model::PolicyKind::kCadrl,
                              model::PolicyKind::kLstmRl}) {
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

}  // namespace
}  // namespace dsarl::trainer
