// CrowdNav's ORCA policy (crowd_sim/envs/policy/orca.py): each agent runs its
// own RVO2 simulator in which it is agent 0 and the agents it observes follow.
#pragma once

#include <cstddef>

#include "dsarl/world/agent.hpp"

namespace dsarl::sim {

struct CrowdNavOrcaParams {
  double time_step = 0.25;
  double safety_space = 0.0;  // 0 for humans and the test-time robot; 0.15 for IL demos
  // Fixed in CrowdNav's ORCA (configure() ignores the config file).
  double neighbor_dist = 10.0;
  std::size_t max_neighbors = 10;
  double time_horizon = 5.0;
  double others_max_speed = 1.0;  // the simulator's default maxSpeed, given to all observed agents
  double radius_margin = 0.01;    // every radius grows by 0.01 in CrowdNav's simulator
};

// Velocity the agent `self` chooses given the others it observes, in order.
// Agent 0: own radius + 0.01 + safety_space, max speed v_pref, preferred
// velocity toward the goal scaled to unit length if longer. Others: their
// radius + 0.01 + safety_space, max speed 1, preferred velocity 0. Inputs are
// rounded to float as RVO2 does; the float result is returned as double.
// count must be below orca::kMaxAgents (checked by the caller's config).
Vec2d crowdnav_orca_velocity(const FullState& self, const ObservableState* others, std::size_t count,
                             const CrowdNavOrcaParams& params);

}  // namespace dsarl::sim
