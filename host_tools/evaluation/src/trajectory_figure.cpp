#include "dsarl/evaluation/trajectory_figure.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "dsarl/evaluation/text_file.hpp"

namespace dsarl::tools {

namespace {

std::string num(double v, int decimals = 2) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// A palette for humans that stays readable on white; the robot is yellow, as in the paper.
const char* human_colour(std::size_t i) {
  static const char* kColours[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e",
                                   "#17becf", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22"};
  return kColours[i % (sizeof kColours / sizeof kColours[0])];
}

}  // namespace

void write_trajectory_csv(const std::string& path, const std::vector<sim::TrajectoryFrame>& frames) {
  std::ostringstream out;
  out.precision(17);
  const std::size_t n = frames.empty() ? 0 : frames.front().humans.size();
  out << "t,robot_px,robot_py,robot_vx,robot_vy";
  for (std::size_t i = 0; i < n; ++i) out << ",h" << i << "_px,h" << i << "_py,h" << i << "_vx,h" << i << "_vy";
  out << "\n";
  for (const sim::TrajectoryFrame& f : frames) {
    out << f.t << ',' << f.robot.px << ',' << f.robot.py << ',' << f.robot.vx << ',' << f.robot.vy;
    for (const sim::FullState& h : f.humans) out << ',' << h.px << ',' << h.py << ',' << h.vx << ',' << h.vy;
    out << "\n";
  }
  write_text_file(path, out.str());
}

std::string trajectory_svg(const std::vector<sim::TrajectoryFrame>& frames, const FigureOptions& o) {
  // World extent: every position, padded, at least the standard [-5, 5] square.
  double lo_x = -5, hi_x = 5, lo_y = -5, hi_y = 5;
  for (const sim::TrajectoryFrame& f : frames) {
    auto grow = [&](const sim::FullState& s) {
      lo_x = std::min(lo_x, s.px - 1);
      hi_x = std::max(hi_x, s.px + 1);
      lo_y = std::min(lo_y, s.py - 1);
      hi_y = std::max(hi_y, s.py + 1);
    };
    grow(f.robot);
    for (const sim::FullState& h : f.humans) grow(h);
  }
  lo_x = std::floor(lo_x);
  lo_y = std::floor(lo_y);
  hi_x = std::ceil(hi_x);
  hi_y = std::ceil(hi_y);
  const double s = o.pixels_per_meter;
  const double margin_left = 60, margin_top = 40, margin_bottom = 50, legend_width = 150;
  const double plot_w = (hi_x - lo_x) * s, plot_h = (hi_y - lo_y) * s;
  const double width = margin_left + plot_w + legend_width, height = margin_top + plot_h + margin_bottom;
  auto X = [&](double x) { return margin_left + (x - lo_x) * s; };
  auto Y = [&](double y) { return margin_top + (hi_y - y) * s; };

  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(width, 0) << "\" height=\"" << num(height, 0)
      << "\" viewBox=\"0 0 " << num(width, 0) << ' ' << num(height, 0)
      << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  svg << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << num(margin_left, 0) << "\" y=\"24\" font-size=\"14\">" << o.title << "</text>\n";
  // Axes with 1 m grid and 2 m labels.
  svg << "<g stroke=\"#eeeeee\">\n";
  for (double x = lo_x; x <= hi_x; x += 1) {
    svg << "<line x1=\"" << num(X(x)) << "\" y1=\"" << num(Y(lo_y)) << "\" x2=\"" << num(X(x)) << "\" y2=\""
        << num(Y(hi_y)) << "\"/>\n";
  }
  for (double y = lo_y; y <= hi_y; y += 1) {
    svg << "<line x1=\"" << num(X(lo_x)) << "\" y1=\"" << num(Y(y)) << "\" x2=\"" << num(X(hi_x)) << "\" y2=\""
        << num(Y(y)) << "\"/>\n";
  }
  svg << "</g>\n<rect x=\"" << num(X(lo_x)) << "\" y=\"" << num(Y(hi_y)) << "\" width=\"" << num(plot_w)
      << "\" height=\"" << num(plot_h) << "\" fill=\"none\" stroke=\"black\"/>\n";
  for (double x = std::ceil(lo_x / 2) * 2; x <= hi_x; x += 2) {
    svg << "<text x=\"" << num(X(x)) << "\" y=\"" << num(Y(lo_y) + 16) << "\" text-anchor=\"middle\">" << num(x, 0)
        << "</text>\n";
  }
  for (double y = std::ceil(lo_y / 2) * 2; y <= hi_y; y += 2) {
    svg << "<text x=\"" << num(X(lo_x) - 8) << "\" y=\"" << num(Y(y) + 4) << "\" text-anchor=\"end\">" << num(y, 0)
        << "</text>\n";
  }
  svg << "<text x=\"" << num(X((lo_x + hi_x) / 2)) << "\" y=\"" << num(height - 12)
      << "\" text-anchor=\"middle\">x (m)</text>\n";
  svg << "<text x=\"16\" y=\"" << num(Y((lo_y + hi_y) / 2)) << "\" transform=\"rotate(-90 16 "
      << num(Y((lo_y + hi_y) / 2)) << ")\" text-anchor=\"middle\">y (m)</text>\n";
  if (frames.empty()) {
    svg << "</svg>\n";
    return svg.str();
  }

  const std::size_t n = frames.front().humans.size();
  auto path_of = [&](auto get) {
    std::ostringstream p;
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const sim::FullState& st = get(frames[k]);
      p << (k == 0 ? 'M' : 'L') << num(X(st.px)) << ',' << num(Y(st.py)) << ' ';
    }
    return p.str();
  };
  // Trajectories.
  for (std::size_t i = 0; i < n; ++i) {
    svg << "<path d=\"" << path_of([i](const sim::TrajectoryFrame& f) -> const sim::FullState& { return f.humans[i]; })
        << "\" fill=\"none\" stroke=\"" << human_colour(i) << "\" stroke-width=\"1\" opacity=\"0.6\"/>\n";
  }
  svg << "<path d=\"" << path_of([](const sim::TrajectoryFrame& f) -> const sim::FullState& { return f.robot; })
      << "\" fill=\"none\" stroke=\"#b8860b\" stroke-width=\"2\"/>\n";
  // Marked moments: every mark_every seconds, plus the last frame.
  std::vector<std::size_t> marks;
  double next = 0.0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    if (frames[k].t + 1e-9 >= next) {
      marks.push_back(k);
      next += o.mark_every;
    }
  }
  if (marks.back() != frames.size() - 1) marks.push_back(frames.size() - 1);
  for (std::size_t k : marks) {
    const sim::TrajectoryFrame& f = frames[k];
    for (std::size_t i = 0; i < n; ++i) {
      const sim::FullState& h = f.humans[i];
      svg << "<circle cx=\"" << num(X(h.px)) << "\" cy=\"" << num(Y(h.py)) << "\" r=\"" << num(h.radius * s)
          << "\" fill=\"" << human_colour(i) << "\" fill-opacity=\"0.15\" stroke=\"" << human_colour(i) << "\"/>\n";
      svg << "<text x=\"" << num(X(h.px)) << "\" y=\"" << num(Y(h.py) + 4) << "\" text-anchor=\"middle\">"
          << num(f.t, 1) << "</text>\n";
    }
    svg << "<circle cx=\"" << num(X(f.robot.px)) << "\" cy=\"" << num(Y(f.robot.py)) << "\" r=\""
        << num(f.robot.radius * s) << "\" fill=\"gold\" fill-opacity=\"0.8\" stroke=\"black\" stroke-width=\"1.5\"/>\n";
    svg << "<text x=\"" << num(X(f.robot.px)) << "\" y=\"" << num(Y(f.robot.py) + 4)
        << "\" text-anchor=\"middle\" font-weight=\"bold\">" << num(f.t, 1) << "</text>\n";
  }
  // Goal of the robot.
  const sim::FullState& r0 = frames.front().robot;
  svg << "<path d=\"M" << num(X(r0.gx) - 7) << ',' << num(Y(r0.gy)) << " L" << num(X(r0.gx) + 7) << ',' << num(Y(r0.gy))
      << " M" << num(X(r0.gx)) << ',' << num(Y(r0.gy) - 7) << " L" << num(X(r0.gx)) << ',' << num(Y(r0.gy) + 7)
      << "\" stroke=\"black\" stroke-width=\"2\"/>\n";
  // Legend.
  const double lx = margin_left + plot_w + 20;
  double ly = margin_top + 10;
  svg << "<circle cx=\"" << num(lx) << "\" cy=\"" << num(ly) << "\" r=\"7\" fill=\"gold\" stroke=\"black\"/>"
      << "<text x=\"" << num(lx + 14) << "\" y=\"" << num(ly + 4) << "\">Robot</text>\n";
  ly += 20;
  svg << "<text x=\"" << num(lx - 7) << "\" y=\"" << num(ly + 4) << "\" font-weight=\"bold\">+</text><text x=\""
      << num(lx + 14) << "\" y=\"" << num(ly + 4) << "\">Robot goal</text>\n";
  for (std::size_t i = 0; i < n; ++i) {
    ly += 20;
    svg << "<circle cx=\"" << num(lx) << "\" cy=\"" << num(ly) << "\" r=\"7\" fill=\"" << human_colour(i)
        << "\" fill-opacity=\"0.15\" stroke=\"" << human_colour(i) << "\"/><text x=\"" << num(lx + 14) << "\" y=\""
        << num(ly + 4) << "\">Human " << i << "</text>\n";
  }
  ly += 28;
  svg << "<text x=\"" << num(lx - 7) << "\" y=\"" << num(ly) << "\">Numbers: time (s)</text>\n";
  svg << "</svg>\n";
  return svg.str();
}

void write_trajectory_svg(const std::string& path, const std::vector<sim::TrajectoryFrame>& frames,
                          const FigureOptions& options) {
  write_text_file(path, trajectory_svg(frames, options));
}

}  // namespace dsarl::tools
