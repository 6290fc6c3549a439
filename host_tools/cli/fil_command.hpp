// `dsarl fil`: firmware-in-the-loop evaluation from the command line.
#pragma once

#include <memory>

#include <CLI/CLI.hpp>

#include "built_in_kernel.hpp"

namespace dsarl::tools {

struct FilCommand;

// Registers the subcommand; the returned object holds its parsed options.
std::shared_ptr<FilCommand> add_fil_command(CLI::App& app);
// The same options on `app` itself, for a program built around `kernel`:
// --engine, --max-humans and --calibration-episodes come from the kernel.
std::shared_ptr<FilCommand> add_fil_options(CLI::App& app, const BuiltInKernel& kernel);
// Runs it; bad options throw std::invalid_argument (exit 2 in main). Returns
// the exit code: 1 if the firmware run differs from the in-process one.
int run_fil_command(const FilCommand& c);

}  // namespace dsarl::tools
