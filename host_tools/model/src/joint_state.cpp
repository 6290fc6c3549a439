#include "dsarl/model/joint_state.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "dsarl/runtime/lookahead/features.hpp"

namespace dsarl::model {

namespace {
HumanFeatureState<double> feature_state(const sim::ObservableState& h) { return {h.px, h.py, h.vx, h.vy, h.radius}; }
}  // namespace

void build_local_maps(const Architecture& arch, const std::vector<sim::ObservableState>& humans,
                      std::vector<float>& out) {
  out.clear();
  if (!arch.with_local_map) return;
  const int n = static_cast<int>(humans.size());
  const int size = arch.local_map.size();
  std::vector<HumanFeatureState<double>> hs;
  hs.reserve(humans.size());
  for (const auto& h : humans) hs.push_back(feature_state(h));
  out.resize(static_cast<std::size_t>(n) * size);
  std::vector<double> map(size);
  for (int i = 0; i < n; ++i) {
    local_map(hs.data(), n, i, arch.local_map, map.data());
    for (int k = 0; k < size; ++k) out[static_cast<std::size_t>(i) * size + k] = static_cast<float>(map[k]);
  }
}

void build_joint_rows(const Architecture& arch, const sim::FullState& robot,
                      const std::vector<sim::ObservableState>& humans, const std::vector<float>& maps, float* out) {
  const RobotFeatureState<double> r{robot.px, robot.py, robot.vx,     robot.vy,   robot.radius,
                                    robot.gx, robot.gy, robot.v_pref, robot.theta};
  const RobotFrame<double> frame = robot_frame(r);
  double self[kSelfDim];
  rotate_self(r, frame, self);
  const int dim = arch.input_dim();
  const int map_size = arch.with_local_map ? arch.local_map.size() : 0;
  std::vector<std::size_t> order(humans.size());
  std::iota(order.begin(), order.end(), 0);
  if (arch.kind == PolicyKind::kLstmRl) {
    // lstm_rl.py: sorted by decreasing distance, so the closest human is fed last.
    auto dist = [&](std::size_t i) { return std::hypot(humans[i].px - robot.px, humans[i].py - robot.py); };
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return dist(a) > dist(b); });
  }
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::size_t i = order[k];
    float* row = out + k * dim;
    double human[kHumanDim];
    rotate_human(r, frame, feature_state(humans[i]), human);
    for (int j = 0; j < kSelfDim; ++j) row[j] = static_cast<float>(self[j]);
    for (int j = 0; j < kHumanDim; ++j) row[kSelfDim + j] = static_cast<float>(human[j]);
    if (map_size > 0) std::copy(maps.begin() + i * map_size, maps.begin() + (i + 1) * map_size, row + kJointDim);
  }
}

}  // namespace dsarl::model
