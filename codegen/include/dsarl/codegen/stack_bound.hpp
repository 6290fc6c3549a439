// Worst-case stack of a Cortex-M entry point, bounded from its call graph.
//
// Frames and calls of our own code come from GCC's `-fcallgraph-info=su`
// files (.ci, one per object: each function's frame in bytes and its calls).
// Functions that have no .ci node (newlib's memset/memmove, libgcc's 64-bit
// division) are read from the linked image's disassembly
// (`arm-none-eabi-objdump -d`): every instruction that lowers sp (push,
// vpush, stmdb sp!, [sp, #-N]!, sub sp) adds to the frame, every bl and
// every branch to another function is a call. The bound is the deepest path
// from the root. Recursion, an indirect call, a frame of unbounded size or a
// function found nowhere is an error that names the function: a bound that
// silently left something out would be no bound.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "dsarl/codegen/float_graph.hpp"  // CodegenError

namespace dsarl::codegen {

struct StackFunction {
  std::int64_t frame_bytes = 0;
  bool from_disassembly = false;     // not in any .ci file
  bool unbounded = false;            // .ci "dynamic" without "bounded", or sp lowered by a register
  bool indirect_call = false;        // calls through a pointer
  std::vector<std::string> callees;  // symbol names, in the order seen
};

// Symbol name (mangled) -> function.
struct CallGraph {
  std::map<std::string, StackFunction> functions;
  // Library routines GCC declared as possible calls ("<built-in>" nodes,
  // e.g. __aeabi_uldivmod for a 64-bit division). GCC lists one as soon as it
  // expands such an operation, even when later passes remove the call.
  std::set<std::string> builtins;
  // A disassembly of the linked image was added: a routine absent from it
  // cannot be called (the link would have pulled it in).
  bool linked_image = false;
};

// Adds the nodes and edges of one .ci file. Nodes without a frame size
// (GCC's placeholders for functions defined elsewhere) are not added; their
// callers keep the edge.
void add_gcc_callgraph(CallGraph& graph, std::string_view ci_text);

// Adds, from `objdump -d` text, every function the graph does not have yet.
void add_disassembly(CallGraph& graph, std::string_view objdump_text);

struct StackBound {
  std::int64_t bytes = 0;
  std::vector<std::string> path;          // root first: the deepest call chain
  std::vector<std::string> disassembled;  // functions on any path whose frames came from the disassembly
};

// Deepest stack from `root` (its own frame included). Throws CodegenError
// naming the function for recursion, indirect calls, unbounded frames and
// functions found nowhere.
StackBound worst_case_stack(const CallGraph& graph, const std::string& root);

}  // namespace dsarl::codegen
