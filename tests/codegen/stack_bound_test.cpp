// The call-graph stack bound (codegen/stack_bound.hpp) on small call graphs
// in GCC's .ci format and objdump's text, as arm-none-eabi-gcc 12 writes them.
#include "dsarl/codegen/stack_bound.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using dsarl::codegen::add_disassembly;
using dsarl::codegen::add_gcc_callgraph;
using dsarl::codegen::CallGraph;
using dsarl::codegen::CodegenError;
using dsarl::codegen::worst_case_stack;

// root (100) calls a (50) and b (30, dynamic but bounded); a calls memset,
// defined elsewhere (a node with no frame size).
const char* kCallGraph = R"ci(graph: { title: "k.cpp"
node: { title: "_Z4rootv" label: "void root()\nk.cpp:9:6\n100 bytes (static)" }
node: { title: "k.cpp:_ZL1av" label: "void a()\nk.cpp:3:13\n50 bytes (static)" }
node: { title: "k.cpp:_ZL1bv" label: "void b()\nk.cpp:5:13\n30 bytes (dynamic,bounded)" }
node: { title: "memset" label: "void* __builtin_memset(void*, int, unsigned int)\n<built-in>" }
edge: { sourcename: "_Z4rootv" targetname: "k.cpp:_ZL1av" label: "k.cpp:9:20" }
edge: { sourcename: "_Z4rootv" targetname: "k.cpp:_ZL1bv" label: "k.cpp:9:26" }
edge: { sourcename: "k.cpp:_ZL1av" targetname: "memset" label: "k.cpp:3:30" }
}
)ci";

// memset: push of three registers and sub sp, #8 = 20 bytes; it branches
// inside itself only.
const char* kMemset =
    "000190ac <memset>:\n"
    "   190ac:\t0783      \tlsls\tr3, r0, #30\n"
    "   190ae:\tb530      \tpush\t{r4, r5, lr}\n"
    "   190b0:\tb082      \tsub\tsp, #8\n"
    "   190b2:\td047      \tbeq.n\t19144 <memset+0x98>\n"
    "   190b4:\tbd30      \tpop\t{r4, r5, pc}\n"
    "\n";

TEST(StackBound, SumsTheDeepestChainOfCompilerAndDisassembledFrames) {
  CallGraph g;
  add_gcc_callgraph(g, kCallGraph);
  add_disassembly(g, kMemset);
  ASSERT_EQ(g.functions.count("_ZL1av"), 1u);  // the "file:" of local functions goes
  EXPECT_EQ(g.functions.at("memset").frame_bytes, 20);
  const auto b = worst_case_stack(g, "_Z4rootv");
  EXPECT_EQ(b.bytes, 100 + 50 + 20);
  EXPECT_EQ(b.path, (std::vector<std::string>{"_Z4rootv", "_ZL1av", "memset"}));
  EXPECT_EQ(b.disassembled, std::vector<std::string>{"memset"});
  // A deeper second branch takes over the path.
  g.functions["_ZL1bv"].frame_bytes = 80;
  EXPECT_EQ(worst_case_stack(g, "_Z4rootv").bytes, 180);
  EXPECT_EQ(worst_case_stack(g, "_Z4rootv").path.back(), "_ZL1bv");
}

TEST(StackBound, TheCompilersFrameWinsOverTheDisassembly) {
  CallGraph g;
  add_gcc_callgraph(g, kCallGraph);
  add_disassembly(g, "0000804c <_Z4rootv>:\n    804c:\tb500      \tpush\t{lr}\n\n");
  EXPECT_EQ(g.functions.at("_Z4rootv").frame_bytes, 100);
  EXPECT_FALSE(g.functions.at("_Z4rootv").from_disassembly);
}

