// Call-graph stack bound: GCC's .ci files for our code, the disassembly for
// library routines (stack_bound.hpp).
#include "dsarl/codegen/stack_bound.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <functional>
#include <set>

namespace dsarl::codegen {
namespace {

std::vector<std::string_view> lines_of(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return lines;
}

// A .ci title is "file:symbol" for functions local to the object and
// "symbol" otherwise; mangled symbols hold no ':'.
std::string symbol_of_title(const std::string& title) {
  const std::size_t colon = title.rfind(':');
  return colon == std::string::npos ? title : title.substr(colon + 1);
}

constexpr const char* kIndirectCall = "__indirect_call";

void add_callee(StackFunction& f, const std::string& callee) {
  if (std::find(f.callees.begin(), f.callees.end(), callee) == f.callees.end()) f.callees.push_back(callee);
}

// Registers in "{r4, r5, lr}" or "{d8-d15}": 4 bytes each, 8 for d registers.
std::int64_t register_list_bytes(const std::string& operands) {
  const std::size_t open = operands.find('{'), close = operands.find('}');
  if (open == std::string::npos || close == std::string::npos || close < open) return -1;
  const std::string list = operands.substr(open + 1, close - open - 1);
  std::int64_t bytes = 0;
  std::size_t start = 0;
  while (start <= list.size()) {
    std::size_t end = list.find(',', start);
    if (end == std::string::npos) end = list.size();
    std::string item = list.substr(start, end - start);
    item.erase(std::remove(item.begin(), item.end(), ' '), item.end());
    if (!item.empty()) {
      const std::int64_t size = item[0] == 'd' ? 8 : 4;
      const std::size_t dash = item.find('-');
      std::int64_t count = 1;
      if (dash != std::string::npos) {
        const int first = std::atoi(item.c_str() + 1), last = std::atoi(item.c_str() + dash + 2);
        count = last - first + 1;
        if (count < 1) return -1;
      }
      bytes += count * size;
    }
    start = end + 1;
  }
  return bytes;
}

// The immediate after the last '#' ("#16", "#0x400").
std::int64_t last_immediate(const std::string& operands) {
  const std::size_t hash = operands.rfind('#');
  if (hash == std::string::npos) return -1;
  return std::strtoll(operands.c_str() + hash + 1, nullptr, 0);
}

std::string strip_width_suffix(std::string m) {
  if (m.size() > 2 && (m.compare(m.size() - 2, 2, ".w") == 0 || m.compare(m.size() - 2, 2, ".n") == 0))
    m.resize(m.size() - 2);
  return m;
}

bool is_condition(const std::string& c) {
  static const std::set<std::string> kConditions = {"eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs",
                                                    "vc", "hi", "ls", "ge", "lt", "gt", "le", "al"};
  return c.empty() || kConditions.count(c) != 0;
}

// The symbol of a branch target "18cec <__udivmoddi4>", empty for a place
// inside a function ("<memset+0x1c>").
std::string branch_symbol(const std::string& operands) {
  const std::size_t lt = operands.rfind('<'), gt = operands.rfind('>');
  if (lt == std::string::npos || gt == std::string::npos || gt < lt) return {};
  const std::string target = operands.substr(lt + 1, gt - lt - 1);
  return target.find('+') == std::string::npos ? target : std::string{};
}

// One instruction's effect on the function being read.
void read_instruction(StackFunction& f, const std::string& self, std::string mnemonic, const std::string& operands) {
  mnemonic = strip_width_suffix(mnemonic);
  const bool sp_first = operands.rfind("sp", 0) == 0;
  if (mnemonic.rfind("push", 0) == 0 || mnemonic.rfind("vpush", 0) == 0 ||
      ((mnemonic.rfind("stmdb", 0) == 0 || mnemonic.rfind("stmfd", 0) == 0 || mnemonic.rfind("vstmdb", 0) == 0) &&
       operands.rfind("sp!", 0) == 0)) {
    const std::int64_t bytes = register_list_bytes(operands);
    if (bytes < 0) {
      f.unbounded = true;
    } else {
      f.frame_bytes += bytes;
    }
    return;
  }
  if ((mnemonic == "sub" || mnemonic == "subw" || mnemonic == "subs") && sp_first) {
    const std::int64_t imm = last_immediate(operands);
    if (imm < 0) {
      f.unbounded = true;  // sp lowered by a register
    } else {
      f.frame_bytes += imm;
    }
    return;
  }
  if ((mnemonic == "mov" || mnemonic == "movs") && sp_first) {
    f.unbounded = true;
    return;
  }
  if (const std::size_t pre = operands.find("[sp, #-");
      pre != std::string::npos && operands.find("]!", pre) != std::string::npos) {
    f.frame_bytes += std::strtoll(operands.c_str() + pre + 7, nullptr, 0);
    return;
  }
  if (mnemonic == "bl" || mnemonic == "blx") {
    const std::string target = branch_symbol(operands);
    if (operands.find('<') == std::string::npos) {
      f.indirect_call = true;  // blx rN
    } else if (!target.empty() && target != self) {
      add_callee(f, target);
    }
    return;
  }
  if (mnemonic.rfind("bx", 0) == 0) {
    if (operands.rfind("lr", 0) != 0) f.indirect_call = true;  // a jump through a register, not a return
    return;
  }
  if (mnemonic[0] == 'b' && is_condition(mnemonic.substr(1))) {
    const std::string target = branch_symbol(operands);
    if (!target.empty() && target != self) add_callee(f, target);  // a tail call
  }
}

// The text up to the quote that ends it, after `key` (which ends in a quote)
// at the start of the line (`at_start`) or anywhere in it.
bool quoted_after(const std::string& line, const std::string& key, bool at_start, std::string& out) {
  const std::size_t at = line.find(key);
  if (at == std::string::npos || (at_start && at != 0)) return false;
  const std::size_t begin = at + key.size();
  const std::size_t end = line.find('"', begin);
  if (end == std::string::npos) return false;
  out = line.substr(begin, end - begin);
  return true;
}

// "00018c4c <__aeabi_ldivmod>:" -> "__aeabi_ldivmod".
bool function_header(const std::string& line, std::string& name) {
  const std::size_t lt = line.find(" <");
  if (lt == std::string::npos || lt == 0 || line.size() < lt + 5 || line.compare(line.size() - 2, 2, ">:") != 0)
    return false;
  for (std::size_t i = 0; i < lt; ++i) {
    if (std::isxdigit(static_cast<unsigned char>(line[i])) == 0) return false;
  }
  name = line.substr(lt + 2, line.size() - lt - 4);
  return true;
}

}  // namespace

void add_gcc_callgraph(CallGraph& graph, std::string_view ci_text) {
  std::vector<std::pair<std::string, std::string>> edges;
  for (std::string_view view : lines_of(ci_text)) {
    const std::string line(view);
    std::string title;
    if (quoted_after(line, "node: { title: \"", true, title)) {
      if (line.find("\\n<built-in>\"") != std::string::npos) graph.builtins.insert(symbol_of_title(title));
      // The label ends "...\n<N> bytes (static|dynamic|dynamic,bounded)"; a
      // node without it is declared here and defined elsewhere.
      const std::size_t bytes = line.rfind(" bytes (");
      if (bytes == std::string::npos) continue;
      std::size_t first_digit = bytes;
      while (first_digit > 0 && std::isdigit(static_cast<unsigned char>(line[first_digit - 1])) != 0) --first_digit;
      const std::size_t close = line.find(')', bytes);
      if (first_digit == bytes || close == std::string::npos) continue;
      StackFunction& f = graph.functions[symbol_of_title(title)];
      f.frame_bytes = std::max<std::int64_t>(f.frame_bytes, std::stoll(line.substr(first_digit, bytes - first_digit)));
      const std::string qualifier = line.substr(bytes + 8, close - bytes - 8);
      if (qualifier.find("dynamic") != std::string::npos && qualifier.find("bounded") == std::string::npos)
        f.unbounded = true;
      continue;
    }
    std::string source, target;
    if (quoted_after(line, "edge: { sourcename: \"", true, source) &&
        quoted_after(line, "targetname: \"", false, target)) {
      edges.emplace_back(symbol_of_title(source), symbol_of_title(target));
    }
  }
  for (const auto& [from, to] : edges) {
    StackFunction& f = graph.functions[from];
    if (to == kIndirectCall) {
      f.indirect_call = true;
    } else {
      add_callee(f, to);
    }
  }
}

void add_disassembly(CallGraph& graph, std::string_view objdump_text) {
  graph.linked_image = true;
  std::string current;
  StackFunction reading;
  bool skip = true;
  auto finish = [&] {
    if (!skip) {
      reading.from_disassembly = true;
      graph.functions[current] = reading;
    }
  };
  for (std::string_view view : lines_of(objdump_text)) {
    const std::string line(view);
    std::string name;
    if (function_header(line, name)) {
      finish();
      current = name;
      reading = StackFunction{};
      skip = graph.functions.count(current) != 0;  // the compiler's frame is the better one
      continue;
    }
    if (skip) continue;
    // "   18c4c:\tb97b      \tcbnz\tr3, 18c6e <...>": address, encoding, mnemonic, operands.
    std::vector<std::string> fields;
    std::size_t start = 0;
    while (start <= line.size()) {
      std::size_t end = line.find('\t', start);
      if (end == std::string::npos) end = line.size();
      fields.push_back(line.substr(start, end - start));
      start = end + 1;
    }
    if (fields.size() < 3 || fields[0].find(':') == std::string::npos || fields[2].empty() || fields[2][0] == '.')
      continue;
    read_instruction(reading, current, fields[2], fields.size() > 3 ? fields[3] : std::string{});
  }
  finish();
}

StackBound worst_case_stack(const CallGraph& graph, const std::string& root) {
  struct Best {
    std::int64_t bytes = 0;
    std::string next;  // the callee on the deepest path, empty for a leaf
  };
  std::map<std::string, Best> done;
  std::vector<std::string> active;
  std::function<std::int64_t(const std::string&)> deepest = [&](const std::string& name) -> std::int64_t {
    if (auto it = done.find(name); it != done.end()) return it->second.bytes;
    if (std::find(active.begin(), active.end(), name) != active.end()) {
      std::string cycle;
      for (auto it = std::find(active.begin(), active.end(), name); it != active.end(); ++it) cycle += *it + " -> ";
      throw CodegenError("stack bound: recursion has no bound: " + cycle + name);
    }
    const auto found = graph.functions.find(name);
    if (found == graph.functions.end()) {
      throw CodegenError("stack bound: " + name + " is called" +
                         (active.empty() ? std::string{} : " by " + active.back()) +
                         " but is in no call-graph file and not in the disassembly");
    }
    const StackFunction& f = found->second;
    if (f.indirect_call)
      throw CodegenError("stack bound: " + name + " calls through a function pointer; its callee is unknown");
    if (f.unbounded) throw CodegenError("stack bound: " + name + " has a stack frame of unbounded size");
    active.push_back(name);
    Best best;
    for (const std::string& callee : f.callees) {
      // A routine GCC listed but the linked image lacks: the call was dropped.
      if (graph.linked_image && graph.builtins.count(callee) != 0 && graph.functions.count(callee) == 0) continue;
      const std::int64_t below = deepest(callee);
      if (best.next.empty() || below > best.bytes) best = Best{below, callee};
    }
    active.pop_back();
    best.bytes += f.frame_bytes;
    done[name] = best;
    return best.bytes;
  };
  StackBound bound;
  bound.bytes = deepest(root);
  for (std::string at = root; !at.empty(); at = done[at].next) bound.path.push_back(at);
  for (const auto& [name, best] : done) {
    if (graph.functions.at(name).from_disassembly) bound.disassembled.push_back(name);
  }
  return bound;
}

}  // namespace dsarl::codegen
