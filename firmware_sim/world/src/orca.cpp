#include "dsarl/world/orca.hpp"

#include <algorithm>
#include <utility>

namespace dsarl::sim::orca {

Line agent_line(const Agent& self, const Agent& other, const Params& params) {
  const float inv_time_horizon = 1.0f / params.time_horizon;
  const Vec2f rel_pos = other.position - self.position;
  const Vec2f rel_vel = self.velocity - other.velocity;
  const float dist_sq = abs_sq(rel_pos);
  const float combined_radius = self.radius + other.radius;
  const float combined_radius_sq = combined_radius * combined_radius;

  Line line;
  Vec2f u;
  if (dist_sq > combined_radius_sq) {
    // No collision yet. w: relative velocity measured from the centre of the
    // truncation circle of the velocity obstacle.
    const Vec2f w = rel_vel - inv_time_horizon * rel_pos;
    const float w_length_sq = abs_sq(w);
    const float dot1 = dot(w, rel_pos);
    if (dot1 < 0.0f && dot1 * dot1 > combined_radius_sq * w_length_sq) {
      // Closest boundary point is on the cut-off circle.
      const float w_length = std::sqrt(w_length_sq);
      const Vec2f unit_w = w / w_length;
      line.direction = Vec2f{unit_w.y, -unit_w.x};
      u = (combined_radius * inv_time_horizon - w_length) * unit_w;
    } else {
      // Closest boundary point is on one of the two legs.
      const float leg = std::sqrt(dist_sq - combined_radius_sq);
      if (det(rel_pos, w) > 0.0f) {
        line.direction =
            Vec2f{rel_pos.x * leg - rel_pos.y * combined_radius, rel_pos.x * combined_radius + rel_pos.y * leg} /
            dist_sq;
      } else {
        line.direction =
            -(Vec2f{rel_pos.x * leg + rel_pos.y * combined_radius, -rel_pos.x * combined_radius + rel_pos.y * leg} /
              dist_sq);
      }
      const float dot2 = dot(rel_vel, line.direction);
      u = dot2 * line.direction - rel_vel;
    }
  } else {
    // Already overlapping: resolve within one simulator step.
    const float inv_time_step = 1.0f / params.time_step;
    const Vec2f w = rel_vel - inv_time_step * rel_pos;
    const float w_length = length(w);
    const Vec2f unit_w = w / w_length;
    line.direction = Vec2f{unit_w.y, -unit_w.x};
    u = (combined_radius * inv_time_step - w_length) * unit_w;
  }
  line.point = self.velocity + 0.5f * u;
  return line;
}

bool linear_program1(const Line* lines, std::size_t line_no, float radius, Vec2f opt_velocity, bool direction_opt,
                     Vec2f& result) {
  const Line& l = lines[line_no];
  const float dot_product = dot(l.point, l.direction);
  const float discriminant = dot_product * dot_product + radius * radius - abs_sq(l.point);
  if (discriminant < 0.0f) {
    return false;  // the speed circle misses this line entirely
  }
  const float sqrt_discriminant = std::sqrt(discriminant);
  float t_left = -dot_product - sqrt_discriminant;
  float t_right = -dot_product + sqrt_discriminant;

  for (std::size_t i = 0; i < line_no; ++i) {
    const float denominator = det(l.direction, lines[i].direction);
    const float numerator = det(lines[i].direction, l.point - lines[i].point);
    if (std::fabs(denominator) <= kEpsilon) {
      // Parallel lines: either this one is wholly outside, or line i adds nothing.
      if (numerator < 0.0f) return false;
      continue;
    }
    const float t = numerator / denominator;
    if (denominator >= 0.0f) {
      t_right = std::min(t_right, t);
    } else {
      t_left = std::max(t_left, t);
    }
    if (t_left > t_right) return false;
  }

  if (direction_opt) {
    result = dot(opt_velocity, l.direction) > 0.0f ? l.point + t_right * l.direction : l.point + t_left * l.direction;
  } else {
    const float t = dot(l.direction, opt_velocity - l.point);
    if (t < t_left) {
      result = l.point + t_left * l.direction;
    } else if (t > t_right) {
      result = l.point + t_right * l.direction;
    } else {
      result = l.point + t * l.direction;
    }
  }
  return true;
}

std::size_t linear_program2(const Line* lines, std::size_t count, float radius, Vec2f opt_velocity, bool direction_opt,
                            Vec2f& result) {
  if (direction_opt) {
    // opt_velocity is a unit direction here.
    result = opt_velocity * radius;
  } else if (abs_sq(opt_velocity) > radius * radius) {
    result = normalize(opt_velocity) * radius;
  } else {
    result = opt_velocity;
  }
  for (std::size_t i = 0; i < count; ++i) {
    if (det(lines[i].direction, lines[i].point - result) > 0.0f) {
      // result violates line i: move it onto the line.
      const Vec2f previous = result;
      if (!linear_program1(lines, i, radius, opt_velocity, direction_opt, result)) {
        result = previous;
        return i;
      }
    }
  }
  return count;
}

void linear_program3(const Line* lines, std::size_t count, std::size_t begin_line, float radius, Vec2f& result) {
  float distance = 0.0f;
  std::array<Line, kMaxLines> projected{};
  for (std::size_t i = begin_line; i < count; ++i) {
    if (det(lines[i].direction, lines[i].point - result) > distance) {
      // result violates line i by more than the current worst: re-solve on
      // the bisectors of line i with every earlier line.
      std::size_t n = 0;
      for (std::size_t j = 0; j < i; ++j) {
        Line line;
        const float determinant = det(lines[i].direction, lines[j].direction);
        if (std::fabs(determinant) <= kEpsilon) {
          if (dot(lines[i].direction, lines[j].direction) > 0.0f) {
            continue;  // same direction: line j adds nothing
          }
          line.point = 0.5f * (lines[i].point + lines[j].point);  // opposite: midway
        } else {
          line.point = lines[i].point +
                       (det(lines[j].direction, lines[i].point - lines[j].point) / determinant) * lines[i].direction;
        }
        line.direction = normalize(lines[j].direction - lines[i].direction);
        projected[n++] = line;
      }
      const Vec2f previous = result;
      const Vec2f perpendicular{-lines[i].direction.y, lines[i].direction.x};
      if (linear_program2(projected.data(), n, radius, perpendicular, true, result) < n) {
        // Only floating-point error can make this fail; keep the old result.
        result = previous;
      }
      distance = det(lines[i].direction, lines[i].point - result);
    }
  }
}

std::size_t select_neighbors(const Agent* agents, std::size_t count, std::size_t self_index, const Params& params,
                             std::array<std::size_t, kMaxLines>& out) {
  const std::size_t cap = std::min(params.max_neighbors, kMaxLines);
  std::array<float, kMaxLines> dist_sq{};
  float range_sq = params.neighbor_dist * params.neighbor_dist;
  std::size_t n = 0;
  if (cap == 0) return 0;
  for (std::size_t j = 0; j < count; ++j) {
    if (j == self_index) continue;
    const float d = abs_sq(agents[self_index].position - agents[j].position);
    if (!(d < range_sq)) continue;
    if (n < cap) {
      ++n;
    }
    // Insertion sort from the back; equal distances keep visiting order.
    std::size_t k = n - 1;
    while (k != 0 && d < dist_sq[k - 1]) {
      dist_sq[k] = dist_sq[k - 1];
      out[k] = out[k - 1];
      --k;
    }
    dist_sq[k] = d;
    out[k] = j;
    if (n == cap) range_sq = dist_sq[n - 1];
  }
  return n;
}

Vec2f compute_new_velocity(const Agent* agents, std::size_t count, std::size_t self_index, const Params& params) {
  std::array<std::size_t, kMaxLines> neighbors{};
  const std::size_t n = select_neighbors(agents, count, self_index, params, neighbors);
  std::array<Line, kMaxLines> lines{};
  const Agent& self = agents[self_index];
  for (std::size_t k = 0; k < n; ++k) {
    lines[k] = agent_line(self, agents[neighbors[k]], params);
  }
  Vec2f new_velocity;
  const std::size_t line_fail =
      linear_program2(lines.data(), n, self.max_speed, self.pref_velocity, false, new_velocity);
  if (line_fail < n) {
    linear_program3(lines.data(), n, line_fail, self.max_speed, new_velocity);
  }
  if (params.strict_speed_limit && abs_sq(new_velocity) > self.max_speed * self.max_speed) {
    new_velocity = normalize(new_velocity) * self.max_speed;
  }
  return new_velocity;
}

}  // namespace dsarl::sim::orca
