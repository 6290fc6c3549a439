# The README's board snippet, compiled and run. Configure extracts the ```cpp
# block between <!-- board-snippet:begin --> and <!-- board-snippet:end --> of
# README.md into the build tree; it builds against the test suite's generated
# q16 kernel (dsarl_invisible_q16) and the runtime, as a board's firmware
# would. A snippet that stops compiling fails the build; one whose decide()
# stops deciding fails the test.
set(readme ${CMAKE_SOURCE_DIR}/README.md)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${readme})
file(READ ${readme} readme_text)
string(REGEX MATCH "<!-- board-snippet:begin -->[ \t\r\n]*```cpp\r?\n(.*)```[ \t\r\n]*<!-- board-snippet:end -->"
  snippet_block "${readme_text}")
if(NOT snippet_block)
  message(FATAL_ERROR "README.md: no ```cpp block between <!-- board-snippet:begin --> and <!-- board-snippet:end -->")
endif()
# Written through configure_file so an unchanged snippet is not rebuilt.
set(snippet_source ${CMAKE_CURRENT_BINARY_DIR}/readme_board_snippet.cpp)
file(WRITE ${snippet_source}.in "// Extracted from README.md at configure time: edit it there.\n${CMAKE_MATCH_1}")
configure_file(${snippet_source}.in ${snippet_source} COPYONLY)

add_executable(dsarl_readme_board_snippet ${snippet_source})
target_link_libraries(dsarl_readme_board_snippet PRIVATE dsarl_test_kernel_dsarl_q16)
# As on a board: no exceptions, no RTTI.
target_compile_options(dsarl_readme_board_snippet PRIVATE -fno-exceptions -fno-rtti)
dsarl_warnings(dsarl_readme_board_snippet)
add_test(NAME readme_board_snippet COMMAND dsarl_readme_board_snippet)
set_tests_properties(readme_board_snippet PROPERTIES LABELS codegen)
