// A fixed test scene for the kernels' edge-case tests: the robot at (0, -4)
// heading for (0, 4) at v_pref 1, and `humans` humans in a row across its
// path, all walking the same way.
#pragma once

#include "dsarl/runtime/nn/qpolicy.hpp"

namespace dsarl::test {

inline q::Observation scene(int humans) {
  q::Observation o{};
  o.robot = {Q16::from_double(0.0), Q16::from_double(-4.0), Q16(0), Q16(0), Q16::from_double(0.3),
             Q16::from_double(0.0), Q16::from_double(4.0),  Q16(1), Q16(0)};
  o.human_count = humans;
  for (int i = 0; i < humans; ++i) {
    o.humans[i] = {Q16::from_double(-2.0 + 0.9 * i), Q16::from_double(0.5 * (i % 3)), Q16::from_double(0.3),
                   Q16::from_double(-0.2), Q16::from_double(0.3)};
  }
  return o;
}

}  // namespace dsarl::test
