// What the trainer and the distiller share: checkpoint records (strings in
// uint8 tensors), the time stamp of a model card, and a float-reference copy
// of a torch network for acting in the world.
#pragma once

#include <cstring>
#include <ctime>
#include <string>
#include <utility>

#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include "dsarl/model/value_net.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/trainer/torch_value_net.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::trainer::support {

using nlohmann::json;

// A float-reference value function kept in step with the torch parameters.
class SyncedFloatValue final : public model::BatchValueFunction {
 public:
  explicit SyncedFloatValue(model::Model m) : model_(std::move(m)), net_(model_) {}
  void sync(const TorchValueNet& net) {
    net.store_into(model_);
    net_ = model::ValueNetwork(model_);
  }
  void values(const float* rows, int batch, int humans, float* out) override { net_.values(rows, batch, humans, out); }

 private:
  model::Model model_;
  model::ValueNetwork net_;
};

inline std::string iso_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

inline torch::Tensor string_tensor(const std::string& s) {
  torch::Tensor t = torch::empty({static_cast<int64_t>(s.size())}, torch::kUInt8);
  std::memcpy(t.data_ptr<uint8_t>(), s.data(), s.size());
  return t;
}

// A fresh tensor for every read: InputArchive::read re-seats a defined
// tensor onto the stored one, which would alias earlier reads.
inline torch::Tensor read_tensor(torch::serialize::InputArchive& a, const std::string& key) {
  torch::Tensor t;
  a.read(key, t);
  return t;
}

inline std::string tensor_string(const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous();
  return std::string(reinterpret_cast<const char*>(c.data_ptr<uint8_t>()), static_cast<std::size_t>(c.numel()));
}

// A schedule file's keys onto a schedule struct: a key not in `known`, a
// value that is not a number or out of range is a sim::ConfigError
// "PREFIX.key: why".
class ScheduleReader {
 public:
  ScheduleReader(const json& j, const json& known, std::string prefix) : j_(j), prefix_(std::move(prefix)) {
    if (!j.is_object()) throw sim::ConfigError(prefix_ + ": must be a JSON object");
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!known.contains(it.key())) throw sim::ConfigError(prefix_ + "." + it.key() + ": unknown key");
      if (!it.value().is_number()) throw sim::ConfigError(prefix_ + "." + it.key() + ": must be a number");
    }
  }
  void integer(const char* k, int& v, int lo, int hi) const {
    if (!j_.contains(k)) return;
    if (!j_.at(k).is_number_integer()) throw sim::ConfigError(prefix_ + "." + k + ": must be an integer");
    const auto x = j_.at(k).get<long long>();
    if (x < lo || x > hi) out_of_range(k, std::to_string(lo), std::to_string(hi));
    v = static_cast<int>(x);
  }
  void number(const char* k, double& v, double lo, double hi) const {
    if (!j_.contains(k)) return;
    const double x = j_.at(k).get<double>();
    if (!(x >= lo && x <= hi)) out_of_range(k, std::to_string(lo), std::to_string(hi));
    v = x;
  }

 private:
  [[noreturn]] void out_of_range(const char* k, const std::string& lo, const std::string& hi) const {
    throw sim::ConfigError(prefix_ + "." + k + ": must be in [" + lo + ", " + hi + "]");
  }
  const json& j_;
  std::string prefix_;
};

// JSON text as JSON, or as a string when it does not parse (old or hand-made provenance).
inline json json_or_text(const std::string& text) {
  json j = json::parse(text, nullptr, false);
  return j.is_discarded() ? json(text) : j;
}

}  // namespace dsarl::trainer::support
