// Links against the no-heap rule on purpose: the test that builds it expects
// the link to fail (tests/target/QemuTests.cmake).
#include <cstdlib>

#include "entry.hpp"

int target_main() {
  void* volatile p = std::malloc(16);
  return p == nullptr ? 1 : 0;
}
