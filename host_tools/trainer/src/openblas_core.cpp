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
  const int tier = cpu_vector_tier();
  if (tier < 2) return false;  // Prescott is right for this CPU (or near enough)
  return setenv("OPENBLAS_CORETYPE", tier == 3 ? "SkylakeX" : "Haswell", 1) == 0;
}

void reexec_with_openblas_core_if_needed(char** argv) {
  if (!choose_openblas_core_for_this_cpu()) return;
  execv("/proc/self/exe", argv);
  std::fprintf(stderr,
               "note: could not re-execute with OPENBLAS_CORETYPE=%s; OpenBLAS keeps its slower Prescott kernels\n",
               std::getenv("OPENBLAS_CORETYPE"));
}

int openblas_core_vector_tier(const char* core) {
  // OpenBLAS's x86-64 core names (driver/others/dynamic.c), by instruction set.
  static const char* const kAvx512[] = {"SkylakeX", "Cooperlake", "SapphireRapids"};
  static const char* const kAvx2[] = {"Haswell", "Zen", "Excavator"};
  static const char* const kAvx[] = {"Sandybridge", "Bulldozer", "Piledriver", "Steamroller"};
  for (const char* c : kAvx512)
    if (std::strcmp(core, c) == 0) return 3;
  for (const char* c : kAvx2)
    if (std::strcmp(core, c) == 0) return 2;
  for (const char* c : kAvx)
    if (std::strcmp(core, c) == 0) return 1;
  return 0;
}

int cpu_vector_tier() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
      __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512cd")) {
    return 3;
  }
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return 2;
  if (__builtin_cpu_supports("avx")) return 1;
#endif
  return 0;
}

std::string openblas_core_note() {
  const char* chosen = std::getenv("OPENBLAS_CORETYPE");
  const char* core = openblas_core_name();
  if (chosen == nullptr || *core == '\0') return "";
  const int have = cpu_vector_tier();
  if (openblas_core_vector_tier(core) >= have) return "";
  static const char* const kTierName[] = {"SSE", "AVX", "AVX2", "AVX-512"};
  return std::string("OPENBLAS_CORETYPE=") + chosen + " holds OpenBLAS to " + core + " kernels; this CPU has " +
         kTierName[have] +
         ". Unset it to let OpenBLAS choose: on our AVX-512 dev machine that trained about 1.3x "
         "faster (README, Tools)";
}

void set_openblas_threads(int n) {
  using SetThreads = void (*)(int);
  if (auto* f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) f(n);
}

}  // namespace dsarl::trainer
