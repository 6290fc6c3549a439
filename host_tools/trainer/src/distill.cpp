#include "dsarl/trainer/distill.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <vector>

#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include "dsarl/evaluation/progress.hpp"
#include "dsarl/model/random_init.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/trainer/openblas_core.hpp"
#include "dsarl/trainer/torch_value_net.hpp"
#include "training_support.hpp"

namespace dsarl::trainer {

using nlohmann::json;
using sim::ConfigError;

json to_json(const DistillSchedule& s) {
  return json{{"rounds", s.rounds},
              {"episodes_per_round", s.episodes_per_round},
              {"epochs_per_round", s.epochs_per_round},
              {"batch_states", s.batch_states},
              {"learning_rate", s.learning_rate},
              {"drive_epsilon", s.drive_epsilon},
              {"val_cases", s.val_cases},
              {"max_states", s.max_states}};
}

DistillSchedule distill_schedule_from_json(const json& j, DistillSchedule s) {
  const support::ScheduleReader r(j, to_json(s), "distill_schedule");
  r.integer("rounds", s.rounds, 1, 1000);
  r.integer("episodes_per_round", s.episodes_per_round, 1, 1000000);
  r.integer("epochs_per_round", s.epochs_per_round, 0, 1000);
  r.integer("batch_states", s.batch_states, 1, 4096);
  r.number("learning_rate", s.learning_rate, 1e-9, 1.0);
  r.number("drive_epsilon", s.drive_epsilon, 0.0, 1.0);
  r.integer("val_cases", s.val_cases, 1, 100);  // the validation set has 100 cases
  r.integer("max_states", s.max_states, 1, 100000000);
  return s;
}

namespace {

using support::read_tensor;
using support::string_tensor;
using support::SyncedFloatValue;
using support::tensor_string;

constexpr int kRobotFields = 9;  // FullState: px py vx vy radius gx gy v_pref theta
constexpr int kHumanFields = 5;  // ObservableState: px py vx vy radius

// The states gathered so far: each a robot and its humans (the lookahead rows
// are rebuilt from them, so a state costs ~60 numbers instead of ~24,000),
// with the teacher's value of every action's lookahead state and the
// reward estimates, in a bounded first-in first-out store.
class StateStore {
 public:
  StateStore(int humans, int actions, int capacity) : humans_(humans), actions_(actions), capacity_(capacity) {}
  int state_width() const { return kRobotFields + kHumanFields * humans_; }
  long long size() const { return static_cast<long long>(v_.size()) / actions_; }

  void push(const std::vector<double>& state, const std::vector<float>& v, const std::vector<double>& r) {
    state_.insert(state_.end(), state.begin(), state.end());
    v_.insert(v_.end(), v.begin(), v.end());
    for (double x : r) r_.push_back(static_cast<float>(x));
    if (size() > capacity_) {
      state_.erase(state_.begin(), state_.begin() + state_width());
      v_.erase(v_.begin(), v_.begin() + actions_);
      r_.erase(r_.begin(), r_.begin() + actions_);
    }
  }
  const double* state(long long i) const { return state_.data() + i * state_width(); }
  const float* teacher_values(long long i) const { return v_.data() + i * actions_; }
  const float* rewards(long long i) const { return r_.data() + i * actions_; }

  void save(torch::serialize::OutputArchive& a) const {
    a.write("data.states", torch::tensor(state_, torch::kFloat64));
    a.write("data.values", torch::tensor(v_, torch::kFloat32));
    a.write("data.rewards", torch::tensor(r_, torch::kFloat32));
  }
  void load(torch::serialize::InputArchive& a, const std::string& origin) {
    const torch::Tensor s = read_tensor(a, "data.states").contiguous();
    const torch::Tensor v = read_tensor(a, "data.values").contiguous();
    const torch::Tensor r = read_tensor(a, "data.rewards").contiguous();
    if (s.numel() % state_width() != 0 || v.numel() % actions_ != 0 || r.numel() != v.numel() ||
        s.numel() / state_width() != v.numel() / actions_) {
      throw ConfigError("--resume: checkpoint " + origin + " is inconsistent (stored states)");
    }
    state_.assign(s.data_ptr<double>(), s.data_ptr<double>() + s.numel());
    v_.assign(v.data_ptr<float>(), v.data_ptr<float>() + v.numel());
    r_.assign(r.data_ptr<float>(), r.data_ptr<float>() + r.numel());
  }

