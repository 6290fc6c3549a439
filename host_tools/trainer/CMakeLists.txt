# host_tools/trainer/: the libtorch trainer (imitation, then RL) behind
# `dsarl train`, with the same named tensors as the float reference network
# of dsarl_model, and the OpenBLAS core choice for reproducible runs.
add_library(dsarl_trainer src/torch_value_net.cpp src/trainer.cpp src/distill.cpp src/openblas_core.cpp)
target_include_directories(dsarl_trainer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# dsarl_evaluation for its progress line only.
target_link_libraries(dsarl_trainer PUBLIC dsarl_model ${TORCH_LIBRARIES} PRIVATE dsarl_evaluation)
target_compile_definitions(dsarl_trainer PRIVATE DSARL_VERSION="${PROJECT_VERSION}")
dsarl_warnings(dsarl_trainer)
