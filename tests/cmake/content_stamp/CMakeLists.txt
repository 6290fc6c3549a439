# A minimal project for expect_content_regeneration.cmake: one rule that
# copies INPUT, keyed on INPUT's content stamp as the kernel rules are. As in
# the real project, the file is first stamped in one directory (first/, as
# tests/ does) and the rule reads the stamp in another (rule/, as bench/).
cmake_minimum_required(VERSION 3.25)
project(content_stamp_check NONE)
include(${DSARL_CMAKE_DIR}/ContentStamp.cmake)
add_subdirectory(first)
add_subdirectory(rule)
