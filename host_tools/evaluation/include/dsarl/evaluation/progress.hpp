// A progress line for long runs, on stderr: updated in place on a terminal,
// a line every 2 s otherwise (CI logs). Silent for runs under a second.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

namespace dsarl::tools {

class ProgressLine {
 public:
  ProgressLine(std::string label, unsigned total, bool enabled);
  // done items so far; `extra` is appended (e.g. "success 0.43").
  void update(unsigned done, const std::string& extra = {});
  void finish();
  // Items already done before this line started (a resumed run): the rate
  // and ETA count only the items done since.
  void set_already_done(unsigned n) { already_done_ = n; }

 private:
  std::string label_;
  unsigned total_;
  unsigned already_done_ = 0;
  bool enabled_;
  bool tty_;
  bool printed_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
};

}  // namespace dsarl::tools
