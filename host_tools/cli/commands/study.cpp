// dsarl study: several trained seeds per method over the same cases, mean ±
// sd, and a paired comparison with a bootstrap interval and a verdict.
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsarl/evaluation/eval.hpp"
#include "dsarl/evaluation/study.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {
namespace {

struct StudyArgs {
  std::vector<std::string> methods;
  std::string phase = "test", markdown;
  std::uint32_t cases = 500;
  int bootstrap = 10000;
  std::uint64_t seed = 1;
  bool quiet = false;
};

// "NAME=W1,W2,W3"
tools::StudyMethod parse_method(const std::string& text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
    throw std::invalid_argument("--method: expected NAME=WEIGHTS[,WEIGHTS...], got '" + text + "'");
  tools::StudyMethod m{text.substr(0, eq), {}};
  std::string rest = text.substr(eq + 1);
  for (std::size_t at = 0; at <= rest.size();) {
    const std::size_t comma = std::min(rest.find(',', at), rest.size());
    const std::string w = rest.substr(at, comma - at);
    if (w.empty()) throw std::invalid_argument("--method " + m.name + ": an empty weights file name in '" + text + "'");
    if (!std::ifstream(w).good()) throw std::invalid_argument("--method " + m.name + ": cannot read " + w);
    m.weights.push_back(w);
    at = comma + 1;
  }
  return m;
}

int run_study_command(const StudyArgs& a) {
  tools::StudyOptions o;
  for (const std::string& m : a.methods) o.methods.push_back(parse_method(m));
  o.phase = tools::parse_phase(a.phase);
  o.cases = a.cases;
  o.bootstrap = a.bootstrap;
  o.seed = a.seed;
  o.progress = !a.quiet;
  const std::string text = tools::format_study(tools::run_study(o));
  std::cout << text;
  if (!a.markdown.empty()) {
    std::ofstream f(a.markdown);
    if (!(f << text) || !f.flush()) throw std::runtime_error("study: cannot write " + a.markdown);
  }
  return 0;
}

}  // namespace

Subcommand add_study(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand(
      "study",
      "several trained seeds per method over the same cases: mean ± sd, and a paired comparison of the "
      "first method with each other one (bootstrap interval, verdict)");
  auto a = std::make_shared<StudyArgs>();
  cmd->add_option("--method", a->methods,
                  "NAME=WEIGHTS[,WEIGHTS...]: one trained seed per weights file; repeat for each method")
      ->required();
  cmd->add_option("--phase", a->phase, "case set: test (the final table's), val or train")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  cmd->add_option("--cases", a->cases, "number of cases")->check(CLI::Range(1u, 1000000u))->capture_default_str();
  cmd->add_option("--bootstrap", a->bootstrap, "bootstrap resamples for the interval")
      ->check(CLI::Range(100, 10000000))
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "seed of the bootstrap's resampling")->capture_default_str();
  cmd->add_option("--markdown", a->markdown, "also write the tables and the verdict here");
  cmd->add_flag("--quiet", a->quiet, "no progress lines");
  return {cmd, [a] { return run_study_command(*a); }};
}

}  // namespace dsarl::cli
