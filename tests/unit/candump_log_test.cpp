// candump -L logs (firmware_sim/candump_log.hpp): the exact line format,
// parse round trips, clear errors for malformed lines, the writer; python-can's
// can.LogReader reading what we wrote; and `decode_records` over a log.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "can_examples.hpp"
#include "dsarl/bus/candump_log.hpp"
#include "dsarl/evaluation/decode.hpp"
#include "dsarl/runtime/can/can_protocol.hpp"

namespace {

using dsarl::can::Frame;
using namespace dsarl::sim;
namespace can = dsarl::can;

Frame frame(std::uint32_t id, std::vector<std::uint8_t> data, bool fd = false) {
  Frame f{};
  f.id = id;
  f.fd = fd;
  f.len = static_cast<std::uint8_t>(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) f.data[i] = data[i];
  return f;
}

std::filesystem::path temp_dir() {
  static const std::filesystem::path d = [] {
    auto p = std::filesystem::temp_directory_path() / ("dsarl_candump_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    return p;
  }();
  return d;
}

void expect_same_frame(const Frame& a, const Frame& b, const std::string& where) {
  EXPECT_EQ(a.id, b.id) << where;
  EXPECT_EQ(a.len, b.len) << where;
  EXPECT_EQ(a.fd, b.fd) << where;
  EXPECT_EQ(0, std::memcmp(a.data, b.data, a.len)) << where;
}

TEST(CandumpFormat, LinesAreWhatCandumpDashLWrites) {
  EXPECT_EQ(format_candump_line(0.25, "vcan0", frame(0x021, {0xFA, 0x00, 0x9C, 0xFF, 0x11, 0x05, 0x03, 0x5A})),
            "(0000000000.250000) vcan0 021#FA009CFF1105035A");
  EXPECT_EQ(format_candump_line(1436509052.249713, "can0", frame(0x7FF, {})), "(1436509052.249713) can0 7FF#");
  EXPECT_EQ(format_candump_line(0, "can0", frame(0x12345678 | can::kEffFlag, {0xab})),
            "(0000000000.000000) can0 12345678#AB");
  EXPECT_EQ(format_candump_line(2.5, "can1", frame(0x101, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}, true)),
            "(0000000002.500000) can1 101##00102030405060708090A0B0C");
  EXPECT_EQ(format_candump_line(3, "can0",
                                frame(can::kErrFlag | can::kErrBusOff | can::kErrCrtl, {0, 0x10, 0, 0, 0, 0, 0, 0})),
            "(0000000003.000000) can0 20000044#0010000000000000");
  EXPECT_EQ(format_candump_frame(frame(0x123 | can::kRtrFlag, {})), "123#R");
  Frame rtr = frame(0x123 | can::kRtrFlag, {});
  rtr.len = 5;
  EXPECT_EQ(format_candump_frame(rtr), "123#R5");
  EXPECT_EQ(format_candump_frame(frame(0x100, {}, true)), "100##0");
}

TEST(CandumpFormat, TimesRoundToTheMicrosecondAndBadInputThrows) {
  EXPECT_EQ(format_candump_line(1.0000004, "c", frame(1, {})).substr(0, 19), "(0000000001.000000)");
  EXPECT_EQ(format_candump_line(1.0000006, "c", frame(1, {})).substr(0, 19), "(0000000001.000001)");
  EXPECT_EQ(format_candump_line(0.9999996, "c", frame(1, {})).substr(0, 19), "(0000000001.000000)");
  EXPECT_EQ(format_candump_line(12345.678901, "c", frame(1, {})).substr(0, 19), "(0000012345.678901)");
  EXPECT_THROW(format_candump_line(-0.001, "c", frame(1, {})), std::invalid_argument);
  EXPECT_THROW(format_candump_line(std::nan(""), "c", frame(1, {})), std::invalid_argument);
  EXPECT_THROW(format_candump_line(INFINITY, "c", frame(1, {})), std::invalid_argument);
  EXPECT_THROW(format_candump_line(0, "", frame(1, {})), std::invalid_argument);
  EXPECT_THROW(format_candump_line(0, "can 0", frame(1, {})), std::invalid_argument);
  EXPECT_THROW(format_candump_frame(frame(0x800, {})), std::invalid_argument);  // 11-bit ID out of range
  Frame long_classic = frame(0x100, {});
  long_classic.len = 9;
  EXPECT_THROW(format_candump_frame(long_classic), std::invalid_argument);
  Frame odd_fd = frame(0x100, {}, true);
  odd_fd.len = 9;
  EXPECT_THROW(format_candump_frame(odd_fd), std::invalid_argument);
  EXPECT_THROW(format_candump_frame(frame(can::kErrFlag, {}, true)), std::invalid_argument);
}

TEST(CandumpParse, EveryKindOfFrameRoundTrips) {
  std::mt19937 rng(7);
  std::vector<Frame> frames;
  for (int len = 0; len <= 8; ++len)
    frames.push_back(frame(static_cast<std::uint32_t>(rng() & 0x7FF), std::vector<std::uint8_t>(len, 0)));
  for (int len : {0, 1, 7, 8, 12, 16, 20, 24, 32, 48, 64})
    frames.push_back(frame(0x130 + static_cast<std::uint32_t>(len % 16), std::vector<std::uint8_t>(len, 0), true));
  frames.push_back(frame(0x1FFFFFFF | can::kEffFlag, {1, 2, 3}));
  frames.push_back(frame(0x00000000 | can::kEffFlag, {}));
  frames.push_back(frame(can::kErrFlag | 0x80, {0, 0, 0, 0, 0, 0, 0, 0}));
  frames.push_back(frame(0x7FF | can::kRtrFlag, {}));
  Frame rtr8 = frame(0x10 | can::kRtrFlag, {});
  rtr8.len = 8;
  frames.push_back(rtr8);
  for (Frame& f : frames) {
    if ((f.id & can::kRtrFlag) == 0) {
      for (int i = 0; i < f.len; ++i) f.data[i] = static_cast<std::uint8_t>(rng());
    }
  }
  std::int64_t t = 0;
  for (const Frame& f : frames) {
    t += 123457;
    const std::string line = format_candump_line(static_cast<double>(t) * 1e-6, "vcan0", f);
    const CandumpRecord r = parse_candump_line(line);
    EXPECT_EQ(r.time_us, t) << line;
    EXPECT_EQ(r.interface, "vcan0");
    expect_same_frame(r.frame, f, line);
    EXPECT_EQ(format_candump_line(r.time_s(), r.interface, r.frame), line);
  }
}

TEST(CandumpParse, AcceptsWhatOtherToolsWrite) {
  // python-can's writer adds a direction; lower-case hex; CRLF; FD flags (BRS).
  CandumpRecord r = parse_candump_line("(1.000000) can0 01a#ab T\r\n");
  EXPECT_EQ(r.time_us, 1000000);
  EXPECT_EQ(r.frame.id, 0x01Au);
  EXPECT_EQ(r.frame.len, 1);
  EXPECT_EQ(r.frame.data[0], 0xAB);
  r = parse_candump_line("(0000000005.000001)   can0   101##1" + std::string(24, '0'));
  EXPECT_TRUE(r.frame.fd);
  EXPECT_EQ(r.frame.len, 12);
  EXPECT_EQ(r.time_us, 5000001);
}

TEST(CandumpParse, MalformedLinesSayWhatIsWrong) {
  struct Bad {
    const char* line;
    const char* mention;
  };
  const Bad cases[] = {
      {"", "expected '(SECONDS.MICROSECONDS) IFACE ID#DATA'"},
      {"vcan0 123#00", "expected"},
      {"(0.25) vcan0 123#00", "6 digits of microseconds"},
      {"0.250000 vcan0 123#00", "time stamp"},
      {"(x.250000) vcan0 123#00", "time stamp"},
      {"(0.250000) vcan0 123#00 extra", "expected"},
      {"(0.250000) vcan0 12300", "no '#'"},
      {"(0.250000) vcan0 12G#00", "not hexadecimal"},
      {"(0.250000) vcan0 1234#00", "3 hex digits (11-bit) or 8"},
      {"(0.250000) vcan0 800#00", "above 7FF"},
      {"(0.250000) vcan0 E0000000#00", "above CAN_ERR_FLAG"},
      {"(0.250000) vcan0 40000000#00", "above 1FFFFFFF"},
      {"(0.250000) vcan0 123#0", "odd number"},
      {"(0.250000) vcan0 123#0011223344556677889", "odd number"},
      {"(0.250000) vcan0 123#001122334455667788", "at most 8 in a classic frame"},
      {"(0.250000) vcan0 123#zz", "bad data byte \"zz\""},
      {"(0.250000) vcan0 123##", "one hex digit of flags"},
      {"(0.250000) vcan0 123##x00", "one hex digit of flags"},
      {"(0.250000) vcan0 123##0001122334455667788", "FD lengths are"},
      {"(0.250000) vcan0 123#R9", "length digit 0..8"},
      {"(0.250000) vcan0 20000080##000", "marked as FD"},
  };
  for (const Bad& b : cases) {
    try {
      parse_candump_line(b.line);
      ADD_FAILURE() << "accepted: " << b.line;
    } catch (const CandumpParseError& e) {
      EXPECT_NE(std::string(e.what()).find(b.mention), std::string::npos) << b.line << " -> " << e.what();
    }
  }
}

TEST(CandumpParse, ReadingAFileNamesTheLineAndSkipsBlankLines) {
  std::istringstream ok("(0.000000) vcan0 011#52535421000000FF\n\n   \n(0.250000) vcan0 021#\n");
  EXPECT_EQ(read_candump_log(ok, "ok.log").size(), 2u);
  std::istringstream bad("(0.000000) vcan0 011#00\n\n(0.250000) vcan0 021#0\n");
  try {
    read_candump_log(bad, "bus.log");
    ADD_FAILURE() << "a malformed line was accepted";
  } catch (const CandumpParseError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("bus.log:3: ", 0), 0u) << e.what();
  }
  EXPECT_THROW(read_candump_log((temp_dir() / "missing.log").string()), std::invalid_argument);
}

