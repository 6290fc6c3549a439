add_executable(dsarl_bench_world world_bench.cpp)
target_link_libraries(dsarl_bench_world PRIVATE dsarl_sim benchmark::benchmark)
dsarl_warnings(dsarl_bench_world)

# A smoke run so the suite notices a broken benchmark; it measures nothing.
add_test(NAME bench_world_smoke COMMAND dsarl_bench_world --benchmark_min_time=0.001)
