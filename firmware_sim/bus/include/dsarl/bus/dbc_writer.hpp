// The DBC files outside tools (CANdb++, SavvyCAN, cantools, canmatrix,
// python-can, Wireshark) read, written from the one definition of the
// protocol: can::kMessages (runtime/include/dsarl/runtime/can/can_protocol.hpp).
// `dsarl dbc` writes them; dsarl.dbc and dsarl_fd.dbc in the repository are
// node 0's, and a test holds them equal to this writer's output.
// Host side only.
#pragma once

#include <string>

namespace dsarl::sim {

struct DbcOptions {
  // The node whose IDs the file lists (0..15), or kAllNodes: one file with
  // every node's, message names suffixed "_N" (DBC names must be unique).
  int node = 0;
  // CAN FD framing of the snapshot (PROTOCOL.md, "CAN FD variant"): RobotMotion
  // as one 24-byte frame holding the three robot records, HumanTrack frames of
  // 8 record slots, VFrameFormat StandardCAN_FD on them; RobotGoal and
  // RobotParams do not travel on their own. The other messages stay classic.
  bool fd = false;
};
inline constexpr int kAllNodes = -1;

// The whole file. Throws std::invalid_argument for a node outside 0..15.
std::string write_dbc(const DbcOptions& options);

// raw * factor in the shortest exact decimal ("0.002" * -32768 = "-65.536"),
// as the DBC's ranges are written. `factor` is a plain decimal ("10", "0.005").
std::string dbc_physical(long long raw, const char* factor);

}  // namespace dsarl::sim
