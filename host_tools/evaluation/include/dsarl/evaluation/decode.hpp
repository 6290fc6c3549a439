// `dsarl decode LOG`: a candump -L bus log, frame by frame, with message
// names, nodes and physical values (can_protocol.hpp's table), command and
// reset CRCs checked, snapshots checked at their commit against the records
// seen before it, and a count of frames per message at the end.
#pragma once

#include <cstdint>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "dsarl/bus/candump_log.hpp"
#include "dsarl/runtime/can/can_protocol.hpp"

namespace dsarl::tools {

// A physical value from a raw signal value and the table's factor string
// ("0.002", "10"), exact: raw * factor printed with the factor's decimals.
std::string physical_value(std::int32_t raw, const char* factor);

// Per-message tallies. Keys: message names (kMessages), "unknown", "error".
struct MessageTally {
  std::uint64_t frames = 0;
  std::uint64_t bad = 0;  // CRC or field check failed, wrong length, incomplete snapshot
};

struct DecodeSummary {
  std::uint64_t frames_read = 0;
  std::uint64_t frames_shown = 0;  // after the node filter
  std::map<std::string, MessageTally> per_message;
};

// Decodes frames one after the other; remembers each node's snapshot
// records so a SnapshotCommit can be checked (records, count, CRC).
class FrameDecoder {
 public:
  // The frame's description: one line, plus indented lines for the records
  // of an FD frame. No trailing newline.
  std::string decode(const can::Frame& f);
  const std::map<std::string, MessageTally>& tallies() const { return tallies_; }

 private:
  struct NodeSnapshot {
    int robot_records = 0;  // 0..3 seen in order since the last commit
    bool out_of_order = false;
    std::vector<std::uint8_t> robot;   // 8 bytes a record
    std::vector<std::uint8_t> humans;  // 8 bytes a record (FD: padding slots included)
  };
  std::string decode_known(const can::MessageSpec& m, const can::Frame& f, MessageTally& t);
  std::string check_commit(std::uint8_t node, const can::Frame& f, MessageTally& t);
  void note_record(std::uint8_t node, can::MessageType type, const std::uint8_t* record8);

  NodeSnapshot snapshots_[can::kMaxNode + 1];
  std::map<std::string, MessageTally> tallies_;
};

struct DecodeOptions {
  int node = -1;  // -1: every node; else only that node's frames (error frames are always shown)
};

// Reads `path` (candump -L; a malformed line throws sim::CandumpParseError
// naming FILE:LINE) and writes one description per frame, then the summary.
DecodeSummary decode_log(const std::string& path, std::ostream& out, const DecodeOptions& options = {});
DecodeSummary decode_records(const std::vector<sim::CandumpRecord>& records, std::ostream& out,
                             const DecodeOptions& options = {});

}  // namespace dsarl::tools
