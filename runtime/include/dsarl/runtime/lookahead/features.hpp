// The state features, defined once: CrowdNav's rotate() (the 13-dim
// robot-centric joint state) and the human-human local map M_i (4x4 cells x
// 3 channels). Templates over the number type, so that training, the float
// reference and the fixed point compute the same thing.
//
// Formulas: ../shared/reference/crowdnav.md sections 4 and 5.
#pragma once

#include <cmath>

namespace dsarl {

inline constexpr int kSelfDim = 6;   // dg, v_pref, theta, radius, vx, vy
inline constexpr int kHumanDim = 7;  // px1, py1, vx1, vy1, radius1, da, radius_sum
inline constexpr int kJointDim = kSelfDim + kHumanDim;

template <class T>
struct RobotFeatureState {
  T px, py, vx, vy, radius, gx, gy, v_pref, theta;
};

template <class T>
struct HumanFeatureState {
  T px, py, vx, vy, radius;
};

// sin and cos of one angle. Q16.16 has its own (fixed_q16.hpp): one CORDIC
// run gives both, at half the instructions of two.
template <class T>
void sin_cos(T x, T& s, T& c) {
  using std::cos;
  using std::sin;
  s = sin(x);
  c = cos(x);
}

// The robot-centric frame: x-axis from the robot toward its goal.
template <class T>
struct RobotFrame {
  T cos_rot, sin_rot, rot, dg;
};

template <class T>
RobotFrame<T> robot_frame(const RobotFeatureState<T>& r) {
  using std::atan2;
  using std::sqrt;
  const T dx = r.gx - r.px;
  const T dy = r.gy - r.py;
  const T rot = atan2(dy, dx);
  T s, c;
  sin_cos(rot, s, c);
  return {c, s, rot, sqrt(dx * dx + dy * dy)};
}

// The robot's 6 self features in the frame (holonomic: theta is 0).
template <class T>
void rotate_self(const RobotFeatureState<T>& r, const RobotFrame<T>& f, T* out, bool unicycle = false) {
  out[0] = f.dg;
  out[1] = r.v_pref;
  out[2] = unicycle ? r.theta - f.rot : T(0);
  out[3] = r.radius;
  out[4] = r.vx * f.cos_rot + r.vy * f.sin_rot;
  out[5] = r.vy * f.cos_rot - r.vx * f.sin_rot;
}

// The 7 human features of one human in the robot's frame. The human's
// velocity is its absolute velocity, rotated (CrowdNav's convention).
template <class T>
void rotate_human(const RobotFeatureState<T>& r, const RobotFrame<T>& f, const HumanFeatureState<T>& h, T* out) {
  using std::sqrt;
  const T rx = h.px - r.px;
  const T ry = h.py - r.py;
  out[0] = rx * f.cos_rot + ry * f.sin_rot;
  out[1] = ry * f.cos_rot - rx * f.sin_rot;
  out[2] = h.vx * f.cos_rot + h.vy * f.sin_rot;
  out[3] = h.vy * f.cos_rot - h.vx * f.sin_rot;
  out[4] = h.radius;
  const T ax = r.px - h.px;
  const T ay = r.py - h.py;
  out[5] = sqrt(ax * ax + ay * ay);
  out[6] = r.radius + h.radius;
}

// rotate(): the 13-dim row for one human = self features then human features.
template <class T>
void rotate(const RobotFeatureState<T>& r, const HumanFeatureState<T>& h, T* out13, bool unicycle = false) {
  const RobotFrame<T> f = robot_frame(r);
  rotate_self(r, f, out13, unicycle);
  rotate_human(r, f, h, out13 + kSelfDim);
}

struct LocalMapSpec {
  int cell_num = 4;        // cells per side
  double cell_size = 1.0;  // metres
  int channels = 3;        // 3: occupancy + mean rotated velocity; 1: occupancy only
  int size() const { return cell_num * cell_num * channels; }
};

inline constexpr int kMaxCellNum = 16;
inline constexpr int kMaxLocalMapSize = kMaxCellNum * kMaxCellNum * 3;

inline bool valid(const LocalMapSpec& s) {
  return s.cell_num >= 1 && s.cell_num <= kMaxCellNum && (s.channels == 1 || s.channels == 3) && s.cell_size > 0.0;
}

// LocalMapSpec with the cell size already in the number type, so the board
// (fixed point) never converts a double at run time: build it once with
// local_map_grid<T>() on the host or at compile time.
template <class T>
struct LocalMapGrid {
  int cell_num;
  int channels;
  T cell_size;
  constexpr int size() const { return cell_num * cell_num * channels; }
};

template <class T>
constexpr LocalMapGrid<T> local_map_grid(const LocalMapSpec& s) {
  return {s.cell_num, s.channels, T(s.cell_size)};
}

template <class T>
constexpr bool valid(const LocalMapGrid<T>& g) {
  return g.cell_num >= 1 && g.cell_num <= kMaxCellNum && (g.channels == 1 || g.channels == 3) && g.cell_size > T(0);
}

namespace features_detail {

// Whether a human counts as standing still, so that it has no heading: both
// velocity components below 2^-7 m/s (7.8 mm/s). CrowdNav takes atan2 of
// whatever velocity is left, and a human stopped at its goal keeps ORCA's
// residue, 1e-7 m/s and falling, so its map turns with a direction no sensor
// could resolve. A board receives velocities in Q16.16 (LSB 1.5e-5 m/s),
// where that residue is 0: under CrowdNav's rule the float policy's maps of
// stopped humans could not be computed from the frames. Components, not the
// norm, so that the test is exact in every number type (2^-7 is exact in
// Q16.16 and float; rounding a velocity to Q16.16 flips it only within half
// an LSB of the threshold).
template <class T>
bool standing_still(const HumanFeatureState<T>& h) {
  const T still = T(1) / T(128);
  return h.vx < still && -h.vx < still && h.vy < still && -h.vy < still;
}

// local_map() after validation; `grid` must be valid.
template <class T>
void fill_local_map(const HumanFeatureState<T>* humans, int count, int i, const LocalMapGrid<T>& grid, T* out) {
  using std::atan2;
  using std::floor;
  using std::sqrt;
  const int cells = grid.cell_num * grid.cell_num;
  int members[kMaxCellNum * kMaxCellNum] = {};
  for (int k = 0; k < grid.size(); ++k) out[k] = T(0);
  const HumanFeatureState<T>& me = humans[i];
  const T heading = standing_still(me) ? T(0) : atan2(me.vy, me.vx);  // world frame, as atan2(0, 0)
  const T half = T(grid.cell_num) / T(2);
  const T cell = grid.cell_size;
  for (int j = 0; j < count; ++j) {
    if (j == i) continue;
    const HumanFeatureState<T>& o = humans[j];
    const T dx = o.px - me.px;
    const T dy = o.py - me.py;
    const T rotation = atan2(dy, dx) - heading;
    const T dist = sqrt(dx * dx + dy * dy);
    T sr, cr;
    sin_cos(rotation, sr, cr);
    const T fx = floor(dist * cr / cell + half);
    const T fy = floor(dist * sr / cell + half);
    if (!(fx >= T(0) && fx < T(grid.cell_num) && fy >= T(0) && fy < T(grid.cell_num))) continue;
    const int index = grid.cell_num * static_cast<int>(fy) + static_cast<int>(fx);
    ++members[index];
    if (grid.channels == 3) {
      const T speed = sqrt(o.vx * o.vx + o.vy * o.vy);
      const T angle = atan2(o.vy, o.vx) - heading;
      T sa, ca;
      sin_cos(angle, sa, ca);
      out[3 * index + 1] += speed * ca;
      out[3 * index + 2] += speed * sa;
    }
  }
  for (int c = 0; c < cells; ++c) {
    if (members[c] == 0) continue;
    if (grid.channels == 3) {
      out[3 * c] = T(1);
      out[3 * c + 1] /= T(members[c]);
      out[3 * c + 2] /= T(members[c]);
    } else {
      out[c * grid.channels] = T(1);
    }
  }
}

}  // namespace features_detail

// Local map of human `i` from the other humans, in i's heading frame (the
// world frame for a human standing still, see standing_still()).
// out gets grid.size() values, interleaved per cell [occ, vx, vy, ...].
// Cells average the rotated velocities of the humans inside; empty cells 0.
// An invalid grid (see valid()) leaves `out` untouched: it has no defined size.
template <class T>
void local_map(const HumanFeatureState<T>* humans, int count, int i, const LocalMapGrid<T>& grid, T* out) {
  if (!valid(grid)) return;
  features_detail::fill_local_map(humans, count, i, grid, out);
}

// The same from a LocalMapSpec (host: converts spec.cell_size to T here).
template <class T>
void local_map(const HumanFeatureState<T>* humans, int count, int i, const LocalMapSpec& spec, T* out) {
  if (!valid(spec)) return;
  features_detail::fill_local_map(humans, count, i, local_map_grid<T>(spec), out);
}

}  // namespace dsarl