 private:
  int humans_, actions_;
  long long capacity_;
  std::vector<double> state_;
  std::vector<float> v_, r_;
};

std::vector<double> encode_state(const sim::FullState& r, const std::vector<sim::ObservableState>& humans) {
  std::vector<double> s = {r.px, r.py, r.vx, r.vy, r.radius, r.gx, r.gy, r.v_pref, r.theta};
  for (const sim::ObservableState& h : humans) s.insert(s.end(), {h.px, h.py, h.vx, h.vy, h.radius});
  return s;
}

void decode_state(const double* s, int humans, sim::FullState& r, std::vector<sim::ObservableState>& hs) {
  r = {};
  r.px = s[0], r.py = s[1], r.vx = s[2], r.vy = s[3], r.radius = s[4];
  r.gx = s[5], r.gy = s[6], r.v_pref = s[7], r.theta = s[8];
  hs.resize(static_cast<std::size_t>(humans));
  for (int i = 0; i < humans; ++i) {
    const double* h = s + kRobotFields + kHumanFields * i;
    hs[static_cast<std::size_t>(i)] = {h[0], h[1], h[2], h[3], h[4]};
  }
}

model::Model student_model(const DistillOptions& o) {
  if (!o.teacher) throw ConfigError("--teacher: a trained weights file is required");
  const model::Model& t = *o.teacher;
  if (t.arch.kind != model::PolicyKind::kSarl && t.arch.kind != model::PolicyKind::kDsarl) {
    throw ConfigError("--teacher: " + o.teacher_label + " is a " + model::to_string(t.arch.kind) +
                      " network; distillation takes a sarl or dsarl teacher");
  }
  if (t.lookahead != model::LookaheadMode::kConstantVelocity) {
    throw ConfigError("--teacher: " + o.teacher_label +
                      " uses the oracle lookahead; a board can only run constant_velocity");
  }
  if (t.env.human_num < 1) throw ConfigError("--teacher: " + o.teacher_label + "'s world has no humans to learn from");
  model::Model m = model::random_model(with_widths(t.arch, o.widths), t.actions, t.env, t.lookahead, o.seed);
  m.gamma = t.gamma;
  return m;
}

class Distiller {
 public:
  explicit Distiller(const DistillOptions& o)
      : o_(o),
        s_(o.schedule),
        student_(student_model(o)),
        teacher_(*o.teacher),
        net_(student_),
        best_net_(student_),
        adam_(net_.parameters(), torch::optim::AdamOptions(o.schedule.learning_rate)),
        acting_(std::make_shared<SyncedFloatValue>(student_)),
        world_(o.teacher->env),
        store_(o.teacher->env.human_num, o.teacher->actions.count(), o.schedule.max_states),
        gen_(o.seed ^ 0x5851f42d4c957f2dull) {
    checkpoint_ = o.checkpoint_path.empty() ? o.out_path + ".ckpt" : o.checkpoint_path;
    discount_ = std::pow(student_.gamma, student_.env.time_step * student_.env.robot_v_pref);
  }

  DistillResult run() {
    start_ = std::chrono::steady_clock::now();
    if (o_.resume) load_checkpoint();
    DistillResult r;
    while (round_ < s_.rounds) {
      if (!gathered_) {
        gather();
        gathered_ = true;
        save_checkpoint();
      }
      if (!fit()) return stopped(r);
      validate();
      ++round_;
      gathered_ = false;
      epoch_ = 0;
      save_checkpoint();
      if (round_ < s_.rounds && ((o_.stop_after_round > 0 && round_ >= o_.stop_after_round) || out_of_time())) {
        return stopped(r);
      }
    }
    r.finished = true;
    return finish(r);
  }

