# cmake -DDSARL_CMAKE_DIR=<cmake/> -DGENERATOR=<g> -DMAKE_PROGRAM=<p> -DWORK_DIR=<dir>
#       -P expect_content_regeneration.cmake
# Rules keyed on dsarl_content_stamp() rerun when the input's content changes,
# even when the new file is older than their outputs (as after `git mv` or a
# checkout), and do not rerun when it has not changed.
set(src ${CMAKE_CURRENT_LIST_DIR}/content_stamp)
set(bin ${WORK_DIR}/build)
set(input ${WORK_DIR}/input.txt)
file(REMOVE_RECURSE ${WORK_DIR})
file(WRITE ${input} "model A\n")

function(build_and_expect content expect_run)
  execute_process(COMMAND ${CMAKE_COMMAND} --build ${bin} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "build failed:\n${out}\n${err}")
  endif()
  file(READ ${bin}/copy.txt copy)
  if(NOT copy STREQUAL content)
    message(FATAL_ERROR "the output holds '${copy}', expected '${content}': the rule did not rerun for new content\n${out}")
  endif()
  string(FIND "${out}" "copying the input" at)
  if(expect_run AND at EQUAL -1)
    message(FATAL_ERROR "the rule did not run:\n${out}")
  elseif(NOT expect_run AND NOT at EQUAL -1)
    message(FATAL_ERROR "the rule reran with unchanged content:\n${out}")
  endif()
endfunction()

execute_process(COMMAND ${CMAKE_COMMAND} -S ${src} -B ${bin} -G ${GENERATOR} -DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM}
                        -DDSARL_CMAKE_DIR=${DSARL_CMAKE_DIR} -DINPUT=${input}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configure failed:\n${out}\n${err}")
endif()
build_and_expect("model A\n" TRUE)
build_and_expect("model A\n" FALSE)
# Another model at the same path, with an mtime older than the output.
file(WRITE ${input} "model B\n")
execute_process(COMMAND touch -d 2000-01-01 ${input} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "touch -d failed")
endif()
build_and_expect("model B\n" TRUE)
# The same content, touched newer: nothing to regenerate.
file(TOUCH ${input})
build_and_expect("model B\n" FALSE)
message(STATUS "content-stamped rules rerun exactly when the content changes")
