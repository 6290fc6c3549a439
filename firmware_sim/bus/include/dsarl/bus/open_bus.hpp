// A bus from a spec string, as the firmware and plant programs take it:
//   "socketcan:IFACE"  a CAN_RAW socket on IFACE (vcan0, can0, ...)
//   "inprocess"        an endpoint of this process's in-process hub (tests,
//                      several endpoints in one process; monotonic time)
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dsarl/bus/bus.hpp"

namespace dsarl::sim {

struct BusOpenOptions {
  bool fd = false;                 // CAN FD frames where the bus carries them
  std::vector<BusFilter> filters;  // empty: everything
  bool receive_errors = false;     // error frames (CAN_RAW_ERR_FILTER)
};

// Throws std::invalid_argument for a malformed spec (naming the forms it
// takes) and std::runtime_error when the bus cannot be opened.
std::unique_ptr<Bus> open_bus(const std::string& spec, const BusOpenOptions& options = {});

}  // namespace dsarl::sim
