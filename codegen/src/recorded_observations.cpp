#include "dsarl/codegen/recorded_observations.hpp"

#include <algorithm>
#include <memory>
#include <random>

#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/model/value_net.hpp"
#include "dsarl/model/value_policy.hpp"
#include "dsarl/world/world.hpp"

namespace dsarl::codegen {

std::vector<RecordedScene> recorded_scenes(const std::string& weights, std::size_t count, std::uint32_t first_case) {
  const model::Model m = model::load_model(weights);
  model::ValuePolicy policy(m, std::make_shared<model::FloatValueFunction>(m));
  sim::CrowdWorld world(m.env);
  std::vector<RecordedScene> out;
  std::mt19937 rng(first_case);
  for (std::uint32_t c = first_case; out.size() < count; ++c) {
    world.reset(sim::Phase::kTest, c % 500);
    for (int t = 0; t < 200 && out.size() < count; ++t) {
      std::vector<sim::ObservableState> humans = world.observation();
      const int variant = static_cast<int>(rng() % 8);
      if (variant < 6) {
        humans.resize(std::min<std::size_t>(humans.size(), static_cast<std::size_t>(variant)));
      } else if (variant == 6) {
        const std::size_t n = humans.size();
        for (std::size_t k = 0; humans.size() < 14; ++k) {
          sim::ObservableState h = humans[k % n];
          h.px += 0.37 * static_cast<double>(k + 1);
          humans.push_back(h);
        }
      }
      q::Observation obs{};
      if (to_observation(world.robot(), humans, obs, nullptr)) out.push_back({world.robot(), humans});
      const sim::StepResult r = world.step(policy.act(world));
      if (r.done) break;
    }
  }
  return out;
}

std::vector<q::Observation> recorded_observations(const std::string& weights, std::size_t count,
                                                  std::uint32_t first_case) {
  return recorded_observations(recorded_scenes(weights, count, first_case));
}

std::vector<q::Observation> recorded_observations(const std::vector<RecordedScene>& scenes) {
  std::vector<q::Observation> out;
  for (const RecordedScene& s : scenes) {
    q::Observation obs{};
    to_observation(s.robot, s.humans, obs, nullptr);
    out.push_back(obs);
  }
  return out;
}

}  // namespace dsarl::codegen
