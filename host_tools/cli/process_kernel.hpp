// The kernel the firmware and plant programs decide with: a weights file
// quantized in memory exactly as `dsarl codegen` (and `dsarl fil`) does, so
// two processes given the same options hold the same kernel bit for bit.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/runtime/firmware/firmware_core.hpp"

namespace dsarl::tools {

struct ProcessKernelOptions {
  std::string policy;  // weights file (also the world's settings)
  // "in-memory" (quantize the weights now) or, in programs built with a
  // generated kernel (DSARL_GENERATED_KERNEL_HEADER), "generated": no
  // calibration at start-up, which under emulation takes a minute.
  std::string kernel = "in-memory";
  std::string engine = "q16";  // q16 | q8w16
  std::uint32_t calibration_episodes = 20;
  int max_humans = 10;
  // Set by add_process_kernel_options: whether each was given on the command
  // line (a generated kernel fixes them; a given one must match it).
  const CLI::Option* engine_option = nullptr;
  const CLI::Option* calibration_option = nullptr;
  const CLI::Option* max_humans_option = nullptr;
};

// --policy, --kernel, --engine, --calibration-episodes, --max-humans.
void add_process_kernel_options(CLI::App& app, ProcessKernelOptions& o);

struct ProcessKernel {
  std::shared_ptr<codegen::DecisionEngine> engine;
  fw::DecisionKernel kernel() const;
};

// "generated": the --policy file must be the one the built-in kernel was
// generated from (its fingerprint), and --engine, --calibration-episodes and
// --max-humans, when given, must be the kernel's; o then holds the kernel's
// values (the plant records them as the in-process run's identity).
// Throws std::invalid_argument naming the mismatch. "in-memory": no change.
void resolve_kernel_options(ProcessKernelOptions& o);

// resolve_kernel_options, then the kernel (in-memory: quantized now).
ProcessKernel load_process_kernel(ProcessKernelOptions& o);

}  // namespace dsarl::tools
