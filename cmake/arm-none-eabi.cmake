# Cross build for Cortex-M with Debian's arm-none-eabi-gcc and newlib
# (gcc-arm-none-eabi, libnewlib-arm-none-eabi). DSARL_TARGET_CPU picks the
# core: cortex-m4 (FPv4-SP, QEMU mps2-an386) or cortex-m7 (FPv5, mps2-an500).
# Hard-float ABI on both; the fixed-point code itself uses no floating point.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
# No executable can run on the build machine: test the compiler on a library.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(DSARL_TARGET_CPU cortex-m4 CACHE STRING "Cortex-M core: cortex-m4 or cortex-m7")
set_property(CACHE DSARL_TARGET_CPU PROPERTY STRINGS cortex-m4 cortex-m7)
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES DSARL_TARGET_CPU)
include(${CMAKE_CURRENT_LIST_DIR}/CortexM.cmake)
if(DSARL_TARGET_CPU STREQUAL "cortex-m4")
  set(dsarl_cpu_flags "${DSARL_CORTEX_M4_CPU_FLAGS}")
elseif(DSARL_TARGET_CPU STREQUAL "cortex-m7")
  set(dsarl_cpu_flags "${DSARL_CORTEX_M7_CPU_FLAGS}")
else()
  message(FATAL_ERROR "DSARL_TARGET_CPU must be cortex-m4 or cortex-m7, not '${DSARL_TARGET_CPU}'")
endif()

set(CMAKE_C_FLAGS_INIT "${dsarl_cpu_flags} ${DSARL_CORTEX_M_C_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${dsarl_cpu_flags} ${DSARL_CORTEX_M_CXX_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${dsarl_cpu_flags} ${DSARL_CORTEX_M_LINK_FLAGS}")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
