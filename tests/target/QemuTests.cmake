# CTest tests that run Cortex-M images under QEMU, for the cross build
# (tests/target/CMakeLists.txt) and for a host build that builds the images
# itself (HostSide.cmake).
set(DSARL_QEMU_SCRIPTS ${CMAKE_CURRENT_LIST_DIR})
find_program(DSARL_QEMU qemu-system-arm)

# dsarl_qemu_tests(<prefix> <machine> <image dir> <cross build dir>)
function(dsarl_qemu_tests prefix machine image_dir cross_build_dir)
  if(NOT DSARL_QEMU)
    message(WARNING "qemu-system-arm not found: no on-target tests (apt-get install qemu-system-arm)")
    return()
  endif()
  foreach(kernel IN LISTS DSARL_TARGET_TEST_KERNELS)
    # The codegen report's stack bound is for the M4 build of the kernel.
    set(stack_bound "")
    if(prefix STREQUAL "m4")
      set(stack_bound -DSTACK_BOUND_REPORT=${DSARL_TARGET_INPUTS}/kernels/${kernel}/${kernel}_report.json)
    endif()
    add_test(NAME target_${prefix}_${kernel}_same_as_host
      COMMAND ${CMAKE_COMMAND} -DQEMU=${DSARL_QEMU} -DMACHINE=${machine} -DELF=${image_dir}/decide_${kernel}.elf
              -DEXPECTED=${DSARL_TARGET_INPUTS}/expected_${kernel}.txt -DMIN_DECISIONS=200 ${stack_bound}
              -P ${DSARL_QEMU_SCRIPTS}/run_qemu_compare.cmake)
    set_tests_properties(target_${prefix}_${kernel}_same_as_host PROPERTIES TIMEOUT 900)
  endforeach()
  # The float32 kernel runs on the core's FPU and values both benchmark
  # observations (its instruction counts: bench/mcu/mcu_report.py).
  foreach(kernel IN LISTS DSARL_TARGET_FLOAT_KERNELS)
    add_test(NAME target_${prefix}_${kernel}_decides
      COMMAND ${DSARL_QEMU} -M ${machine} -nographic -monitor none -serial none
              -semihosting-config enable=on,target=native -icount shift=0 -kernel ${image_dir}/measure_${kernel}.elf)
    # "end" follows only two valued decisions (status 0); the image exits 1 before it otherwise.
    set_tests_properties(target_${prefix}_${kernel}_decides PROPERTIES TIMEOUT 600
      PASS_REGULAR_EXPRESSION "decide float 5 [0-9]+ 0 [0-9]+.*decide float 16 [0-9]+ 0 [0-9]+.*end")
  endforeach()
  # Without -icount, as the decide tests run: see systick_on_target.cpp.
  add_test(NAME target_${prefix}_systick_never_steps_back
    COMMAND ${DSARL_QEMU} -M ${machine} -nographic -monitor none -serial none
            -semihosting-config enable=on,target=native -kernel ${image_dir}/systick_on_target.elf)
  set_tests_properties(target_${prefix}_systick_never_steps_back PROPERTIES TIMEOUT 300
    PASS_REGULAR_EXPRESSION "systick reads [0-9]+ backwards 0 ")
  add_test(NAME target_${prefix}_kernel_widths_bit_exact
    COMMAND ${DSARL_QEMU} -M ${machine} -nographic -monitor none -serial none
            -semihosting-config enable=on,target=native -kernel ${image_dir}/kernel_widths_on_target.elf)
  set_tests_properties(target_${prefix}_kernel_widths_bit_exact PROPERTIES TIMEOUT 300
    PASS_REGULAR_EXPRESSION "kernel_widths cases [0-9]+ mismatches 0")
  add_test(NAME target_${prefix}_malloc_fails_to_link
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${cross_build_dir} -P ${DSARL_QEMU_SCRIPTS}/expect_no_heap_link_error.cmake)
endfunction()
