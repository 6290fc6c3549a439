# The libFuzzer targets (preset fuzz: clang, ASan + UBSan, the host
# libraries built with coverage), each run by CTest for a short fixed count on
# its seed corpus (corpus/, from make_corpus.py). Long runs: README "Fuzzing".
set(DSARL_FUZZ_RUNS 20000 CACHE STRING "Executions of each libFuzzer target in its CTest run")
function(dsarl_libfuzzer target corpus)
  add_executable(${target} ${ARGN})
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  dsarl_warnings(${target})
  # The corpus is copied, so the fuzzer's new inputs never land in the source tree.
  add_test(NAME ${target}
    COMMAND sh -c "rm -rf corpus_${target} && cp -r '${CMAKE_CURRENT_SOURCE_DIR}/corpus/${corpus}' corpus_${target} && \
exec '$<TARGET_FILE:${target}>' -runs=${DSARL_FUZZ_RUNS} -seed=1 -print_final_stats=1 corpus_${target}"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${target} PROPERTIES TIMEOUT 600 LABELS fuzz)
endfunction()

dsarl_libfuzzer(dsarl_fuzz_firmware_frames frames libfuzzer_main.cpp firmware_frames_fuzz.cpp)
target_link_libraries(dsarl_fuzz_firmware_frames PRIVATE dsarl_runtime)
dsarl_libfuzzer(dsarl_fuzz_weights weights weights_fuzz_main.cpp)
target_link_libraries(dsarl_fuzz_weights PRIVATE dsarl_model)
