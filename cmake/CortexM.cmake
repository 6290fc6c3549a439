# The Cortex-M compile and link flags, in one place: the cross build
# (arm-none-eabi.cmake) uses them, and so does `dsarl codegen`, which
# compiles each generated kernel with them to bound its stack on the M4.
set(DSARL_CORTEX_M4_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(DSARL_CORTEX_M7_CPU_FLAGS "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard")
# As on the board: no exceptions, RTTI or thread-safe statics; sections per
# function and object so the linker drops what is unused.
set(DSARL_CORTEX_M_C_FLAGS "-ffunction-sections -fdata-sections")
set(DSARL_CORTEX_M_CXX_FLAGS "${DSARL_CORTEX_M_C_FLAGS} -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit")
# Our own startup (no crt0), newlib-nano for memcpy/memset, no syscalls.
set(DSARL_CORTEX_M_LINK_FLAGS "-nostartfiles --specs=nano.specs -Wl,--gc-sections")
# What else the Release cross build gives a compact-workspace kernel
# (CMAKE_CXX_FLAGS_RELEASE, Warnings.cmake's -ffp-contract=off, C++17,
# tests/target's COMPACT kernels): the codegen's stack bound compiles with
# these so that it bounds the code the images run.
set(DSARL_CORTEX_M_KERNEL_FLAGS "-O3 -DNDEBUG -ffp-contract=off -std=c++17 -DDSARL_COMPACT_WORKSPACE=1")
