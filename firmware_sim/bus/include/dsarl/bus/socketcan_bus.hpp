// The Bus over Linux SocketCAN (CAN_RAW): one non-blocking socket bound to
// one interface (vcan0, can0, ...).
// - Filters go to the kernel (CAN_RAW_FILTER) and are set before bind; a
//   later set_filters() also re-checks queued frames in user space, since
//   the kernel's filters are not retroactive.
// - Error frames (CAN_RAW_ERR_FILTER) arrive as frames with can::kErrFlag,
//   which the firmware core latches as faults.
// - Receive timestamps come from SO_TIMESTAMP (recvmsg), in seconds of
//   CLOCK_REALTIME; the kernel's receive-queue drop count from SO_RXQ_OVFL.
// - A failed send (ENOBUFS after a short POLLOUT wait, a down link, a frame
//   too long for the device's MTU) returns false with the reason and counts.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dsarl/bus/bus.hpp"

namespace dsarl::sim {

struct SocketCanOptions {
  bool fd = false;                 // CAN_RAW_FD_FRAMES (needs a device MTU of 72)
  std::vector<BusFilter> filters;  // empty: everything (set before bind)
  bool receive_errors = false;     // CAN_RAW_ERR_FILTER = CAN_ERR_MASK
  bool receive_own = false;        // CAN_RAW_RECV_OWN_MSGS (tests)
  int send_wait_ms = 20;           // POLLOUT wait after ENOBUFS/EAGAIN before giving up
  int receive_buffer_bytes = 0;    // SO_RCVBUF; 0: the kernel's default
};

// Opens and binds a CAN_RAW socket on `interface_name`. Throws
// std::runtime_error naming the interface (and, when it does not exist, the
// commands that create a vcan one) or the failing call.
std::unique_ptr<Bus> open_socketcan_bus(const std::string& interface_name, const SocketCanOptions& options = {});

// Whether this kernel has CAN_RAW sockets at all; *why says what failed.
bool socketcan_supported(std::string* why = nullptr);

}  // namespace dsarl::sim
