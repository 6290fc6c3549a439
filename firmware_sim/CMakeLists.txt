# firmware_sim/: the simulated world (agents, ORCA, scenarios, step rules,
# episodes), the bus interface and its in-process implementation, the plant
# (world state as CAN snapshots, fault injection, firmware in the loop), the
# firmware loop over any bus and the SocketCAN bus (Linux only, like the rest
# of firmware_sim/; runtime/ stays portable).
add_library(dsarl_sim
  src/orca.cpp
  src/crowdnav_orca.cpp
  src/scenario.cpp
  src/world.cpp
  src/episode.cpp
  src/candump_log.cpp
  src/in_process_bus.cpp
  src/plant.cpp
  src/fault_injector.cpp
  src/realtime_loop.cpp
  src/firmware_loop.cpp
  src/bus_plant.cpp
  src/open_bus.cpp
  src/socketcan_bus.cpp)
target_include_directories(dsarl_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dsarl_sim PUBLIC dsarl_runtime Threads::Threads)
dsarl_warnings(dsarl_sim)
