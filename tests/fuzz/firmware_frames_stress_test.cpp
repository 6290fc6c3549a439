// The fuzz target's invariants on deterministic random inputs, in every
// CTest run (under ASan + UBSan in .ci/test.sh): no crash or UB, no motion
// without an accepted snapshot. The libFuzzer build explores further.
#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "firmware_frames_fuzz.hpp"

namespace {

TEST(FirmwareFramesStress, RandomInputsKeepTheInvariants) {
  std::mt19937_64 rng(20261214);
  std::uniform_int_distribution<int> byte(0, 255), length(0, 4096);
  std::vector<std::uint8_t> input;
  std::size_t decisions = 0;
  for (int run = 0; run < 3000; ++run) {
    input.resize(static_cast<std::size_t>(length(rng)));
    for (auto& b : input) b = static_cast<std::uint8_t>(byte(rng));
    const char* what = nullptr;
    ASSERT_TRUE(dsarl::fuzz::run_firmware_on_frames(input.data(), input.size(), &what, &decisions))
        << "run " << run << ": " << what;
  }
}

}  // namespace
