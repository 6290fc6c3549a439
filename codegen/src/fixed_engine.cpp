#include "dsarl/codegen/fixed_engine.hpp"

#include <cmath>

#include "dsarl/runtime/nn/qnet_hoisted.hpp"
#include "dsarl/runtime/nn/qnet_reference.hpp"

namespace dsarl::codegen {

namespace {
constexpr int kHostMaxHumans = q::kObservationCapacity;

bool convert(double v, Q16& out, const char* field, std::string* error) {
  if (!std::isfinite(v)) {
    if (error) *error = std::string(field) + " is not finite";
    return false;
  }
  if (std::fabs(v) >= 32767.0) {
    if (error) *error = std::string(field) + " = " + std::to_string(v) + " is beyond Q16.16";
    return false;
  }
  out = Q16::from_double(v);
  return true;
}

class ReferenceEngine final : public DecisionEngine {
 public:
  explicit ReferenceEngine(std::shared_ptr<const QuantizedPolicy> t)
      : tables_(std::move(t)), ws_(std::make_unique<q::ReferenceWorkspace<kHostMaxHumans>>()) {}
  void decide(const q::Observation& obs, q::Decision& out) override {
    q::decide_reference(tables_->policy, obs, out, *ws_);
  }
  const q::Policy* fixed_policy() const override { return &tables_->policy; }

 private:
  std::shared_ptr<const QuantizedPolicy> tables_;
  std::unique_ptr<q::ReferenceWorkspace<kHostMaxHumans>> ws_;
};

class HoistedEngine final : public DecisionEngine {
 public:
  using Workspace = q::HoistedWorkspace<kHostMaxHumans, q::kMaxLayerWidth, q::kMaxInputDim - kJointDim, 4>;
  explicit HoistedEngine(std::shared_ptr<const QuantizedPolicy> t)
      : tables_(std::move(t)), ws_(std::make_unique<Workspace>()) {}
  void decide(const q::Observation& obs, q::Decision& out) override {
    q::decide_hoisted(tables_->policy, obs, out, *ws_);
  }
  const q::Policy* fixed_policy() const override { return &tables_->policy; }

 private:
  std::shared_ptr<const QuantizedPolicy> tables_;
  std::unique_ptr<Workspace> ws_;
};
}  // namespace

bool to_observation(const sim::FullState& r, const std::vector<sim::ObservableState>& humans, q::Observation& out,
                    std::string* error) {
  if (humans.size() > static_cast<std::size_t>(q::kObservationCapacity)) {
    if (error)
      *error = std::to_string(humans.size()) + " humans exceed the observation capacity of " +
               std::to_string(q::kObservationCapacity);
    return false;
  }
  q::ObservedRobot& o = out.robot;
  if (!convert(r.px, o.px, "robot px", error) || !convert(r.py, o.py, "robot py", error) ||
      !convert(r.vx, o.vx, "robot vx", error) || !convert(r.vy, o.vy, "robot vy", error) ||
      !convert(r.radius, o.radius, "robot radius", error) || !convert(r.gx, o.gx, "robot gx", error) ||
      !convert(r.gy, o.gy, "robot gy", error) || !convert(r.v_pref, o.v_pref, "robot v_pref", error) ||
      !convert(r.theta, o.theta, "robot theta", error)) {
    return false;
  }
  out.human_count = static_cast<std::int32_t>(humans.size());
  for (std::size_t i = 0; i < humans.size(); ++i) {
    const sim::ObservableState& h = humans[i];
    q::ObservedHuman& d = out.humans[i];
    if (!convert(h.px, d.px, "human px", error) || !convert(h.py, d.py, "human py", error) ||
        !convert(h.vx, d.vx, "human vx", error) || !convert(h.vy, d.vy, "human vy", error) ||
        !convert(h.radius, d.radius, "human radius", error)) {
      return false;
    }
  }
  return true;
}

std::unique_ptr<DecisionEngine> make_engine(std::shared_ptr<const QuantizedPolicy> tables, EngineKind kind) {
  if (kind == EngineKind::kReference) return std::make_unique<ReferenceEngine>(std::move(tables));
  return std::make_unique<HoistedEngine>(std::move(tables));
}

sim::Vec2d FixedRobotPolicy::act(sim::CrowdWorld& world) {
  // ValuePolicy draws once per decision from the world's RNG (CrowdNav's
  // predict()); do the same so both engines see identical worlds.
  (void)world.rng().random();
  if (!to_observation(world.robot(), world.observation(), obs_, nullptr)) {
    ++invalid_;
    return {0.0, 0.0};
  }
  engine_->decide(obs_, decision_);
  if (decision_.status == q::DecisionStatus::kInvalidObservation) {
    ++invalid_;
    return {0.0, 0.0};
  }
  return {decision_.vx.to_double(), decision_.vy.to_double()};
}

}  // namespace dsarl::codegen
