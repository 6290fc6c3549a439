// The bus interface firmware and plant talk through, and its in-process
// implementation. SocketCAN is the other implementation (socketcan_bus.hpp); both keep
// kernel filter semantics (a frame passes if id & mask == filter.id & mask)
// and report errors instead of hiding them.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "dsarl/runtime/can/can_protocol.hpp"

namespace dsarl::sim {

struct BusFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;  // 0: everything
  bool matches(std::uint32_t frame_id) const { return (frame_id & mask) == (id & mask); }
};

// Exact 11-bit match for one node's IDs of a message type (the RTR/EFF bits
// in the mask so an extended ID with the same low bits does not pass).
inline BusFilter exact_filter(std::uint32_t id) { return {id, can::kEffFlag | can::kRtrFlag | can::kSffMask}; }

enum class ReceiveStatus : std::uint8_t { kFrame, kTimeout, kError };

struct Received {
  ReceiveStatus status = ReceiveStatus::kTimeout;
  can::Frame frame{};
  double timestamp_s = 0.0;  // receive time on the bus's clock
  std::string error;         // kError: what happened
};

struct BusStats {
  std::uint64_t sent = 0;
  std::uint64_t received = 0;
  std::uint64_t filtered_out = 0;
  std::uint64_t send_errors = 0;
  std::uint64_t receive_drops = 0;  // frames the kernel dropped from a full receive queue (SocketCAN)
};

class Bus {
 public:
  virtual ~Bus() = default;
  // Replaces the receive filters (empty: receive everything). Error frames
  // pass only with receive_errors on, as CAN_RAW_ERR_FILTER does.
  virtual void set_filters(const std::vector<BusFilter>& filters, bool receive_errors) = 0;
  // false and *error set if the frame could not be sent (counted, never ignored).
  virtual bool send(const can::Frame& frame, std::string* error) = 0;
  // Waits up to timeout_us for a frame (0: poll).
  virtual Received receive(std::int64_t timeout_us) = 0;
  virtual BusStats stats() const = 0;
};

// A bus inside one process: every endpoint sees every frame the others send
// (no echo to the sender, like CAN_RAW's default), in send order.
// - Virtual time (default, lockstep): set_time() by whoever drives the
//   simulation; single-threaded use is deterministic.
// - Monotonic time (real-time mode): timestamps from CLOCK_MONOTONIC, and
//   receive() waits up to its timeout; endpoints may live in different threads.
class InProcessBusHub : public std::enable_shared_from_this<InProcessBusHub> {
 public:
  static std::shared_ptr<InProcessBusHub> create() { return std::shared_ptr<InProcessBusHub>(new InProcessBusHub()); }
  std::unique_ptr<Bus> open_endpoint();
  void set_time(double t_s) { time_s_ = t_s; }
  double time() const;
  void use_monotonic_clock() { monotonic_ = true; }
  // Sees every frame put on the bus (for logs): (time, frame).
  void set_tap(std::function<void(double, const can::Frame&)> tap) { tap_ = std::move(tap); }
  // Puts a frame on the bus as if from outside (error frames, injected traffic).
  void inject(const can::Frame& frame) { deliver(frame, nullptr); }
  std::uint64_t frames_on_bus() {
    std::lock_guard<std::mutex> lock(mutex_);
    return frames_;
  }

 private:
  InProcessBusHub() = default;
  friend class InProcessEndpoint;
  struct Queue;
  void deliver(const can::Frame& frame, Queue* from);
  std::mutex mutex_;  // guards the queues, the tap and the counters
  std::vector<Queue*> queues_;
  std::function<void(double, const can::Frame&)> tap_;
  double time_s_ = 0.0;
  bool monotonic_ = false;
  std::uint64_t frames_ = 0;
};

}  // namespace dsarl::sim
