# host_tools/cli/: the programs. `dsarl` (dsarl_main.cpp, one file per
# subcommand in commands/), and the firmware and the plant as separate
# programs on a CAN bus, and dsarl-fil with a generated kernel built in.
# They land in <build>/host_tools/, where the README, CI and scripts run them.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/host_tools)

add_executable(dsarl dsarl_main.cpp fil_command.cpp
  commands/options.cpp
  commands/eval.cpp
  commands/fil.cpp
  commands/sim.cpp
  commands/codegen.cpp
  commands/compare.cpp
  commands/value.cpp
  commands/tables.cpp
  commands/train.cpp
  commands/distill.cpp
  commands/slim_checkpoint.cpp
  commands/import_crowdnav.cpp
  commands/decode.cpp
  commands/dbc.cpp
  commands/study.cpp)
target_include_directories(dsarl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dsarl PRIVATE dsarl_evaluation dsarl_codegen CLI11::CLI11)
target_compile_definitions(dsarl PRIVATE DSARL_VERSION="${PROJECT_VERSION}")
if(Torch_FOUND)
  target_link_libraries(dsarl PRIVATE dsarl_trainer dsarl_crowdnav_import)
  target_compile_definitions(dsarl PRIVATE DSARL_HAVE_TORCH=1)
endif()
dsarl_warnings(dsarl)

# The firmware and the plant as separate programs on a CAN bus (SocketCAN:
# vcan0 between processes), kernels quantized in memory as `dsarl fil` does.
add_executable(dsarl-firmware firmware_main.cpp process_kernel.cpp)
target_link_libraries(dsarl-firmware PRIVATE dsarl_evaluation dsarl_codegen CLI11::CLI11)
dsarl_warnings(dsarl-firmware)
add_executable(dsarl-plant plant_main.cpp process_kernel.cpp)
target_link_libraries(dsarl-plant PRIVATE dsarl_evaluation dsarl_codegen CLI11::CLI11)
dsarl_warnings(dsarl-plant)

# dsarl_fil_program(<target> KERNEL <library> NAME <id>)
# Firmware in the loop with a generated kernel built in: KERNEL is a library
# holding dsarl_generated::<id> (dsarl_generated_kernel() or dsarl_kernel_library()).
set(DSARL_CLI_SRC ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "host_tools/cli: sources of the programs")
function(dsarl_fil_program target)
  cmake_parse_arguments(F "" "KERNEL;NAME" "" ${ARGN})
  add_executable(${target} ${DSARL_CLI_SRC}/fil_main.cpp ${DSARL_CLI_SRC}/fil_command.cpp)
  target_include_directories(${target} PRIVATE ${DSARL_CLI_SRC})
  target_link_libraries(${target} PRIVATE dsarl_evaluation dsarl_codegen CLI11::CLI11 ${F_KERNEL})
  target_compile_definitions(${target} PRIVATE DSARL_GENERATED_KERNEL_HEADER="${F_NAME}.hpp"
    DSARL_GENERATED_KERNEL_NAMESPACE=dsarl_generated::${F_NAME} DSARL_GENERATED_KERNEL_NAME="${F_NAME}")
  dsarl_warnings(${target})
endfunction()

# The main job generates a kernel (`dsarl codegen WEIGHTS --out DIR`), then
# configures with -DDSARL_FIL_KERNEL=DIR/<id> and builds dsarl-fil around it.
set(DSARL_FIL_KERNEL "" CACHE FILEPATH "generated kernel to build dsarl-fil with: DIR/<id>, the path of <id>.cpp without .cpp")
if(DSARL_FIL_KERNEL)
  if(NOT EXISTS ${DSARL_FIL_KERNEL}.cpp OR NOT EXISTS ${DSARL_FIL_KERNEL}.hpp)
    message(FATAL_ERROR "DSARL_FIL_KERNEL=${DSARL_FIL_KERNEL}: ${DSARL_FIL_KERNEL}.cpp/.hpp not found; generate them first: "
                        "dsarl codegen WEIGHTS --out DIR (then DSARL_FIL_KERNEL=DIR/<name>)")
  endif()
  get_filename_component(fil_kernel_name ${DSARL_FIL_KERNEL} NAME)
  dsarl_kernel_library(dsarl_fil_kernel ${DSARL_FIL_KERNEL}.cpp)
  dsarl_fil_program(dsarl-fil KERNEL dsarl_fil_kernel NAME ${fil_kernel_name})
endif()
