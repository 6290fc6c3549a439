#include "dsarl/world/scenario.hpp"

#include <cmath>
#include <string>

namespace dsarl::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

double norm2(double x, double y) { return std::sqrt(x * x + y * y); }

FullState new_human(const ScenarioParams& p, NumpyRandomState& rng) {
  FullState h;
  h.radius = p.human_radius;
  h.v_pref = p.human_v_pref;
  if (p.randomize_attributes) {
    // agent.py sample_random_attributes(): v_pref first, then radius.
    h.v_pref = rng.uniform(0.5, 1.5);
    h.radius = rng.uniform(0.3, 0.5);
  }
  return h;
}

[[noreturn]] void give_up(const char* scenario, int index, int attempts) {
  throw SceneError(
      std::string("cannot place human ") + std::to_string(index) + " in " + scenario + " after " +
      std::to_string(attempts) +
      " tries: the scene is too crowded for its size (raise circle_radius/square_width or lower human_num)");
}

FullState circle_crossing_human(const ScenarioParams& p, const FullState& robot, const std::vector<FullState>& humans,
                                NumpyRandomState& rng) {
  FullState h = new_human(p, rng);
  double px = 0.0, py = 0.0;
  for (int attempt = 0;; ++attempt) {
    if (attempt >= p.max_attempts_per_human) give_up("circle_crossing", static_cast<int>(humans.size()), attempt);
    const double angle = rng.random() * kPi * 2.0;
    // Noise so the robot meets every kind of crossing (crowd_sim.py).
    const double px_noise = (rng.random() - 0.5) * h.v_pref;
    const double py_noise = (rng.random() - 0.5) * h.v_pref;
    px = p.circle_radius * std::cos(angle) + px_noise;
    py = p.circle_radius * std::sin(angle) + py_noise;
    bool collide = false;
    // Clear of every agent already placed (robot first), both its position and its goal.
    auto clashes = [&](const FullState& a) {
      const double min_dist = h.radius + a.radius + p.discomfort_dist;
      return norm2(px - a.px, py - a.py) < min_dist || norm2(px - a.gx, py - a.gy) < min_dist;
    };
    if (clashes(robot)) {
      collide = true;
    } else {
      for (const FullState& a : humans) {
        if (clashes(a)) {
          collide = true;
          break;
        }
      }
    }
    if (!collide) break;
  }
  h.px = px;
  h.py = py;
  h.gx = -px;
  h.gy = -py;
  return h;
}

FullState square_crossing_human(const ScenarioParams& p, const FullState& robot, const std::vector<FullState>& humans,
                                NumpyRandomState& rng) {
  FullState h = new_human(p, rng);
  const double sign = rng.random() > 0.5 ? -1.0 : 1.0;
  const int index = static_cast<int>(humans.size());
  // Clear of every agent already placed (robot first), comparing with the
  // point that `at` picks: positions for the start, goals for the goal.
  auto clear_of_all = [&](double x, double y, Vec2d (*at)(const FullState&)) {
    auto clear = [&](const FullState& a) {
      const Vec2d q = at(a);
      return !(norm2(x - q.x, y - q.y) < h.radius + a.radius + p.discomfort_dist);
    };
    if (!clear(robot)) return false;
    for (const FullState& a : humans) {
      if (!clear(a)) return false;
    }
    return true;
  };
  auto position = [](const FullState& a) { return Vec2d{a.px, a.py}; };
  auto goal = [](const FullState& a) { return Vec2d{a.gx, a.gy}; };
  // Start on one side.
  for (int attempt = 0;; ++attempt) {
    if (attempt >= p.max_attempts_per_human) give_up("square_crossing", index, attempt);
    h.px = rng.random() * p.square_width * 0.5 * sign;
    h.py = (rng.random() - 0.5) * p.square_width;
    if (clear_of_all(h.px, h.py, position)) break;
  }
  // Goal on the opposite side.
  for (int attempt = 0;; ++attempt) {
    if (attempt >= p.max_attempts_per_human) give_up("square_crossing", index, attempt);
    h.gx = rng.random() * p.square_width * 0.5 * -sign;
    h.gy = (rng.random() - 0.5) * p.square_width;
    if (clear_of_all(h.gx, h.gy, goal)) break;
  }
  return h;
}

}  // namespace

const char* to_string(Scenario s) {
  switch (s) {
    case Scenario::kCircleCrossing: return "circle_crossing";
    case Scenario::kSquareCrossing: return "square_crossing";
  }
  return "?";
}

void generate_humans(Scenario scenario, const ScenarioParams& params, const FullState& robot, int count,
                     NumpyRandomState& rng, std::vector<FullState>& humans) {
  for (int i = 0; i < count; ++i) {
    FullState h = scenario == Scenario::kCircleCrossing ? circle_crossing_human(params, robot, humans, rng)
                                                        : square_crossing_human(params, robot, humans, rng);
    h.vx = 0.0;
    h.vy = 0.0;
    h.theta = 0.0;
    humans.push_back(h);
  }
}

}  // namespace dsarl::sim
