// How the dsarl programs end on bad input, as `dsarl` does: a command line
// that does not parse, bad options, weights files and unconvertible models
// are usage errors (exit 2, the message says what to fix); anything else
// that fails a run is exit 1.
#pragma once

#include <cstdio>
#include <exception>
#include <stdexcept>

#include <CLI/CLI.hpp>

#include "dsarl/codegen/quantize.hpp"
#include "dsarl/model/model.hpp"

namespace dsarl::tools {

inline constexpr int kExitUsage = 2;

// -1 when the command line parsed; else the exit code (0 after --help).
inline int parse_command_line(CLI::App& app, int argc, char** argv, const char* program) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: error: %s\nRun '%s --help' for the allowed options.\n", program, e.what(), program);
    return kExitUsage;
  }
  return -1;
}

inline bool is_usage_error(const std::exception& e) {
  return dynamic_cast<const std::invalid_argument*>(&e) || dynamic_cast<const model::ModelError*>(&e) ||
         dynamic_cast<const codegen::CodegenError*>(&e);
}

}  // namespace dsarl::tools
