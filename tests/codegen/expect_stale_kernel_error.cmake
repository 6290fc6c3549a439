# cmake -DDSARL=<dsarl> -DWEIGHTS=<sarl weights> -DCXX=<compiler> -DRUNTIME_INCLUDE=<dir>
#       -DWORK_DIR=<dir> -P expect_stale_kernel_error.cmake
# A kernel generated for another generated-code format must fail to compile
# with the message that says to regenerate it. For each precision it first
# compiles the fresh kernel (which must pass, so a failure below is the
# format check's), then the same kernel with its header's format number
# changed, as an older codegen would have written it.
foreach(precision q16 float)
  set(dir ${WORK_DIR}/${precision})
  file(REMOVE_RECURSE ${dir})
  execute_process(COMMAND ${DSARL} codegen ${WEIGHTS} --out ${dir} --precision ${precision} --name stale_${precision}
                          --calibration-episodes 1 --no-stack-bound --quiet
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "dsarl codegen failed:\n${out}\n${err}")
  endif()
  set(compile ${CXX} -std=c++17 -fsyntax-only -I${RUNTIME_INCLUDE} -I${dir} ${dir}/stale_${precision}.cpp)
  execute_process(COMMAND ${compile} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "the fresh ${precision} kernel does not compile:\n${out}\n${err}")
  endif()
  file(READ ${dir}/stale_${precision}.hpp header)
  string(REGEX MATCH "kGeneratedCodeFormat == ([0-9]+)" found "${header}")
  if(NOT found)
    message(FATAL_ERROR "stale_${precision}.hpp has no format check:\n${header}")
  endif()
  math(EXPR other "${CMAKE_MATCH_1} + 1000")
  string(REPLACE "kGeneratedCodeFormat == ${CMAKE_MATCH_1}" "kGeneratedCodeFormat == ${other}" header "${header}")
  file(WRITE ${dir}/stale_${precision}.hpp "${header}")
  execute_process(COMMAND ${compile} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0)
    message(FATAL_ERROR "a ${precision} kernel of another format compiled: the format check did not fire")
  endif()
  if(NOT "${out}${err}" MATCHES "stale_${precision} was generated for generated-code format [0-9]+ and these runtime headers are another format: regenerate it")
    message(FATAL_ERROR "the ${precision} kernel of another format failed, but not with the format message:\n${out}\n${err}")
  endif()
  message(STATUS "${precision}: a kernel of another format fails with the regenerate message, as it must")
endforeach()
