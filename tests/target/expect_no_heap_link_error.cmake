# cmake -DBUILD_DIR=<cross build> -P expect_no_heap_link_error.cmake
# Builds malloc_probe (an image that calls malloc) and requires its link to
# fail on the no-heap rule, so a passing image build means no allocator.
execute_process(COMMAND ${CMAKE_COMMAND} --build ${BUILD_DIR} --target malloc_probe
  OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(rc EQUAL 0)
  message(FATAL_ERROR "malloc_probe linked: the no-heap check did not catch malloc")
endif()
if(NOT "${out}${err}" MATCHES "undefined reference to `__wrap_malloc'")
  message(FATAL_ERROR "malloc_probe failed to build, but not on the no-heap rule:\n${out}\n${err}")
endif()
message(STATUS "malloc_probe fails to link: undefined __wrap_malloc, as it must")
