// Firmware-in-the-loop evaluation: the firmware core and the plant over the
// in-process bus in lockstep, beside the in-process evaluation of the same
// kernel with the frames' quantization, compared case by case.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dsarl/evaluation/eval.hpp"
#include "dsarl/plant/plant.hpp"
#include "dsarl/runtime/firmware/firmware_core.hpp"

namespace dsarl::tools {

struct FilRunOptions {
  EvalOptions eval;  // phase, cases, gamma, progress (policy: the label)
  sim::FilOptions fil;
  bool compare = true;  // also run the in-process evaluation and compare
  // The firmware's decision clock; null: the host's steady clock. A test that
  // must not depend on host timing passes a virtual one.
  fw::MicrosecondClock clock{nullptr, nullptr};
  // The in-process run's kernel; null: the firmware's own.
  fw::DecisionKernel reference{nullptr, nullptr};
};

struct FilReport {
  EvalReport fil;
  EvalReport in_process;                        // empty records unless compare
  std::vector<std::uint32_t> mismatched_cases;  // case indices whose records differ
  sim::FilStats stats;
  can::RejectCounters rejects{};  // summed over episodes
  fw::FirmwareCounters firmware{};
  double decision_us_median = 0.0, decision_us_p99 = 0.0, decision_us_max = 0.0;
};

// Throws std::invalid_argument for bad options (naming them).
FilReport run_fil(const sim::WorldConfig& config, const FilRunOptions& options, fw::DecisionKernel kernel);

// Two episode records equal in everything the table reads.
bool same_episode(const sim::EpisodeRecord& a, const sim::EpisodeRecord& b);

// "crc N, sequence N, incomplete N, stale N, range N, malformed N": the
// firmware's snapshot refusals by reason, as dsarl fil and dsarl-firmware print them.
std::string reject_reasons_text(const can::RejectCounters& r);

// Median, p99 (nearest rank) and max of a sample; zeros when empty.
struct Spread {
  double median = 0.0, p99 = 0.0, max = 0.0;
};
Spread spread_of(std::vector<double> samples);

// A steady_clock microsecond clock for the firmware's decision timing.
fw::MicrosecondClock host_clock();

}  // namespace dsarl::tools
