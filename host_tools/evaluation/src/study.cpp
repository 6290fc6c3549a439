// The seed study: evaluation of every seed, mean ± sd, the paired comparison.
#include "dsarl/evaluation/study.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsarl/evaluation/eval.hpp"

namespace dsarl::tools {
namespace {

bool succeeded(const sim::EpisodeRecord& r) { return r.outcome == sim::EpisodeOutcome::kSuccess; }

void check_runs(const MethodRuns& m) {
  if (m.runs.empty()) throw std::invalid_argument("study: method " + m.name + " has no runs");
  for (const auto& run : m.runs) {
    if (run.size() != m.runs.front().size())
      throw std::invalid_argument("study: the runs of " + m.name + " hold different numbers of cases");
    for (std::size_t i = 0; i < run.size(); ++i) {
      if (run[i].seed != m.runs.front()[i].seed)
        throw std::invalid_argument("study: the runs of " + m.name + " hold different cases");
    }
  }
}

// Mean navigation time over the successes among (seed, case) draws.
double mean_success_time(const MethodRuns& m, const std::vector<int>& seeds, const std::vector<int>& cases) {
  double sum = 0.0;
  int n = 0;
  for (int s : seeds) {
    for (int c : cases) {
      const sim::EpisodeRecord& r = m.runs[s][c];
      if (succeeded(r)) {
        sum += r.time;
        ++n;
      }
    }
  }
  return n > 0 ? sum / n : std::nan("");
}

std::vector<int> iota_vector(int n) {
  std::vector<int> v(n);
  for (int i = 0; i < n; ++i) v[i] = i;
  return v;
}

std::string seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", s);
  return b;
}

std::string verdict_of(const PairedComparison& p, std::size_t seeds_a, std::size_t seeds_b, std::size_t cases) {
  const std::string interval = "95% bootstrap interval of the difference in mean navigation time [" +
                               seconds(p.ci_low) + ", " + seconds(p.ci_high) + "] s, " + std::to_string(seeds_a) +
                               " and " + std::to_string(seeds_b) + " seeds, " + std::to_string(cases) + " cases";
  if (p.ci_high < 0) return p.a + " is faster than " + p.b + " (" + interval + ").";
  if (p.ci_low > 0) return p.b + " is faster than " + p.a + " (" + interval + ").";
  return "No clear difference in navigation time between " + p.a + " and " + p.b + ": the interval includes 0 (" +
         interval + ").";
}

}  // namespace

MeanSd mean_sd(const std::vector<double>& v) {
  MeanSd m;
  if (v.empty()) return m;
  for (double x : v) m.mean += x;
  m.mean /= static_cast<double>(v.size());
  if (v.size() < 2) return m;
  double ss = 0.0;
  for (double x : v) ss += (x - m.mean) * (x - m.mean);
  m.sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
  return m;
}

PairedComparison compare_methods(const MethodRuns& a, const MethodRuns& b, int resamples, std::uint64_t seed) {
  check_runs(a);
  check_runs(b);
  const std::size_t cases = a.runs.front().size();
  if (b.runs.front().size() != cases)
    throw std::invalid_argument("study: " + a.name + " and " + b.name + " ran different cases");
  for (std::size_t i = 0; i < cases; ++i) {
    if (a.runs.front()[i].seed != b.runs.front()[i].seed)
      throw std::invalid_argument("study: " + a.name + " and " + b.name + " ran different cases");
  }
  PairedComparison p;
  p.a = a.name;
  p.b = b.name;
  double diff_sum = 0.0;
  for (std::size_t c = 0; c < cases; ++c) {
    double ta = 0.0, tb = 0.0;
    bool all = true;
    for (const auto& run : a.runs) {
      all = all && succeeded(run[c]);
      ta += run[c].time;
    }
    for (const auto& run : b.runs) {
      all = all && succeeded(run[c]);
      tb += run[c].time;
    }
    if (!all) {
      ++p.excluded;
      continue;
    }
    ta /= static_cast<double>(a.runs.size());
    tb /= static_cast<double>(b.runs.size());
    ++p.cases_compared;
    diff_sum += ta - tb;
    if (std::abs(ta - tb) < 1e-9) {
      ++p.ties;
    } else if (ta < tb) {
      ++p.a_faster;
    } else {
      ++p.b_faster;
    }
  }
  p.mean_difference = p.cases_compared > 0 ? diff_sum / p.cases_compared : 0.0;

  std::mt19937_64 rng(seed);
  auto draw = [&](int n) {
    std::uniform_int_distribution<int> pick(0, n - 1);
    std::vector<int> v(n);
    for (int& x : v) x = pick(rng);
    return v;
  };
  std::vector<double> diffs;
  for (int r = 0; r < resamples; ++r) {
    const std::vector<int> sa = draw(static_cast<int>(a.runs.size())), sb = draw(static_cast<int>(b.runs.size()));
    const std::vector<int> cs = draw(static_cast<int>(cases));
    const double d = mean_success_time(a, sa, cs) - mean_success_time(b, sb, cs);
    if (std::isfinite(d)) diffs.push_back(d);
  }
  p.resamples = static_cast<int>(diffs.size());
  if (!diffs.empty()) {
    std::sort(diffs.begin(), diffs.end());
    auto at = [&](double q) {
      return diffs[static_cast<std::size_t>(q * static_cast<double>(diffs.size() - 1) + 0.5)];
    };
    p.ci_low = at(0.025);
    p.ci_high = at(0.975);
  } else {  // no method ever reached the goal: nothing to compare
    p.ci_low = -INFINITY;
    p.ci_high = INFINITY;
  }
  p.verdict = verdict_of(p, a.runs.size(), b.runs.size(), cases);
  // The point estimate the interval is about: the difference of the two
  // methods' mean navigation times over all their runs.
  const double full =
      mean_success_time(a, iota_vector(static_cast<int>(a.runs.size())), iota_vector(static_cast<int>(cases))) -
      mean_success_time(b, iota_vector(static_cast<int>(b.runs.size())), iota_vector(static_cast<int>(cases)));
  if (std::isfinite(full)) p.verdict += " Difference of the mean times: " + seconds(full) + " s.";
  if (a.runs.size() < 3 || b.runs.size() < 3)
    p.verdict += " With fewer than 3 seeds a method's seed-to-seed spread is barely sampled: read it as a lower bound.";
  return p;
}

