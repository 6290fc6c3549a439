#include "dsarl/trainer/trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <random>
#include <sstream>

#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include "dsarl/evaluation/progress.hpp"
#include "dsarl/model/env_config.hpp"
#include "dsarl/model/joint_state.hpp"
#include "dsarl/model/random_init.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/trainer/openblas_core.hpp"
#include "dsarl/trainer/torch_value_net.hpp"
#include "training_support.hpp"

namespace dsarl::trainer {

using nlohmann::json;
using sim::ConfigError;
using support::iso_now;
using support::json_or_text;
using support::read_tensor;
using support::string_tensor;
using support::SyncedFloatValue;
using support::tensor_string;

json to_json(const Schedule& s) {
  return json{{"il_episodes", s.il_episodes},
              {"il_epochs", s.il_epochs},
              {"il_learning_rate", s.il_learning_rate},
              {"il_safety_space", s.il_safety_space},
              {"rl_episodes", s.rl_episodes},
              {"rl_learning_rate", s.rl_learning_rate},
              {"train_batches", s.train_batches},
              {"batch_size", s.batch_size},
              {"target_update_interval", s.target_update_interval},
              {"evaluation_interval", s.evaluation_interval},
              {"val_cases", s.val_cases},
              {"capacity", s.capacity},
              {"epsilon_start", s.epsilon_start},
              {"epsilon_end", s.epsilon_end},
              {"epsilon_decay", s.epsilon_decay},
              {"momentum", s.momentum},
              {"checkpoint_interval", s.checkpoint_interval}};
}

Schedule schedule_from_json(const json& j, Schedule s) {
  const support::ScheduleReader r(j, to_json(s), "schedule");
  r.integer("il_episodes", s.il_episodes, 0, 1000000);
  r.integer("il_epochs", s.il_epochs, 0, 10000);
  r.number("il_learning_rate", s.il_learning_rate, 0.0, 10.0);
  r.number("il_safety_space", s.il_safety_space, 0.0, 5.0);
  r.integer("rl_episodes", s.rl_episodes, 0, 10000000);
  r.number("rl_learning_rate", s.rl_learning_rate, 0.0, 10.0);
  r.integer("train_batches", s.train_batches, 0, 100000);
  r.integer("batch_size", s.batch_size, 1, 100000);
  r.integer("target_update_interval", s.target_update_interval, 1, 10000000);
  r.integer("evaluation_interval", s.evaluation_interval, 1, 10000000);
  r.integer("val_cases", s.val_cases, 0, 100);
  r.integer("capacity", s.capacity, 1, 10000000);
  r.number("epsilon_start", s.epsilon_start, 0.0, 1.0);
  r.number("epsilon_end", s.epsilon_end, 0.0, 1.0);
  r.integer("epsilon_decay", s.epsilon_decay, 1, 10000000);
  r.number("momentum", s.momentum, 0.0, 1.0);
  r.integer("checkpoint_interval", s.checkpoint_interval, 1, 10000000);
  return s;
}

model::Architecture with_widths(model::Architecture arch, const LayerWidths& widths) {
  if (!widths.any()) return arch;
  if (arch.kind != model::PolicyKind::kSarl && arch.kind != model::PolicyKind::kDsarl)
    throw ConfigError("layer widths (--mlp1 ... --mlp3) are options of sarl and dsarl only");
  if (arch.kind == model::PolicyKind::kSarl && !widths.attention2.empty())
    throw ConfigError("--attention2: SARL has no second attention (dsarl only)");
  const std::pair<const std::vector<int>*, std::vector<int>*> pairs[] = {{&widths.mlp1, &arch.mlp1},
                                                                         {&widths.mlp2, &arch.mlp2},
                                                                         {&widths.attention, &arch.attention},
                                                                         {&widths.attention2, &arch.attention2},
                                                                         {&widths.mlp3, &arch.mlp3}};
  for (const auto& [given, field] : pairs) {
    if (!given->empty()) *field = *given;
  }
  try {
    model::expected_tensors(arch);
  } catch (const model::ModelError& e) {  // "architecture.mlp2: ..." -> the option's name
    std::string what = e.what();
    if (what.rfind("architecture.", 0) == 0) what = "--" + what.substr(13);
    throw ConfigError(what);
  }
  return arch;
}

namespace {

// Replay memory: a ring buffer of (joint state rows, value), CrowdNav's ReplayMemory.
class Memory {
 public:
  Memory(int capacity, int humans, int dim)
      : states_(torch::zeros({capacity, humans, dim})), values_(torch::zeros({capacity})), humans_(humans), dim_(dim) {}

  void push(const float* rows, float value) {
    const int64_t slot = head_;
    std::memcpy(states_[slot].data_ptr<float>(), rows, sizeof(float) * static_cast<std::size_t>(humans_ * dim_));
    values_[slot] = value;
    head_ = (head_ + 1) % states_.size(0);
    size_ = std::min<int64_t>(size_ + 1, states_.size(0));
  }
  int64_t size() const { return size_; }
  const torch::Tensor& states() const { return states_; }
  const torch::Tensor& values() const { return values_; }
  torch::Tensor& mutable_states() { return states_; }
  torch::Tensor& mutable_values() { return values_; }
  int64_t head() const { return head_; }
  void restore(int64_t size, int64_t head) {
    size_ = size;
    head_ = head;
  }

