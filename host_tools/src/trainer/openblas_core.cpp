#include "dsarl/trainer/openblas_core.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace dsarl::trainer {

const char* openblas_core_name() {
  using GetCorename = char* (*)();
  auto* f = reinterpret_cast<GetCorename>(dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  const char* name = f != nullptr ? f() : nullptr;
  return name != nullptr ? name : "";
}

bool choose_openblas_core_for_this_cpu() {
  if (std::getenv("OPENBLAS_CORETYPE") != nullptr) return false;  // the user's choice stands (and no exec loop)
  if (std::strcmp(openblas_core_name(), "Prescott") != 0) return false;
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();
  const char* core = nullptr;
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
      __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512cd")) {
    core = "SkylakeX";
  } else if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    core = "Haswell";
  }
  if (core == nullptr) return false;  // Prescott is right for this CPU
  return setenv("OPENBLAS_CORETYPE", core, 1) == 0;
#else
  return false;
#endif
}

void reexec_with_openblas_core_if_needed(char** argv) {
  if (!choose_openblas_core_for_this_cpu()) return;
  execv("/proc/self/exe", argv);
  std::fprintf(stderr, "note: could not re-execute with OPENBLAS_CORETYPE=%s; OpenBLAS keeps its slower Prescott kernels\n",
               std::getenv("OPENBLAS_CORETYPE"));
}

void set_openblas_threads(int n) {
  using SetThreads = void (*)(int);
  if (auto* f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) f(n);
}

}  // namespace dsarl::trainer