 private:
  double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }
  bool out_of_time() const { return o_.max_seconds > 0.0 && elapsed() >= o_.max_seconds; }
  int humans() const { return teacher_.env.human_num; }
  int actions() const { return teacher_.actions.count(); }

  DistillResult stopped(DistillResult& r) {
    save_checkpoint();
    std::fprintf(stderr, "[distill] stopping early: checkpoint %s (round %d of %d, epoch %d); rerun with --resume\n",
                 checkpoint_.c_str(), round_ + 1, s_.rounds, epoch_);
    return finish(r);
  }

  // The lookahead rows of stored state i (every action), into rows.
  void lookahead_of(long long i, std::vector<float>& rows, std::vector<double>& rewards) {
    sim::FullState robot;
    decode_state(store_.state(i), humans(), robot, humans_);
    lookahead(robot, humans_, rows, rewards);
  }
  void lookahead(const sim::FullState& robot, const std::vector<sim::ObservableState>& hs, std::vector<float>& rows,
                 std::vector<double>& rewards) {
    if (table_v_pref_ != robot.v_pref) {
      table_.resize(static_cast<std::size_t>(actions()));
      build_action_table(teacher_.actions, robot.v_pref, table_.data());
      table_v_pref_ = robot.v_pref;
    }
    model::constant_velocity_lookahead(student_.arch, table_, robot, hs, teacher_.env, rows, rewards);
  }

  // One round's visits: train cases [round * E, (round + 1) * E), the teacher
  // driving in round 0 and the student (epsilon-greedy) after. Every state
  // before a step is stored with the teacher's values of its lookahead.
  void gather() {
    std::shared_ptr<model::BatchValueFunction> teacher_value = std::make_shared<model::FloatValueFunction>(teacher_);
    acting_->sync(net_);
    const bool teacher_drives = round_ == 0;
    model::ValuePolicy driver(student_, teacher_drives ? teacher_value : acting_);
    driver.set_exploration(!teacher_drives && s_.drive_epsilon > 0.0, teacher_drives ? 0.0 : s_.drive_epsilon);
    tools::ProgressLine progress("distill round " + std::to_string(round_ + 1) + "/" + std::to_string(s_.rounds) +
                                     (teacher_drives ? " visits (teacher drives)" : " visits (student drives)"),
                                 static_cast<unsigned>(s_.episodes_per_round), o_.progress);
    std::vector<float> rows, tv(static_cast<std::size_t>(actions())), sv(tv.size());
    std::vector<double> rewards;
    long long agree = 0, valued = 0, before = store_.size();
    for (int e = 0; e < s_.episodes_per_round; ++e) {
      const auto index = static_cast<std::uint32_t>(round_ * s_.episodes_per_round + e);
      world_.reset(sim::Phase::kTrain, index, humans());
      driver.begin_episode(world_);
      sim::StepResult step;
      do {
        const sim::FullState robot = world_.robot();
        const std::vector<sim::ObservableState> hs = world_.observation();
        if (std::hypot(robot.px - robot.gx, robot.py - robot.gy) >= robot.radius && !hs.empty()) {
          lookahead(robot, hs, rows, rewards);
          teacher_value->values(rows.data(), actions(), humans(), tv.data());
          acting_->values(rows.data(), actions(), humans(), sv.data());
          agree += greedy(tv.data(), rewards) == greedy(sv.data(), rewards) ? 1 : 0;
          ++valued;
          store_.push(encode_state(robot, hs), tv, rewards);
        }
        step = world_.step(driver.act(world_));
      } while (!step.done);
      progress.update(static_cast<unsigned>(e + 1), std::to_string(store_.size() - before) + " states");
    }
    progress.finish();
    agreement_ = valued > 0 ? static_cast<double>(agree) / static_cast<double>(valued) : 0.0;
    gathered_states_ += valued;
    std::fprintf(stderr,
                 "[distill] round %d: %lld states visited (%lld kept); the student picks the teacher's action in "
                 "%.4f of them\n",
                 round_ + 1, valued, store_.size(), agreement_);
  }