 private:
  torch::Tensor states_, values_;
  int humans_, dim_;
  int64_t head_ = 0, size_ = 0;
};

// SGD with momentum, PyTorch's formula (dampening 0, no Nesterov): buf = m*buf + g; p -= lr*buf.
class Sgd {
 public:
  explicit Sgd(const std::vector<torch::Tensor>& params) : params_(params) { reset(); }
  void reset() {
    bufs_.clear();
    for (const auto& p : params_) bufs_.push_back(torch::zeros_like(p));
  }
  void step(double lr, double momentum) {
    torch::NoGradGuard no_grad;
    for (std::size_t i = 0; i < params_.size(); ++i) {
      torch::Tensor& p = params_[i];
      if (!p.grad().defined()) continue;
      bufs_[i].mul_(momentum).add_(p.grad());
      p.add_(bufs_[i], -lr);
      p.mutable_grad().zero_();
    }
  }
  std::vector<torch::Tensor>& buffers() { return bufs_; }

 private:
  std::vector<torch::Tensor> params_;
  std::vector<torch::Tensor> bufs_;
};

struct Episode {
  std::vector<float> rows;  // steps x humans x dim, the pre-action states
  std::vector<double> rewards;
  sim::EpisodeOutcome outcome = sim::EpisodeOutcome::kTimeout;
  double time = 0.0;
};

// Episodes a slim-checkpoint refill may run at most (rebuild_memory()).
int refill_budget(const Schedule& s) { return s.capacity / 20 + 5; }

// The train cases a model's training used (an upper bound), so that a
// fine-tuning stage starts after them: provenance.notes.train_cases_used, or
// for models from before that key their schedule's IL + RL episodes + refill budget.
int train_cases_used(const model::Model& m, const std::string& label) {
  const json notes = json::parse(m.provenance.notes, nullptr, false);
  if (notes.is_object() && notes.contains("train_cases_used") && notes.at("train_cases_used").is_number_integer()) {
    return notes.at("train_cases_used").get<int>();
  }
  const json schedule = json::parse(m.provenance.schedule, nullptr, false);
  if (!schedule.is_object()) {
    throw ConfigError("--init-weights: " + label +
                      " records no training schedule (provenance.schedule), so the training cases it used are unknown");
  }
  const Schedule s = schedule_from_json(schedule);
  return s.il_episodes + s.rl_episodes + refill_budget(s);
}

// The network the options ask for: the paper's widths, or the given ones.
model::Architecture architecture_of(const TrainOptions& o) {
  return with_widths(model::default_architecture(o.policy, o.with_local_map), o.widths);
}

// Fine-tuning keeps the file's network, whatever its widths (the parser has
// validated it); the widths options do not apply.
model::Model initial_model(const TrainOptions& o) {
  if (!o.init) return model::random_model(architecture_of(o), o.actions, o.env, o.lookahead, o.seed);
  model::Model m = *o.init;
  if (m.arch.kind != o.policy) {
    throw ConfigError("--init-weights: " + o.init_label + " is a " + model::to_string(m.arch.kind) + " network, not " +
                      model::to_string(o.policy));
  }
  if (o.widths.any()) throw ConfigError("--init-weights: the layer widths come from " + o.init_label);
  if (m.actions.speed_samples != o.actions.speed_samples || m.actions.rotation_samples != o.actions.rotation_samples ||
      m.actions.include_stop != o.actions.include_stop) {
    throw ConfigError("--init-weights: " + o.init_label + " has " + std::to_string(m.actions.count()) +
                      " actions, the options " + std::to_string(o.actions.count()));
  }
  m.env = o.env;
  m.lookahead = o.lookahead;
  m.provenance = {};
  return m;
}

class Trainer {
 public:
  explicit Trainer(const TrainOptions& o)
      : o_(o),
        s_(o.schedule),
        model_(initial_model(o)),
        net_(model_),
        target_(model_),
        best_net_(model_),
        sgd_(net_.parameters()),
        acting_(std::make_shared<SyncedFloatValue>(model_)),
        target_value_(std::make_shared<SyncedFloatValue>(model_)),
        world_(o.env),
        gen_(o.seed ^ 0x9e3779b97f4a7c15ull) {
    model_.gamma = o.gamma;
    // CADRL trains on one human (multiagent_training = false) and is tested on all.
    train_humans_ = o.policy == model::PolicyKind::kCadrl ? 1 : o.env.human_num;
    if (train_humans_ < 1) throw ConfigError("human_num: training needs at least one human");
    memory_ = std::make_unique<Memory>(s_.capacity, train_humans_, model_.arch.input_dim());
    checkpoint_ = o.checkpoint_path.empty() ? o.out_path + ".ckpt" : o.checkpoint_path;
    first_rl_case_ = s_.il_episodes;
    if (o.init) {
      init_cases_used_ = train_cases_used(*o.init, o.init_label);
      first_rl_case_ = init_cases_used_ + refill_budget(s_);  // after the initial fill's cases
      il_done_ = il_demos_done_ = true;                       // no imitation: RL continues from the weights
    }
    refill_first_case_ = first_rl_case_ + s_.rl_episodes;  // a slim-checkpoint refill: after every RL case
  }

