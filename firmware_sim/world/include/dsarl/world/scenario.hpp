// CrowdNav's scenario generators (crowd_sim.py generate_*_human), drawing from
// the same numpy RNG stream in the same order, so test case i here has the
// same human starts and goals as CrowdNav's test case i.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <vector>

#include "dsarl/world/agent.hpp"
#include "dsarl/world/numpy_random.hpp"

namespace dsarl::sim {

enum class Scenario : std::uint8_t { kCircleCrossing, kSquareCrossing };

const char* to_string(Scenario s);

struct ScenarioParams {
  double circle_radius = 4.0;
  double square_width = 10.0;
  double discomfort_dist = 0.2;  // spawn clearance margin, from [reward]
  double human_radius = 0.3;
  double human_v_pref = 1.0;
  bool randomize_attributes = false;  // v_pref ~ U(0.5, 1.5), radius ~ U(0.3, 0.5)
  // CrowdNav retries forever; a scene that cannot be placed would hang, so we
  // give up after this many tries per human with SceneError. Never reached by
  // the standard scenes (a test checks their retry counts are far below).
  int max_attempts_per_human = 100000;
};

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Appends `count` humans to `humans`, after the robot has been placed.
// Uses `rng` exactly as CrowdNav's generator does.
void generate_humans(Scenario scenario, const ScenarioParams& params, const FullState& robot, int count,
                     NumpyRandomState& rng, std::vector<FullState>& humans);

}  // namespace dsarl::sim
