// The DBC files (`dsarl dbc`, firmware_sim/bus/src/dbc_writer.cpp) against
// the protocol's one definition, can::kMessages: the checked-in dsarl.dbc and
// dsarl_fd.dbc are the writer's output; every node's file, classic and FD,
// lists the table's messages and signals; every frame our encoder writes, for
// every node, decodes through its DBC to the values encoded; every value-table
// entry shows up in a decoded log. The DBC is read by a strict parser of its
// own here, so the writer and the check share no code.
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "can_examples.hpp"
#include "dsarl/bus/candump_log.hpp"
#include "dsarl/bus/dbc_writer.hpp"
#include "dsarl/runtime/can/can_protocol.hpp"

namespace {

using namespace dsarl::can;
using dsarl::sim::DbcOptions;
using dsarl::sim::write_dbc;

struct DbcSignal {
  std::string name, byte_order, sign, factor, offset, min, max, unit;
  int start = -1, length = -1;
  std::vector<std::string> receivers;
};
struct DbcMessage {
  std::uint32_t id = 0;
  std::string name, sender;
  int dlc = -1;
  std::vector<DbcSignal> signals;
};
struct Dbc {
  std::vector<std::string> nodes;
  std::vector<DbcMessage> messages;
  std::map<std::uint32_t, std::string> message_comments;
  std::map<std::pair<std::uint32_t, std::string>, std::string> signal_comments;
  bool cycle_time_defined = false;
  bool frame_format_defined = false;          // FD files: VFrameFormat and BusType
  std::string bus_type;                       // BA_ "BusType"
  std::map<std::uint32_t, int> frame_format;  // BA_ "VFrameFormat": 0 StandardCAN, 14 StandardCAN_FD
  std::map<std::uint32_t, int> cycle_ms;
  std::map<std::string, std::map<int, std::string>> value_tables;  // signal -> raw -> name
  std::vector<std::string> errors;
};

// Reads one line of the DBC left to right; any mismatch throws, so a line
// either is a statement exactly as we write them or is reported.
class LineCursor {
 public:
  explicit LineCursor(const std::string& line) : s_(line) {}
  bool starts_with(const char* lit) const { return s_.compare(pos_, std::strlen(lit), lit) == 0; }
  void lit(const char* lit) {
    if (!starts_with(lit)) fail(std::string("expected \"") + lit + "\"");
    pos_ += std::strlen(lit);
  }
  std::string word() {  // identifier or unsigned integer
    const std::size_t start = pos_;
    while (pos_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '_')) ++pos_;
    if (pos_ == start) fail("expected a name or number");
    return s_.substr(start, pos_ - start);
  }
  int integer() {
    const std::string w = word();
    if (w.find_first_not_of("0123456789") != std::string::npos) fail("expected an integer, got " + w);
    return std::stoi(w);
  }
  std::string number() {  // as written: -?digits[.digits]
    const std::size_t start = pos_;
    if (pos_ < s_.size() && s_[pos_] == '-') ++pos_;
    while (pos_ < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '.')) ++pos_;
    if (pos_ == start || s_[pos_ - 1] == '-') fail("expected a number");
    return s_.substr(start, pos_ - start);
  }
  char one_of(const char* chars) {
    if (pos_ >= s_.size() || std::strchr(chars, s_[pos_]) == nullptr) fail(std::string("expected one of ") + chars);
    return s_[pos_++];
  }
  std::string quoted() {
    lit("\"");
    const std::size_t close = s_.find('"', pos_);
    if (close == std::string::npos) fail("unterminated string");
    std::string q = s_.substr(pos_, close - pos_);
    pos_ = close + 1;
    return q;
  }
  bool at_end() const { return pos_ == s_.size(); }
  void end() {
    if (!at_end()) fail("unexpected \"" + s_.substr(pos_) + "\"");
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(what + " at column " + std::to_string(pos_ + 1));
  }
  const std::string& s_;
  std::size_t pos_ = 0;
};