TEST(CandumpWriter, WritesEveryFrameAndReadsBack) {
  const std::string path = (temp_dir() / "writer.log").string();
  std::vector<Frame> written;
  {
    CandumpLogWriter w(path, "vcan0");
    written.push_back(can::encode_reset(1));
    written.push_back(can::encode_command(1, can::VelocityCommand{250, -100, 17, 5, 3, can::CommandMode::kPolicy}));
    written.push_back(frame(can::kErrFlag | can::kErrBusOff, {0, 0, 0, 0, 0, 0, 0, 0}));
    for (std::size_t k = 0; k < written.size(); ++k) w.write(0.25 * static_cast<double>(k), written[k]);
    EXPECT_EQ(w.frames_written(), written.size());
    EXPECT_EQ(w.path(), path);
    EXPECT_THROW(w.write(-1.0, written[0]), std::invalid_argument);
    EXPECT_EQ(w.frames_written(), written.size()) << "a refused frame writes nothing";
  }
  const std::vector<CandumpRecord> back = read_candump_log(path);
  ASSERT_EQ(back.size(), written.size());
  for (std::size_t k = 0; k < back.size(); ++k) {
    EXPECT_EQ(back[k].time_us, static_cast<std::int64_t>(250000 * k));
    expect_same_frame(back[k].frame, written[k], std::to_string(k));
  }
  EXPECT_THROW(CandumpLogWriter("/nonexistent/dir/bus.log"), std::runtime_error);
  EXPECT_THROW(CandumpLogWriter(path, "two words"), std::invalid_argument);
}