  TrainResult run() {
    start_ = std::chrono::steady_clock::now();
    if (o_.resume) load_checkpoint();
    if (o_.init && !o_.resume) {
      // Fine-tuning starts with a memory of the initial policy's own episodes,
      // as a resume from a slim checkpoint does.
      rebuild_memory_ = true;
      memory_target_ = s_.capacity;
      refill_first_case_ = init_cases_used_;
    }
    if (rebuild_memory_) rebuild_memory();
    TrainResult result;
    if (!il_done_) {
      if (!imitation()) return stopped(result);
      il_done_ = true;
      target_.copy_from(net_);
      save_checkpoint();
    }
    if (!reinforcement()) return stopped(result);
    result.finished = true;
    return finish(result);
  }

 private:
  double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }
  bool out_of_time() const { return o_.max_seconds > 0.0 && elapsed() >= o_.max_seconds; }

  TrainResult stopped(TrainResult& r) {
    save_checkpoint();
    std::fprintf(stderr, "[train] stopping early: checkpoint %s (%s, RL episode %d); rerun with --resume\n",
                 checkpoint_.c_str(), il_state().c_str(), rl_episode_);
    return finish(r);
  }

  std::string il_state() const {
    if (il_done_) return "IL done";
    if (!il_demos_done_) return "IL not started";
    return "IL epoch " + std::to_string(il_epoch_) + " of " + std::to_string(s_.il_epochs) + " done";
  }

  TrainResult finish(TrainResult& r) {
    const bool from_best = o_.keep_best && !best_.is_null();
    (from_best ? best_net_ : net_).store_into(model_);
    model_.provenance.source = "trained";
    model_.provenance.trainer_version = "dsarl " DSARL_VERSION;
    model_.provenance.seed = o_.seed;
    model_.provenance.schedule = to_json(s_).dump();
    model_.provenance.wall_seconds = wall_before_ + elapsed();
    model_.provenance.created = iso_now();
    json notes = {{"il_loss_first_epoch", first_il_loss_},
                  {"il_loss_last_epoch", last_il_loss_},
                  {"il_losses", il_losses_},
                  {"validation", history_},
                  {"rl_episodes_done", rl_episode_},
                  {"weights_from", from_best ? json{{"selected", "best validation reward"}, {"validation", best_}}
                                             : json{{"selected", "last"}, {"rl_episode", rl_episode_}}},
                  {"openblas_core", openblas_core_name()},
                  {"finished", r.finished},
                  // An upper bound (a slim-checkpoint refill included): a fine-tuning stage starts after it.
                  {"train_cases_used", first_rl_case_ + s_.rl_episodes + refill_budget(s_)}};
    if (o_.init) {
      const model::Provenance& p = o_.init->provenance;
      notes["initialized_from"] = {{"weights", o_.init_label},
                                   {"source", p.source},
                                   {"seed", p.seed},
                                   {"schedule", json_or_text(p.schedule)},
                                   {"wall_seconds", p.wall_seconds},
                                   {"created", p.created},
                                   {"notes", json_or_text(p.notes)}};
    }
    model_.provenance.notes = notes.dump();
    r.model = model_;
    r.il_episodes_done = il_done_ && !o_.init ? s_.il_episodes : 0;
    r.rl_episodes_done = rl_episode_;
    r.weights_from_rl_episode = from_best ? best_.at("rl_episode").get<int>() : rl_episode_;
    r.wall_seconds = model_.provenance.wall_seconds;
    r.first_il_loss = first_il_loss_;
    r.last_il_loss = last_il_loss_;
    r.il_epoch_seconds = il_epoch_seconds_;
    r.rl_episode_seconds = rl_timed_ > 0 ? rl_time_ / static_cast<double>(rl_timed_) : 0.0;
    return r;
  }

  // Runs one episode of train case `index`, recording the pre-action states.
  Episode run_episode(sim::RobotPolicy& policy, sim::Phase phase, std::uint32_t index, bool record,
                      const model::ValuePolicy* value_policy) {
    Episode ep;
    world_.reset(phase, index, phase == sim::Phase::kTest ? -1 : train_humans_);
    policy.begin_episode(world_);
    const int dim = model_.arch.input_dim();
    sim::StepResult r;
    std::vector<float> maps;
    do {
      if (record && value_policy == nullptr) {
        // The demonstrator's state, as CrowdNav's transform() sees it.
        const auto humans = world_.observation();
        model::build_local_maps(model_.arch, humans, maps);
        const std::size_t at = ep.rows.size();
        ep.rows.resize(at + humans.size() * static_cast<std::size_t>(dim));
        model::build_joint_rows(model_.arch, world_.robot(), humans, maps, ep.rows.data() + at);
      }
      const sim::Vec2d v = policy.act(world_);
      if (record && value_policy != nullptr) {
        const auto& rows = value_policy->last_state_rows();
        ep.rows.insert(ep.rows.end(), rows.begin(), rows.end());
      }
      r = world_.step(v);
      ep.rewards.push_back(r.reward);
    } while (!r.done);
    ep.time = world_.global_time();
    ep.outcome = r.outcome == StepOutcome::kReachGoal   ? sim::EpisodeOutcome::kSuccess
                 : r.outcome == StepOutcome::kCollision ? sim::EpisodeOutcome::kCollision
                                                        : sim::EpisodeOutcome::kTimeout;
    return ep;
  }