void parse_dbc_line(const std::string& line, Dbc& dbc) {
  LineCursor c(line);
  if (c.starts_with("BO_ ")) {
    c.lit("BO_ ");
    DbcMessage msg;
    msg.id = static_cast<std::uint32_t>(c.integer());
    c.lit(" ");
    msg.name = c.word();
    c.lit(": ");
    msg.dlc = c.integer();
    c.lit(" ");
    msg.sender = c.word();
    c.end();
    dbc.messages.push_back(msg);
  } else if (c.starts_with(" SG_ ")) {
    if (dbc.messages.empty()) throw std::runtime_error("SG_ before any BO_");
    c.lit(" SG_ ");
    DbcSignal s;
    s.name = c.word();
    c.lit(" : ");
    s.start = c.integer();
    c.lit("|");
    s.length = c.integer();
    c.lit("@");
    s.byte_order = std::string(1, c.one_of("01"));
    s.sign = std::string(1, c.one_of("+-"));
    c.lit(" (");
    s.factor = c.number();
    c.lit(",");
    s.offset = c.number();
    c.lit(") [");
    s.min = c.number();
    c.lit("|");
    s.max = c.number();
    c.lit("] ");
    s.unit = c.quoted();
    c.lit(" ");
    s.receivers.push_back(c.word());
    while (!c.at_end()) {
      c.lit(",");
      s.receivers.push_back(c.word());
    }
    dbc.messages.back().signals.push_back(s);
  } else if (c.starts_with("CM_ BO_ ")) {
    c.lit("CM_ BO_ ");
    const auto id = static_cast<std::uint32_t>(c.integer());
    c.lit(" ");
    dbc.message_comments[id] = c.quoted();
    c.lit(";");
    c.end();
  } else if (c.starts_with("CM_ SG_ ")) {
    c.lit("CM_ SG_ ");
    const auto id = static_cast<std::uint32_t>(c.integer());
    c.lit(" ");
    const std::string sig = c.word();
    c.lit(" ");
    dbc.signal_comments[{id, sig}] = c.quoted();
    c.lit(";");
    c.end();
  } else if (c.starts_with("CM_ ")) {  // the file's and the nodes' comments
    c.lit("CM_ ");
    if (c.starts_with("BU_ ")) {
      c.lit("BU_ ");
      c.word();
      c.lit(" ");
    }
    c.quoted();
    c.lit(";");
    c.end();
  } else if (c.starts_with("BA_DEF_ BO_ \"VFrameFormat\" ENUM ")) {
    c.lit("BA_DEF_ BO_ \"VFrameFormat\" ENUM \"StandardCAN\",\"ExtendedCAN\",\"reserved\",\"J1939PG\"");
    for (int i = 0; i < 10; ++i) c.lit(",\"reserved\"");
    c.lit(",\"StandardCAN_FD\",\"ExtendedCAN_FD\";");
    c.end();
    dbc.frame_format_defined = true;
  } else if (c.starts_with("BA_DEF_ ")) {
    if (c.starts_with("BA_DEF_ \"BusType\"")) {
      c.lit("BA_DEF_ \"BusType\" STRING ;");
    } else {
      c.lit("BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;");
      dbc.cycle_time_defined = true;
    }
    c.end();
  } else if (c.starts_with("BA_DEF_DEF_ ")) {
    if (c.starts_with("BA_DEF_DEF_ \"VFrameFormat\"")) {
      c.lit("BA_DEF_DEF_ \"VFrameFormat\" \"StandardCAN\";");
    } else if (c.starts_with("BA_DEF_DEF_ \"BusType\"")) {
      c.lit("BA_DEF_DEF_ \"BusType\" \"CAN FD\";");
    } else {
      c.lit("BA_DEF_DEF_ \"GenMsgCycleTime\" 0;");
    }
    c.end();
  } else if (c.starts_with("BA_ \"BusType\" ")) {
    c.lit("BA_ \"BusType\" ");
    dbc.bus_type = c.quoted();
    c.lit(";");
    c.end();
  } else if (c.starts_with("BA_ \"VFrameFormat\" BO_ ")) {
    c.lit("BA_ \"VFrameFormat\" BO_ ");
    const auto id = static_cast<std::uint32_t>(c.integer());
    c.lit(" ");
    dbc.frame_format[id] = c.integer();
    c.lit(";");
    c.end();
  } else if (c.starts_with("BA_ ")) {
    c.lit("BA_ \"GenMsgCycleTime\" BO_ ");
    const auto id = static_cast<std::uint32_t>(c.integer());
    c.lit(" ");
    dbc.cycle_ms[id] = c.integer();
    c.lit(";");
    c.end();
  } else if (c.starts_with("VAL_ ")) {
    c.lit("VAL_ ");
    c.integer();
    c.lit(" ");
    auto& table = dbc.value_tables[c.word()];
    c.lit(" ");
    while (!c.starts_with(";")) {
      const int raw = c.integer();
      c.lit(" ");
      table[raw] = c.quoted();
      c.lit(" ");
    }
    c.lit(";");
    c.end();
  } else if (c.starts_with("BU_:")) {
    c.lit("BU_:");
    while (!c.at_end()) {
      c.lit(" ");
      dbc.nodes.push_back(c.word());
    }
  } else if (c.starts_with("VERSION ")) {
    c.lit("VERSION ");
    c.quoted();
    c.end();
  } else if (c.starts_with("\t")) {  // the NS_ block's entries
    c.lit("\t");
    c.word();
    c.end();
  } else if (line != "NS_ :" && line != "BS_:") {
    throw std::runtime_error("no statement this test knows");
  }
}

