// One decision as one line of text, the same on the host and on the target,
// so that comparing a QEMU run with the host build is comparing lines:
//   decision <index> <status> <action> <humans_used> <vx raw> <vy raw> <value count> <values...>
// Integers only (Q16.16 / Q8.24 raw values); no stdio, no heap.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dsarl/runtime/nn/qpolicy.hpp"

namespace dsarl_target {

// Text in a fixed buffer; what does not fit is dropped.
template <std::size_t kSize>
class TextBuffer {
 public:
  void text(const char* s) {
    while (*s != '\0') put(*s++);
  }
  void integer(std::int64_t v) {
    char digits[24];
    int n = 0;
    std::uint64_t u = v < 0 ? 0 - static_cast<std::uint64_t>(v) : static_cast<std::uint64_t>(v);
    do {
      digits[n++] = static_cast<char>('0' + u % 10);
      u /= 10;
    } while (u != 0);
    if (v < 0) put('-');
    while (n > 0) put(digits[--n]);
  }
  void field(std::int64_t v) {
    put(' ');
    integer(v);
  }
  // NUL-terminated contents.
  const char* c_str() {
    buf_[size_] = '\0';
    return buf_;
  }
  void clear() { size_ = 0; }

 private:
  void put(char c) {
    if (size_ + 1 < kSize) buf_[size_++] = c;
  }
  char buf_[kSize];
  std::size_t size_ = 0;
};

// The longest decision line: 8 fields plus 96 values of up to 11 characters each.
using LineBuffer = TextBuffer<1280>;

inline void format_decision(int index, const dsarl::q::Decision& d, LineBuffer& line) {
  line.clear();
  line.text("decision");
  line.field(index);
  line.field(static_cast<int>(d.status));
  line.field(d.action);
  line.field(d.humans_used);
  line.field(d.vx.raw);
  line.field(d.vy.raw);
  line.field(d.value_count);
  for (int k = 0; k < d.value_count; ++k) line.field(d.values[k]);
  line.text("\n");
}

}  // namespace dsarl_target
