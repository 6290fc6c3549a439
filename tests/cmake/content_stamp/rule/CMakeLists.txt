# The rule, in another directory than the stamp target (see ../CMakeLists.txt).
dsarl_content_stamp(${INPUT} input_stamp)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/copy.txt
  COMMAND ${CMAKE_COMMAND} -E copy ${INPUT} ${CMAKE_BINARY_DIR}/copy.txt
  DEPENDS ${input_stamp}
  COMMENT "copying the input"
  VERBATIM)
add_custom_target(copy ALL DEPENDS ${CMAKE_BINARY_DIR}/copy.txt)
add_dependencies(copy ${input_stamp_target})