TEST(StackBound, ReadsEveryWayThumbCodeLowersTheStack) {
  CallGraph g;
  add_disassembly(g,
                  "00018c4c <__aeabi_ldivmod>:\n"
                  "   18c6e:\tf1ad 0c08 \tsub.w\tip, sp, #8\n"          // not sp itself
                  "   18c72:\te96d ce04 \tstrd\tip, lr, [sp, #-16]!\n"  // 16
                  "   18c7e:\tf000 f835 \tbl\t18cec <__udivmoddi4>\n"
                  "   18c8a:\tb004      \tadd\tsp, #16\n"
                  "   18c8c:\t4770      \tbx\tlr\n"
                  "\n"
                  "00018cec <__udivmoddi4>:\n"
                  "   18cec:\te92d 4ff0 \tstmdb\tsp!, {r4, r5, r6, r7, r8, r9, sl, fp, lr}\n"  // 36
                  "   18cf0:\ted2d 8b10 \tvpush\t{d8-d15}\n"                                   // 64
                  "   18cf4:\tf5ad 6d80 \tsub.w\tsp, sp, #1024\t@ 0x400\n"                     // 1024
                  "   18cf8:\tf000 b956 \tb.w\t18fa8 <__aeabi_idiv0>\n"                        // tail call
                  "\n"
                  "00018fa8 <__aeabi_idiv0>:\n"
                  "   18fa8:\t4770      \tbx\tlr\n"
                  "\n");
  EXPECT_EQ(g.functions.at("__aeabi_ldivmod").frame_bytes, 16);
  EXPECT_EQ(g.functions.at("__udivmoddi4").frame_bytes, 36 + 64 + 1024);
  const auto b = worst_case_stack(g, "__aeabi_ldivmod");
  EXPECT_EQ(b.bytes, 16 + 36 + 64 + 1024);
  EXPECT_EQ(b.path, (std::vector<std::string>{"__aeabi_ldivmod", "__udivmoddi4", "__aeabi_idiv0"}));
}

// Each kind of unbounded stack is an error naming the function.
void expect_refused(const CallGraph& g, const std::string& root, const std::string& mention) {
  try {
    (void)worst_case_stack(g, root);
    ADD_FAILURE() << "no error; expected one mentioning " << mention;
  } catch (const CodegenError& e) {
    EXPECT_NE(std::string(e.what()).find(mention), std::string::npos) << e.what();
  }
}

// GCC lists a library routine it expanded a call to even when a later pass
// removes the call (seen: __aeabi_uldivmod in a local-map function). Absent
// from the linked image's disassembly, it is not called; before any
// disassembly is added, it is still unknown (the next test).
TEST(StackBound, ABuiltinAbsentFromTheLinkedImageIsNotCalled) {
  CallGraph g;
  add_gcc_callgraph(g, kCallGraph);
  add_disassembly(g, "00018fa8 <__aeabi_idiv0>:\n   18fa8:\t4770      \tbx\tlr\n\n");
  const auto b = worst_case_stack(g, "_Z4rootv");
  EXPECT_EQ(b.bytes, 100 + 50);
  EXPECT_EQ(b.path, (std::vector<std::string>{"_Z4rootv", "_ZL1av"}));
  // A non-builtin callee missing everywhere is still refused.
  g.functions["_ZL1bv"].callees.push_back("_Z7missingv");
  expect_refused(g, "_Z4rootv", "_Z7missingv is called");
}

TEST(StackBound, RefusesWhatItCannotBound) {
  {
    CallGraph g;  // memset in neither the .ci nor the disassembly
    add_gcc_callgraph(g, kCallGraph);
    expect_refused(g, "_Z4rootv", "memset is called by _ZL1av but is in no call-graph file");
  }
  {
    CallGraph g;
    add_gcc_callgraph(g, kCallGraph);
    add_disassembly(g, kMemset);
    g.functions["memset"].callees.push_back("_ZL1av");  // a -> memset -> a
    expect_refused(g, "_Z4rootv", "recursion has no bound: _ZL1av -> memset -> _ZL1av");
  }
  {
    CallGraph g;
    add_gcc_callgraph(g, R"ci(node: { title: "_Z1fv" label: "void f()\nf.cpp:2:5\n48 bytes (static)" }
node: { title: "__indirect_call" label: "Indirect Call Placeholder" shape : ellipse }
edge: { sourcename: "_Z1fv" targetname: "__indirect_call" label: "f.cpp:2:63" }
)ci");
    expect_refused(g, "_Z1fv", "_Z1fv calls through a function pointer");
  }
  {
    CallGraph g;
    add_gcc_callgraph(g, R"ci(node: { title: "_Z1gi" label: "void g(int)\ng.cpp:1:6\n16 bytes (dynamic)" }
)ci");
    expect_refused(g, "_Z1gi", "_Z1gi has a stack frame of unbounded size");
  }
  {
    CallGraph g;
    add_disassembly(g, "00001000 <alloca_like>:\n    1000:\tebad 0d03 \tsub.w\tsp, sp, r3\n\n");
    expect_refused(g, "alloca_like", "alloca_like has a stack frame of unbounded size");
  }
  {
    CallGraph g;
    add_disassembly(g, "00001000 <through_pointer>:\n    1000:\t4798      \tblx\tr3\n\n");
    expect_refused(g, "through_pointer", "through_pointer calls through a function pointer");
  }
}

}  // namespace
