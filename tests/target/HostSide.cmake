# Host side of the Cortex-M images (included by tests/CMakeLists.txt):
# generates the kernels (dsarl codegen, max humans 8/16/32), the observation
# bundles and the host build's expected results into target_inputs/, then,
# when arm-none-eabi-g++ is installed, cross-builds the images for M4 and M7
# (ExternalProject, build/<preset>/target/m4|m7) and runs them under QEMU as
# CTest tests that compare with the host build.
include(${CMAKE_CURRENT_LIST_DIR}/Kernels.cmake)
set(DSARL_TARGET_INPUTS ${CMAKE_BINARY_DIR}/target_inputs)

set(dsarl_target_generated "")
set(dsarl_target_stamps "")  # the targets that consume these rules depend on them (cmake/ContentStamp.cmake)
foreach(kernel IN LISTS DSARL_TARGET_KERNELS)
  dsarl_target_kernel_model(${kernel} model)
  string(REGEX MATCH "_(q16|q8w16)_h([0-9]+)$" _ ${kernel})
  set(precision ${CMAKE_MATCH_1})
  set(humans ${CMAKE_MATCH_2})
  set(dir ${DSARL_TARGET_INPUTS}/kernels/${kernel})
  set(weights ${CMAKE_SOURCE_DIR}/weights/${model}_invisible.json)
  dsarl_content_stamp(${weights} weights_stamp)
  list(APPEND dsarl_target_stamps ${weights_stamp_target})
  dsarl_codegen_layer_args(${precision} layer_args)
  add_custom_command(
    OUTPUT ${dir}/${kernel}.cpp ${dir}/${kernel}.hpp ${dir}/${kernel}_report.md ${dir}/${kernel}_report.json
    COMMAND dsarl codegen ${weights} --out ${dir} --precision ${precision} --name ${kernel} --max-humans ${humans}
            --calibration-episodes 5 ${layer_args} --quiet
    DEPENDS dsarl ${weights_stamp}
    COMMENT "dsarl codegen ${kernel} (target)"
    VERBATIM)
  list(APPEND dsarl_target_generated ${dir}/${kernel}.cpp)
endforeach()
foreach(kernel IN LISTS DSARL_TARGET_FLOAT_KERNELS)
  dsarl_target_kernel_model(${kernel} model)
  string(REGEX MATCH "_h([0-9]+)$" _ ${kernel})
  set(humans ${CMAKE_MATCH_1})
  set(dir ${DSARL_TARGET_INPUTS}/kernels/${kernel})
  set(weights ${CMAKE_SOURCE_DIR}/weights/${model}_invisible.json)
  dsarl_content_stamp(${weights} weights_stamp)
  list(APPEND dsarl_target_stamps ${weights_stamp_target})
  add_custom_command(
    OUTPUT ${dir}/${kernel}.cpp ${dir}/${kernel}.hpp ${dir}/${kernel}_report.md ${dir}/${kernel}_report.json
    COMMAND dsarl codegen ${weights} --out ${dir} --precision float --name ${kernel} --max-humans ${humans} --quiet
    DEPENDS dsarl ${weights_stamp}
    COMMENT "dsarl codegen ${kernel} (target, float)"
    VERBATIM)
  list(APPEND dsarl_target_generated ${dir}/${kernel}.cpp)
endforeach()

# The host build of the test kernels: what the QEMU runs must equal.
foreach(kernel IN LISTS DSARL_TARGET_TEST_KERNELS)
  set(dir ${DSARL_TARGET_INPUTS}/kernels/${kernel})
  add_library(dsarl_target_host_${kernel} STATIC ${dir}/${kernel}.cpp)
  target_include_directories(dsarl_target_host_${kernel} PUBLIC ${dir})
  target_link_libraries(dsarl_target_host_${kernel} PUBLIC dsarl_runtime)
  target_compile_options(dsarl_target_host_${kernel} PRIVATE -fno-exceptions -fno-rtti)
  dsarl_warnings(dsarl_target_host_${kernel})
  add_dependencies(dsarl_target_host_${kernel} ${dsarl_target_stamps})
endforeach()
add_executable(dsarl_target_inputs ${CMAKE_CURRENT_LIST_DIR}/make_target_inputs.cpp)
target_include_directories(dsarl_target_inputs PRIVATE ${CMAKE_CURRENT_LIST_DIR})
target_link_libraries(dsarl_target_inputs PRIVATE dsarl_codegen dsarl_plant)
foreach(kernel IN LISTS DSARL_TARGET_TEST_KERNELS)
  target_link_libraries(dsarl_target_inputs PRIVATE dsarl_target_host_${kernel})
