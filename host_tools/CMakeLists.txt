# host_tools/: the evaluator, figures and the `dsarl` CLI, the model format
# and float reference networks, and (with libtorch) the trainer.
add_library(dsarl_tools
  src/decode.cpp
  src/env_config.cpp
  src/eval.cpp
  src/fil.cpp
  src/progress.cpp
  src/tables.cpp
  src/text_file.cpp
  src/trajectory_figure.cpp
  src/model/model.cpp
  src/model/value_net.cpp
  src/model/joint_state.cpp
  src/model/value_policy.cpp
  src/model/random_init.cpp)
target_include_directories(dsarl_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dsarl_tools PUBLIC dsarl_sim nlohmann_json::nlohmann_json)
if(Eigen3_FOUND)
  target_link_libraries(dsarl_tools PRIVATE Eigen3::Eigen)
  target_compile_definitions(dsarl_tools PRIVATE DSARL_HAVE_EIGEN=1)
endif()
dsarl_warnings(dsarl_tools)

add_executable(dsarl src/main.cpp src/fil_command.cpp)
target_link_libraries(dsarl PRIVATE dsarl_tools dsarl_codegen CLI11::CLI11)
dsarl_warnings(dsarl)

if(Torch_FOUND)
  add_library(dsarl_trainer src/trainer/torch_value_net.cpp src/trainer/trainer.cpp
    src/trainer/openblas_core.cpp src/model/crowdnav_import.cpp)
  target_link_libraries(dsarl_trainer PUBLIC dsarl_tools ${TORCH_LIBRARIES})
  dsarl_warnings(dsarl_trainer)
  target_link_libraries(dsarl PRIVATE dsarl_trainer)
  target_compile_definitions(dsarl PRIVATE DSARL_HAVE_TORCH=1)
endif()

# The firmware and the plant as separate programs on a CAN bus (SocketCAN:
# vcan0 between processes), kernels quantized in memory as `dsarl fil` does.
add_executable(dsarl-firmware src/firmware_main.cpp src/process_kernel.cpp)
target_link_libraries(dsarl-firmware PRIVATE dsarl_tools dsarl_codegen CLI11::CLI11)
dsarl_warnings(dsarl-firmware)
add_executable(dsarl-plant src/plant_main.cpp src/process_kernel.cpp)
target_link_libraries(dsarl-plant PRIVATE dsarl_tools dsarl_codegen CLI11::CLI11)
dsarl_warnings(dsarl-plant)

# dsarl_fil_program(<target> KERNEL <library> NAME <id>)
# Firmware in the loop with a generated kernel built in: KERNEL is a library
# holding dsarl_generated::<id> (dsarl_generated_kernel() or dsarl_kernel_library()).
set(DSARL_HOST_TOOLS_SRC ${CMAKE_CURRENT_SOURCE_DIR}/src CACHE INTERNAL "")
function(dsarl_fil_program target)
  cmake_parse_arguments(F "" "KERNEL;NAME" "" ${ARGN})
  add_executable(${target} ${DSARL_HOST_TOOLS_SRC}/fil_main.cpp ${DSARL_HOST_TOOLS_SRC}/fil_command.cpp)
  target_include_directories(${target} PRIVATE ${DSARL_HOST_TOOLS_SRC})
  target_link_libraries(${target} PRIVATE dsarl_tools dsarl_codegen CLI11::CLI11 ${F_KERNEL})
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