// Just enough of the DBC grammar for the file we write: every line must be
// one of its statements, so a typo is an error, not a skipped line.
Dbc parse_dbc(const std::string& text) {
  Dbc dbc;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    try {
      parse_dbc_line(line, dbc);
    } catch (const std::runtime_error& e) {
      dbc.errors.push_back("line " + std::to_string(number) + ": " + e.what() + ": " + line);
    }
  }
  return dbc;
}

const char* sender_name(Sender s) { return s == Sender::kPlant ? "Plant" : "Firmware"; }
const char* receiver_name(Sender s) { return s == Sender::kPlant ? "Firmware" : "Plant"; }

// raw * factor, to compare a DBC's [min|max] numerically.
double physical(std::int64_t raw, const std::string& factor) { return static_cast<double>(raw) * std::stod(factor); }
bool same_number(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(a)); }

const DbcMessage* find_id(const Dbc& dbc, std::uint32_t id) {
  const auto it =
      std::find_if(dbc.messages.begin(), dbc.messages.end(), [&](const DbcMessage& d) { return d.id == id; });
  return it == dbc.messages.end() ? nullptr : &*it;
}

// The signals a message of the table becomes in a DBC: (table signal, start
// bit, name). Classic: the table's. FD: RobotMotion holds the three robot
// records, HumanTrack 8 slots; RobotGoal and RobotParams are not listed.
struct ExpectedSignal {
  const SignalSpec* spec;
  int start;
  std::string name;
};
std::vector<ExpectedSignal> expected_signals(const MessageSpec& m, bool fd) {
  std::vector<ExpectedSignal> out;
  auto add = [&](const MessageSpec& record, int byte_offset, const std::string& suffix) {
    for (int i = 0; i < record.signal_count; ++i)
      out.push_back(
          {&record.signals[i], record.signals[i].start_bit + 8 * byte_offset, record.signals[i].name + suffix});
  };
  const auto record = [](MessageType t) -> const MessageSpec& { return *find_message(static_cast<std::uint8_t>(t)); };
  if (fd && m.type == MessageType::kRobotMotion) {
    add(m, 0, "");
    add(record(MessageType::kRobotGoal), 8, "");
    add(record(MessageType::kRobotParams), 16, "");
  } else if (fd && m.type == MessageType::kHumanTrack) {
    for (int slot = 0; slot < 8; ++slot) add(m, 8 * slot, "_" + std::to_string(slot));
  } else {
    add(m, 0, "");
  }
  return out;
}
bool fd_only_absent(const MessageSpec& m, bool fd) {
  return fd && (m.type == MessageType::kRobotGoal || m.type == MessageType::kRobotParams);
}
bool fd_framed(const MessageSpec& m, bool fd) {
  return fd && m.sender == Sender::kPlant && m.type != MessageType::kReset;
}
int fd_length(const MessageSpec& m) {
  return m.type == MessageType::kRobotMotion ? 24 : m.type == MessageType::kHumanTrack ? 64 : m.length;
}

