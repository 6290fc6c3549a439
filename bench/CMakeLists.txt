add_executable(dsarl_bench_world world_bench.cpp)
target_link_libraries(dsarl_bench_world PRIVATE dsarl_world benchmark::benchmark)
dsarl_warnings(dsarl_bench_world)

# A smoke run so the suite notices a broken benchmark; it measures nothing.
add_test(NAME bench_world_smoke COMMAND dsarl_bench_world --benchmark_min_time=0.001)
set_tests_properties(bench_world_smoke PROPERTIES LABELS bench)

# Decision latency: generated kernel vs reference fixed point vs float vs libtorch.
dsarl_generated_kernel(dsarl_bench_kernel_q16 WEIGHTS ${CMAKE_SOURCE_DIR}/weights/dsarl_invisible.json
  PRECISION q16 NAME dsarl_invisible_q16)
dsarl_generated_kernel(dsarl_bench_kernel_q8w16 WEIGHTS ${CMAKE_SOURCE_DIR}/weights/dsarl_invisible.json
  PRECISION q8w16 NAME dsarl_invisible_q8w16)
dsarl_generated_kernel(dsarl_bench_kernel_float WEIGHTS ${CMAKE_SOURCE_DIR}/weights/dsarl_invisible.json
  PRECISION float NAME dsarl_invisible_float)
add_executable(dsarl_bench_decide decide_bench.cpp)
target_link_libraries(dsarl_bench_decide PRIVATE dsarl_codegen dsarl_bench_kernel_q16 dsarl_bench_kernel_q8w16 dsarl_bench_kernel_float
  benchmark::benchmark)
target_compile_definitions(dsarl_bench_decide PRIVATE DSARL_BENCH_WEIGHTS="${CMAKE_SOURCE_DIR}/weights/dsarl_invisible.json")
if(Torch_FOUND)
  target_sources(dsarl_bench_decide PRIVATE torch_bench_main.cpp)
  target_link_libraries(dsarl_bench_decide PRIVATE dsarl_trainer)
  target_compile_definitions(dsarl_bench_decide PRIVATE DSARL_HAVE_TORCH=1)
endif()
dsarl_warnings(dsarl_bench_decide)
add_test(NAME bench_decide_smoke COMMAND dsarl_bench_decide --benchmark_min_time=0.001)
set_tests_properties(bench_decide_smoke PROPERTIES LABELS bench)

if(Torch_FOUND)
  # Training throughput: seconds per IL epoch and per RL episode.
  add_executable(dsarl_bench_train train_bench.cpp torch_bench_main.cpp)
  target_link_libraries(dsarl_bench_train PRIVATE dsarl_trainer benchmark::benchmark)
  dsarl_warnings(dsarl_bench_train)
endif()
