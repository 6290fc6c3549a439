# A minimal project for expect_content_regeneration.cmake: one rule that
# copies INPUT, keyed on INPUT's content stamp as the kernel rules are.
cmake_minimum_required(VERSION 3.25)
project(content_stamp_check NONE)
include(${DSARL_CMAKE_DIR}/ContentStamp.cmake)
dsarl_content_stamp(${INPUT} input_stamp)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/copy.txt
  COMMAND ${CMAKE_COMMAND} -E copy ${INPUT} ${CMAKE_BINARY_DIR}/copy.txt
  DEPENDS ${input_stamp}
  COMMENT "copying the input"
  VERBATIM)
add_custom_target(copy ALL DEPENDS ${CMAKE_BINARY_DIR}/copy.txt)