// Every way one node's messages in the DBC differ from kMessages.
void message_differences(const Dbc& dbc, const MessageSpec& spec, int node, bool fd, const std::string& suffix,
                         std::vector<std::string>& diff) {
  auto check = [&](bool ok, const std::string& what) {
    if (!ok) diff.push_back(what);
    return ok;
  };
  const std::uint32_t id = frame_id(spec.type, static_cast<std::uint8_t>(node));
  const std::string msg_name = spec.name + suffix;
  const DbcMessage* msg = find_id(dbc, id);
  if (fd_only_absent(spec, fd)) {
    check(msg == nullptr, msg_name + " travels inside RobotMotion in FD: no BO_ of its own");
    return;
  }
  if (!check(msg != nullptr, "no BO_ " + std::to_string(id) + " (" + msg_name + ")")) return;
  check(msg->name == msg_name, "BO_ " + std::to_string(id) + " is " + msg->name + ", not " + msg_name);
  check(msg->dlc == (fd_framed(spec, fd) ? fd_length(spec) : spec.length),
        msg_name + ": DLC " + std::to_string(msg->dlc));
  check(msg->sender == sender_name(spec.sender), msg_name + ": sender " + msg->sender);
  const std::vector<ExpectedSignal> want = expected_signals(spec, fd_framed(spec, fd));
  if (!check(msg->signals.size() == want.size(), msg_name + ": " + std::to_string(msg->signals.size()) +
                                                     " signals, the table has " + std::to_string(want.size()))) {
    return;
  }
  for (std::size_t i = 0; i < want.size(); ++i) {
    const SignalSpec& s = *want[i].spec;
    const DbcSignal& d = msg->signals[i];
    const std::string where = msg_name + "." + want[i].name + ": ";
    check(d.name == want[i].name, where + "signal " + std::to_string(i) + " is " + d.name);
    check(d.start == want[i].start, where + "start bit " + std::to_string(d.start));
    check(d.length == s.length, where + "length " + std::to_string(d.length));
    check(d.byte_order == "1", where + "not little-endian (@1)");
    check(d.sign == (s.is_signed ? "-" : "+"), where + "sign " + d.sign);
    check(d.factor == s.factor, where + "factor " + d.factor + ", the table has " + s.factor);
    check(d.offset == "0", where + "offset " + d.offset);
    check(d.unit == s.unit, where + "unit \"" + d.unit + "\"");
    const RawRange legal = legal_range(s);
    check(same_number(physical(legal.min, s.factor), std::stod(d.min)),
          where + "min " + d.min + " is not the legal raw minimum times the factor");
    check(same_number(physical(legal.max, s.factor), std::stod(d.max)),
          where + "max " + d.max + " is not the legal raw maximum times the factor");
    check(d.receivers == std::vector<std::string>{receiver_name(spec.sender)}, where + "receivers");
    const auto c = dbc.signal_comments.find({id, d.name});
    if (s.comment != nullptr) {
      std::string text = s.comment;
      std::replace(text.begin(), text.end(), '"', '\'');
      check(c != dbc.signal_comments.end() && c->second == text, where + "CM_ SG_ must be the table's comment");
    } else {
      check(c == dbc.signal_comments.end(), where + "a CM_ SG_ the table does not have");
    }
  }
  const auto t = dbc.cycle_ms.find(id);
  if (spec.cycle_ms > 0) {
    check(t != dbc.cycle_ms.end() && t->second == spec.cycle_ms,
          msg_name + ": GenMsgCycleTime must be " + std::to_string(spec.cycle_ms));
  } else {
    check(t == dbc.cycle_ms.end(), msg_name + " is event-driven: no GenMsgCycleTime (default 0)");
  }
  if (fd) {
    const auto f = dbc.frame_format.find(id);
    check(f != dbc.frame_format.end() && f->second == (fd_framed(spec, fd) ? 14 : 0),
          msg_name + ": VFrameFormat must be " + (fd_framed(spec, fd) ? "14 (StandardCAN_FD)" : "0 (StandardCAN)"));
  }
}

// Every way the DBC differs from kMessages for these nodes, one line each.
std::vector<std::string> dbc_differences(const Dbc& dbc, const std::vector<int>& nodes, bool fd, bool suffixed) {
  std::vector<std::string> diff = dbc.errors;
  auto check = [&](bool ok, const std::string& what) {
    if (!ok) diff.push_back(what);
  };
  check(dbc.nodes == std::vector<std::string>{"Plant", "Firmware"}, "BU_ must list Plant Firmware");
  std::size_t listed = 0;
  for (int node : nodes) {
    for (const MessageSpec& spec : kMessages) {
      message_differences(dbc, spec, node, fd, suffixed ? "_" + std::to_string(node) : "", diff);
      listed += fd_only_absent(spec, fd) ? 0 : 1;
    }
  }
  check(dbc.messages.size() == listed,
        std::to_string(dbc.messages.size()) + " BO_ for " + std::to_string(listed) + " messages of the table");
  check(dbc.cycle_time_defined, "no BA_DEF_ GenMsgCycleTime");
  check(fd == dbc.frame_format_defined, fd ? "no BA_DEF_ VFrameFormat" : "VFrameFormat in a classic file");
  check(fd == (dbc.bus_type == "CAN FD"), fd ? "BusType must be \"CAN FD\"" : "BusType in a classic file");
  for (const auto& [id, ms] : dbc.cycle_ms)
    check(find_id(dbc, id) != nullptr, "GenMsgCycleTime for unknown BO_ " + std::to_string(id));
  for (const auto& [key, text] : dbc.signal_comments) {
    const DbcMessage* m = find_id(dbc, key.first);
    const bool known = m != nullptr && std::any_of(m->signals.begin(), m->signals.end(),
                                                   [&](const DbcSignal& s) { return s.name == key.second; });
    check(known, "CM_ SG_ for unknown signal " + std::to_string(key.first) + " " + key.second);
  }
  for (const DbcMessage& m : dbc.messages) {
    const auto c = dbc.message_comments.find(m.id);
    check(c != dbc.message_comments.end() && !c->second.empty(), m.name + ": no CM_ BO_");
  }
  return diff;
}

std::vector<int> all_nodes() {
  std::vector<int> n;
  for (int i = 0; i <= kMaxNode; ++i) n.push_back(i);
  return n;
}

