# Required host dependencies come from Debian packages (see .ci/deps.sh).
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)

# Optional: found means enabled, missing means a clear message and the feature off.
find_package(Eigen3 3.3 CONFIG QUIET)
if(Eigen3_FOUND)
  message(STATUS "dsarl: Eigen ${Eigen3_VERSION} found: Eigen float reference enabled")
else()
  message(STATUS "dsarl: Eigen not found (apt-get install libeigen3-dev): plain C++ float reference only")
endif()

find_package(Torch CONFIG QUIET)
if(Torch_FOUND)
  message(STATUS "dsarl: libtorch found: trainer enabled")
else()
  message(STATUS "dsarl: libtorch not found (apt-get install libtorch-dev): trainer disabled")
endif()
