// dsarl sim: one case, its trajectory (CSV) and a figure (SVG).
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "dsarl/evaluation/eval.hpp"
#include "dsarl/evaluation/trajectory_figure.hpp"
#include "dsarl/world/episode.hpp"
#include "options.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {
namespace {

struct SimArgs {
  WorldArgs world;
  std::string policy = "orca";
  std::string lookahead;
  std::string phase = "test";
  std::uint32_t case_index = 0;
  std::string csv, svg;
};

void write_figure(const SimArgs& a, const std::vector<sim::TrajectoryFrame>& frames, const std::string& policy_name,
                  sim::Phase phase, const sim::EpisodeRecord& rec, bool robot_visible) {
  tools::FigureOptions fo;
  char title[200];
  std::snprintf(title, sizeof title, "%s, %s case %u, %s robot: %s at %.2f s", method_name(policy_name).c_str(),
                sim::to_string(phase), rec.index, robot_visible ? "visible" : "invisible", sim::to_string(rec.outcome),
                rec.time);
  fo.title = title;
  tools::write_trajectory_svg(a.svg, frames, fo);
  std::printf("wrote %s\n", a.svg.c_str());
}

int run(const SimArgs& a, const CLI::App* cmd) {
  const sim::Phase phase = tools::parse_phase(a.phase);
  tools::validate_case_range(phase, a.case_index, 1);
  const sim::WorldConfig config = build_world(a.world, cmd, tools::default_world(a.policy));
  auto policy = tools::make_policy(a.policy, a.lookahead);
  sim::CrowdWorld world(config);
  std::vector<sim::TrajectoryFrame> frames;
  sim::EpisodeOptions opts;
  opts.trajectory = &frames;
  const sim::EpisodeRecord rec = sim::run_episode(world, *policy, phase, a.case_index, opts);
  std::printf("%s case %u (seed %u), %s: %s after %.2f s, reward %.4f, min separation %.3f m\n", sim::to_string(phase),
              rec.index, rec.seed, config.robot_visible ? "visible" : "invisible", sim::to_string(rec.outcome),
              rec.time, rec.reward, rec.min_separation);
  if (!a.csv.empty()) {
    tools::write_trajectory_csv(a.csv, frames);
    std::printf("wrote %s (%zu steps)\n", a.csv.c_str(), frames.size());
  }
  if (!a.svg.empty()) write_figure(a, frames, policy->name(), phase, rec, config.robot_visible);
  return 0;
}

}  // namespace

Subcommand add_sim(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand("sim", "run one case, write its trajectory (CSV) and a figure (SVG)");
  auto a = std::make_shared<SimArgs>();
  cmd->add_option("--policy", a->policy, kPolicyHelp)->capture_default_str();
  cmd->add_option("--lookahead", a->lookahead, "learned policies: constant_velocity or oracle (default: the model's)")
      ->check(CLI::IsMember({"constant_velocity", "oracle"}));
  add_world_options(cmd, a->world);
  cmd->add_option("--phase", a->phase, "case set: test, val or train")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  cmd->add_option("--case", a->case_index, "case index within the phase")->required();
  cmd->add_option("--trajectory", a->csv, "write per-step positions and velocities to this CSV file");
  cmd->add_option("--figure", a->svg, "draw the episode (circles with time stamps, robot in yellow) to this SVG file");
  return {cmd, [a, cmd] { return run(*a, cmd); }};
}

}  // namespace dsarl::cli