// ------------------------------------------------- python-can LogReader --

constexpr const char* kPython = "/usr/bin/python3";

std::string run_command(const std::string& cmd, int& code) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) {
    code = -1;
    return out;
  }
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = pclose(p);
  code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

bool python_has_can() {
  int code = -1;
  run_command(std::string(kPython) + " -c 'import can'", code);
  return code == 0;
}

// One snapshot in each framing, a command, a reset, error frames, a 29-bit
// and an empty frame: every line kind the writer produces.
std::vector<Frame> mixed_frames() {
  can::Snapshot s{};
  s.motion = {0, -2000, 0, 0};
  s.goal = {0, 2000, 15708};
  s.params = {300, 1000};
  s.human_count = 9;
  for (int i = 0; i < 9; ++i) s.humans[i] = {static_cast<std::int16_t>(100 * i), -5, -2048, 2047, 30};
  s.sequence = 7;
  std::vector<Frame> frames;
  Frame buf[16];
  const int n = can::encode_snapshot(3, s, false, buf, 16);
  frames.insert(frames.end(), buf, buf + n);
  const int nfd = can::encode_snapshot(3, s, true, buf, 16);
  frames.insert(frames.end(), buf, buf + nfd);
  frames.push_back(can::encode_command(3, can::VelocityCommand{-1, 1, 0, 7, 14, can::CommandMode::kSafeStop}));
  frames.push_back(can::encode_reset(3));
  frames.push_back(frame(can::kErrFlag | 0x80, {0, 0, 0x08, 0, 0, 0, 0, 0}));  // bus error
  frames.push_back(frame(can::kErrFlag | can::kErrBusOff | can::kErrCrtl, {0, 0x20, 0, 0, 0, 0, 0, 0}));
  frames.push_back(frame(0x1ABCDEF0 | can::kEffFlag, {0xDE, 0xAD}));
  frames.push_back(frame(0x7FF, {}));
  return frames;
}

