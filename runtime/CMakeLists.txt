# runtime/: portable C++17 that the robot board runs. No heap, no exceptions,
# no RTTI, no iostream, nothing that knows about Linux.
add_library(dsarl_runtime INTERFACE)
target_include_directories(dsarl_runtime INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(dsarl_runtime INTERFACE cxx_std_17)