  double discount() const { return std::pow(o_.gamma, o_.env.time_step * o_.env.robot_v_pref); }

  // Mean loss over `batches` batches of random samples (without replacement in a batch).
  double optimize_batches(int batches, double lr) {
    if (memory_->size() == 0 || batches == 0) return 0.0;
    const int64_t n = memory_->size();
    const int64_t b = std::min<int64_t>(s_.batch_size, n);
    double total = 0.0;
    std::vector<int64_t> idx(static_cast<std::size_t>(b));
    for (int k = 0; k < batches; ++k) {
      // b distinct indices (Floyd's algorithm).
      std::vector<int64_t> chosen;
      chosen.reserve(static_cast<std::size_t>(b));
      for (int64_t j = n - b; j < n; ++j) {
        std::uniform_int_distribution<int64_t> u(0, j);
        const int64_t t = u(gen_);
        chosen.push_back(std::find(chosen.begin(), chosen.end(), t) == chosen.end() ? t : j);
      }
      total += step_on(torch::tensor(chosen, torch::kInt64), lr);
    }
    return total / batches;
  }

  double step_on(const torch::Tensor& index, double lr) {
    const torch::Tensor x = memory_->states().index_select(0, index);
    const torch::Tensor y = memory_->values().index_select(0, index);
    const torch::Tensor loss = torch::mse_loss(net_.forward(x), y);
    loss.backward();
    sgd_.step(lr, s_.momentum);
    return loss.item<double>();
  }

