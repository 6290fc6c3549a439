// The one definition of state features and actions (runtime/features.hpp,
// runtime/action_space.hpp) against CrowdNav's formulas.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "dsarl/runtime/lookahead/action_space.hpp"
#include "dsarl/runtime/lookahead/features.hpp"

namespace dsarl {
namespace {

TEST(ActionSpace, PaperSpaceHas80ActionsInHeadingMajorOrder) {
  ActionSpaceSpec spec;
  EXPECT_EQ(spec.count(), 80);
  std::vector<ActionVelocity> t(80);
  build_action_table(spec, 1.0, t.data());
  // Speeds of CrowdNav's build_action_space (numpy values, crowdnav.md §6).
  const double speeds[] = {0.12885124808584156, 0.2862305178902687, 0.47845399210662953, 0.7132362736976232, 1.0};
  for (int s = 0; s < 5; ++s) {
    EXPECT_NEAR(t[s].vx, speeds[s], 1e-15) << s;  // heading 0: along +x
    EXPECT_NEAR(t[s].vy, 0.0, 1e-15);
  }
  // Index 5..9: heading pi/8.
  EXPECT_NEAR(t[9].vx, std::cos(M_PI / 8), 1e-15);
  EXPECT_NEAR(t[9].vy, std::sin(M_PI / 8), 1e-15);
  // Last: heading 15 pi / 8, full speed.
  EXPECT_NEAR(t[79].vx, std::cos(15 * M_PI / 8), 1e-15);
  EXPECT_NEAR(t[79].vy, std::sin(15 * M_PI / 8), 1e-15);
}

TEST(ActionSpace, CrowdNavSpaceHasTheStopActionFirst) {
  ActionSpaceSpec spec;
  spec.include_stop = true;
  EXPECT_EQ(spec.count(), 81);
  const ActionVelocity stop = action_velocity(spec, 0, 1.0);
  EXPECT_EQ(stop.vx, 0.0);
  EXPECT_EQ(stop.vy, 0.0);
  const ActionVelocity first = action_velocity(spec, 1, 1.0);
  EXPECT_NEAR(first.vx, 0.12885124808584156, 1e-15);
  // Speeds scale with v_pref.
  EXPECT_NEAR(action_velocity(spec, 5, 0.5).vx, 0.5, 1e-15);
}

TEST(Features, RotatePutsTheGoalOnTheXAxis) {
  // Robot at (1, 1) heading for (1, 5): rot = pi/2. Human at (2, 3) moving (-1, 0).
  RobotFeatureState<double> r{1, 1, 0.5, 0.0, 0.3, 1, 5, 1.0, 0.7};
  HumanFeatureState<double> h{2, 3, -1, 0, 0.4};
  double out[kJointDim];
  rotate(r, h, out);
  EXPECT_NEAR(out[0], 4.0, 1e-12);  // dg
  EXPECT_EQ(out[1], 1.0);           // v_pref
  EXPECT_EQ(out[2], 0.0);           // theta: holonomic
  EXPECT_EQ(out[3], 0.3);           // radius
  EXPECT_NEAR(out[4], 0.0, 1e-12);  // robot velocity (0.5, 0) rotated by -pi/2 -> (0, -0.5)
  EXPECT_NEAR(out[5], -0.5, 1e-12);
  EXPECT_NEAR(out[6], 2.0, 1e-12);  // human relative position (1, 2) -> (2, -1)
  EXPECT_NEAR(out[7], -1.0, 1e-12);
  EXPECT_NEAR(out[8], 0.0, 1e-12);  // human velocity (-1, 0) -> (0, 1)
  EXPECT_NEAR(out[9], 1.0, 1e-12);
  EXPECT_EQ(out[10], 0.4);                      // radius1
  EXPECT_NEAR(out[11], std::sqrt(5.0), 1e-12);  // da: centre distance
  EXPECT_NEAR(out[12], 0.7, 1e-12);             // radius sum
}

TEST(Features, LocalMapCellsAndVelocities) {
  // Human 0 at the origin heading +y; in its frame (x-axis = heading):
  //  human 1 at (0, 1.5) world = 1.5 m ahead -> x' = 1.5, y' = 0 -> cell ix = 3, iy = 2
  //  human 2 at (-0.5, 0.5) world -> x' = 0.5, y' = 0.5 -> ix = 2, iy = 2 (same row)
  //  human 3 far away -> dropped
  std::vector<HumanFeatureState<double>> hs = {
      {0, 0, 0, 1, 0.3}, {0, 1.5, 1, 0, 0.3}, {-0.5, 0.5, 0, 2, 0.3}, {10, 10, 0, 0, 0.3}};
  LocalMapSpec spec;
  std::vector<double> m(spec.size());
  local_map(hs.data(), 4, 0, spec, m.data());
  const int c1 = 4 * 2 + 3, c2 = 4 * 2 + 2;
  EXPECT_EQ(m[3 * c1], 1.0);
  // Velocity (1, 0) in the frame of heading +y: angle -pi/2 -> (0, -1).
  EXPECT_NEAR(m[3 * c1 + 1], 0.0, 1e-12);
  EXPECT_NEAR(m[3 * c1 + 2], -1.0, 1e-12);
  EXPECT_EQ(m[3 * c2], 1.0);
  EXPECT_NEAR(m[3 * c2 + 1], 2.0, 1e-12);  // (0, 2) along the heading
  EXPECT_NEAR(m[3 * c2 + 2], 0.0, 1e-12);
  double occupied = 0;
  for (int c = 0; c < 16; ++c) occupied += m[3 * c];
  EXPECT_EQ(occupied, 2.0);
}

// A human stopped at its goal keeps ORCA's residual velocity (here the one
// of test case 468's human 0 at t = 21 s, 3.4e-7 m/s, heading about -163
// degrees). Below 2^-7 m/s per component it has no heading: its map is the
// world-frame map of a human with velocity exactly 0, which is what a board
// computes from Q16.16 velocities (where the residue rounds to 0).
TEST(Features, LocalMapOfAHumanStandingStillIsInTheWorldFrame) {
  const double residue_vx = -3.2595968946225184e-07, residue_vy = -9.8894751943134906e-08;
  std::vector<HumanFeatureState<double>> stopped = {{0, 0, residue_vx, residue_vy, 0.3}, {1.5, 0.2, 0, 1, 0.3}};
  std::vector<HumanFeatureState<double>> at_rest = {{0, 0, 0, 0, 0.3}, {1.5, 0.2, 0, 1, 0.3}};
  LocalMapSpec spec;
  std::vector<double> a(spec.size()), b(spec.size());
  local_map(stopped.data(), 2, 0, spec, a.data());
  local_map(at_rest.data(), 2, 0, spec, b.data());
  EXPECT_EQ(a, b);
  const int ahead = 4 * 2 + 3;  // world frame: (1.5, 0.2) -> ix 3, iy 2
  EXPECT_EQ(a[3 * ahead], 1.0);
  EXPECT_NEAR(a[3 * ahead + 2], 1.0, 1e-12);  // its velocity (0, 1), unrotated
  // Just above the threshold a human has a heading again: 8 mm/s along -x
  // turns the map by pi, so the other human lands behind it.
  std::vector<HumanFeatureState<double>> slow = {{0, 0, -0.008, 0, 0.3}, {1.5, 0.2, 0, 1, 0.3}};
  local_map(slow.data(), 2, 0, spec, a.data());
  const int behind = 4 * 1 + 0;  // (-1.5, -0.2) -> ix 0, iy 1
  EXPECT_EQ(a[3 * behind], 1.0);
  EXPECT_EQ(a[3 * ahead], 0.0);
  EXPECT_NEAR(a[3 * behind + 2], -1.0, 1e-12);
}

// `dsarl compare --engines float32 --first 116 --cases 1` reports a value
// error of 0.0515 at t = 7.25 s with the shipped DSARL (0.0205 with the model
// shipped before it, weights/experiments/dsarl_invisible_full_schedule.json: in the
// invisible setting the humans' paths do not depend on the robot). The cause is the
// board's Q16.16 frames, not float32 arithmetic: human 1 sits 1.7e-5 m (about
// one Q16 step) inside the outer edge of human 2's local map, and rounding the
// states to Q16.16 moves it outside, so one cell empties. The same states in
// float32 without the Q16 rounding give the double map. (The world's states at
// that decision, %.17g; maps are built from the positions one step ahead.)
TEST(Features, TheFloat32KernelsLargestErrorIsAMapEdgeWithinOneQ16Step) {
  const double dt = 0.25;
  const double h1[4] = {-1.2411974505581203, 0.41217426297695325, -0.9748193621635437, -0.22299601137638092};
  const double h2[4] = {0.82687218112789851, 1.5866516368977122, 0.24044184386730194, 0.97066354751586914};
  auto ahead = [&](const double* h, auto round) {
    using T = decltype(round(0.0));
    const T px = round(h[0]), py = round(h[1]), vx = round(h[2]), vy = round(h[3]);
    return HumanFeatureState<T>{T(px + vx * T(dt)), T(py + vy * T(dt)), vx, vy, T(0.3)};
  };
  auto exact = [](double v) { return v; };
  auto to_float = [](double v) { return static_cast<float>(v); };
  auto q16_float = [](double v) { return static_cast<float>(std::nearbyint(v * 65536.0) / 65536.0); };
  const LocalMapSpec spec;
  const int cell = 4 * 3 + 0;  // human 1 seen from human 2: ix 0 (the map's edge), iy 3

  const HumanFeatureState<double> d[2] = {ahead(h1, exact), ahead(h2, exact)};
  std::vector<double> md(spec.size());
  local_map(d, 2, 1, spec, md.data());
  EXPECT_EQ(md[3 * cell], 1.0);
  // How far inside the edge: x in cells from the map's left side.
  const double dx = d[0].px - d[1].px, dy = d[0].py - d[1].py;
  const double x = std::hypot(dx, dy) * std::cos(std::atan2(dy, dx) - std::atan2(d[1].vy, d[1].vx)) + 2.0;
  EXPECT_GT(x, 0.0);
  EXPECT_LT(x, 2.0 / 65536.0);

  const HumanFeatureState<float> f[2] = {ahead(h1, to_float), ahead(h2, to_float)};
  std::vector<float> mf(spec.size());
  local_map(f, 2, 1, spec, mf.data());
  EXPECT_EQ(mf[3 * cell], 1.0f);  // float32 alone keeps it

  const HumanFeatureState<float> q[2] = {ahead(h1, q16_float), ahead(h2, q16_float)};
  std::vector<float> mq(spec.size());
  local_map(q, 2, 1, spec, mq.data());
  EXPECT_EQ(mq[3 * cell], 0.0f);                                      // the Q16.16 frame moves it out of the map
  for (int k = 0; k < spec.size(); ++k) EXPECT_EQ(mq[k], 0.0f) << k;  // the two-human map is empty
}

TEST(Features, LocalMapAveragesACellsVelocities) {
  std::vector<HumanFeatureState<double>> hs = {{0, 0, 1, 0, 0.3}, {0.2, 0.2, 1, 0, 0.3}, {0.3, 0.1, 0, 1, 0.3}};
  LocalMapSpec spec;
  std::vector<double> m(spec.size());
  local_map(hs.data(), 3, 0, spec, m.data());
  const int c = 4 * 2 + 2;  // both in [0, 1) x [0, 1)
  EXPECT_EQ(m[3 * c], 1.0);
  EXPECT_NEAR(m[3 * c + 1], 0.5, 1e-12);
  EXPECT_NEAR(m[3 * c + 2], 0.5, 1e-12);
}

TEST(Features, LocalMapRefusesSpecsBeyondItsFixedCapacity) {
  std::vector<HumanFeatureState<double>> hs = {{0, 0, 1, 0, 0.3}, {0.2, 0.2, 1, 0, 0.3}};
  LocalMapSpec big;
  big.cell_num = kMaxCellNum + 1;  // would overflow the per-cell counters
  EXPECT_FALSE(valid(big));
  std::vector<double> m(static_cast<std::size_t>(big.size()), -7.0);
  local_map(hs.data(), 2, 0, big, m.data());
  for (double v : m) EXPECT_EQ(v, -7.0);
  LocalMapSpec ok;
  EXPECT_TRUE(valid(ok));
}

}  // namespace
}  // namespace dsarl