TEST(CanDbc, TheCheckedInFilesAreTheGeneratorsOutput) {
  EXPECT_EQ(dsarl::can::test::read_text(DSARL_DBC_PATH), write_dbc({0, false}))
      << "dsarl.dbc is not what the protocol table gives: build/release/host_tools/dsarl dbc --out dsarl.dbc";
  EXPECT_EQ(dsarl::can::test::read_text(DSARL_FD_DBC_PATH), write_dbc({0, true}))
      << "dsarl_fd.dbc is stale: build/release/host_tools/dsarl dbc --fd --out dsarl_fd.dbc";
}

TEST(CanDbc, EveryNodesFileClassicAndFdEqualsTheTable) {
  for (bool fd : {false, true}) {
    for (int node : all_nodes()) {
      for (const std::string& d : dbc_differences(parse_dbc(write_dbc({node, fd})), {node}, fd, false))
        ADD_FAILURE() << "node " << node << (fd ? " FD" : "") << ": " << d;
    }
    for (const std::string& d :
         dbc_differences(parse_dbc(write_dbc({dsarl::sim::kAllNodes, fd})), all_nodes(), fd, true))
      ADD_FAILURE() << "all nodes" << (fd ? " FD" : "") << ": " << d;
  }
  EXPECT_THROW(write_dbc({16, false}), std::invalid_argument);
  EXPECT_THROW(write_dbc({-2, false}), std::invalid_argument);
}

TEST(CanDbc, TheComparisonCatchesEachKindOfDrift) {
  const std::string text = dsarl::can::test::read_text(DSARL_DBC_PATH);
  struct Mutation {
    std::string from, to, mention;
  };
  const Mutation mutations[] = {
      {" SG_ HumanVx : 32|12@1- (0.005,0)", " SG_ HumanVx : 32|12@1- (0.004,0)", "HumanTrack.HumanVx: factor 0.004"},
      {" SG_ HumanVy : 44|12@1-", " SG_ HumanVy : 44|12@1+", "HumanTrack.HumanVy: sign +"},
      {" SG_ CmdMode : 52|4@1+", " SG_ CmdMode : 51|4@1+", "VelocityCommand.CmdMode: start bit 51"},
      {" SG_ CmdCrc : 56|8@1+ (1,0) [0|255] \"\" Plant\n", "", "VelocityCommand: 6 signals"},
      {"[-10.24|10.235] \"m/s\" Firmware\n SG_ HumanVy", "[-10.24|10.24] \"m/s\" Firmware\n SG_ HumanVy", "max 10.24"},
      {"CmdMode : 52|4@1+ (1,0) [0|3]", "CmdMode : 52|4@1+ (1,0) [0|15]", "CmdMode: max 15"},
      {"\"m/s\" Plant", "\"mm/s\" Plant", "unit \"mm/s\""},
      {"BO_ 48 FirmwareStatus: 8 Firmware", "BO_ 48 FirmwareStatus: 8 Plant", "FirmwareStatus: sender Plant"},
      {"BO_ 64 RejectCounters: 8 Firmware", "BO_ 64 RejectCounters: 6 Firmware", "RejectCounters: DLC 6"},
      {"BA_ \"GenMsgCycleTime\" BO_ 48 250;", "BA_ \"GenMsgCycleTime\" BO_ 48 100;", "FirmwareStatus: GenMsgCycleTime"},
      {"CM_ SG_ 320 SnapFlags \"Reserved, 0.\";", "CM_ SG_ 320 SnapFlags \"Reserved.\";", "SnapFlags: CM_ SG_"},
      {"BU_: Plant Firmware\n", "BU_: Plant Firmware\n\nBO_ 1792 Extra: 8 Plant\n", "10 BO_ for 9"},
  };
  for (const Mutation& m : mutations) {
    const std::size_t at = text.find(m.from);
    ASSERT_NE(at, std::string::npos) << m.from;
    std::string mutated = text;
    mutated.replace(at, m.from.size(), m.to);
    const std::vector<std::string> diff = dbc_differences(parse_dbc(mutated), {0}, false, false);
    EXPECT_TRUE(std::any_of(diff.begin(), diff.end(),
                            [&](const std::string& d) { return d.find(m.mention) != std::string::npos; }))
        << "changing \"" << m.from << "\" should report \"" << m.mention << "\"; reported " << diff.size()
        << " differences" << (diff.empty() ? std::string() : ", first: " + diff.front());
  }
  // And in the FD file: a record slot moved, a frame format lost.
  const std::string fd = dsarl::can::test::read_text(DSARL_FD_DBC_PATH);
  for (const Mutation& m :
       {Mutation{" SG_ HumanPx_3 : 192|16@1-", " SG_ HumanPx_3 : 200|16@1-", "HumanPx_3: start bit 200"},
        Mutation{"BA_ \"VFrameFormat\" BO_ 304 14;", "BA_ \"VFrameFormat\" BO_ 304 0;",
                 "HumanTrack: VFrameFormat must be 14"}}) {
    std::string mutated = fd;
    const std::size_t at = mutated.find(m.from);
    ASSERT_NE(at, std::string::npos) << m.from;
    mutated.replace(at, m.from.size(), m.to);
    const std::vector<std::string> diff = dbc_differences(parse_dbc(mutated), {0}, true, false);
    EXPECT_TRUE(std::any_of(diff.begin(), diff.end(), [&](const std::string& d) {
      return d.find(m.mention) != std::string::npos;
    })) << m.mention;
  }
}

