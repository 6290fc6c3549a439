# host_tools/model/: the value networks as data. The weights file format
# (weights/SCHEMA.md) with its world config, the joint-state rows, the float
# reference network, the value policy over it and random initialisation.
# No libtorch: codegen and the evaluator build on this library.
add_library(dsarl_model
  src/model.cpp
  src/env_config.cpp
  src/value_net.cpp
  src/joint_state.cpp
  src/value_policy.cpp
  src/random_init.cpp)
target_include_directories(dsarl_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dsarl_model PUBLIC dsarl_world nlohmann_json::nlohmann_json)
if(Eigen3_FOUND)
  target_link_libraries(dsarl_model PRIVATE Eigen3::Eigen)
  target_compile_definitions(dsarl_model PRIVATE DSARL_HAVE_EIGEN=1)
endif()
dsarl_warnings(dsarl_model)

# The CrowdNav importer reads torch.save's zip container with libtorch's
# reader, so it is a library of its own, built only with libtorch.
if(Torch_FOUND)
  add_library(dsarl_crowdnav_import src/crowdnav_import.cpp)
  target_link_libraries(dsarl_crowdnav_import PUBLIC dsarl_model PRIVATE ${TORCH_LIBRARIES})
  target_compile_definitions(dsarl_crowdnav_import PRIVATE DSARL_VERSION="${PROJECT_VERSION}")
  dsarl_warnings(dsarl_crowdnav_import)
endif()