  // One epoch: every memory sample once, shuffled, in batches (the last may be short).
  double optimize_epoch(double lr) {
    const int64_t n = memory_->size();
    std::vector<int64_t> perm(static_cast<std::size_t>(n));
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), gen_);
    double total = 0.0;
    int batches = 0;
    for (int64_t at = 0; at < n; at += s_.batch_size) {
      const int64_t end = std::min<int64_t>(n, at + s_.batch_size);
      std::vector<int64_t> chunk(perm.begin() + at, perm.begin() + end);
      total += step_on(torch::tensor(chunk, torch::kInt64), lr);
      ++batches;
    }
    return batches > 0 ? total / batches : 0.0;
  }

  // Demonstrations: the ORCA robot, with a safety margin when humans cannot see it.
  void collect_demonstrations() {
    sim::OrcaRobotPolicy demonstrator(o_.env.robot_visible ? 0.0 : s_.il_safety_space);
    const int dim = model_.arch.input_dim();
    const std::size_t row_block = static_cast<std::size_t>(train_humans_) * dim;
    tools::ProgressLine progress("train " + std::string(model::to_string(o_.policy)) + " IL demos",
                                 static_cast<unsigned>(s_.il_episodes), o_.progress);
    for (int k = 0; k < s_.il_episodes; ++k) {
      const Episode ep = run_episode(demonstrator, sim::Phase::kTrain, static_cast<std::uint32_t>(k), true, nullptr);
      if (ep.outcome != sim::EpisodeOutcome::kTimeout) {  // timeouts are never stored
        // Discounted Monte-Carlo return from each step.
        const std::size_t steps = ep.rewards.size();
        std::vector<double> ret(steps);
        double acc = 0.0;
        for (std::size_t i = steps; i-- > 0;) {
          acc = ep.rewards[i] + discount() * acc;
          ret[i] = acc;
        }
        for (std::size_t i = 0; i < steps; ++i)
          memory_->push(ep.rows.data() + i * row_block, static_cast<float>(ret[i]));
        ++il_stored_;
      }
      progress.update(static_cast<unsigned>(k + 1), "stored " + std::to_string(il_stored_));
    }
    progress.finish();
    il_demos_done_ = true;
  }

  // Resumable at epoch granularity: a checkpoint after the demonstrations and
  // after every epoch holds the demonstrations (the memory), the parameters,
  // the momentum and the shuffling generator, so the next epoch runs as it
  // would have.
  bool imitation() {
    if (!il_demos_done_) {
      collect_demonstrations();
      if (out_of_time()) return false;  // stopped() checkpoints
      save_checkpoint();                // a killed run keeps the demonstrations
    }
    tools::ProgressLine epochs("train " + std::string(model::to_string(o_.policy)) + " IL epochs",
                               static_cast<unsigned>(s_.il_epochs), o_.progress);
    epochs.set_already_done(static_cast<unsigned>(il_epoch_));
    const double epochs_start = elapsed();
    const int first_epoch = il_epoch_;
    while (il_epoch_ < s_.il_epochs) {
      const double loss = optimize_epoch(s_.il_learning_rate);
      ++il_epoch_;
      il_epoch_seconds_ = (elapsed() - epochs_start) / (il_epoch_ - first_epoch);
      il_losses_.push_back(loss);
      if (il_epoch_ == 1) first_il_loss_ = loss;
      last_il_loss_ = loss;
      char extra[64];
      std::snprintf(extra, sizeof extra, "loss %.5f", loss);
      epochs.update(static_cast<unsigned>(il_epoch_), extra);
      if (il_epoch_ < s_.il_epochs) {
        if (out_of_time()) return false;  // stopped() checkpoints at this epoch boundary
        save_checkpoint();                // a killed run loses at most the epoch under way
      }
    }
    epochs.finish();
    std::fprintf(stderr, "[train] IL: %d demonstrations stored (%lld samples), loss %.5f -> %.5f\n", il_stored_,
                 static_cast<long long>(memory_->size()), first_il_loss_, last_il_loss_);
    sgd_.reset();  // CrowdNav builds a new optimizer for the RL learning rate
    return true;
  }

  bool validated_at(int rl_episode) const {
    return !history_.empty() && history_.back().at("rl_episode").get<int>() == rl_episode;
  }

  // A validation, recorded; the best one's weights are kept (keep_best).
  void validate() {
    history_.push_back(validate_now());
    const json& v = history_.back();
    if (best_.is_null() || v.at("reward").get<double>() > best_.at("reward").get<double>()) {
      best_ = v;
      best_net_.copy_from(net_);
    }
  }

  json validate_now() {
    acting_->sync(net_);
    model::ValuePolicy policy(model_, acting_);
    policy.set_exploration(false, 0.0);
    std::vector<sim::EpisodeRecord> recs;
    for (int c = 0; c < s_.val_cases; ++c) {
      Episode ep = run_episode(policy, sim::Phase::kVal, static_cast<std::uint32_t>(c), false, nullptr);
      sim::EpisodeRecord r;
      r.outcome = ep.outcome;
      r.time = ep.time;
      for (std::size_t t = 0; t < ep.rewards.size(); ++t) {
        r.reward += std::pow(o_.gamma, static_cast<double>(t) * o_.env.time_step * o_.env.robot_v_pref) * ep.rewards[t];
      }
      recs.push_back(r);
    }
    const sim::RunSummary s = sim::summarize(recs, o_.env);
    json j = {{"rl_episode", rl_episode_},
              {"success", s.success},
              {"collision", s.collision},
              {"nav_time", s.nav_time},
              {"reward", s.reward}};
    std::fprintf(stderr, "[train] validation at RL episode %d: success %.2f collision %.2f time %.2f reward %.4f\n",
                 rl_episode_, s.success, s.collision, s.nav_time, s.reward);
    return j;
  }

  // TD(0) targets from the target network: r_i + gamma_bar * V'(s_{i+1}); the last is r_i.
  void store_td_targets(const Episode& ep) {
    const std::size_t row_block = static_cast<std::size_t>(train_humans_) * model_.arch.input_dim();
    const std::size_t steps = ep.rewards.size();
    std::vector<float> next_v(steps, 0.0f);
    if (steps > 1) {
      target_value_->values(ep.rows.data() + row_block, static_cast<int>(steps - 1), train_humans_, next_v.data());
    }
    for (std::size_t i = 0; i < steps; ++i) {
      const double value = i + 1 == steps ? ep.rewards[i] : ep.rewards[i] + discount() * next_v[i];
      memory_->push(ep.rows.data() + i * row_block, static_cast<float>(value));
    }
  }

  double epsilon_at(int episode) const {
    return episode < s_.epsilon_decay
               ? s_.epsilon_start + (s_.epsilon_end - s_.epsilon_start) / s_.epsilon_decay * episode
               : s_.epsilon_end;
  }

  // A checkpoint saved without its replay memory (slim_checkpoint) is resumed
  // by rebuilding the memory before anything trains. In imitation the memory
  // is the demonstrations, which are deterministic: collecting them again
  // makes the resumed run bit-identical to the uninterrupted one. In RL the
  // lost transitions came from earlier policies, which are gone: the memory
  // is refilled to its saved size with episodes of the checkpointed policy at
  // the current epsilon (train cases after all the schedule's, so no training
  // case repeats), TD targets from the checkpointed target network. From
  // there the run is a close relative of the uninterrupted one, not a copy.
  void rebuild_memory() {
    if (!il_demos_done_) return;  // nothing was in it
    if (!il_done_) {
      il_demos_done_ = false;
      il_stored_ = 0;
      collect_demonstrations();
      std::fprintf(stderr, "[train] replay memory rebuilt: the %d demonstrations collected again (%lld samples)\n",
                   il_stored_, static_cast<long long>(memory_->size()));
      return;
    }
    acting_->sync(net_);
    target_value_->sync(target_);
    model::ValuePolicy policy(model_, acting_);
    policy.set_exploration(true, epsilon_at(rl_episode_));
    const int64_t want = std::min<int64_t>(memory_target_, s_.capacity);
    tools::ProgressLine progress("train " + std::string(model::to_string(o_.policy)) + " refill memory",
                                 static_cast<unsigned>(want), o_.progress);
    // An episode that ends in success or collision stores one transition per
    // step (~45 in CrowdNav's world); timeouts store nothing. Budgeting 20 per
    // episode leaves room for half of them to time out; a policy that times
    // out more stops the refill with a smaller memory rather than running on.
    const int64_t max_episodes = want / 20 + 5;
    int episodes = 0;
    for (; memory_->size() < want && episodes < max_episodes; ++episodes) {
      const std::uint32_t index = static_cast<std::uint32_t>(refill_first_case_ + episodes);
      const Episode ep = run_episode(policy, sim::Phase::kTrain, index, true, &policy);
      if (ep.outcome != sim::EpisodeOutcome::kTimeout) store_td_targets(ep);
      progress.update(static_cast<unsigned>(std::min<int64_t>(memory_->size(), want)),
                      "episodes " + std::to_string(episodes + 1));
    }
    progress.finish();
    const bool initial_fill = o_.init && !o_.resume;  // fine-tuning's first fill, not a slim-checkpoint refill
    std::fprintf(
        stderr, "[train] replay memory refilled: %lld transitions (%lld %s) from %d episodes of %s (eps %.3f)\n",
        static_cast<long long>(memory_->size()), static_cast<long long>(want), initial_fill ? "wanted" : "saved",
        episodes, initial_fill ? "the initial weights' policy" : "the checkpointed policy", epsilon_at(rl_episode_));
  }

  bool reinforcement() {
    model::ValuePolicy policy(model_, acting_);
    tools::ProgressLine progress("train " + std::string(model::to_string(o_.policy)) + " RL",
                                 static_cast<unsigned>(s_.rl_episodes), o_.progress);
    progress.set_already_done(static_cast<unsigned>(rl_episode_));  // resumed: rate over this run's episodes
    acting_->sync(net_);
    target_value_->sync(target_);
    while (rl_episode_ < s_.rl_episodes) {
      // Validation before the stop checks: a run stopped at a validation
      // episode has that validation (for --keep-best), and its resumed run
      // does not repeat it. Validation leaves the training state untouched.
      if (rl_episode_ % s_.evaluation_interval == 0 && s_.val_cases > 0 && !validated_at(rl_episode_)) validate();
      if (out_of_time() || (o_.stop_at_rl_episode > 0 && rl_episode_ >= o_.stop_at_rl_episode)) return false;
      const double eps = epsilon_at(rl_episode_);
      policy.set_exploration(true, eps);
      const double episode_start = elapsed();
      // Train cases continue after the IL ones (CrowdNav's shared counter).
      const Episode ep = run_episode(policy, sim::Phase::kTrain,
                                     static_cast<std::uint32_t>(first_rl_case_ + rl_episode_), true, &policy);
      recent_.push_back(ep.outcome == sim::EpisodeOutcome::kSuccess ? 1 : 0);
      if (recent_.size() > 100) recent_.erase(recent_.begin());
      if (ep.outcome != sim::EpisodeOutcome::kTimeout) store_td_targets(ep);
      const double loss = optimize_batches(s_.train_batches, s_.rl_learning_rate);
      acting_->sync(net_);
      ++rl_episode_;
      rl_time_ += elapsed() - episode_start;
      ++rl_timed_;
      if (rl_episode_ % s_.target_update_interval == 0) {
        target_.copy_from(net_);
        target_value_->sync(target_);
      }
      if (rl_episode_ % s_.checkpoint_interval == 0) save_checkpoint();
      double rate = 0.0;
      for (int x : recent_) rate += x;
      char extra[96];
      std::snprintf(extra, sizeof extra, "eps %.3f  success(last %zu) %.2f  loss %.5f", eps, recent_.size(),
                    recent_.empty() ? 0.0 : rate / static_cast<double>(recent_.size()), loss);
      progress.update(static_cast<unsigned>(rl_episode_), extra);
    }
    progress.finish();
    if (s_.val_cases > 0 && !validated_at(rl_episode_)) validate();
    save_checkpoint();
    return true;
  }

  void save_checkpoint() {
    torch::serialize::OutputArchive a;
    for (const auto& [name, p] : net_.named_parameters()) a.write("model." + name, p.detach());
    for (const auto& [name, p] : target_.named_parameters()) a.write("target." + name, p.detach());
    if (!best_.is_null()) {
      const std::vector<torch::Tensor> best = best_net_.parameters();
      for (std::size_t i = 0; i < best.size(); ++i) a.write("best." + std::to_string(i), best[i].detach());
    }
    auto& bufs = sgd_.buffers();
    for (std::size_t i = 0; i < bufs.size(); ++i) a.write("momentum." + std::to_string(i), bufs[i]);
    // Only the filled part of the replay memory (a fresh one is mostly zeros).
    a.write("memory.states", memory_->states().slice(0, 0, memory_->size()));
    a.write("memory.values", memory_->values().slice(0, 0, memory_->size()));
    std::ostringstream rng;
    rng << gen_;
    const json meta = {{"il_done", il_done_},
                       {"il_demos_done", il_demos_done_},
                       {"il_epoch", il_epoch_},
                       {"il_stored", il_stored_},
                       {"il_losses", il_losses_},
                       {"rl_episode", rl_episode_},
                       {"memory_size", memory_->size()},
                       {"memory_head", memory_->head()},
                       {"wall_seconds", wall_before_ + elapsed()},
                       {"first_il_loss", first_il_loss_},
                       {"last_il_loss", last_il_loss_},
                       {"history", history_},
                       {"best", best_},
                       {"recent", recent_},
                       {"rng", rng.str()},
                       {"options", options_json()}};
    a.write("meta", string_tensor(meta.dump()));
    const std::string tmp = checkpoint_ + ".tmp";
    a.save_to(tmp);
    std::filesystem::rename(tmp, checkpoint_);
  }

  json options_json() const {
    json j = {{"policy", model::to_string(o_.policy)},
              {"with_local_map", o_.with_local_map},
              {"env", model::world_config_to_json(o_.env)},
              {"actions",
               {{"speed_samples", o_.actions.speed_samples},
                {"rotation_samples", o_.actions.rotation_samples},
                {"include_stop", o_.actions.include_stop}}},
              {"lookahead", model::to_string(o_.lookahead)},
              {"gamma", o_.gamma},
              {"seed", o_.seed},
              {"schedule", to_json(s_)}};
    if (o_.init) j["init_weights"] = o_.init_label;  // absent otherwise, so older checkpoints still match
    if (o_.widths.any()) {                           // likewise
      j["widths"] = {{"mlp1", o_.widths.mlp1},
                     {"mlp2", o_.widths.mlp2},
                     {"attention", o_.widths.attention},
                     {"attention2", o_.widths.attention2},
                     {"mlp3", o_.widths.mlp3}};
    }
    return j;
  }

  void load_checkpoint() {
    if (!std::filesystem::exists(checkpoint_)) {
      throw ConfigError("--resume: no checkpoint at " + checkpoint_ + " (start without --resume)");
    }
    torch::serialize::InputArchive a;
    a.load_from(checkpoint_);
    auto read = [&](const std::string& key) { return read_tensor(a, key); };
    const json meta = json::parse(tensor_string(read("meta")));
    if (meta.at("options") != options_json()) {
      throw ConfigError("--resume: checkpoint " + checkpoint_ +
                        " was made with other options: " + meta.at("options").dump());
    }
    torch::NoGradGuard no_grad;
    for (auto& [name, p] : net_.named_parameters()) p.copy_(read("model." + name));
    for (auto& [name, p] : target_.named_parameters()) p.copy_(read("target." + name));
    auto& bufs = sgd_.buffers();
    for (std::size_t i = 0; i < bufs.size(); ++i) bufs[i].copy_(read("momentum." + std::to_string(i)));
    const int64_t size = meta.at("memory_size").get<int64_t>();
    if (size < 0 || size > s_.capacity) {
      throw ConfigError("--resume: checkpoint " + checkpoint_ + " is inconsistent (memory size " +
                        std::to_string(size) + ")");
    }
    if (meta.value("memory_saved", true)) {
      const torch::Tensor states = read("memory.states");
      const torch::Tensor values = read("memory.values");
      if (states.size(0) != size || values.size(0) != size) {
        throw ConfigError("--resume: checkpoint " + checkpoint_ + " is inconsistent (memory size)");
      }
      memory_->mutable_states().slice(0, 0, size).copy_(states);
      memory_->mutable_values().slice(0, 0, size).copy_(values);
      memory_->restore(size, meta.at("memory_head").get<int64_t>());
    } else {
      memory_->restore(0, 0);
      memory_target_ = size;
      rebuild_memory_ = true;
    }
    il_done_ = meta.at("il_done").get<bool>();
    // Checkpoints from before IL was resumable have no IL keys: IL is then done or redone.
    il_demos_done_ = meta.value("il_demos_done", il_done_);
    il_epoch_ = meta.value("il_epoch", il_done_ ? s_.il_epochs : 0);
    il_stored_ = meta.value("il_stored", 0);
    il_losses_ = meta.value("il_losses", std::vector<double>{});
    if (il_epoch_ < 0 || il_epoch_ > s_.il_epochs || (!il_demos_done_ && il_epoch_ != 0)) {
      throw ConfigError("--resume: checkpoint " + checkpoint_ + " is inconsistent (IL epoch " +
                        std::to_string(il_epoch_) + ")");
    }
    rl_episode_ = meta.at("rl_episode").get<int>();
    wall_before_ = meta.at("wall_seconds").get<double>();
    first_il_loss_ = meta.at("first_il_loss").get<double>();
    last_il_loss_ = meta.at("last_il_loss").get<double>();
    history_ = meta.at("history");
    best_ = meta.value("best", json());
    if (!best_.is_null()) {
      if (!best_.is_object() || !best_.contains("reward")) {
        throw ConfigError("--resume: checkpoint " + checkpoint_ + " is inconsistent (best validation)");
      }
      const std::vector<torch::Tensor> best = best_net_.parameters();
      for (std::size_t i = 0; i < best.size(); ++i) {
        const torch::Tensor t = read("best." + std::to_string(i));
        if (!t.sizes().equals(best[i].sizes())) {
          throw ConfigError("--resume: checkpoint " + checkpoint_ + " is inconsistent (best weights' shapes)");
        }
        best[i].copy_(t);
      }
    }
    recent_ = meta.at("recent").get<std::vector<int>>();
    std::istringstream rng(meta.at("rng").get<std::string>());
    rng >> gen_;
    if (!il_done_ && il_demos_done_) {
      std::fprintf(stderr,
                   "[train] resumed from %s: IL resumes at epoch %d of %d (%d done; demonstrations from the "
                   "checkpoint), %.0f s so far\n",
                   checkpoint_.c_str(), il_epoch_ + 1, s_.il_epochs, il_epoch_, wall_before_);
    } else {
      std::fprintf(stderr, "[train] resumed from %s: IL %s, RL episode %d, %.0f s so far\n", checkpoint_.c_str(),
                   il_done_ ? "done" : "to redo", rl_episode_, wall_before_);
    }
    if (!il_demos_done_) {  // an old checkpoint without the IL state: IL is redone from scratch
      memory_->restore(0, 0);
    }
    if (rebuild_memory_) {
      std::fprintf(stderr, "[train] %s was saved without its replay memory (%lld transitions): rebuilding it\n",
                   checkpoint_.c_str(), static_cast<long long>(memory_target_));
    }
  }

  TrainOptions o_;
  Schedule s_;
  model::Model model_;
  TorchValueNet net_, target_;
  TorchValueNet best_net_;  // net_ at the best validation (best_), when there is one
  Sgd sgd_;
  std::shared_ptr<SyncedFloatValue> acting_, target_value_;
  sim::CrowdWorld world_;
  std::mt19937_64 gen_;
  std::unique_ptr<Memory> memory_;
  int train_humans_ = 5;
  std::string checkpoint_;
  bool il_done_ = false;
  bool il_demos_done_ = false;     // the demonstrations are in the memory
  int il_epoch_ = 0;               // IL epochs done
  int il_stored_ = 0;              // demonstrations stored (non-timeout episodes)
  std::vector<double> il_losses_;  // mean loss of each IL epoch done
  int rl_episode_ = 0;
  bool rebuild_memory_ = false;  // resumed from a checkpoint without the memory, or fine-tuning
  int first_rl_case_ = 0;        // train case of RL episode 0
  int refill_first_case_ = 0;    // train case of a memory refill's first episode
  int init_cases_used_ = 0;      // fine-tuning: the train cases the initial weights used
  int64_t memory_target_ = 0;    // the memory size that checkpoint recorded
  double wall_before_ = 0.0;
  double il_epoch_seconds_ = 0.0;
  double rl_time_ = 0.0;
  long long rl_timed_ = 0;
  double first_il_loss_ = 0.0, last_il_loss_ = 0.0;
  json history_ = json::array();
  json best_;  // the best validation so far (null: none with weights)
  std::vector<int> recent_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace

