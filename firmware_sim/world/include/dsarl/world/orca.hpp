// ORCA: optimal reciprocal collision avoidance for n agents, without static
// obstacles (CrowdNav has none). A clean-room implementation of the algorithm
// of van den Berg, Guy, Snape, Lin and Manocha, "Reciprocal n-body Collision
// Avoidance" (ISRR 2011), written to follow RVO2's float32 arithmetic step by
// step so that CrowdNav's humans move here exactly as they do there.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

namespace dsarl::sim::orca {

// RVO2 works in float; so do we, in the same operation order.
struct Vec2f {
  float x = 0.0f;
  float y = 0.0f;
};

inline Vec2f operator+(Vec2f a, Vec2f b) { return {a.x + b.x, a.y + b.y}; }
inline Vec2f operator-(Vec2f a, Vec2f b) { return {a.x - b.x, a.y - b.y}; }
inline Vec2f operator-(Vec2f a) { return {-a.x, -a.y}; }
inline Vec2f operator*(float s, Vec2f a) { return {s * a.x, s * a.y}; }
inline Vec2f operator*(Vec2f a, float s) { return {a.x * s, a.y * s}; }
// Division multiplies by the reciprocal, as RVO2's Vector2 does: it changes
// the last bit, and the last bit decides ties in the linear programs.
inline Vec2f operator/(Vec2f a, float s) {
  const float inv = 1.0f / s;
  return {a.x * inv, a.y * inv};
}
inline float dot(Vec2f a, Vec2f b) { return a.x * b.x + a.y * b.y; }
inline float abs_sq(Vec2f a) { return dot(a, a); }
inline float length(Vec2f a) { return std::sqrt(abs_sq(a)); }
inline float det(Vec2f a, Vec2f b) { return a.x * b.y - a.y * b.x; }
inline Vec2f normalize(Vec2f a) { return a / length(a); }

// A half-plane of permitted velocities: the side left of `direction` through `point`.
struct Line {
  Vec2f point;
  Vec2f direction;
};

// Parallel-line threshold of the linear programs (RVO2's RVO_EPSILON).
inline constexpr float kEpsilon = 0.00001f;

// With no obstacles every line comes from a neighbour, so lines <= neighbours.
inline constexpr std::size_t kMaxLines = 64;

// Most agents one simulator call handles (the world caps its crowd below this).
inline constexpr std::size_t kMaxAgents = 128;

struct Agent {
  Vec2f position;
  Vec2f velocity;
  Vec2f pref_velocity;
  float radius = 0.0f;
  float max_speed = 0.0f;
};

struct Params {
  float time_step = 0.25f;         // simulator step, used when agents already overlap
  float neighbor_dist = 10.0f;     // neighbours are strictly closer than this
  std::size_t max_neighbors = 10;  // at most kMaxLines
  float time_horizon = 5.0f;
  // RVO2's float32 linear programs can overshoot the speed circle: LP3
  // intersects nearly parallel lines far away, and LP1's discriminant then
  // loses its precision. CrowdNav inherits this (up to 0.08% over v_pref in its
  // scenes; several times over in adversarial ones). Off reproduces RVO2 bit
  // for bit; on rescales such a result onto the speed circle.
  bool strict_speed_limit = false;
};

// The ORCA half-plane that `self` must respect with respect to `other`,
// taking half the responsibility for avoiding the collision.
Line agent_line(const Agent& self, const Agent& other, const Params& params);

// 1-D program on line `line_no` inside the speed circle, clipped by lines
// [0, line_no). False if infeasible.
bool linear_program1(const Line* lines, std::size_t line_no, float radius, Vec2f opt_velocity, bool direction_opt,
                     Vec2f& result);

// Incremental 2-D program: the velocity closest to opt_velocity (or furthest
// along it when direction_opt) satisfying all lines. Returns the index of the
// first line that failed, or count when all were satisfied.
std::size_t linear_program2(const Line* lines, std::size_t count, float radius, Vec2f opt_velocity, bool direction_opt,
                            Vec2f& result);

// Infeasible case: starting at begin_line, minimise the largest violation.
void linear_program3(const Line* lines, std::size_t count, std::size_t begin_line, float radius, Vec2f& result);

// Neighbours of agents[self_index] as RVO2 picks them: strictly within
// neighbor_dist, the closest max_neighbors, sorted by squared distance, ties
// in index order. Writes indices to `out`, returns how many.
std::size_t select_neighbors(const Agent* agents, std::size_t count, std::size_t self_index, const Params& params,
                             std::array<std::size_t, kMaxLines>& out);

// The new velocity of agents[self_index] for one simulator step.
Vec2f compute_new_velocity(const Agent* agents, std::size_t count, std::size_t self_index, const Params& params);

}  // namespace dsarl::sim::orca