TEST(CanDbc, TheParserRefusesWhatItDoesNotKnow) {
  // The drift test is only as good as its parser: a mangled line is an error.
  const Dbc bad = parse_dbc(
      "BO_ 16 Reset: 8 Plant\n SG_ ResetMagic : 0|32@1+ (1,0) [0|4294967295] \"\" Firmware\n"
      " SG_ Broken : 0|32@1+ (1;0) [0|1] \"\" Firmware\nFOO_ 1 2\n"
      "BO_ 32 VelocityCommand: 8 Firmware extra\nVAL_ 32 CmdMode 0 \"policy\"\n");
  EXPECT_EQ(bad.errors.size(), 4u);
  for (const std::string& e : bad.errors) EXPECT_NE(e.find("line "), std::string::npos) << e;
  ASSERT_EQ(bad.messages.size(), 1u);
  EXPECT_EQ(bad.messages[0].signals.size(), 1u);
}

// ------------------------------------------- frames decoded through a DBC --

// Each signal of the frame's BO_, by the DBC's own start, length and sign:
// name -> raw value. Fails the test on a frame the DBC cannot hold.
std::map<std::string, std::int64_t> decode_with(const Dbc& dbc, const Frame& f) {
  std::map<std::string, std::int64_t> out;
  const DbcMessage* m = find_id(dbc, f.id);
  if (m == nullptr) {
    ADD_FAILURE() << "no BO_ for ID 0x" << std::hex << f.id;
    return out;
  }
  EXPECT_LE(f.len, m->dlc) << m->name;
  const auto format = dbc.frame_format.find(f.id);
  EXPECT_EQ(f.fd, format != dbc.frame_format.end() && format->second == 14) << m->name << ": VFrameFormat";
  for (const DbcSignal& s : m->signals) {
    std::uint64_t raw = 0;
    for (int i = 0; i < s.length; ++i) {
      const int bit = s.start + i;
      const std::uint8_t byte = bit / 8 < f.len ? f.data[bit / 8] : 0;  // past the payload: FD padding reads as 0
      raw |= static_cast<std::uint64_t>((byte >> (bit % 8)) & 1U) << i;
    }
    std::int64_t value = static_cast<std::int64_t>(raw);
    if (s.sign == "-" && ((raw >> (s.length - 1)) & 1U)) value -= std::int64_t{1} << s.length;
    out[s.name] = value;
  }
  return out;
}

Snapshot wide_snapshot(int humans) {
  Snapshot s{};
  s.motion = {-32768, 32767, -1234, 4321};
  s.goal = {25000, -25000, -31416};
  s.params = {65535, 1000};
  s.human_count = humans;
  for (int i = 0; i < humans; ++i) {
    s.humans[i] = {static_cast<std::int16_t>(-32768 + 1000 * i), static_cast<std::int16_t>(500 * i - 7),
                   static_cast<std::int16_t>(i % 2 ? -2048 : 2047), static_cast<std::int16_t>(i - 30),
                   static_cast<std::uint8_t>(255 - i)};
  }
  s.sequence = 65535;
  s.timestamp_ms = 12345;
  return s;
}

void expect_human(std::map<std::string, std::int64_t>& want, const HumanTrackRecord& h, const std::string& suffix) {
  want["HumanPx" + suffix] = h.px;
  want["HumanPy" + suffix] = h.py;
  want["HumanVx" + suffix] = h.vx;
  want["HumanVy" + suffix] = h.vy;
  want["HumanRadius" + suffix] = h.radius;
}