SlimCheckpoint slim_checkpoint(const std::string& in_path, const std::string& out_path) {
  if (!std::filesystem::exists(in_path)) throw ConfigError(in_path + ": no such checkpoint");
  if (std::filesystem::absolute(in_path) == std::filesystem::absolute(out_path)) {
    throw ConfigError("--out: must differ from the input checkpoint");
  }
  torch::serialize::InputArchive in;
  try {
    in.load_from(in_path);
  } catch (const c10::Error&) {
    throw ConfigError(in_path + ": not a training checkpoint (not a torch archive)");
  }
  const std::vector<std::string> keys = in.keys();
  if (std::find(keys.begin(), keys.end(), "meta") == keys.end()) {
    throw ConfigError(in_path + ": not a training checkpoint (no meta record)");
  }
  auto read = [&](const std::string& key) { return read_tensor(in, key); };
  json meta;
  try {
    meta = json::parse(tensor_string(read("meta")));
  } catch (const json::exception& e) {
    throw ConfigError(in_path + ": meta record is not JSON (" + e.what() + ")");
  }
  if (!meta.is_object() || !meta.contains("memory_size") || !meta.contains("options")) {
    throw ConfigError(in_path + ": not a training checkpoint (meta lacks memory_size/options)");
  }
  SlimCheckpoint r;
  r.memory_size = meta.at("memory_size").get<long long>();
  r.rl_episode = meta.value("rl_episode", 0);
  torch::serialize::OutputArchive out;
  for (const std::string& key : keys) {
    if (key == "meta" || key.rfind("memory.", 0) == 0) continue;
    out.write(key, read(key));
  }
  meta["memory_saved"] = false;
  meta["memory_head"] = 0;
  out.write("meta", string_tensor(meta.dump()));
  const std::string tmp = out_path + ".tmp";
  out.save_to(tmp);
  std::filesystem::rename(tmp, out_path);
  r.bytes_in = static_cast<long long>(std::filesystem::file_size(in_path));
  r.bytes_out = static_cast<long long>(std::filesystem::file_size(out_path));
  return r;
}

TrainResult train(const TrainOptions& options) {
  sim::validate(options.env);
  if (!options.actions.valid())
    throw ConfigError("actions: speed_samples must be in [1, 16], rotation_samples in [1, 64]");
  if (options.out_path.empty()) throw ConfigError("--out: a weights file path is required");
  if (options.threads < 1 || options.threads > 64) throw ConfigError("--threads: must be in [1, 64]");
  torch::set_num_threads(options.threads);
  set_openblas_threads(options.threads);
  torch::manual_seed(options.seed);
  at::globalContext().setUserEnabledMkldnn(false);
  // The kernels decide the speed and the rounding (so the weights bit for bit).
  std::fprintf(stderr, "[train] OpenBLAS core: %s, %d thread%s\n",
               *openblas_core_name() ? openblas_core_name() : "(none)", options.threads,
               options.threads == 1 ? "" : "s");
  const std::string blas_note = openblas_core_note();
  if (!blas_note.empty()) std::fprintf(stderr, "[train] note: %s\n", blas_note.c_str());
  Trainer t(options);
  return t.run();
}

}  // namespace dsarl::trainer
