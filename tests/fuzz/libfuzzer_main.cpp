// libFuzzer entry (clang -fsanitize=fuzzer,address,undefined): an invariant
// broken is a crash, so the fuzzer keeps the input.
#include <cstdio>
#include <cstdlib>

#include "firmware_frames_fuzz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const char* what = nullptr;
  if (!dsarl::fuzz::run_firmware_on_frames(data, size, &what)) {
    std::fprintf(stderr, "invariant broken: %s\n", what);
    std::abort();
  }
  return 0;
}
