# codegen/: the host converter, weights -> generated fixed-point C++ plus a
# quantization and footprint report (`dsarl codegen`), and the host adapters
# that run quantized tables through the runtime's engines (`dsarl eval --engine`).
add_library(dsarl_codegen
  src/float_graph.cpp
  src/quantize.cpp
  src/emit.cpp
  src/fixed_engine.cpp
  src/float_kernel.cpp
  src/compare.cpp
  src/int16_choice.cpp
  src/recorded_observations.cpp
  src/stack_bound.cpp
  src/target_stack.cpp)
target_include_directories(dsarl_codegen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# The Cortex-M4 flags the stack bound compiles the kernel with.
include(${PROJECT_SOURCE_DIR}/cmake/CortexM.cmake)
configure_file(src/cortex_m_build.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/config/cortex_m_build.hpp @ONLY)
target_include_directories(dsarl_codegen PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/config)
target_link_libraries(dsarl_codegen PUBLIC dsarl_model dsarl_runtime)
dsarl_warnings(dsarl_codegen)

# dsarl_codegen_layer_args(<precision> <out var>): the kernels built for
# tests, benchmarks and the Cortex-M images are q8w16 with int8 weights in
# every layer (`--int16-layers none`), the build with the most int8 arithmetic
# to test and measure; `dsarl codegen`'s own default chooses int16 layers.
function(dsarl_codegen_layer_args precision out)
  if(precision STREQUAL "q8w16")
    set(${out} --int16-layers none PARENT_SCOPE)
  else()
    set(${out} "" PARENT_SCOPE)
  endif()
endfunction()

# dsarl_generated_kernel(<target> WEIGHTS <file> PRECISION <q16|q8w16|float> [NAME <id>] [EPISODES <n>])
# Runs `dsarl codegen` at build time and builds the generated C++ as a static
# library <target>, which tests and benchmarks link. The output lives in the
# build tree only, and is regenerated when the weights' content changes
# (dsarl_content_stamp), whatever their mtime.
function(dsarl_generated_kernel target)
  cmake_parse_arguments(G "" "WEIGHTS;PRECISION;NAME;EPISODES" "" ${ARGN})
  if(NOT G_EPISODES)
    set(G_EPISODES 5)
  endif()
  set(dir ${CMAKE_BINARY_DIR}/generated/${target})
  dsarl_codegen_layer_args(${G_PRECISION} layer_args)
  dsarl_content_stamp(${G_WEIGHTS} weights_stamp)
  add_custom_command(
    OUTPUT ${dir}/${G_NAME}.cpp ${dir}/${G_NAME}.hpp ${dir}/${G_NAME}_report.md
    COMMAND dsarl codegen ${G_WEIGHTS} --out ${dir} --precision ${G_PRECISION} --name ${G_NAME}
            --calibration-episodes ${G_EPISODES} ${layer_args} --no-stack-bound --quiet
    DEPENDS dsarl ${weights_stamp}
    COMMENT "dsarl codegen ${G_WEIGHTS} (${G_PRECISION})"
    VERBATIM)
  dsarl_kernel_library(${target} ${dir}/${G_NAME}.cpp)
  add_dependencies(${target} ${weights_stamp_target})
endfunction()

# dsarl_kernel_library(<target> <generated .cpp>): a generated kernel as a
# static library; its header is next to the source.
function(dsarl_kernel_library target source)
  get_filename_component(dir ${source} DIRECTORY)
  add_library(${target} STATIC ${source})
  target_include_directories(${target} PUBLIC ${dir})
  target_link_libraries(${target} PUBLIC dsarl_runtime)
  # As on a board: no exceptions, no RTTI in the generated kernel.
  target_compile_options(${target} PRIVATE -fno-exceptions -fno-rtti)
  dsarl_warnings(${target})
endfunction()

# Diagnostic, not part of the product, built only with -DDSARL_DIAG_TOOLS=ON:
# per-tensor error and saturation of the q16 reference engine against a
# double forward pass of the float network, decision by decision
# (docs/ARCHITECTURE.md, Quantization).
#   dsarl_diag_qerr WEIGHTS CASES [HEADROOM FIRST EXPLORATION EPISODES CHANNEL_FLOOR]
option(DSARL_DIAG_TOOLS "Build codegen/tools/ (dsarl_diag_qerr), diagnostics not part of the product" OFF)
if(DSARL_DIAG_TOOLS)
  add_executable(dsarl_diag_qerr tools/diag_qerr.cpp)
  target_link_libraries(dsarl_diag_qerr PRIVATE dsarl_codegen)
  dsarl_warnings(dsarl_diag_qerr)
endif()