// What each frame of encode_snapshot holds, by signal name.
std::vector<std::map<std::string, std::int64_t>> snapshot_values(const Snapshot& s, bool fd) {
  std::vector<std::map<std::string, std::int64_t>> frames;
  std::map<std::string, std::int64_t> robot = {
      {"RobotPx", s.motion.px}, {"RobotPy", s.motion.py}, {"RobotVx", s.motion.vx}, {"RobotVy", s.motion.vy}};
  const std::map<std::string, std::int64_t> goal = {
      {"GoalX", s.goal.gx}, {"GoalY", s.goal.gy}, {"RobotTheta", s.goal.theta}};
  const std::map<std::string, std::int64_t> params = {{"RobotRadius", s.params.radius},
                                                      {"RobotVPref", s.params.v_pref}};
  if (fd) {
    robot.insert(goal.begin(), goal.end());
    robot.insert(params.begin(), params.end());
    frames.push_back(robot);
    for (int first = 0; first < s.human_count; first += 8) {
      std::map<std::string, std::int64_t> slots;
      for (int k = 0; k < 8; ++k)
        expect_human(slots, first + k < s.human_count ? s.humans[first + k] : HumanTrackRecord{},
                     "_" + std::to_string(k));
      frames.push_back(slots);
    }
  } else {
    frames.push_back(robot);
    frames.push_back(goal);
    frames.push_back(params);
    for (int i = 0; i < s.human_count; ++i) {
      std::map<std::string, std::int64_t> one;
      expect_human(one, s.humans[i], "");
      frames.push_back(one);
    }
  }
  frames.push_back({{"SnapSequence", s.sequence},
                    {"SnapHumanCount", s.human_count},
                    {"SnapFlags", 0},
                    {"SnapTimestamp", s.timestamp_ms},
                    {"SnapCrc", snapshot_crc(s)}});
  return frames;
}

// A frame decoded through the DBC is what was encoded: every signal, and
// nothing else. (The all-nodes file suffixes message names, not signals.)
void expect_decodes(const Dbc& dbc, const Frame& f, const std::map<std::string, std::int64_t>& want,
                    const std::string& what) {
  EXPECT_EQ(decode_with(dbc, f), want) << what;
}

std::vector<std::pair<Frame, std::map<std::string, std::int64_t>>> node_frames(std::uint8_t node, bool fd) {
  std::vector<std::pair<Frame, std::map<std::string, std::int64_t>>> out;
  const Snapshot s = wide_snapshot(fd ? 9 : 3);  // FD: two HumanTrack frames, the second padded
  Frame frames[16];
  const int n = encode_snapshot(node, s, fd, frames, 16);
  const auto values = snapshot_values(s, fd);
  EXPECT_EQ(static_cast<std::size_t>(n), values.size());
  for (int k = 0; k < n && k < static_cast<int>(values.size()); ++k) out.emplace_back(frames[k], values[k]);
  const VelocityCommand c{-32767, 32767, 79, 200, 14, CommandMode::kIdle};
  const Frame cf = encode_command(node, c);
  out.emplace_back(cf, std::map<std::string, std::int64_t>{{"CmdVx", c.vx},
                                                           {"CmdVy", c.vy},
                                                           {"CmdAction", c.action},
                                                           {"CmdSequenceEcho", c.sequence_echo},
                                                           {"CmdCounter", 14},
                                                           {"CmdMode", 3},
                                                           {"CmdCrc", frame_crc8(cf.id, cf.data)}});
  const FirmwareStatus st{FirmwareState::kSafeStop, 0x0B, 65535, 7, 40000, 201};
  out.emplace_back(encode_status(node, st), std::map<std::string, std::int64_t>{{"FwState", 3},
                                                                                {"FwFaults", 0x0B},
                                                                                {"FwDecisionTime", 65535},
                                                                                {"FwDeadlineMisses", 7},
                                                                                {"FwRejectedSnapshots", 40000},
                                                                                {"FwCounter", 201}});
  const RejectCounters r{1, 2, 3, 4, 5, 6, 7, 255};
  out.emplace_back(encode_reject_counters(node, r), std::map<std::string, std::int64_t>{{"RejCrc", 1},
                                                                                        {"RejSequence", 2},
                                                                                        {"RejIncomplete", 3},
                                                                                        {"RejStale", 4},
                                                                                        {"RejRange", 5},
                                                                                        {"RejMalformed", 6},
                                                                                        {"RejOverrun", 7},
                                                                                        {"RejTruncatedTracks", 255}});
  const Frame rf = encode_reset(node);
  out.emplace_back(
      rf, std::map<std::string, std::int64_t>{{"ResetMagic", kResetMagic}, {"ResetCrc", frame_crc8(rf.id, rf.data)}});
  return out;
}

TEST(CanDbc, EveryNodesFramesClassicAndFdDecodeThroughItsDbcToWhatWasEncoded) {
  for (bool fd : {false, true}) {
    const Dbc every = parse_dbc(write_dbc({dsarl::sim::kAllNodes, fd}));
    for (int node : all_nodes()) {
      const Dbc own = parse_dbc(write_dbc({node, fd}));
      for (const auto& [frame, want] : node_frames(static_cast<std::uint8_t>(node), fd)) {
        const std::string what =
            "node " + std::to_string(node) + (fd ? " FD" : "") + ", ID " + std::to_string(frame.id);
        expect_decodes(own, frame, want, what);
        expect_decodes(every, frame, want, what + " (all-nodes file)");
      }
    }
  }
}

// ---------------------------------------------------------- value tables --