std::string write_log(const char* name, const std::vector<Frame>& frames) {
  const std::string path = (temp_dir() / name).string();
  CandumpLogWriter w(path, "vcan0");
  for (std::size_t k = 0; k < frames.size(); ++k) w.write(1.5 + 0.001 * static_cast<double>(k), frames[k]);
  return path;
}

TEST(CandumpPython, CanLogReaderParsesOurLog) {
  if (!python_has_can()) {
    GTEST_SKIP() << kPython << " cannot import can (apt-get install python3-can; .ci/deps.sh installs it)";
  }
  const std::vector<Frame> frames = mixed_frames();
  const std::string path = write_log("python.log", frames);
  const std::string script = (temp_dir() / "read_log.py").string();
  std::ofstream(script) << R"(import json, sys
import can
for m in can.LogReader(sys.argv[1]):
    print(json.dumps({"t": m.timestamp, "id": m.arbitration_id, "ext": m.is_extended_id, "err": m.is_error_frame,
                      "fd": m.is_fd, "dlc": m.dlc, "data": bytes(m.data or b"").hex(), "ch": m.channel}))
)";
  int code = -1;
  const std::string out = run_command(std::string(kPython) + " " + script + " " + path, code);
  ASSERT_EQ(code, 0) << out;
  std::istringstream lines(out);
  std::size_t k = 0;
  for (std::string line; std::getline(lines, line); ++k) {
    ASSERT_LT(k, frames.size()) << "python-can read more messages than we wrote:\n" << out;
    const nlohmann::json m = nlohmann::json::parse(line);
    const Frame& f = frames[k];
    const std::string where = "message " + std::to_string(k) + ": " + line;
    EXPECT_NEAR(m["t"].get<double>(), 1.5 + 0.001 * static_cast<double>(k), 1e-9) << where;
    if (f.id & can::kErrFlag) {
      // python-can 4.1 reports an error frame only when the bus-error class
      // bit is set; otherwise it reads the line as a 29-bit frame.
      if (f.id & 0x80) {
        EXPECT_TRUE(m["err"].get<bool>()) << where;
      } else if (!m["err"].get<bool>()) {
        EXPECT_EQ(m["id"].get<std::uint32_t>(), f.id & 0x1FFFFFFFU) << where;
      }
      continue;
    }
    char hex[2 * 64 + 1] = {};
    for (int i = 0; i < f.len; ++i) std::snprintf(hex + 2 * i, 3, "%02x", static_cast<unsigned>(f.data[i]));
    EXPECT_FALSE(m["err"].get<bool>()) << where;
    EXPECT_EQ(m["id"].get<std::uint32_t>(), f.id & 0x1FFFFFFFU) << where;
    EXPECT_EQ(m["ext"].get<bool>(), (f.id & can::kEffFlag) != 0) << where;
    EXPECT_EQ(m["fd"].get<bool>(), f.fd) << where;
    EXPECT_EQ(m["dlc"].get<int>(), f.len) << where;
    EXPECT_EQ(m["data"].get<std::string>(), std::string(hex)) << where;
    EXPECT_EQ(m["ch"].get<std::string>(), "vcan0") << where;
  }
  EXPECT_EQ(k, frames.size()) << "python-can read fewer messages than we wrote:\n" << out;
}

