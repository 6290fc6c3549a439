# host_tools/evaluation/: what the programs report, over the crowd world and
# the bus: policies over CrowdNav's test cases (`dsarl eval`), the paper's
# tables, firmware in the loop, the bus-log decoder, trajectory figures,
# progress lines. Beside codegen, not above it: fixed-point engines come in
# through EvalOptions::policy_factory.
add_library(dsarl_evaluation
  src/decode.cpp
  src/eval.cpp
  src/fil.cpp
  src/study.cpp
  src/progress.cpp
  src/tables.cpp
  src/text_file.cpp
  src/trajectory_figure.cpp)
target_include_directories(dsarl_evaluation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dsarl_evaluation PUBLIC dsarl_model dsarl_plant)
dsarl_warnings(dsarl_evaluation)
