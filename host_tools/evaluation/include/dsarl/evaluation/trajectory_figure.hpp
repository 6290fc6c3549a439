// Per-step trajectories as CSV, and an SVG picture in the style of the DSARL
// paper's Figure 5: agents as circles at marked times with time stamps, the
// robot highlighted.
#pragma once

#include <string>
#include <vector>

#include "dsarl/world/episode.hpp"

namespace dsarl::tools {

// Columns: t, robot_px, robot_py, robot_vx, robot_vy, then h<i>_px, h<i>_py,
// h<i>_vx, h<i>_vy for each human. Throws std::runtime_error naming the file.
void write_trajectory_csv(const std::string& path, const std::vector<sim::TrajectoryFrame>& frames);

struct FigureOptions {
  std::string title;
  double mark_every = 4.0;  // seconds between stamped circles (the paper uses 4 s)
  double pixels_per_meter = 50.0;
};

std::string trajectory_svg(const std::vector<sim::TrajectoryFrame>& frames, const FigureOptions& options);
void write_trajectory_svg(const std::string& path, const std::vector<sim::TrajectoryFrame>& frames,
                          const FigureOptions& options);

}  // namespace dsarl::tools