endforeach()
dsarl_warnings(dsarl_target_inputs)

set(first_case_dsarl 0)
set(first_case_sarl 250)
set(first_case_dsarl_student 100)
foreach(model IN LISTS DSARL_TARGET_MODELS)
  set(expected "")
  set(test_kernels "")
  dsarl_target_precisions(${model} precisions)
  foreach(precision IN LISTS precisions)
    list(APPEND expected ${DSARL_TARGET_INPUTS}/expected_${model}_${precision}_h16.txt)
    list(APPEND test_kernels ${model}_${precision}_h16)
  endforeach()
  dsarl_content_stamp(${CMAKE_SOURCE_DIR}/weights/${model}_invisible.json weights_stamp)
  list(APPEND dsarl_target_stamps ${weights_stamp_target})
  add_custom_command(
    OUTPUT ${DSARL_TARGET_INPUTS}/observations_${model}.cpp ${expected}
    COMMAND dsarl_target_inputs ${model} ${CMAKE_SOURCE_DIR}/weights/${model}_invisible.json
            ${DSARL_TARGET_OBSERVATIONS} ${first_case_${model}} ${DSARL_TARGET_INPUTS} ${test_kernels}
    DEPENDS dsarl_target_inputs ${weights_stamp}
    COMMENT "target inputs for ${model}: recorded observations and the host build's decisions"
    VERBATIM)
  list(APPEND dsarl_target_generated ${DSARL_TARGET_INPUTS}/observations_${model}.cpp ${expected})
endforeach()
add_custom_target(dsarl_target_inputs_all ALL DEPENDS ${dsarl_target_generated})
list(REMOVE_DUPLICATES dsarl_target_stamps)
add_dependencies(dsarl_target_inputs_all ${dsarl_target_stamps})

find_program(DSARL_ARM_GXX arm-none-eabi-g++)
option(DSARL_TARGET_IMAGES "Host build: cross-build the Cortex-M images and test them under QEMU" ON)
if(DSARL_TARGET_IMAGES AND DSARL_ARM_GXX)
  include(ExternalProject)
  include(${CMAKE_CURRENT_LIST_DIR}/QemuTests.cmake)
  foreach(cpu m4 m7)
    set(cross_dir ${CMAKE_BINARY_DIR}/target/${cpu})
    ExternalProject_Add(dsarl_target_${cpu}
      SOURCE_DIR ${CMAKE_SOURCE_DIR}
      BINARY_DIR ${cross_dir}
      CMAKE_ARGS -DCMAKE_TOOLCHAIN_FILE=${CMAKE_SOURCE_DIR}/cmake/arm-none-eabi.cmake -DCMAKE_BUILD_TYPE=Release
                 -DDSARL_HOST=OFF -DDSARL_TARGET_CPU=cortex-${cpu} -DDSARL_TARGET_INPUTS=${DSARL_TARGET_INPUTS}
      INSTALL_COMMAND ""
      BUILD_ALWAYS ON
      DEPENDS dsarl_target_inputs_all)
    if(cpu STREQUAL "m4")
      dsarl_qemu_tests(m4 mps2-an386 ${cross_dir}/tests/target ${cross_dir})
    else()
      dsarl_qemu_tests(m7 mps2-an500 ${cross_dir}/tests/target ${cross_dir})
    endif()
  endforeach()
elseif(DSARL_TARGET_IMAGES)
  message(WARNING "arm-none-eabi-g++ not found: no Cortex-M images or on-target tests (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)")
endif()

# The portable kernels, which no host build runs otherwise (x86 takes the
# AVX2 path, Cortex-M the DSP one), against the reference kernels.
add_executable(dsarl_kernels_portable_tests ${CMAKE_CURRENT_LIST_DIR}/../unit/kernels_test.cpp
  ${CMAKE_CURRENT_LIST_DIR}/../unit/kernel_widths_test.cpp)
target_compile_definitions(dsarl_kernels_portable_tests PRIVATE DSARL_PORTABLE_KERNELS=1)
target_link_libraries(dsarl_kernels_portable_tests PRIVATE dsarl_runtime GTest::gtest_main)
dsarl_warnings(dsarl_kernels_portable_tests)
gtest_discover_tests(dsarl_kernels_portable_tests TEST_PREFIX portable. DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS target)