// can-utils' own reader: log2asc converts our log to Vector ASC.
TEST(CandumpCanUtils, Log2ascReadsEveryLine) {
  constexpr const char* kLog2asc = "/usr/bin/log2asc";
  if (!std::filesystem::exists(kLog2asc))
    GTEST_SKIP() << kLog2asc << " missing (apt-get install can-utils; .ci/deps.sh installs it)";
  const std::vector<Frame> frames = mixed_frames();
  const std::string path = write_log("log2asc.log", frames);
  int code = -1;
  const std::string out = run_command(std::string(kLog2asc) + " -I " + path + " vcan0", code);
  ASSERT_EQ(code, 0) << out;
  int classic = 0, fd = 0, errors = 0, extended = 0;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    if (line.find("ErrorFrame") != std::string::npos) ++errors;
    if (line.find("CANFD") != std::string::npos) ++fd;
    if (line.find(" Rx   d ") != std::string::npos) ++classic;
    if (line.find("1ABCDEF0x") != std::string::npos) ++extended;
  }
  int want_fd = 0, want_err = 0;
  for (const Frame& f : frames) {
    want_fd += f.fd ? 1 : 0;
    want_err += (f.id & can::kErrFlag) ? 1 : 0;
  }
  EXPECT_EQ(fd, want_fd) << out;
  EXPECT_EQ(errors, want_err) << out;
  EXPECT_EQ(classic, static_cast<int>(frames.size()) - want_fd - want_err) << out;
  EXPECT_EQ(extended, 1) << out;
  EXPECT_NE(out.find("Rx   d 8 00 00 FB FF 00 F8 7F 1E"), std::string::npos)
      << "bytes of the first HumanTrack record:\n"
      << out;
}

// ------------------------------------------------------------- decoding --

TEST(CanDecode, PhysicalValuesAreExactDecimals) {
  using dsarl::tools::physical_value;
  EXPECT_EQ(physical_value(-2048, "0.005"), "-10.240");
  EXPECT_EQ(physical_value(2047, "0.005"), "10.235");
  EXPECT_EQ(physical_value(-1, "0.002"), "-0.002");
  EXPECT_EQ(physical_value(0, "0.001"), "0.000");
  EXPECT_EQ(physical_value(15708, "0.0001"), "1.5708");
  EXPECT_EQ(physical_value(65535, "10"), "655350");
  EXPECT_EQ(physical_value(-32768, "0.002"), "-65.536");
  EXPECT_EQ(physical_value(42, "1"), "42");
  EXPECT_THROW(physical_value(1, "1e-3"), std::invalid_argument);
  EXPECT_THROW(physical_value(1, ""), std::invalid_argument);
  EXPECT_THROW(physical_value(1, "0.0.1"), std::invalid_argument);
  for (const can::MessageSpec& m : can::kMessages) {
    for (int i = 0; i < m.signal_count; ++i)
      EXPECT_NO_THROW(physical_value(1, m.signals[i].factor)) << m.signals[i].name;
  }
}

std::vector<CandumpRecord> records_of(const std::vector<Frame>& frames) {
  std::vector<CandumpRecord> r;
  for (std::size_t k = 0; k < frames.size(); ++k)
    r.push_back({static_cast<std::int64_t>(k) * 1000, "vcan0", frames[k]});
  return r;
}

