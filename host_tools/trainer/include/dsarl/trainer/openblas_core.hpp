// OpenBLAS picks its kernels from the CPU model number. Debian 12's 0.3.21
// does not know every CPU it meets: on the virtualised Xeon of one of our dev
// machines (AVX-512, reported as "Intel(R) Xeon(R) Processor") it falls back
// to the SSE3 "Prescott" kernels, and libtorch's sgemm runs ~3x slower (a
// DSARL RL episode 2.29 s instead of 0.61-0.81 s). OPENBLAS_CORETYPE
// overrides the choice, but only when the library loads, which is before
// main(). So a program that finds the fallback sets the variable from the
// CPU's own feature flags and executes itself again.
#pragma once

#include <string>

namespace dsarl::trainer {

// The OpenBLAS core in use ("Prescott", "SkylakeX", ...), or "" when the
// process has no OpenBLAS (reference BLAS, or no libtorch loaded).
const char* openblas_core_name();

// When OpenBLAS fell back to Prescott on a CPU with AVX2+FMA (Haswell
// kernels) or AVX-512 F/BW/VL/DQ/CD (SkylakeX kernels), and the user did not
// choose OPENBLAS_CORETYPE, sets it and returns true: the caller must
// re-execute itself for it to take effect. Returns false otherwise.
bool choose_openblas_core_for_this_cpu();

// choose_openblas_core_for_this_cpu(), then execv("/proc/self/exe", argv) if
// it chose. Returns only if there was nothing to do or the exec failed (then
// with a note on stderr: the program runs, slower).
void reexec_with_openblas_core_if_needed(char** argv);

// The widest vector extension kernels named `core` use: 3 AVX-512, 2 AVX2 +
// FMA, 1 AVX, 0 SSE or unknown. cpu_vector_tier(): the same for this CPU.
int openblas_core_vector_tier(const char* core);
int cpu_vector_tier();

// One line for the user when OPENBLAS_CORETYPE holds OpenBLAS to narrower
// kernels than this CPU runs, else "". Why: this dev machine's environment
// sets Haswell on an AVX-512 CPU, which costs about 1.3x in training time
// (README, Tools), and a user's choice is kept, so we say so instead.
std::string openblas_core_note();

// OpenBLAS runs its own thread pool beside torch's (torch::set_num_threads
// does not size it); at our matrix sizes the two fight (3x slower on 2
// cores), so callers give it torch's count. No-op without OpenBLAS.
void set_openblas_threads(int n);

}  // namespace dsarl::trainer
