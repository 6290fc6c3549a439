include(GoogleTest)
add_executable(dsarl_unit_tests
  unit/numpy_random_test.cpp
  unit/orca_test.cpp
  unit/scenario_test.cpp
  unit/step_rules_test.cpp
  unit/orca_property_test.cpp
  unit/env_config_test.cpp
  unit/crowdnav_golden_test.cpp
  unit/features_test.cpp
  unit/fixed_q16_test.cpp
  unit/narrow_arithmetic_test.cpp
  unit/model_test.cpp
  unit/kernels_test.cpp
  unit/kernel_widths_test.cpp
  unit/text_file_test.cpp
  unit/crypto_test.cpp)
target_link_libraries(dsarl_unit_tests PRIVATE dsarl_evaluation GTest::gtest_main)
target_compile_definitions(dsarl_unit_tests PRIVATE DSARL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
dsarl_warnings(dsarl_unit_tests)
gtest_discover_tests(dsarl_unit_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS unit)

# The CAN protocol, candump logs and `dsarl decode`'s library; the drift tests
# hold dsarl.dbc and PROTOCOL.md equal to the C++ table.
add_executable(dsarl_study_tests unit/study_test.cpp)
target_link_libraries(dsarl_study_tests PRIVATE dsarl_evaluation GTest::gtest_main)
dsarl_warnings(dsarl_study_tests)
gtest_discover_tests(dsarl_study_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS unit)

add_executable(dsarl_can_tests unit/can_protocol_test.cpp unit/candump_log_test.cpp unit/dbc_test.cpp)
target_link_libraries(dsarl_can_tests PRIVATE dsarl_evaluation GTest::gtest_main)
target_compile_definitions(dsarl_can_tests PRIVATE DSARL_DBC_PATH="${CMAKE_SOURCE_DIR}/dsarl.dbc"
  DSARL_FD_DBC_PATH="${CMAKE_SOURCE_DIR}/dsarl_fd.dbc"
  DSARL_PROTOCOL_MD_PATH="${CMAKE_SOURCE_DIR}/PROTOCOL.md")
dsarl_warnings(dsarl_can_tests)
gtest_discover_tests(dsarl_can_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS unit)

# Integration tests run the real `dsarl` program.
add_executable(dsarl_cli_tests integration/cli_test.cpp)
target_link_libraries(dsarl_cli_tests PRIVATE dsarl_evaluation GTest::gtest_main)
target_compile_definitions(dsarl_cli_tests PRIVATE DSARL_CLI="$<TARGET_FILE:dsarl>"
  DSARL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data" DSARL_WEIGHTS_DIR="${CMAKE_SOURCE_DIR}/weights")
add_dependencies(dsarl_cli_tests dsarl)
if(Torch_FOUND)
  target_compile_definitions(dsarl_cli_tests PRIVATE DSARL_HAVE_TORCH=1)
endif()
# dsarl-fil built around the test kernel below, run by the CLI tests.
dsarl_fil_program(dsarl_test_fil KERNEL dsarl_test_kernel_dsarl_q16 NAME dsarl_invisible_q16)
target_compile_definitions(dsarl_cli_tests PRIVATE DSARL_FIL_PROGRAM="$<TARGET_FILE:dsarl_test_fil>"
  DSARL_PLANT_PROGRAM="$<TARGET_FILE:dsarl_vcan_plant>")
add_dependencies(dsarl_cli_tests dsarl_test_fil dsarl_vcan_plant)
dsarl_warnings(dsarl_cli_tests)
gtest_discover_tests(dsarl_cli_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS integration)

if(Torch_FOUND)
  add_executable(dsarl_trainer_tests unit/torch_net_test.cpp unit/trainer_test.cpp)
  target_link_libraries(dsarl_trainer_tests PRIVATE dsarl_trainer GTest::gtest_main)
  dsarl_warnings(dsarl_trainer_tests)
  gtest_discover_tests(dsarl_trainer_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS unit)

  # `dsarl import-crowdnav` against CrowdNav's own forward pass (PyTorch, run by
  # /usr/bin/python3; the test skips itself if that python has no torch).
  add_executable(dsarl_crowdnav_import_tests integration/crowdnav_import_test.cpp)
  target_link_libraries(dsarl_crowdnav_import_tests PRIVATE dsarl_crowdnav_import GTest::gtest_main)
  target_compile_definitions(dsarl_crowdnav_import_tests PRIVATE DSARL_CLI="$<TARGET_FILE:dsarl>"
    DSARL_CROWDNAV_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/integration/make_crowdnav_sarl.py")
  add_dependencies(dsarl_crowdnav_import_tests dsarl)
  dsarl_warnings(dsarl_crowdnav_import_tests)
  gtest_discover_tests(dsarl_crowdnav_import_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS integration)
endif()

# Generated kernels (`dsarl codegen` at build time) against the runtime's
# reference engine, the in-memory engines and the float policy.
set(DSARL_GENERATED_EPISODES 5)
dsarl_generated_kernel(dsarl_test_kernel_dsarl_q16 WEIGHTS ${CMAKE_SOURCE_DIR}/weights/dsarl_invisible.json
  PRECISION q16 NAME dsarl_invisible_q16 EPISODES ${DSARL_GENERATED_EPISODES})
dsarl_generated_kernel(dsarl_test_kernel_dsarl_q8w16 WEIGHTS ${CMAKE_SOURCE_DIR}/weights/dsarl_invisible.json
  PRECISION q8w16 NAME dsarl_invisible_q8w16 EPISODES ${DSARL_GENERATED_EPISODES})
dsarl_generated_kernel(dsarl_test_kernel_sarl_q16 WEIGHTS ${CMAKE_SOURCE_DIR}/weights/sarl_invisible.json
  PRECISION q16 NAME sarl_invisible_q16 EPISODES ${DSARL_GENERATED_EPISODES})
dsarl_generated_kernel(dsarl_test_kernel_dsarl_float WEIGHTS ${CMAKE_SOURCE_DIR}/weights/dsarl_invisible.json
  PRECISION float NAME dsarl_invisible_float)
add_executable(dsarl_codegen_tests codegen/codegen_test.cpp)
target_link_libraries(dsarl_codegen_tests PRIVATE dsarl_codegen dsarl_test_kernel_dsarl_q16
  dsarl_test_kernel_dsarl_q8w16 dsarl_test_kernel_sarl_q16 GTest::gtest_main)
target_compile_definitions(dsarl_codegen_tests PRIVATE DSARL_WEIGHTS_DIR="${CMAKE_SOURCE_DIR}/weights"
  DSARL_GENERATED_CALIBRATION_EPISODES=${DSARL_GENERATED_EPISODES})
dsarl_warnings(dsarl_codegen_tests)
gtest_discover_tests(dsarl_codegen_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS codegen TIMEOUT 900)

# The float32 kernel against the in-memory float engine and the float policy.
add_executable(dsarl_float_kernel_tests codegen/float_kernel_test.cpp)
target_link_libraries(dsarl_float_kernel_tests PRIVATE dsarl_codegen dsarl_test_kernel_dsarl_float GTest::gtest_main)
target_compile_definitions(dsarl_float_kernel_tests PRIVATE DSARL_WEIGHTS_DIR="${CMAKE_SOURCE_DIR}/weights")
dsarl_warnings(dsarl_float_kernel_tests)
gtest_discover_tests(dsarl_float_kernel_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS codegen TIMEOUT 600)

# The golden generated kernel (codegen/golden/, a tiny random DSARL at q16,
# q8w16 and float): any change to the emitted code fails this test until the
# files are regenerated with the target below and the diff is committed.
add_executable(dsarl_codegen_golden codegen/golden_kernel.cpp)
target_link_libraries(dsarl_codegen_golden PRIVATE dsarl_codegen)
dsarl_warnings(dsarl_codegen_golden)
add_test(NAME codegen_golden_files_are_current
  COMMAND dsarl_codegen_golden check ${CMAKE_CURRENT_SOURCE_DIR}/codegen/golden)
add_custom_target(dsarl_update_codegen_golden
  COMMAND dsarl_codegen_golden write ${CMAKE_CURRENT_SOURCE_DIR}/codegen/golden
  COMMENT "rewriting tests/codegen/golden/ from the codegen"
  VERBATIM)

# The call-graph stack bound behind the codegen report's worst-case stack.
add_executable(dsarl_stack_bound_tests codegen/stack_bound_test.cpp)
target_link_libraries(dsarl_stack_bound_tests PRIVATE dsarl_codegen GTest::gtest_main)
dsarl_warnings(dsarl_stack_bound_tests)
gtest_discover_tests(dsarl_stack_bound_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS codegen)

add_executable(dsarl_noheap_tests codegen/no_heap_test.cpp)
target_link_libraries(dsarl_noheap_tests PRIVATE dsarl_codegen dsarl_test_kernel_dsarl_q16 dsarl_test_kernel_dsarl_float
  GTest::gtest_main)
target_link_options(dsarl_noheap_tests PRIVATE -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc)
target_compile_definitions(dsarl_noheap_tests PRIVATE DSARL_WEIGHTS_DIR="${CMAKE_SOURCE_DIR}/weights")
dsarl_warnings(dsarl_noheap_tests)
gtest_discover_tests(dsarl_noheap_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS codegen)

# The generated kernels are built without exceptions: nothing in them may throw.
add_test(NAME generated_kernel_has_no_exceptions
  COMMAND sh -c "! nm -C $<TARGET_FILE:dsarl_test_kernel_dsarl_q16> | grep -E '__cxa_throw|__cxa_allocate_exception|__gxx_personality'")
add_test(NAME generated_float_kernel_has_no_exceptions
  COMMAND sh -c "! nm -C $<TARGET_FILE:dsarl_test_kernel_dsarl_float> | grep -E '__cxa_throw|__cxa_allocate_exception|__gxx_personality'")

# Generated code is version-locked to the runtime headers: a stale kernel
# must fail to compile with the message that says to regenerate it.
add_test(NAME generated_kernel_of_another_format_fails_with_regenerate_message
  COMMAND ${CMAKE_COMMAND} -DDSARL=$<TARGET_FILE:dsarl> -DWEIGHTS=${CMAKE_SOURCE_DIR}/weights/sarl_invisible.json
    -DCXX=${CMAKE_CXX_COMPILER} -DRUNTIME_INCLUDE=${CMAKE_SOURCE_DIR}/runtime/include
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/stale_kernel -P ${CMAKE_CURRENT_SOURCE_DIR}/codegen/expect_stale_kernel_error.cmake)

# Kernel rules are keyed on the weights' content, not their mtime
# (cmake/ContentStamp.cmake): a small project with one such rule, built with
# this tree's generator and with Makefiles (what a plain `cmake -B build`
# gives a user who does not use the presets).
add_test(NAME content_stamped_rules_rerun_when_content_changes
  COMMAND ${CMAKE_COMMAND} -DDSARL_CMAKE_DIR=${CMAKE_SOURCE_DIR}/cmake -DGENERATOR=${CMAKE_GENERATOR}
    -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/content_stamp
    -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/expect_content_regeneration.cmake)
find_program(DSARL_GNU_MAKE NAMES make gmake REQUIRED)  # build-essential (.ci/deps.sh)
add_test(NAME content_stamped_rules_rerun_when_content_changes_makefiles
  COMMAND ${CMAKE_COMMAND} -DDSARL_CMAKE_DIR=${CMAKE_SOURCE_DIR}/cmake "-DGENERATOR=Unix Makefiles"
    -DMAKE_PROGRAM=${DSARL_GNU_MAKE} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/content_stamp_makefiles
    -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/expect_content_regeneration.cmake)

# Cortex-M images (QEMU mps2-an386/an500) bit-identical with the host build.
include(target/HostSide.cmake)

# The firmware core frame by frame, and firmware in the loop over the
# in-process bus against the in-process evaluation.
add_executable(dsarl_firmware_tests unit/firmware_core_test.cpp)
target_link_libraries(dsarl_firmware_tests PRIVATE dsarl_runtime GTest::gtest_main)
dsarl_warnings(dsarl_firmware_tests)
gtest_discover_tests(dsarl_firmware_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS unit)
# The bus plant's fault injection against a firmware loop thread (in-process bus, monotonic clock).
add_executable(dsarl_bus_plant_fault_tests unit/bus_plant_fault_test.cpp)
target_link_libraries(dsarl_bus_plant_fault_tests PRIVATE dsarl_plant GTest::gtest_main)
dsarl_warnings(dsarl_bus_plant_fault_tests)
gtest_discover_tests(dsarl_bus_plant_fault_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS unit)
add_executable(dsarl_fil_tests codegen/fil_test.cpp)
target_link_libraries(dsarl_fil_tests PRIVATE dsarl_evaluation dsarl_test_kernel_dsarl_q16 GTest::gtest_main)
target_compile_definitions(dsarl_fil_tests PRIVATE DSARL_WEIGHTS_DIR="${CMAKE_SOURCE_DIR}/weights")
dsarl_warnings(dsarl_fil_tests)
gtest_discover_tests(dsarl_fil_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS integration)

# SocketCAN on a real kernel CAN stack: the bus's GoogleTests (they skip
# where the kernel has no CAN or no vcan0), and the vcan suite with the
# firmware and plant programs and can-utils, run inside a QEMU guest booting
# Debian's kernel when this host has no CAN (tests/vcan/run_vm_tests.sh).
add_executable(dsarl_vcan_tests vcan/socketcan_bus_test.cpp)
target_link_libraries(dsarl_vcan_tests PRIVATE dsarl_firmware_loop GTest::gtest_main)
dsarl_warnings(dsarl_vcan_tests)
gtest_discover_tests(dsarl_vcan_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS vcan)
# The guest runs this build's binaries as they are (sanitized ones with their
# runtimes). Its 50-case lockstep comparison is against in-process runs
# computed natively beforehand, so the guest's time goes to the bus run,
# nearly all of it in the firmware's decisions (see the vcan programs below).
# COST: start it first, so the rest of the suite runs beside it.
add_test(NAME vcan_suite COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan/run_vm_tests.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(vcan_suite PROPERTIES TIMEOUT 3000 COST 100000 ENVIRONMENT "DSARL_VCAN_CASES=50;DSARL_VCAN_TIMEOUT=2700")
# The same programs with the generated q16 DSARL kernel built in (--kernel
# generated): no calibration at start-up, which takes a minute under QEMU TCG.
# In a sanitized build the kernel is compiled here without sanitizers
# (vcan/unsanitized_kernel.cpp): the guest emulates every instruction, and
# ASan/UBSan checks in the kernel's inner loops made an emulated decision
# cost over a second, which put the 50-case run past the CI time limit. The
# kernel is checked under the sanitizers by the host tests (the bit-exact
# shards); the transport, firmware loop and codec here stay sanitized. The
# wrapper is an object of each program, so its copies of the runtime's inline
# kernels are the ones the linker keeps.
set(dsarl_vcan_kernel_dir ${CMAKE_BINARY_DIR}/generated/dsarl_test_kernel_dsarl_q16)
set_source_files_properties(vcan/unsanitized_kernel.cpp PROPERTIES
  OBJECT_DEPENDS ${dsarl_vcan_kernel_dir}/dsarl_invisible_q16.cpp
  COMPILE_OPTIONS "-fno-exceptions;-fno-rtti;$<$<BOOL:${DSARL_SANITIZE}>:-fno-sanitize=all>")
foreach(program firmware plant)
  add_executable(dsarl_vcan_${program} ${DSARL_CLI_SRC}/${program}_main.cpp
    ${DSARL_CLI_SRC}/process_kernel.cpp vcan/unsanitized_kernel.cpp)
  target_include_directories(dsarl_vcan_${program} PRIVATE ${DSARL_CLI_SRC} ${dsarl_vcan_kernel_dir})
  target_link_libraries(dsarl_vcan_${program} PRIVATE dsarl_evaluation dsarl_codegen dsarl_runtime CLI11::CLI11)
  add_dependencies(dsarl_vcan_${program} dsarl_test_kernel_dsarl_q16)
  target_compile_definitions(dsarl_vcan_${program} PRIVATE DSARL_GENERATED_KERNEL_HEADER="dsarl_invisible_q16.hpp"
    DSARL_GENERATED_KERNEL_NAMESPACE=dsarl_generated::dsarl_invisible_q16 DSARL_GENERATED_KERNEL_NAME="dsarl_invisible_q16")
  dsarl_warnings(dsarl_vcan_${program})
endforeach()

# The fuzz target's invariants (no crash/UB, no motion without an accepted
# snapshot) on deterministic random inputs. The libFuzzer targets themselves
# build with clang in preset fuzz (tests/fuzz/CMakeLists.txt).
add_executable(dsarl_fuzz_stress_tests fuzz/firmware_frames_stress_test.cpp fuzz/firmware_frames_fuzz.cpp)
target_link_libraries(dsarl_fuzz_stress_tests PRIVATE dsarl_runtime GTest::gtest_main)
dsarl_warnings(dsarl_fuzz_stress_tests)
gtest_discover_tests(dsarl_fuzz_stress_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120 PROPERTIES LABELS fuzz)

# The seed study's sweep on a one-node Slurm started by the test on localhost
# (host_tools/sweep/): a tiny two-task array, one task requeued mid-run, which
# must resume bit for bit.
if(Torch_FOUND)
  add_test(NAME slurm_sweep_requeue_resumes
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/slurm_sweep_test.sh $<TARGET_FILE:dsarl> ${CMAKE_SOURCE_DIR})
  set_tests_properties(slurm_sweep_requeue_resumes PROPERTIES TIMEOUT 2400)
endif()

# The generated DBCs in an outside tool: canmatrix decodes `dsarl fil` bus logs
# (nodes 0, 9, 15; classic and FD) and must agree with `dsarl decode`.
add_test(NAME dbc_decodes_in_canmatrix
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/dbc_outside_tool_test.py $<TARGET_FILE:dsarl>
          ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})

# The library graph of the CMake files (add_library, target_link_libraries
# between dsarl_* libraries) has no cycle: each layer links only the ones below.
add_test(NAME library_graph_is_a_dag COMMAND python3 ${CMAKE_SOURCE_DIR}/cmake/library_graph.py --check)

# Labels for the tests added by name (add_test) here and in target/HostSide.cmake;
# the GoogleTest binaries above carry theirs. `ctest -L unit` runs one label.
get_property(dsarl_named_tests DIRECTORY PROPERTY TESTS)
foreach(t IN LISTS dsarl_named_tests)
  if(t MATCHES "^target_")
    set(label target)
  elseif(t MATCHES "^vcan_")
    set(label vcan)
  elseif(t MATCHES "^(generated_|codegen_|content_stamped_|library_graph|readme_)")
    set(label codegen)
  else()
    set(label integration)
  endif()
  set_tests_properties(${t} PROPERTIES LABELS ${label})
endforeach()

# The long serial tests start first, so that the rest of the suite runs
# beside them on the other core instead of after them (`ctest -j2`).
foreach(t IN ITEMS slurm_sweep_requeue_resumes vcan_suite dbc_decodes_in_canmatrix)
  if(TEST ${t})
    set_tests_properties(${t} PROPERTIES COST 100000)
  endif()
endforeach()

# The README's board snippet, compiled against the generated q16 kernel and run.
add_subdirectory(docs)