TEST(CanDecode, PrintsSignalsWithUnitsChecksCrcsAndSnapshots) {
  std::vector<Frame> frames;
  Frame buf[8];
  const can::Snapshot s = can::test::protocol_example_snapshot();
  int n = can::encode_snapshot(1, s, false, buf, 8);
  frames.insert(frames.end(), buf, buf + n);
  n = can::encode_snapshot(1, s, true, buf, 8);
  frames.insert(frames.end(), buf, buf + n);
  n = can::encode_snapshot(2, s, false, buf, 8);
  buf[4].data[0] ^= 0x01;  // a corrupted human record: the commit's CRC no longer matches
  frames.insert(frames.end(), buf, buf + n);
  Frame cmd = can::encode_command(1, can::VelocityCommand{250, -100, 17, 5, 3, can::CommandMode::kPolicy});
  frames.push_back(cmd);
  cmd.data[0] ^= 0x80;
  frames.push_back(cmd);
  frames.push_back(can::encode_reset(1));
  frames.push_back(frame(can::kErrFlag | can::kErrBusOff, {0, 0, 0, 0, 0, 0, 0, 0}));
  frames.push_back(frame(0x7FF, {0x01, 0x02}));
  frames.push_back(frame(0x021, {1, 2, 3}));  // a command of the wrong length

  std::ostringstream out;
  const dsarl::tools::DecodeSummary sum = dsarl::tools::decode_records(records_of(frames), out);
  const std::string text = out.str();
  for (const char* expected : {
           "0.000000 vcan0 101 RobotMotion node 1: RobotPx=0.000 m RobotPy=-4.000 m RobotVx=0.000 m/s RobotVy=0.000 "
           "m/s\n",
           "RobotGoal node 1: GoalX=0.000 m GoalY=4.000 m RobotTheta=1.5708 rad\n",
           "HumanTrack node 1: HumanPx=1.500 m HumanPy=0.000 m HumanVx=-0.500 m/s HumanVy=0.000 m/s HumanRadius=0.30 "
           "m\n",
           "SnapshotCommit node 1: SnapSequence=1 SnapHumanCount=2 SnapFlags=0x00 SnapTimestamp=250 ms",
           "; snapshot of 3 robot + 2 human records, crc ok\n",
           "RobotMotion node 1 (FD): robot records\n    [0] RobotMotion: RobotPx=0.000 m",
           "\n    [2] RobotParams: RobotRadius=0.300 m RobotVPref=1.000 m/s\n",
           "HumanTrack node 1 (FD): 2 record slots\n    [0] HumanPx=1.500 m",
           "SnapshotCommit node 2: ",
           "crc BAD (the records give 0x",
           "VelocityCommand node 1: CmdVx=0.250 m/s CmdVy=-0.100 m/s CmdAction=17 CmdSequenceEcho=5 CmdCounter=3 "
           "CmdMode=0 (policy) CmdCrc=0x",
           "; crc ok\n",
           "; crc BAD (expected 0x",
           "Reset node 1: ResetMagic=0x21545352 ResetCrc=0x",
           "; valid reset\n",
           "20000040 error frame: bus-off; data 00 00 00 00 00 00 00 00\n",
           "7FF unknown ID 0x7FF (type 0x7F, node 15); data 01 02\n",
           "VelocityCommand node 1: MALFORMED: 3 bytes, expected 8; data 01 02 03\n",
       }) {
    EXPECT_NE(text.find(expected), std::string::npos) << "missing: " << expected << "\nin:\n" << text;
  }
  EXPECT_EQ(sum.frames_read, frames.size());
  EXPECT_EQ(sum.frames_shown, frames.size());
  EXPECT_EQ(sum.per_message.at("SnapshotCommit").frames, 3u);
  EXPECT_EQ(sum.per_message.at("SnapshotCommit").bad, 1u);
  EXPECT_EQ(sum.per_message.at("VelocityCommand").frames, 3u);
  EXPECT_EQ(sum.per_message.at("VelocityCommand").bad, 2u);
  EXPECT_EQ(sum.per_message.at("HumanTrack").frames, 5u);
  EXPECT_EQ(sum.per_message.at("unknown").frames, 1u);
  EXPECT_EQ(sum.per_message.at("error").frames, 1u);
  EXPECT_NE(text.find("\nsummary: 21 frames read\n"), std::string::npos) << text;
  EXPECT_NE(text.find("  SnapshotCommit          3      1\n"), std::string::npos) << text;
}

