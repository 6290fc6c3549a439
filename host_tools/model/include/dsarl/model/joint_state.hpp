// Turning a world state into the value network's input rows, with the one
// definition of the features in runtime/features.hpp.
#pragma once

#include <vector>

#include "dsarl/model/model.hpp"
#include "dsarl/world/agent.hpp"

namespace dsarl::model {

// Local maps of every human (humans x map size), built from the humans only.
void build_local_maps(const Architecture& arch, const std::vector<sim::ObservableState>& humans,
                      std::vector<float>& out);

// Rows [humans][input_dim]: rotate(robot, human_i) then, with local maps,
// human i's map (maps: from build_local_maps, or empty when not used).
// LSTM-RL rows are ordered by decreasing distance to the robot (closest last).
void build_joint_rows(const Architecture& arch, const sim::FullState& robot,
                      const std::vector<sim::ObservableState>& humans, const std::vector<float>& maps, float* out);

}  // namespace dsarl::model
