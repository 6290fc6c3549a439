// Agents of the crowd world: the robot and the humans. Holonomic kinematics,
// double precision, as CrowdNav's Agent (crowd_sim/envs/utils/agent.py).
#pragma once

namespace dsarl::sim {

struct Vec2d {
  double x = 0.0;
  double y = 0.0;
};

// What other agents can observe of an agent.
struct ObservableState {
  double px = 0.0, py = 0.0;
  double vx = 0.0, vy = 0.0;
  double radius = 0.0;
};

// What an agent knows of itself.
struct FullState {
  double px = 0.0, py = 0.0;
  double vx = 0.0, vy = 0.0;
  double radius = 0.0;
  double gx = 0.0, gy = 0.0;
  double v_pref = 0.0;
  double theta = 0.0;

  ObservableState observable() const { return {px, py, vx, vy, radius}; }
};

// Holonomic step: position advances by the commanded velocity, which becomes
// the agent's velocity (agent.py step(), compute_position()).
inline void step_holonomic(FullState& s, Vec2d velocity, double dt) {
  s.px = s.px + velocity.x * dt;
  s.py = s.py + velocity.y * dt;
  s.vx = velocity.x;
  s.vy = velocity.y;
}

}  // namespace dsarl::sim