Frame command_with_mode(std::uint8_t mode) {
  Frame f = encode_command(1, VelocityCommand{0, 0, kNoAction, 0, 0, CommandMode::kPolicy});
  const MessageSpec& m = *find_message(static_cast<std::uint8_t>(MessageType::kVelocityCommand));
  put_signal(m, 5, f.data, mode);
  put_signal(m, 6, f.data, frame_crc8(f.id, f.data));  // a correct CRC: only the field differs
  return f;
}

std::string fault_names(int bits) {
  const char* names[] = {"bus_off", "error_passive", "bus_error", "tx_failure"};
  const int masks[] = {kFaultBusOff, kFaultErrorPassive, kFaultBusError, kFaultTxFailure};
  std::string out;
  for (int i = 0; i < 4; ++i) {
    if (bits & masks[i]) out += (out.empty() ? "" : "+") + std::string(names[i]);
  }
  return out.empty() ? "none" : out;
}

TEST(CanDbc, ValueTablesNameTheEnumerationsAndTheDecodersAcceptExactlyThem) {
  const Dbc dbc = parse_dbc(dsarl::can::test::read_text(DSARL_DBC_PATH));
  const std::map<int, std::string> modes = {{static_cast<int>(CommandMode::kPolicy), "policy"},
                                            {static_cast<int>(CommandMode::kSafeStop), "safe_stop"},
                                            {static_cast<int>(CommandMode::kFault), "fault"},
                                            {static_cast<int>(CommandMode::kIdle), "idle"}};
  const std::map<int, std::string> states = {{static_cast<int>(FirmwareState::kBoot), "boot"},
                                             {static_cast<int>(FirmwareState::kWaitForGoal), "wait_for_goal"},
                                             {static_cast<int>(FirmwareState::kRun), "run"},
                                             {static_cast<int>(FirmwareState::kSafeStop), "safe_stop"},
                                             {static_cast<int>(FirmwareState::kFault), "fault"}};
  std::map<int, std::string> faults;
  for (int bits = 0; bits < 16; ++bits) faults[bits] = fault_names(bits);
  ASSERT_EQ(dbc.value_tables.size(), 4u);
  EXPECT_EQ(dbc.value_tables.at("CmdMode"), modes);
  EXPECT_EQ(dbc.value_tables.at("FwState"), states);
  EXPECT_EQ(dbc.value_tables.at("FwFaults"), faults);
  EXPECT_EQ(dbc.value_tables.at("CmdAction"), (std::map<int, std::string>{{kNoAction, "none"}}));
  for (int mode = 0; mode < 16; ++mode) {
    VelocityCommand out{};
    EXPECT_EQ(decode_command(command_with_mode(static_cast<std::uint8_t>(mode)), out) == DecodeError::kOk,
              modes.count(mode) == 1)
        << mode;
  }
  for (int state = 0; state < 256; ++state) {
    Frame f = encode_status(0, FirmwareStatus{});
    f.data[0] = static_cast<std::uint8_t>(state);
    FirmwareStatus st{};
    EXPECT_EQ(decode_status(f, st) == DecodeError::kOk, states.count(state) == 1) << state;
  }
}

// Every named value, as a receiver sees it: frames written to a candump log,
// read back and decoded through the DBC.
TEST(CanDbc, EveryValueTableEntryDecodesFromALog) {
  std::ostringstream log;
  double t = 0.0;
  auto put = [&](const Frame& f) { log << dsarl::sim::format_candump_line(t += 0.25, "vcan0", f) << "\n"; };
  for (int mode = 0; mode <= static_cast<int>(CommandMode::kIdle); ++mode)
    put(command_with_mode(static_cast<std::uint8_t>(mode)));
  for (int state = 0; state <= static_cast<int>(FirmwareState::kFault); ++state) {
    for (int faults = 0; faults < 16; ++faults)
      put(encode_status(
          1, FirmwareStatus{static_cast<FirmwareState>(state), static_cast<std::uint8_t>(faults), 0, 0, 0, 0}));
  }
  const Dbc dbc = parse_dbc(write_dbc({1, false}));
  std::istringstream in(log.str());
  std::map<std::string, std::set<std::int64_t>> seen;
  for (const dsarl::sim::CandumpRecord& r : dsarl::sim::read_candump_log(in, "value-table log")) {
    for (const auto& [name, raw] : decode_with(dbc, r.frame)) seen[name].insert(raw);
  }
  ASSERT_EQ(dbc.value_tables.size(), 4u);
  for (const auto& [signal, table] : dbc.value_tables) {
    for (const auto& [raw, name] : table)
      EXPECT_TRUE(seen[signal].count(raw))
          << signal << " = " << raw << " (\"" << name << "\") is in no frame of the log";
  }
}

}  // namespace