StudyReport run_study(const StudyOptions& o) {
  if (o.methods.size() < 1) throw std::invalid_argument("study: give at least one --method NAME=WEIGHTS,...");
  if (o.bootstrap < 100) throw std::invalid_argument("study: --bootstrap must be at least 100");
  validate_case_range(o.phase, 0, o.cases);
  StudyReport report;
  for (const StudyMethod& m : o.methods) {
    if (m.weights.empty()) throw std::invalid_argument("study: method " + m.name + " lists no weights file");
    MethodRuns runs{m.name, m.weights, {}, {}};
    for (const std::string& w : m.weights) {
      EvalOptions eo;
      eo.policy = w;
      eo.phase = o.phase;
      eo.count = o.cases;
      eo.progress = o.progress;
      const sim::WorldConfig world = default_world(w);
      EvalReport r = run_eval(world, eo);
      runs.summaries.push_back(r.summary);
      runs.runs.push_back(std::move(r.records));
    }
    report.methods.push_back(std::move(runs));
  }
  for (std::size_t i = 1; i < report.methods.size(); ++i) {
    report.comparisons.push_back(compare_methods(report.methods[0], report.methods[i], o.bootstrap, o.seed));
  }
  return report;
}

std::string format_study(const StudyReport& report) {
  char line[512];
  std::string out =
      "Per seed (each model in its own training world and reward):\n\n"
      "| method | weights | Success | Collision | Time (s) | Reward |\n|---|---|---|---|---|---|\n";
  for (const MethodRuns& m : report.methods) {
    for (std::size_t i = 0; i < m.summaries.size(); ++i) {
      const sim::RunSummary& s = m.summaries[i];
      std::snprintf(line, sizeof line, "| %s | %s | %.3f | %.3f | %.2f | %.4f |\n", m.name.c_str(),
                    m.weights[i].c_str(), s.success, s.collision, s.nav_time, s.reward);
      out += line;
    }
  }
  out +=
      "\nMean ± standard deviation over the seeds:\n\n"
      "| method | seeds | Success | Collision | Time (s) | Reward |\n|---|---|---|---|---|---|\n";
  for (const MethodRuns& m : report.methods) {
    std::vector<double> succ, coll, time, reward;
    for (const sim::RunSummary& s : m.summaries) {
      succ.push_back(s.success);
      coll.push_back(s.collision);
      time.push_back(s.nav_time);
      reward.push_back(s.reward);
    }
    const MeanSd a = mean_sd(succ), b = mean_sd(coll), c = mean_sd(time), d = mean_sd(reward);
    std::snprintf(line, sizeof line, "| %s | %zu | %.3f ± %.3f | %.3f ± %.3f | %.2f ± %.2f | %.4f ± %.4f |\n",
                  m.name.c_str(), m.summaries.size(), a.mean, a.sd, b.mean, b.sd, c.mean, c.sd, d.mean, d.sd);
    out += line;
  }
  for (const PairedComparison& p : report.comparisons) {
    std::snprintf(line, sizeof line,
                  "\n%s against %s, case by case (cases where every run of both reached the goal: %d of %d; "
                  "time = the mean over each method's seeds): %s faster in %d, %s faster in %d, equal in %d; "
                  "mean difference %s - %s = %.3f s.\n\n",
                  p.a.c_str(), p.b.c_str(), p.cases_compared, p.cases_compared + p.excluded, p.a.c_str(), p.a_faster,
                  p.b.c_str(), p.b_faster, p.ties, p.a.c_str(), p.b.c_str(), p.mean_difference);
    out += line;
    out += "**Verdict:** " + p.verdict + " (" + std::to_string(p.resamples) + " bootstrap resamples.)\n";
  }
  return out;
}

}  // namespace dsarl::tools
