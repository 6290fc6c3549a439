# firmware_sim/: the simulated world (agents, ORCA, scenarios, step rules,
# episodes), the bus interface and its in-process implementation, the plant
# (world state as CAN snapshots, fault injection, firmware in the loop).
add_library(dsarl_sim
  src/orca.cpp
  src/crowdnav_orca.cpp
  src/scenario.cpp
  src/world.cpp
  src/episode.cpp
  src/candump_log.cpp
  src/in_process_bus.cpp
  src/plant.cpp
  src/realtime_loop.cpp)
target_include_directories(dsarl_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dsarl_sim PUBLIC dsarl_runtime Threads::Threads)
dsarl_warnings(dsarl_sim)
