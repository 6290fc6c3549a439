# Cortex-M images for QEMU's mps2 boards (cross build: DSARL_HOST=OFF with
# cmake/arm-none-eabi.cmake). The generated kernels, the bundled
# observations and the expected host results come from a host build's
# target_inputs/ (DSARL_TARGET_INPUTS; tests/target/HostSide.cmake).
set(inputs ${DSARL_TARGET_INPUTS})
if(NOT EXISTS ${inputs}/observations_dsarl.cpp)
  message(FATAL_ERROR "DSARL_TARGET_INPUTS=${inputs} holds no target inputs yet: make them with a host build first, "
    "e.g. `cmake --preset release && cmake --build --preset release --target dsarl_target_inputs_all`")
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/Kernels.cmake)

# Startup, semihosting and the linker script, linked into every image.
add_library(dsarl_mps2 OBJECT mps2/startup.cpp mps2/semihosting.cpp mps2/systick.cpp)
target_include_directories(dsarl_mps2 PUBLIC mps2 ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dsarl_mps2 PUBLIC dsarl_runtime)
dsarl_warnings(dsarl_mps2)
# No heap on the target: every allocator entry point is wrapped to a symbol
# that does not exist, so an image that pulls in malloc (new, stdio buffers,
# ...) fails to link, naming __wrap_malloc.
set(dsarl_no_heap_wraps malloc calloc realloc free _malloc_r _calloc_r _realloc_r _free_r)
list(TRANSFORM dsarl_no_heap_wraps PREPEND "-Wl,--wrap=")
target_link_options(dsarl_mps2 PUBLIC -T${CMAKE_CURRENT_SOURCE_DIR}/mps2/mps2.ld ${dsarl_no_heap_wraps})

# The footprint table is for the M4; the M7 build compiles the test kernels only.
if(NOT DSARL_TARGET_CPU STREQUAL "cortex-m4")
  set(DSARL_TARGET_KERNELS ${DSARL_TARGET_TEST_KERNELS})
endif()
# dsarl_target_kernel(<lib> <kernel> [COMPACT]): a generated kernel; COMPACT
# selects its small-RAM workspace (DSARL_COMPACT_WORKSPACE), as a board with
# 32 KB of RAM needs.
function(dsarl_target_kernel lib kernel)
  cmake_parse_arguments(K "COMPACT" "" "" ${ARGN})
  add_library(${lib} STATIC ${inputs}/kernels/${kernel}/${kernel}.cpp)
  target_include_directories(${lib} PUBLIC ${inputs}/kernels/${kernel})
  target_link_libraries(${lib} PUBLIC dsarl_runtime)
  if(K_COMPACT)
    target_compile_definitions(${lib} PRIVATE DSARL_COMPACT_WORKSPACE=1)
  endif()
  target_compile_options(${lib} PRIVATE -fstack-usage)
  dsarl_warnings(${lib})
endfunction()
foreach(kernel IN LISTS DSARL_TARGET_KERNELS)
  dsarl_target_kernel(dsarl_kernel_${kernel} ${kernel} COMPACT)
endforeach()

# dsarl_target_image(<image> <main.cpp> <kernel> <model> [<kernel library>]):
# one kernel (by default its compact build), its model's observation
# bundle, startup; <image>.elf and a link map.
function(dsarl_target_image image main kernel model)
  set(lib dsarl_kernel_${kernel})
  if(ARGC GREATER 4)
    set(lib ${ARGV4})
  endif()
  add_executable(${image} ${main} ${inputs}/observations_${model}.cpp)
  target_compile_definitions(${image} PRIVATE DSARL_KERNEL_HEADER="${kernel}.hpp"
    DSARL_KERNEL=dsarl_generated::${kernel} DSARL_KERNEL_NAME="${kernel}")
  target_link_libraries(${image} PRIVATE ${lib} dsarl_mps2)
  target_link_options(${image} PRIVATE -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${image}.map)
  set_target_properties(${image} PROPERTIES SUFFIX .elf)
  dsarl_warnings(${image})
endfunction()

foreach(kernel IN LISTS DSARL_TARGET_TEST_KERNELS)
  dsarl_target_kernel_model(${kernel} model)
  dsarl_target_image(decide_${kernel} decide_on_target.cpp ${kernel} ${model})
endforeach()
foreach(kernel IN LISTS DSARL_TARGET_KERNELS)
  dsarl_target_kernel_model(${kernel} model)
  dsarl_target_image(footprint_${kernel} footprint_on_target.cpp ${kernel} ${model})
endforeach()
foreach(kernel IN LISTS DSARL_TARGET_BENCH_KERNELS)
  dsarl_target_kernel_model(${kernel} model)
  dsarl_target_image(measure_${kernel} measure_on_target.cpp ${kernel} ${model})
  # The hoisted workspace too (more RAM, fewer MACs), for the comparison.
  dsarl_target_kernel(dsarl_kernel_${kernel}_hoisted ${kernel})
  dsarl_target_image(measure_${kernel}_hoisted measure_on_target.cpp ${kernel} ${model} dsarl_kernel_${kernel}_hoisted)
endforeach()

foreach(kernel IN LISTS DSARL_TARGET_FLOAT_KERNELS)
  dsarl_target_kernel_model(${kernel} model)
  dsarl_target_kernel(dsarl_kernel_${kernel} ${kernel})
  dsarl_target_image(measure_${kernel} measure_float_on_target.cpp ${kernel} ${model})
endforeach()

# SysTick, the clock of every image, never steps back across wraps.
add_executable(systick_on_target systick_on_target.cpp)
target_link_libraries(systick_on_target PRIVATE dsarl_mps2)
set_target_properties(systick_on_target PROPERTIES SUFFIX .elf)
dsarl_warnings(systick_on_target)

# The Armv7E-M layer kernels at other widths than the shipped model's.
add_executable(kernel_widths_on_target kernel_widths_on_target.cpp)
target_link_libraries(kernel_widths_on_target PRIVATE dsarl_mps2)
set_target_properties(kernel_widths_on_target PROPERTIES SUFFIX .elf)
dsarl_warnings(kernel_widths_on_target)

# The no-heap check must be able to fail: an image that calls malloc, built
# only by the test that expects its link to fail.
add_executable(malloc_probe malloc_probe.cpp)
target_link_libraries(malloc_probe PRIVATE dsarl_mps2)
set_target_properties(malloc_probe PROPERTIES SUFFIX .elf EXCLUDE_FROM_ALL ON)

include(${CMAKE_CURRENT_SOURCE_DIR}/QemuTests.cmake)
if(DSARL_TARGET_CPU STREQUAL "cortex-m7")
  dsarl_qemu_tests(m7 mps2-an500 ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_BINARY_DIR})
else()
  dsarl_qemu_tests(m4 mps2-an386 ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_BINARY_DIR})
endif()
