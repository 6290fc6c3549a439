cmake_minimum_required(VERSION 3.25)
project(dsarl VERSION 0.1.0 DESCRIPTION "DSARL crowd navigation for microcontroller robot boards" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Host builds carry the simulator, tools, tests and benchmarks. A cross build
# for a robot board (arm-none-eabi) turns this off and builds runtime/ only.
option(DSARL_HOST "Build host tools, simulator, tests and benchmarks" ON)
option(DSARL_SANITIZE "Build host code with AddressSanitizer and UBSan" OFF)
# Preset fuzz (clang): the libFuzzer targets and their short runs, nothing else.
option(DSARL_FUZZ "Host build of the libFuzzer targets only (tests/fuzz/), with coverage in the host libraries" OFF)

include(cmake/Warnings.cmake)
option(DSARL_AVX2 "Host build: use AVX2 when this machine has it" ON)
if(DSARL_HOST AND DSARL_AVX2)
  include(cmake/HostCpu.cmake)
endif()

if(DSARL_HOST)
  include(cmake/Dependencies.cmake)
  include(cmake/Sanitizers.cmake)
  include(cmake/ContentStamp.cmake)
  if(DSARL_FUZZ)
    add_compile_options(-fsanitize=fuzzer-no-link)
  endif()
endif()

add_subdirectory(runtime)
if(DSARL_HOST)
  add_subdirectory(codegen)
  add_subdirectory(firmware_sim)
  add_subdirectory(host_tools)
  enable_testing()
  if(DSARL_FUZZ)
    add_subdirectory(tests/fuzz)
  else()
    add_subdirectory(tests)
    add_subdirectory(bench)
  endif()
elseif(DSARL_TARGET_INPUTS)
  # Cross build with a host build's generated kernels: the QEMU test images.
  enable_testing()
  add_subdirectory(tests/target)
endif()
