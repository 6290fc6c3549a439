// The seed study's statistics (host_tools/evaluation/src/study.cpp) on
// episode records made up to have a known answer.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsarl/evaluation/study.hpp"

namespace {

using dsarl::sim::EpisodeOutcome;
using dsarl::sim::EpisodeRecord;
using dsarl::tools::compare_methods;
using dsarl::tools::mean_sd;
using dsarl::tools::MethodRuns;

// `seeds` runs of `cases` cases: case c takes base + 0.01 * c seconds, plus
// `seed_shift` * seed; the cases in `collide` end in a collision.
MethodRuns runs(const std::string& name, int seeds, int cases, double base, double seed_shift,
                const std::vector<int>& collide = {}) {
  MethodRuns m;
  m.name = name;
  for (int s = 0; s < seeds; ++s) {
    std::vector<EpisodeRecord> run;
    for (int c = 0; c < cases; ++c) {
      EpisodeRecord r;
      r.index = static_cast<std::uint32_t>(c);
      r.seed = static_cast<std::uint32_t>(1000 + c);
      r.outcome = EpisodeOutcome::kSuccess;
      for (int k : collide) {
        if (k == c && s == 0) r.outcome = EpisodeOutcome::kCollision;
      }
      r.time = base + 0.01 * c + seed_shift * s;
      run.push_back(r);
    }
    m.weights.push_back(name + std::to_string(s) + ".json");
    m.runs.push_back(run);
  }
  return m;
}

TEST(Study, MeanAndSampleStandardDeviation) {
  const auto m = mean_sd({1.0, 2.0, 3.0});
  EXPECT_DOUBLE_EQ(m.mean, 2.0);
  EXPECT_DOUBLE_EQ(m.sd, 1.0);
  EXPECT_DOUBLE_EQ(mean_sd({4.0}).sd, 0.0);
  EXPECT_DOUBLE_EQ(mean_sd({}).mean, 0.0);
}

TEST(Study, AMethodFasterInEveryCaseWinsWithAnIntervalBelowZero) {
  const auto p = compare_methods(runs("DSARL", 3, 100, 10.0, 0.05), runs("SARL", 3, 100, 10.5, 0.05), 2000, 1);
  EXPECT_EQ(p.cases_compared, 100);
  EXPECT_EQ(p.a_faster, 100);
  EXPECT_EQ(p.b_faster, 0);
  EXPECT_NEAR(p.mean_difference, -0.5, 1e-9);
  EXPECT_LT(p.ci_high, 0.0);
  EXPECT_LT(p.ci_low, -0.5 + 0.1);  // seed spread (0.05 s a seed) widens it around -0.5
  EXPECT_EQ(p.verdict.rfind("DSARL is faster than SARL", 0), 0u) << p.verdict;
  const auto q = compare_methods(runs("DSARL", 3, 100, 11.0, 0.05), runs("SARL", 3, 100, 10.5, 0.05), 2000, 1);
  EXPECT_EQ(q.b_faster, 100);
  EXPECT_GT(q.ci_low, 0.0);
  EXPECT_EQ(q.verdict.rfind("SARL is faster than DSARL", 0), 0u) << q.verdict;
}

TEST(Study, EqualMethodsGiveNoVerdictAndTies) {
  const auto p = compare_methods(runs("A", 3, 50, 10.0, 0.2), runs("B", 3, 50, 10.0, 0.2), 2000, 7);
  EXPECT_EQ(p.ties, 50);
  EXPECT_LE(p.ci_low, 0.0);
  EXPECT_GE(p.ci_high, 0.0);
  EXPECT_EQ(p.verdict.rfind("No clear difference", 0), 0u) << p.verdict;
}

TEST(Study, SeedSpreadLargerThanTheGapLeavesItOpen) {
  // A is 0.05 s faster, but its seeds differ by 1 s from one another.
  const auto p = compare_methods(runs("A", 3, 200, 10.0, 1.0), runs("B", 3, 200, 11.05, 1.0), 4000, 3);
  EXPECT_LT(p.ci_low, 0.0);
  EXPECT_GT(p.ci_high, 0.0);
  EXPECT_EQ(p.verdict.rfind("No clear difference", 0), 0u) << p.verdict;
}

TEST(Study, CasesWithAFailureInAnyRunAreLeftOutOfThePairing) {
  const auto p = compare_methods(runs("A", 3, 20, 10.0, 0.0, {3, 7}), runs("B", 3, 20, 10.5, 0.0, {7, 9}), 500, 1);
  EXPECT_EQ(p.excluded, 3);
  EXPECT_EQ(p.cases_compared, 17);
  EXPECT_EQ(p.a_faster, 17);
}

TEST(Study, FewSeedsAreSaidAndMismatchedRunsRefused) {
  EXPECT_NE(
      compare_methods(runs("A", 1, 10, 10, 0), runs("B", 3, 10, 11, 0), 200, 1).verdict.find("fewer than 3 seeds"),
      std::string::npos);
  EXPECT_THROW(compare_methods(runs("A", 2, 10, 10, 0), runs("B", 2, 11, 10, 0), 200, 1), std::invalid_argument);
  MethodRuns empty;
  empty.name = "E";
  EXPECT_THROW(compare_methods(empty, runs("B", 2, 10, 10, 0), 200, 1), std::invalid_argument);
  MethodRuns shifted = runs("C", 2, 10, 10, 0);
  shifted.runs[1][4].seed += 1;  // another case in one run
  EXPECT_THROW(compare_methods(shifted, runs("B", 2, 10, 10, 0), 200, 1), std::invalid_argument);
}

}  // namespace
