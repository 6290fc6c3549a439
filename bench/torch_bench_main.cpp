// main() of the benchmarks that run libtorch: BENCHMARK_MAIN, after making
// sure OpenBLAS runs the kernels this CPU has (openblas_core.hpp), since
// libtorch's figures depend on it.
#include <benchmark/benchmark.h>

#include <cstdio>

#include "dsarl/trainer/openblas_core.hpp"

int main(int argc, char** argv) {
  dsarl::trainer::reexec_with_openblas_core_if_needed(argv);
  std::fprintf(stderr, "OpenBLAS core: %s\n", dsarl::trainer::openblas_core_name());
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
