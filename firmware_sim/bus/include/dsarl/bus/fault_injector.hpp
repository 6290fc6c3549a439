// Fault injection on the plant's snapshot traffic, one definition for every
// plant: the in-process firmware-in-the-loop policy (plant.hpp) and the bus
// plant that drives a dsarl-firmware process over SocketCAN (bus_plant.hpp).
// Each period the plant hands over the snapshot it would send; the injector
// returns the frames that go on the bus instead, in order.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dsarl/runtime/can/can_protocol.hpp"

namespace dsarl::sim {

// Faults the plant can inject into one period's snapshot.
enum class FaultKind : std::uint8_t {
  kNone,
  kDrop,       // the whole snapshot is not sent
  kDropFrame,  // one human track frame is missing
  kDelay,      // the snapshot is sent one period late (after the next one)
  kDuplicate,  // one frame is sent twice
  kReorder,    // two human tracks swapped in transit (CRC must catch it)
  kCorrupt,    // one bit of one frame flipped
  kStale,      // a valid, newly sequenced snapshot of old data with its old timestamp
  kFlood,      // a burst of frames with unrelated IDs before the snapshot
  kBusOff,     // an error frame CAN_ERR_FLAG | CAN_ERR_BUSOFF
  kReset,      // a Reset frame after the snapshot
};
const char* to_string(FaultKind k);
bool parse_fault_kind(const std::string& s, FaultKind& out);

struct FaultWindow {
  FaultKind kind = FaultKind::kNone;
  int first_step = 0;  // episode step (0-based) where it starts
  int steps = 1;       // how many consecutive steps
};

// KIND@STEP or KIND@STEP+COUNT, e.g. drop@10+3 (the --fault option of `dsarl
// fil` and dsarl-plant); throws std::invalid_argument naming the option.
FaultWindow parse_fault_window(const std::string& s);

// Whether the firmware answers a snapshot sent under this fault (kNone and
// kFlood: yes; every other kind damages, withholds or outdates it, or
// latches a fault).
bool fault_expects_answer(FaultKind k);

// Shared by every plant's options (FilOptions, the bus plant).
inline constexpr int kDefaultFloodFrames = 200;
inline constexpr int kDefaultStaleAgePeriods = 4;

struct FaultInjectorOptions {
  std::uint8_t node = 0;
  bool fd = false;                                  // CAN FD framing of snapshots
  double period_s = 0.25;                           // kStale data is stamped this many periods old
  int flood_frames = kDefaultFloodFrames;           // frames per kFlood period
  int stale_age_periods = kDefaultStaleAgePeriods;  // how old kStale data is
  std::vector<FaultWindow> faults;                  // applied in every episode
};

// One period's plant traffic with the fault applied, in bus order. Error
// frames (can::kErrFlag) come from outside the nodes: the in-process bus
// injects them, SocketCAN writes them from user space.
struct InjectedPeriod {
  FaultKind fault = FaultKind::kNone;
  std::vector<can::Frame> frames;
  int snapshots = 0;  // whole snapshots among the frames (a late one included)
};

class FaultInjector {
 public:
  explicit FaultInjector(FaultInjectorOptions options);
  void begin_episode();  // step 0, nothing delayed, no history
  // This period's snapshot in, the frames to send out; advances one step.
  InjectedPeriod next(const can::Snapshot& snapshot);
  const FaultInjectorOptions& options() const { return options_; }

 private:
  std::vector<can::Frame> encode(const can::Snapshot& s) const;

  FaultInjectorOptions options_;
  int step_ = 0;
  std::vector<can::Frame> delayed_;
  std::vector<can::Snapshot> history_;  // recent snapshots for kStale
};

}  // namespace dsarl::sim
