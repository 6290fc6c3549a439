// The seed study (`dsarl study`): several trained seeds of each method over
// the same cases, as mean ± standard deviation, and, for two methods, a
// paired comparison per case with a bootstrap interval and a plain verdict.
// The statistics are pure functions of episode records, tested on their own.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dsarl/world/episode.hpp"

namespace dsarl::tools {

struct StudyMethod {
  std::string name;
  std::vector<std::string> weights;  // one trained seed each
};

struct StudyOptions {
  std::vector<StudyMethod> methods;
  sim::Phase phase = sim::Phase::kTest;
  std::uint32_t cases = 500;
  int bootstrap = 10000;   // resamples for the interval
  std::uint64_t seed = 1;  // of the bootstrap's resampling
  bool progress = true;
};

// One method's seeds: each run's records, over the same cases in the same order.
struct MethodRuns {
  std::string name;
  std::vector<std::string> weights;
  std::vector<std::vector<sim::EpisodeRecord>> runs;
  std::vector<sim::RunSummary> summaries;
};

struct MeanSd {
  double mean = 0.0, sd = 0.0;  // sample standard deviation (n - 1); 0 for one value
};
MeanSd mean_sd(const std::vector<double>& values);

// Method A against method B on the same cases. A case counts when every run
// of both methods reached the goal in it; its time per method is the mean
// over that method's seeds.
struct PairedComparison {
  std::string a, b;
  int cases_compared = 0;
  int a_faster = 0, b_faster = 0, ties = 0;
  int excluded = 0;            // cases with a collision or timeout in some run
  double mean_difference = 0;  // mean over compared cases of time(A) - time(B), seconds
  // Percentile bootstrap 95% interval of the difference in mean navigation
  // time (A - B): each resample draws seeds within each method and cases,
  // with replacement, so both the seed-to-seed and case-to-case spread count.
  double ci_low = 0, ci_high = 0;
  int resamples = 0;
  std::string verdict;  // one plain sentence
};
// Throws std::invalid_argument when a method has no runs or the runs hold
// different cases.
PairedComparison compare_methods(const MethodRuns& a, const MethodRuns& b, int resamples, std::uint64_t seed);

struct StudyReport {
  std::vector<MethodRuns> methods;
  std::vector<PairedComparison> comparisons;  // the first method against each other one
};

StudyReport run_study(const StudyOptions& options);

// Markdown: per-seed rows and mean ± sd for each method, then the comparisons.
std::string format_study(const StudyReport& report);

}  // namespace dsarl::tools
