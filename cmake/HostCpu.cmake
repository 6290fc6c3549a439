# Host builds use AVX2 when this machine runs it (the fixed-point kernels'
# optimized dot products). Every optimized kernel is bit-exact with its
# portable reference, so this changes speed, not results.
include(CheckCXXSourceRuns)
set(CMAKE_REQUIRED_FLAGS "-mavx2")
check_cxx_source_runs([=[
#include <immintrin.h>
int main() {
  const __m256i a = _mm256_set1_epi16(3);
  const __m256i p = _mm256_madd_epi16(a, a);
  return _mm256_extract_epi32(p, 0) == 18 ? 0 : 1;
}]=] DSARL_HOST_HAS_AVX2)
unset(CMAKE_REQUIRED_FLAGS)
if(DSARL_HOST_HAS_AVX2)
  add_compile_options(-mavx2)
endif()
