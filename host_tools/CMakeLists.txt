# host_tools/: the evaluator, figures and the `dsarl` CLI (later the trainer
# and the CrowdNav importer).
add_library(dsarl_tools
  src/env_config.cpp
  src/eval.cpp
  src/progress.cpp
  src/trajectory_figure.cpp)
target_include_directories(dsarl_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dsarl_tools PUBLIC dsarl_sim nlohmann_json::nlohmann_json)
dsarl_warnings(dsarl_tools)

add_executable(dsarl src/main.cpp)
target_link_libraries(dsarl PRIVATE dsarl_tools CLI11::CLI11)
dsarl_warnings(dsarl)
