#include "dsarl/evaluation/progress.hpp"

#include <unistd.h>

namespace dsarl::tools {

ProgressLine::ProgressLine(std::string label, unsigned total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

void ProgressLine::update(unsigned done, const std::string& extra) {
  if (!enabled_ || total_ == 0) return;
  const auto now = std::chrono::steady_clock::now();
  // Runs shorter than a second print nothing; after that a terminal gets 10
  // updates a second, a log one line every 2 s, and both the final count.
  const bool final = done == total_;
  const auto since_start = now - start_;
  const auto since_print = now - last_print_;
  if (tty_) {
    if (since_start < std::chrono::seconds(1) && !(final && printed_)) return;
    if (!final && since_print < std::chrono::milliseconds(100)) return;
  } else {
    if (final ? !printed_ && since_start < std::chrono::seconds(1) : since_print < std::chrono::seconds(2)) return;
  }
  printed_ = true;
  last_print_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const unsigned fresh = done > already_done_ ? done - already_done_ : 0;
  const double rate = elapsed > 0.0 ? fresh / elapsed : 0.0;
  const double eta = rate > 0.0 ? (total_ - done) / rate : 0.0;
  // Slow items (training epochs) read better as seconds per item.
  char speed[32];
  if (rate >= 1.0 || rate == 0.0) {
    std::snprintf(speed, sizeof speed, "%.1f/s", rate);
  } else {
    std::snprintf(speed, sizeof speed, "%.1f s each", 1.0 / rate);
  }
  std::fprintf(stderr, "%s[%s] %u/%u  %s  elapsed %.0fs  ETA %.0fs%s%s%s", tty_ ? "\r\033[K" : "", label_.c_str(), done,
               total_, speed, elapsed, eta, extra.empty() ? "" : "  ", extra.c_str(), tty_ ? "" : "\n");
  std::fflush(stderr);
}

void ProgressLine::finish() {
  if (enabled_ && tty_ && printed_) std::fprintf(stderr, "\n");
}

}  // namespace dsarl::tools