  int greedy(const float* v, const std::vector<double>& rewards) const {
    int best = 0;
    double best_q = -std::numeric_limits<double>::infinity();
    for (int a = 0; a < actions(); ++a) {
      const double q = rewards[static_cast<std::size_t>(a)] + discount_ * v[a];
      if (q > best_q) {
        best_q = q;
        best = a;
      }
    }
    return best;
  }

  // The round's epochs over every stored state; false: out of time (at an epoch boundary).
  bool fit() {
    tools::ProgressLine progress("distill round " + std::to_string(round_ + 1) + " epochs",
                                 static_cast<unsigned>(s_.epochs_per_round), o_.progress);
    progress.set_already_done(static_cast<unsigned>(epoch_));
    while (epoch_ < s_.epochs_per_round) {
      if (out_of_time()) return false;
      last_loss_ = epoch();
      if (round_ == 0 && epoch_ == 0) first_loss_ = last_loss_;
      ++epoch_;
      char extra[48];
      std::snprintf(extra, sizeof extra, "loss %.3g", last_loss_);
      progress.update(static_cast<unsigned>(epoch_), extra);
      if (epoch_ < s_.epochs_per_round) save_checkpoint();
    }
    progress.finish();
    return true;
  }

  double epoch() {
    const long long n = store_.size();
    std::vector<long long> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), 0LL);
    std::shuffle(order.begin(), order.end(), gen_);
    const int dim = student_.arch.input_dim();
    const std::size_t block = static_cast<std::size_t>(actions()) * humans() * dim;
    std::vector<float> x, rows, y;
    std::vector<double> rewards;
    double total = 0.0;
    long long batches = 0;
    for (long long at = 0; at < n; at += s_.batch_states) {
      const long long end = std::min(n, at + s_.batch_states);
      const long long b = end - at;
      x.resize(static_cast<std::size_t>(b) * block);
      y.resize(static_cast<std::size_t>(b * actions()));
      for (long long k = 0; k < b; ++k) {
        const long long i = order[static_cast<std::size_t>(at + k)];
        lookahead_of(i, rows, rewards);
        std::copy(rows.begin(), rows.end(), x.begin() + static_cast<std::ptrdiff_t>(k * block));
        std::copy_n(store_.teacher_values(i), actions(), y.begin() + k * actions());
      }
      const torch::Tensor xt = torch::from_blob(x.data(), {b * actions(), humans(), dim}, torch::kFloat32);
      const torch::Tensor yt = torch::from_blob(y.data(), {b * actions()}, torch::kFloat32);
      adam_.zero_grad();
      const torch::Tensor loss = torch::mse_loss(net_.forward(xt), yt);
      loss.backward();
      adam_.step();
      total += loss.item<double>();
      ++batches;
    }
    return batches > 0 ? total / static_cast<double>(batches) : 0.0;
  }

  // The student on the validation cases, the same run and score as the
  // trainer's validation; the highest reward's weights are kept.
  void validate() {
    acting_->sync(net_);
    model::ValuePolicy policy(student_, acting_);
    std::vector<sim::EpisodeRecord> recs;
    for (int c = 0; c < s_.val_cases; ++c) {
      recs.push_back(sim::run_episode(world_, policy, sim::Phase::kVal, static_cast<std::uint32_t>(c),
                                      sim::EpisodeOptions{student_.gamma, nullptr}));
    }
    const sim::RunSummary s = sim::summarize(recs, teacher_.env);
    const json v = {{"round", round_ + 1},  // 1-based, as the progress lines count
                    {"success", s.success},   {"collision", s.collision}, {"nav_time", s.nav_time},
                    {"reward", s.reward},     {"loss", last_loss_},       {"teacher_agreement", agreement_},
                    {"states", store_.size()}};
    history_.push_back(v);
    if (best_.is_null() || s.reward > best_.at("reward").get<double>()) {
      best_ = v;
      best_net_.copy_from(net_);
    }
    std::fprintf(stderr, "[distill] validation after round %d: success %.2f collision %.2f time %.2f reward %.4f\n",
                 round_ + 1, s.success, s.collision, s.nav_time, s.reward);
  }

  DistillResult finish(DistillResult& r) {
    (best_.is_null() ? net_ : best_net_).store_into(student_);
    model::Provenance& p = student_.provenance;
    p.source = "distilled";
    p.trainer_version = "dsarl " DSARL_VERSION;
    p.seed = o_.seed;
    p.schedule = to_json(s_).dump();
    p.wall_seconds = wall_before_ + elapsed();
    p.created = support::iso_now();
    const model::Provenance& tp = teacher_.provenance;
    const json notes = {
        {"teacher",
         {{"weights", o_.teacher_label},
          {"source", tp.source},
          {"seed", tp.seed},
          {"wall_seconds", tp.wall_seconds},
          {"created", tp.created}}},
        {"data", "states visited on train cases [0, " + std::to_string(round_ * s_.episodes_per_round) +
                     "): round 0 by the teacher, later rounds by the student; teacher values of every action's "
                     "constant-velocity lookahead state"},
        {"states_gathered", gathered_states_},
        {"loss_first_epoch", first_loss_},
        {"loss_last_epoch", last_loss_},
        {"validation", history_},
        {"weights_from", best_.is_null() ? json{{"selected", "last"}}
                                         : json{{"selected", "best validation reward"}, {"validation", best_}}},
        {"openblas_core", openblas_core_name()},
        {"finished", r.finished},
        {"train_cases_used", round_ * s_.episodes_per_round}};
    p.notes = notes.dump();
    r.model = student_;
    r.rounds_done = round_;
    r.weights_from_round = best_.is_null() ? 0 : best_.at("round").get<int>();
    r.states = gathered_states_;
    r.wall_seconds = p.wall_seconds;
    r.first_loss = first_loss_;
    r.last_loss = last_loss_;
    r.teacher_agreement = agreement_;
    return r;
  }

  json options_json() const {
    return {{"teacher", o_.teacher_label},
            {"widths",
             {{"mlp1", student_.arch.mlp1},
              {"mlp2", student_.arch.mlp2},
              {"attention", student_.arch.attention},
              {"attention2", student_.arch.attention2},
              {"mlp3", student_.arch.mlp3}}},
            {"seed", o_.seed},
            {"schedule", to_json(s_)}};
  }

  void save_checkpoint() {
    torch::serialize::OutputArchive a;
    for (const auto& [name, t] : net_.named_parameters()) a.write("model." + name, t.detach());
    for (const auto& [name, t] : best_net_.named_parameters()) a.write("best." + name, t.detach());
    torch::serialize::OutputArchive adam;
    adam_.save(adam);
    a.write("adam", adam);
    store_.save(a);
    std::ostringstream rng;
    rng << gen_;
    const json meta = {{"round", round_},
                       {"gathered", gathered_},
                       {"epoch", epoch_},
                       {"history", history_},
                       {"best", best_},
                       {"agreement", agreement_},
                       {"loss", last_loss_},
                       {"first_loss", first_loss_},
                       {"states", gathered_states_},
                       {"wall_seconds", wall_before_ + elapsed()},
                       {"rng", rng.str()},
                       {"options", options_json()}};
    a.write("meta", string_tensor(meta.dump()));
    const std::string tmp = checkpoint_ + ".tmp";
    a.save_to(tmp);
    std::filesystem::rename(tmp, checkpoint_);
  }

  void load_checkpoint() {
    if (!std::filesystem::exists(checkpoint_)) {
      throw ConfigError("--resume: no checkpoint at " + checkpoint_ + " (start without --resume)");
    }
    torch::serialize::InputArchive a;
    try {
      a.load_from(checkpoint_);
    } catch (const c10::Error&) {
      throw ConfigError("--resume: " + checkpoint_ + " is not a distillation checkpoint (not a torch archive)");
    }
    json meta;
    try {
      meta = json::parse(tensor_string(read_tensor(a, "meta")));
      if (meta.at("options") != options_json()) {
        throw ConfigError("--resume: checkpoint " + checkpoint_ +
                          " was made with other options: " + meta.at("options").dump());
      }
      torch::NoGradGuard no_grad;
      for (auto& [name, t] : net_.named_parameters()) t.copy_(read_tensor(a, "model." + name));
      for (auto& [name, t] : best_net_.named_parameters()) t.copy_(read_tensor(a, "best." + name));
      torch::serialize::InputArchive adam;
      a.read("adam", adam);
      adam_.load(adam);
      store_.load(a, checkpoint_);
      round_ = meta.at("round").get<int>();
      gathered_ = meta.at("gathered").get<bool>();
      epoch_ = meta.at("epoch").get<int>();
      history_ = meta.at("history");
      best_ = meta.at("best");
      agreement_ = meta.at("agreement").get<double>();
      last_loss_ = meta.at("loss").get<double>();
      first_loss_ = meta.at("first_loss").get<double>();
      gathered_states_ = meta.at("states").get<long long>();
      wall_before_ = meta.at("wall_seconds").get<double>();
      std::istringstream rng(meta.at("rng").get<std::string>());
      rng >> gen_;
    } catch (const json::exception& e) {
      throw ConfigError("--resume: " + checkpoint_ + " is not a distillation checkpoint (" + e.what() + ")");
    } catch (const c10::Error&) {
      throw ConfigError("--resume: " + checkpoint_ + " is not a distillation checkpoint (a record is missing)");
    }
    if (round_ < 0 || round_ > s_.rounds || epoch_ < 0 || epoch_ > s_.epochs_per_round) {
      throw ConfigError("--resume: checkpoint " + checkpoint_ + " is inconsistent (round/epoch)");
    }
    std::fprintf(stderr, "[distill] resumed from %s: round %d of %d, %s, epoch %d; %.0f s so far\n",
                 checkpoint_.c_str(), round_ + 1, s_.rounds, gathered_ ? "visits done" : "visits to do", epoch_,
                 wall_before_);
  }

  DistillOptions o_;
  DistillSchedule s_;
  model::Model student_;
  model::Model teacher_;
  TorchValueNet net_, best_net_;
  torch::optim::Adam adam_;
  std::shared_ptr<SyncedFloatValue> acting_;
  sim::CrowdWorld world_;
  StateStore store_;
  std::mt19937_64 gen_;
  std::string checkpoint_;
  double discount_ = 1.0;
  std::vector<ActionVelocity> table_;
  double table_v_pref_ = -1.0;
  std::vector<sim::ObservableState> humans_;
  int round_ = 0, epoch_ = 0;
  bool gathered_ = false;
  long long gathered_states_ = 0;
  double agreement_ = 0.0, first_loss_ = 0.0, last_loss_ = 0.0, wall_before_ = 0.0;
  json history_ = json::array();
  json best_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace

DistillResult distill(const DistillOptions& options) {
  if (options.out_path.empty()) throw ConfigError("--out: a weights file path is required");
  if (options.threads < 1 || options.threads > 64) throw ConfigError("--threads: must be in [1, 64]");
  torch::set_num_threads(options.threads);
  set_openblas_threads(options.threads);
  torch::manual_seed(options.seed);
  at::globalContext().setUserEnabledMkldnn(false);
  Distiller d(options);
  return d.run();
}

}  // namespace dsarl::trainer
