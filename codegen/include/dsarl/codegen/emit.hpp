// Writing the generated kernel: readable C++ with the tables as const arrays
// (flash), one static workspace and one entry point, plus the quantization
// and footprint report.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "dsarl/codegen/quantize.hpp"
#include "dsarl/codegen/target_stack.hpp"

namespace dsarl::codegen {

struct Footprint {
  std::int64_t flash_bytes = 0;              // const tables (weights, biases, multipliers, formats, actions)
  std::int64_t weight_bytes = 0;             // of which weights
  std::int64_t workspace_bytes = 0;          // the static arena on a 32-bit target (4-byte pointers)
  std::int64_t compact_workspace_bytes = 0;  // the same built with DSARL_COMPACT_WORKSPACE
  int max_humans = 0, width = 0, map_size = 0, block = 0;
  int embed_width = 0;  // the e and p rows: the wider of mlp1's and mlp2's outputs, even
  int map_width = 0;    // mlp1's first layer's outputs: the width of the per-human map accumulators
  // The compact workspace hoists the local maps too when their accumulators
  // take at most kCompactMapAccumulatorBytes (a narrow network's do).
  bool compact_hoists_maps = false;
};

// The RAM a compact workspace may spend on hoisted local maps: 4 KiB keeps a
// narrow student's compact workspace near 16 KiB, for a 32 KiB board.
inline constexpr std::int64_t kCompactMapAccumulatorBytes = 4096;

struct MacCount {
  int humans = 0;
  std::int64_t naive = 0;     // every action, every human, the whole network, concatenations built in full
  std::int64_t executed = 0;  // what the hoisted engine multiplies
};

// The layer shapes the MAC count needs, from either kind of tables: (in,
// out) per layer of each MLP (attention2 empty for SARL).
struct NetShape {
  int actions = 0;
  int map_size = 0;  // local map columns of mlp1's first layer
  bool global_state = false;
  std::vector<std::pair<int, int>> mlp1, mlp2, attention, attention2, mlp3;
  // The list of an MLP by its CrowdNav name ("mlp1", ..., "mlp3").
  std::vector<std::pair<int, int>>& mlp(const std::string& name);
};

Footprint footprint(const QuantizedPolicy& qp);
// sizeof(q::HoistedWorkspace) for f's shape (max_humans, width, map_size,
// embed_width), `block` actions per pass, maps hoisted or not, with pointers
// of `pointer_bytes`: computed member by member from qnet_hoisted.hpp's
// layout. footprint() gives it for 4-byte pointers (Cortex-M); every
// generated source static_asserts that figure on 32-bit builds, a host test
// holds it for the host's pointers.
// map_width: the map accumulators' width (HoistedWorkspace's kMapAccWidth), 0 for f.width.
std::int64_t hoisted_workspace_bytes(const Footprint& f, int block, bool hoist_maps, int pointer_bytes,
                                     int map_width = 0);
NetShape net_shape(const QuantizedPolicy& qp);
MacCount count_macs(const NetShape& shape, int humans);
MacCount count_macs(const QuantizedPolicy& qp, int humans);

struct EmitOptions {
  std::string name;         // C++ identifier: namespace dsarl_generated::<name>, files <name>.{hpp,cpp}
  std::string source;       // the weights file, for the header comment
  std::string fingerprint;  // of the weights file's content
  TargetStack stack;        // decide()'s stack bound on Cortex-M4 (target_stack_bound()), for the report
};

struct EmittedFiles {
  std::string header, source, report_md, report_json;  // paths written
};

// Writes all files to `dir` (created if missing) through temporary names and
// renames them at the end, so a failure leaves no partial output.
EmittedFiles emit(const QuantizedPolicy& qp, const EmitOptions& options, const std::string& dir);

// The texts themselves (for tests and for emit()).
std::string generated_header(const QuantizedPolicy& qp, const EmitOptions& options);
std::string generated_source(const QuantizedPolicy& qp, const EmitOptions& options);
std::string report_markdown(const QuantizedPolicy& qp, const EmitOptions& options);
std::string report_json(const QuantizedPolicy& qp, const EmitOptions& options);

// The static_assert every generated header opens with: the kernel NAME
// compiles only against runtime headers of this codegen's
// kGeneratedCodeFormat (runtime/generated_format.hpp).
std::string generated_format_check(const std::string& name);

// Writes the four files through temporary names (see emit()).
EmittedFiles write_kernel_files(const std::string& dir, const std::string& name, const std::string& header,
                                const std::string& source, const std::string& report_md,
                                const std::string& report_json);

// The report's stack line: the bound, its deepest chain, and RAM = the
// board's workspace + the bound.
std::string stack_report_text(const TargetStack& stack, std::int64_t board_workspace_bytes, const char* workspace_name);

// "dsarl::q::decide_hoisted" from a mangled symbol.
std::string short_symbol_name(const std::string& symbol);

// The report JSON's stack fields (stack_bytes, stack_path, ... or
// stack_not_computed), into `footprint`.
void add_stack_json(const TargetStack& stack, nlohmann::json& footprint);

// "mlp1.0" -> "kMlp1_0": the C++ name of a layer's tables.
std::string cpp_layer_name(const std::string& layer);

// "kPaper" / "kCrowdNav": the generated RewardKind enumerator.
const char* reward_kind_name(RewardKind k);

// FNV-1a 64 of a byte string, as 16 hex digits.
std::string fingerprint_of(const std::string& bytes);

// A valid C++ identifier from a file stem ("dsarl_invisible" stays).
std::string identifier_from(const std::string& stem);

}  // namespace dsarl::codegen
