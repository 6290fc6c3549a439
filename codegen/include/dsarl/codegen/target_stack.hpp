// The generated kernel's worst-case stack on Cortex-M4, for the codegen
// report: compiles the generated source with arm-none-eabi-g++ and the
// flags of the Cortex-M images (cmake/CortexM.cmake, compact workspace),
// links it behind a one-line caller of decide(), and bounds decide()'s
// stack from the call graph (stack_bound.hpp).
#pragma once

#include <string>
#include <vector>

#include "dsarl/codegen/stack_bound.hpp"

namespace dsarl::codegen {

struct TargetToolchain {
  std::string cxx;                     // arm-none-eabi-g++ (a name found on PATH, or a path)
  std::vector<std::string> cxx_flags;  // as the M4 images compile the kernel
  std::vector<std::string> link_flags;
  std::string runtime_include;  // runtime/include
};

// The M4 toolchain of this build (the compiler looked up on PATH).
TargetToolchain cortex_m4_toolchain();

struct TargetStack {
  bool computed = false;
  std::string not_computed_why;  // when !computed
  StackBound bound;              // decide() and all it calls
  std::string compiler;          // "arm-none-eabi-g++ 12.2.1"
  std::string flags;             // the compile flags, space-separated
};

// `name` is the kernel's C++ name (EmitOptions::name). A missing compiler
// gives computed = false and the reason; a compile, link or analysis
// failure throws CodegenError with the tool's message.
TargetStack target_stack_bound(const std::string& name, const std::string& header_text, const std::string& source_text,
                               const TargetToolchain& toolchain);

}  // namespace dsarl::codegen
