// Bus logs in candump -L format, one frame a line:
//   (SECONDS.MICROSECONDS) IFACE ID#DATA
// as can-utils' candump, canplayer and python-can's can.LogReader read them:
//   (0000000000.250000) vcan0 021#<16 hex digits>   classic, 11-bit ID (3 hex digits)
//   (0000000000.250000) vcan0 101##0<48 hex digits> CAN FD: "##", flags nibble, data
//   (0000000000.250000) vcan0 12345678#00           29-bit ID (8 hex digits)
//   (0000000000.250000) vcan0 20000040#<16 digits>  error frame: CAN_ERR_FLAG in an 8-digit ID
//   (0000000000.250000) vcan0 123#R                 remote request (R, then the length if > 0)
// Host side only (the board writes no logs).
#pragma once

#include <cstdint>
#include <fstream>
#include <istream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "dsarl/runtime/can/can_protocol.hpp"

namespace dsarl::sim {

// A line that is not a candump -L frame. Reading a file, the message starts
// with "FILE:LINE: ".
class CandumpParseError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct CandumpRecord {
  std::int64_t time_us = 0;  // the line's time stamp, exactly (SECONDS * 1e6 + MICROSECONDS)
  std::string interface;
  can::Frame frame;
  double time_s() const { return static_cast<double>(time_us) * 1e-6; }
};

// The frame part of a line, "ID#DATA" (what cansend takes, too). Throws
// std::invalid_argument for a frame no log line can hold (an 11-bit frame
// with ID bits above 0x7FF, a classic frame longer than 8 bytes, an FD length
// that is no FD length, an FD remote or error frame).
std::string format_candump_frame(const can::Frame& f);

// A whole line without the newline. `time_s` is rounded to the microsecond;
// negative or non-finite times and interface names that are empty or hold
// white space throw std::invalid_argument.
std::string format_candump_line(double time_s, std::string_view interface, const can::Frame& f);

// One line (trailing white space and a python-can " R"/" T" direction
// suffix allowed). Throws CandumpParseError saying what is wrong.
CandumpRecord parse_candump_line(std::string_view line);
can::Frame parse_candump_frame(std::string_view text);

// Every frame of a log; blank lines are skipped. `name` goes into errors.
std::vector<CandumpRecord> read_candump_log(std::istream& in, const std::string& name);
std::vector<CandumpRecord> read_candump_log(const std::string& path);

// Writes every frame it is given to a log file (truncated on open). The bus
// tees its traffic into one of these.
class CandumpLogWriter {
 public:
  explicit CandumpLogWriter(const std::string& path, std::string interface = "vcan0");

  // Throws std::invalid_argument for an unloggable frame or time (see
  // format_candump_line), std::runtime_error if the file cannot be written.
  void write(double time_s, const can::Frame& f);
  void flush();

  std::uint64_t frames_written() const { return frames_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string interface_;
  std::ofstream out_;
  std::uint64_t frames_ = 0;
};

}  // namespace dsarl::sim
