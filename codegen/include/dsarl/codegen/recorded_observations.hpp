// Observations recorded from test-case episodes of a model's float policy:
// the inputs that bit-exactness tests (host and on-target) feed the
// fixed-point kernels.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "dsarl/runtime/nn/qpolicy.hpp"
#include "dsarl/world/agent.hpp"

namespace dsarl::codegen {

// `count` observations from test cases first_case, first_case + 1, ... (mod
// 500), one per step of the float policy's own episode, with the number of
// humans varied (0..5 by dropping, 14 by adding shifted copies) by an RNG
// seeded with first_case.
std::vector<q::Observation> recorded_observations(const std::string& weights, std::size_t count,
                                                  std::uint32_t first_case);

// The same recordings as world states (robot and humans, before
// to_observation), for tests that send them as the plant does
// (sim::snapshot_from_world); recorded_observations is to_observation of each.
struct RecordedScene {
  sim::FullState robot;
  std::vector<sim::ObservableState> humans;
};
std::vector<RecordedScene> recorded_scenes(const std::string& weights, std::size_t count, std::uint32_t first_case);
std::vector<q::Observation> recorded_observations(const std::vector<RecordedScene>& scenes);

}  // namespace dsarl::codegen
