// One fuzz input -> a run of the firmware core (and the frame decoders) on
// the frames it spells, checking the safety invariants:
// - every frame the firmware sends decodes as a valid command, status or
//   reject-counters frame of its node;
// - the kernel runs only in an on_frame call whose frame committed a
//   snapshot the assembler accepted, and a policy command (motion) comes
//   only from such a call, echoing that snapshot's sequence;
// - while a fault is latched nothing is decided.
// Garbage alone would almost never pass the CRCs, so the input also spells
// whole valid snapshots (then perhaps damaged) to reach the accept paths.
// Used by the libFuzzer target (clang) and by a deterministic stress test.
#pragma once

#include <cstddef>
#include <cstdint>

namespace dsarl::fuzz {

// Returns false (and *what says which) if an invariant broke. *decisions
// (if given) grows by the kernel calls, so a test can see the accept paths
// were reached.
bool run_firmware_on_frames(const std::uint8_t* data, std::size_t size, const char** what,
                            std::size_t* decisions = nullptr);

}  // namespace dsarl::fuzz
