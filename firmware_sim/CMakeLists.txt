# firmware_sim/: everything around the board that the host simulates. Four
# libraries, each a folder, each below the next:
#   world/     the crowd world: agents, ORCA (ours and CrowdNav's), scenarios,
#              numpy's RNG, the world's step and whole episodes
#   bus/       the CAN bus interface and its backends (in-process, SocketCAN),
#              candump logs and the fault injector
#   firmware/  the firmware loop: runtime/'s FirmwareCore driven over a bus
#   plant/     the plant (world state as CAN snapshots), the bus plant that
#              runs a world against the firmware, and the real-time loop
# Linux only where a backend needs it (SocketCAN); runtime/ stays portable.
add_library(dsarl_world
  world/src/orca.cpp
  world/src/crowdnav_orca.cpp
  world/src/scenario.cpp
  world/src/world.cpp
  world/src/episode.cpp)
target_include_directories(dsarl_world PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/world/include)
target_link_libraries(dsarl_world PUBLIC dsarl_runtime)
dsarl_warnings(dsarl_world)

add_library(dsarl_bus
  bus/src/in_process_bus.cpp
  bus/src/socketcan_bus.cpp
  bus/src/open_bus.cpp
  bus/src/candump_log.cpp
  bus/src/fault_injector.cpp
  bus/src/dbc_writer.cpp)
target_include_directories(dsarl_bus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/bus/include)
target_link_libraries(dsarl_bus PUBLIC dsarl_runtime Threads::Threads)
dsarl_warnings(dsarl_bus)

add_library(dsarl_firmware_loop firmware/src/firmware_loop.cpp)
target_include_directories(dsarl_firmware_loop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/firmware/include)
target_link_libraries(dsarl_firmware_loop PUBLIC dsarl_bus dsarl_runtime)
dsarl_warnings(dsarl_firmware_loop)

add_library(dsarl_plant
  plant/src/plant.cpp
  plant/src/bus_plant.cpp
  plant/src/realtime_loop.cpp)
target_include_directories(dsarl_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/plant/include)
target_link_libraries(dsarl_plant PUBLIC dsarl_world dsarl_bus dsarl_firmware_loop Threads::Threads)
dsarl_warnings(dsarl_plant)
