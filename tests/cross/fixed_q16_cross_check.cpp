// Cross-compile check, not built by CMake: the feature and step-rule templates
// instantiated with Q16 for a Cortex-M4 must contain no floating point (no
// __aeabi_d* / __aeabi_f* soft-float calls, no VFP instructions).
//
//   arm-none-eabi-g++ -std=c++17 -mcpu=cortex-m4 -mthumb -mfloat-abi=hard
//     -mfpu=fpv4-sp-d16 -O2 -fno-exceptions -fno-rtti -Wall -Wextra -Werror
//     -Iruntime/include -c tests/cross/fixed_q16_cross_check.cpp -o /tmp/q16.o
//   arm-none-eabi-nm -u /tmp/q16.o            # undefined: integer helpers only
//   arm-none-eabi-objdump -d /tmp/q16.o | grep -E '\sv[a-z]+(\.[a-z0-9]+)*\s'  # no VFP: empty
#include "dsarl/runtime/lookahead/features.hpp"
#include "dsarl/runtime/lookahead/step_rules.hpp"
#include "dsarl/runtime/numeric/fixed_q16.hpp"

namespace dsarl {

// Built at compile time from the host-side parameters: no double on the board.
constexpr RewardConstants<Q16> kReward = reward_constants<Q16>(RewardParams{});
constexpr LocalMapGrid<Q16> kGrid = local_map_grid<Q16>(LocalMapSpec{});
constexpr Q16 kLnGamma = Q16(-0.105360515657826);  // ln 0.9

void q16_rotate(const RobotFeatureState<Q16>& r, const HumanFeatureState<Q16>& h, Q16* out13) { rotate(r, h, out13); }

void q16_rotate_parts(const RobotFeatureState<Q16>& r, const HumanFeatureState<Q16>& h, Q16* self6, Q16* human7) {
  const RobotFrame<Q16> f = robot_frame(r);
  rotate_self(r, f, self6, true);
  rotate_human(r, f, h, human7);
}

void q16_local_map(const HumanFeatureState<Q16>* humans, int count, int i, Q16* out) {
  local_map(humans, count, i, kGrid, out);
}

StepVerdict<Q16> q16_evaluate_step(Q16 px, Q16 py, Q16 radius, Q16 gx, Q16 gy, Q16 vx, Q16 vy,
                                   const HumanKinematics<Q16>* humans, int count, Q16 dt, bool timed_out) {
  return evaluate_step(kReward, px, py, radius, gx, gy, vx, vy, humans, count, dt, timed_out, Q16::max());
}

Q16 q16_reward_for(StepOutcome o, Q16 dmin, Q16 dt) { return reward_for(kReward, o, dmin, dt); }

// gamma^(dt v_pref) for the lookahead's discount.
Q16 q16_discount(Q16 dt, Q16 v_pref) { return exp(dt * v_pref * kLnGamma); }

}  // namespace dsarl
