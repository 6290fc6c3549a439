// The snapshot PROTOCOL.md's `cansend` examples show, for the tests that
// encode, log and decode it; and a whole-file reader for the drift tests.
#pragma once

#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "dsarl/runtime/can/can_protocol.hpp"

namespace dsarl::can::test {

// Robot at (0, -4) m standing, goal (0, 4) m, heading pi/2, radius 0.3 m,
// v_pref 1 m/s; two humans of radius 0.3 m at (1.5, 0) m moving (-0.5, 0) m/s
// and at (-2, 1) m moving (0.3, -0.2) m/s; sequence 1, timestamp 250 ms.
inline Snapshot protocol_example_snapshot() {
  Snapshot s{};
  s.motion = {0, -2000, 0, 0};
  s.goal = {0, 2000, 15708};
  s.params = {300, 1000};
  s.human_count = 2;
  s.humans[0] = {750, 0, -100, 0, 30};
  s.humans[1] = {-1000, 500, 60, -40, 30};
  s.sequence = 1;
  s.timestamp_ms = 250;
  return s;
}

// A file the test reads whole (the DBCs, PROTOCOL.md).
inline std::string read_text(const char* path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot open " << path;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace dsarl::can::test
