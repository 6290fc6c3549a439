// The firmware's main loop over any Bus, as a board would run it: answer
// frames as they arrive, run the period work (missed periods, safe stop,
// status) at absolute CLOCK_MONOTONIC deadlines, report every failed send to
// the core (counted as a transmit fault) and latch a receive error as a bus
// fault. Used by the real-time mode's firmware thread and by the firmware
// program on SocketCAN.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dsarl/bus/bus.hpp"
#include "dsarl/runtime/firmware/firmware_core.hpp"

namespace dsarl::sim {

struct FirmwareLoopOptions {
  double period_s = 0.25;
  double first_deadline_s = 0.0;  // CLOCK_MONOTONIC seconds of the first period boundary (0: now + period)
};

struct FirmwareLoopReport {
  std::vector<double> lateness_us;  // period wake-up minus deadline
  std::uint64_t periods = 0;
  std::uint64_t frames_received = 0;
  std::uint64_t send_failures = 0;
  std::uint64_t receive_errors = 0;
  std::string last_error;  // the last send or receive failure
};

// Called after each frame the firmware sent, with the monotonic time.
using SentFrameHook = std::function<void(const can::Frame& sent, double monotonic_s)>;

// Runs until `stop` is set (checked at least once per period).
FirmwareLoopReport run_firmware_loop(Bus& bus, fw::FirmwareCore<>& core, const FirmwareLoopOptions& options,
                                     const std::atomic<bool>& stop, const SentFrameHook& on_sent = {});

// The IDs each side consumes, as exact kernel filters.
std::vector<BusFilter> firmware_receive_filters(std::uint8_t node);  // reset and snapshot frames
std::vector<BusFilter> plant_receive_filters(std::uint8_t node);     // command, status, reject counters

double monotonic_now_s();
// A receive timeout covering dt_s (rounded up; 0 for a past deadline).
std::int64_t to_timeout_us(double dt_s);
void sleep_until_monotonic(double t_s);

}  // namespace dsarl::sim
