#include "dsarl/world/crowdnav_orca.hpp"

#include <array>
#include <cmath>

#include "dsarl/world/orca.hpp"

namespace dsarl::sim {

namespace {
orca::Vec2f to_float(double x, double y) { return {static_cast<float>(x), static_cast<float>(y)}; }
}  // namespace

Vec2d crowdnav_orca_velocity(const FullState& self, const ObservableState* others, std::size_t count,
                             const CrowdNavOrcaParams& params) {
  std::array<orca::Agent, orca::kMaxAgents> agents{};
  const std::size_t total = count + 1 > agents.size() ? agents.size() : count + 1;

  orca::Agent& me = agents[0];
  me.position = to_float(self.px, self.py);
  me.velocity = to_float(self.vx, self.vy);
  me.radius = static_cast<float>(self.radius + params.radius_margin + params.safety_space);
  me.max_speed = static_cast<float>(self.v_pref);
  // Preferred velocity: toward the goal, unit length if longer than 1 (not
  // v_pref: max_speed clips it in the linear program). Computed in double
  // like numpy, then rounded.
  const double dx = self.gx - self.px;
  const double dy = self.gy - self.py;
  const double speed = std::sqrt(dx * dx + dy * dy);
  me.pref_velocity = speed > 1.0 ? to_float(dx / speed, dy / speed) : to_float(dx, dy);

  for (std::size_t i = 1; i < total; ++i) {
    const ObservableState& o = others[i - 1];
    orca::Agent& a = agents[i];
    a.position = to_float(o.px, o.py);
    a.velocity = to_float(o.vx, o.vy);
    a.radius = static_cast<float>(o.radius + params.radius_margin + params.safety_space);
    a.max_speed = static_cast<float>(params.others_max_speed);
    a.pref_velocity = orca::Vec2f{0.0f, 0.0f};
  }

  orca::Params p;
  p.time_step = static_cast<float>(params.time_step);
  p.neighbor_dist = static_cast<float>(params.neighbor_dist);
  p.max_neighbors = params.max_neighbors;
  p.time_horizon = static_cast<float>(params.time_horizon);
  const orca::Vec2f v = orca::compute_new_velocity(agents.data(), total, 0, p);
  return {static_cast<double>(v.x), static_cast<double>(v.y)};
}

}  // namespace dsarl::sim