TEST(CanDecode, SnapshotsWithMissingOrExtraRecordsAreIncomplete) {
  Frame buf[8];
  const int n = can::encode_snapshot(0, can::test::protocol_example_snapshot(), false, buf, 8);
  std::vector<Frame> frames(buf, buf + n);
  frames.erase(frames.begin() + 3);           // a lost HumanTrack frame
  frames.insert(frames.end(), buf, buf + 2);  // a snapshot started again, never committed...
  frames.insert(frames.end(), buf, buf + n);  // ...then a whole one
  std::ostringstream out;
  const auto sum = dsarl::tools::decode_records(records_of(frames), out);
  const std::string text = out.str();
  EXPECT_NE(text.find("snapshot INCOMPLETE: 3 robot records, 1 human records for a count of 2"), std::string::npos)
      << text;
  EXPECT_NE(text.find("RobotMotion node 0: RobotPx=0.000 m RobotPy=-4.000 m RobotVx=0.000 m/s RobotVy=0.000 m/s; the "
                      "previous snapshot had no commit"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("snapshot of 3 robot + 2 human records, crc ok"), std::string::npos) << text;
  EXPECT_EQ(sum.per_message.at("SnapshotCommit").bad, 1u);
}

TEST(CanDecode, StatusAndCountersAreNamedAndDecimal) {
  const std::vector<Frame> frames = {
      can::encode_status(4, can::FirmwareStatus{can::FirmwareState::kSafeStop, can::kFaultBusOff | can::kFaultTxFailure,
                                                123, 2, 300, 9}),
      can::encode_reject_counters(4, can::RejectCounters{1, 2, 3, 4, 5, 6, 7, 200}),
  };
  std::ostringstream out;
  dsarl::tools::decode_records(records_of(frames), out);
  EXPECT_NE(
      out.str().find(
          "FirmwareStatus node 4: FwState=3 (safe_stop) FwFaults=0x09 (bus-off, tx-failure) FwDecisionTime=1230 us "
          "FwDeadlineMisses=2 FwRejectedSnapshots=300 FwCounter=9\n"),
      std::string::npos)
      << out.str();
  EXPECT_NE(out.str().find(
                "RejectCounters node 4: RejCrc=1 RejSequence=2 RejIncomplete=3 RejStale=4 RejRange=5 RejMalformed=6 "
                "RejOverrun=7 RejTruncatedTracks=200\n"),
            std::string::npos)
      << out.str();
}

TEST(CanDecode, NodeFilterKeepsThatNodeAndErrorFrames) {
  std::vector<Frame> frames = {can::encode_reset(1), can::encode_reset(2),
                               frame(can::kErrFlag | 0x80, {0, 0, 0, 0, 0, 0, 0, 0}),
                               frame(0x1234 | can::kEffFlag, {})};
  std::ostringstream out;
  dsarl::tools::DecodeOptions o;
  o.node = 2;
  const auto sum = dsarl::tools::decode_records(records_of(frames), out, o);
  EXPECT_EQ(sum.frames_read, 4u);
  EXPECT_EQ(sum.frames_shown, 2u);
  EXPECT_EQ(out.str().find("Reset node 1"), std::string::npos);
  EXPECT_NE(out.str().find("Reset node 2"), std::string::npos);
  EXPECT_NE(out.str().find("error frame: bus-error"), std::string::npos);
  EXPECT_NE(out.str().find("summary: 4 frames read, 2 of node 2 or error frames"), std::string::npos) << out.str();
}

}  // namespace
