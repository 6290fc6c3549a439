#include "dsarl/bus/candump_log.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

namespace dsarl::sim {
namespace {

constexpr std::uint32_t kEffMask = 0x1FFFFFFFU;  // CAN_EFF_MASK, also CAN_ERR_MASK
constexpr char kHex[] = "0123456789ABCDEF";

bool is_fd_length(int len) { return len >= 0 && len <= can::kFdMaxLen && can::fd_length_for(len) == len; }

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::string quoted(std::string_view s) { return "\"" + std::string(s) + "\""; }

std::string hex32(std::uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%X", static_cast<unsigned>(v));
  return b;
}

std::uint32_t parse_hex_id(std::string_view digits, std::string_view frame_text) {
  std::uint32_t v = 0;
  for (char c : digits) {
    const int h = hex_value(c);
    if (h < 0)
      throw CandumpParseError("bad CAN ID " + quoted(digits) + " in " + quoted(frame_text) + ": not hexadecimal");
    v = (v << 4) | static_cast<std::uint32_t>(h);
  }
  return v;
}

void parse_data(std::string_view hex, int max_len, can::Frame& f, std::string_view frame_text) {
  if (hex.size() % 2 != 0) {
    throw CandumpParseError("odd number of data hex digits in " + quoted(frame_text));
  }
  if (static_cast<int>(hex.size() / 2) > max_len) {
    throw CandumpParseError(std::to_string(hex.size() / 2) + " data bytes in " + quoted(frame_text) + ": at most " +
                            std::to_string(max_len) +
                            (max_len == can::kClassicMaxLen ? " in a classic frame" : " in an FD frame"));
  }
  for (std::size_t i = 0; i < hex.size(); i += 2) {
    const int hi = hex_value(hex[i]);
    const int lo = hex_value(hex[i + 1]);
    if (hi < 0 || lo < 0) {
      throw CandumpParseError("bad data byte " + quoted(hex.substr(i, 2)) + " in " + quoted(frame_text) +
                              ": not hexadecimal");
    }
    f.data[i / 2] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  f.len = static_cast<std::uint8_t>(hex.size() / 2);
}

}  // namespace

std::string format_candump_frame(const can::Frame& f) {
  const bool err = (f.id & can::kErrFlag) != 0;
  const bool eff = (f.id & can::kEffFlag) != 0;
  const bool rtr = (f.id & can::kRtrFlag) != 0;
  char id[16];
  if (err) {
    // candump prints CAN_ERR_FLAG with the error class, as an 8-digit ID.
    std::snprintf(id, sizeof id, "%08X", static_cast<unsigned>(f.id & (can::kErrFlag | kEffMask)));
  } else if (eff) {
    std::snprintf(id, sizeof id, "%08X", static_cast<unsigned>(f.id & kEffMask));
  } else {
    if ((f.id & ~(can::kRtrFlag | can::kSffMask)) != 0) {
      throw std::invalid_argument("frame ID " + hex32(f.id) + ": an 11-bit frame has ID bits above 0x7FF");
    }
    std::snprintf(id, sizeof id, "%03X", static_cast<unsigned>(f.id & can::kSffMask));
  }
  std::string s = id;
  s += '#';
  if (f.fd) {
    if (err || rtr) throw std::invalid_argument("an FD frame cannot be an error or remote frame");
    if (!is_fd_length(f.len))
      throw std::invalid_argument("FD frame of " + std::to_string(f.len) + " bytes: not an FD length");
    s += "#0";  // flags: neither bit-rate switch nor ESI (Frame carries neither)
  } else if (f.len > can::kClassicMaxLen) {
    throw std::invalid_argument("classic frame of " + std::to_string(f.len) + " bytes: at most 8");
  }
  if (rtr && !err) {
    s += 'R';
    if (f.len > 0) s += kHex[f.len];
    return s;
  }
  for (int i = 0; i < f.len; ++i) {
    s += kHex[f.data[i] >> 4];
    s += kHex[f.data[i] & 0x0F];
  }
  return s;
}

std::string format_candump_line(double time_s, std::string_view interface, const can::Frame& f) {
  if (!std::isfinite(time_s) || time_s < 0.0 || time_s >= 1.0e12) {
    throw std::invalid_argument("log time " + std::to_string(time_s) + " s: must be finite, >= 0 and below 1e12 s");
  }
  if (interface.empty() || interface.find_first_of(" \t\r\n") != std::string_view::npos) {
    throw std::invalid_argument("interface name " + quoted(interface) + ": must be non-empty without white space");
  }
  const auto us = static_cast<long long>(std::llround(time_s * 1e6));
  char stamp[48];
  std::snprintf(stamp, sizeof stamp, "(%010lld.%06lld) ", us / 1000000, us % 1000000);
  std::string line = stamp;
  line += interface;
  line += ' ';
  line += format_candump_frame(f);
  return line;
}

can::Frame parse_candump_frame(std::string_view text) {
  const std::size_t hash = text.find('#');
  if (hash == std::string_view::npos) throw CandumpParseError("frame " + quoted(text) + ": no '#' between ID and data");
  const std::string_view id_digits = text.substr(0, hash);
  can::Frame f{};
  if (id_digits.size() == 3) {
    f.id = parse_hex_id(id_digits, text);
    if (f.id > can::kSffMask)
      throw CandumpParseError("11-bit CAN ID " + quoted(id_digits) + " above 7FF in " + quoted(text));
  } else if (id_digits.size() == 8) {
    const std::uint32_t v = parse_hex_id(id_digits, text);
    if (v & can::kErrFlag) {
      if (v > (can::kErrFlag | kEffMask))
        throw CandumpParseError("error frame ID " + quoted(id_digits) + " has flag bits above CAN_ERR_FLAG");
      f.id = v;
    } else {
      if (v > kEffMask)
        throw CandumpParseError("29-bit CAN ID " + quoted(id_digits) + " above 1FFFFFFF in " + quoted(text));
      f.id = v | can::kEffFlag;
    }
  } else {
    throw CandumpParseError("CAN ID " + quoted(id_digits) + " in " + quoted(text) +
                            ": 3 hex digits (11-bit) or 8 (29-bit or error frame)");
  }
  std::string_view data = text.substr(hash + 1);
  if (!data.empty() && data[0] == '#') {
    if ((f.id & can::kErrFlag) != 0) throw CandumpParseError("error frame " + quoted(text) + " marked as FD");
    if (data.size() < 2 || hex_value(data[1]) < 0) {
      throw CandumpParseError("FD frame " + quoted(text) + ": '##' must be followed by one hex digit of flags");
    }
    f.fd = true;
    parse_data(data.substr(2), can::kFdMaxLen, f, text);
    if (!is_fd_length(f.len)) {
      throw CandumpParseError("FD frame " + quoted(text) + " holds " + std::to_string(f.len) +
                              " bytes: FD lengths are 0..8, 12, 16, 20, 24, 32, 48, 64");
    }
    return f;
  }
  if (!data.empty() && (data[0] == 'R' || data[0] == 'r')) {
    if ((f.id & can::kErrFlag) != 0)
      throw CandumpParseError("error frame " + quoted(text) + " marked as remote request");
    f.id |= can::kRtrFlag;
    if (data.size() > 2 || (data.size() == 2 && (data[1] < '0' || data[1] > '8'))) {
      throw CandumpParseError("remote frame " + quoted(text) + ": 'R' may be followed by one length digit 0..8 only");
    }
    f.len = data.size() == 2 ? static_cast<std::uint8_t>(data[1] - '0') : 0;
    return f;
  }
  parse_data(data, can::kClassicMaxLen, f, text);
  return f;
}

CandumpRecord parse_candump_line(std::string_view line) {
  std::size_t end = line.size();
  while (end > 0 && is_blank(line[end - 1])) --end;
  line = line.substr(0, end);
  // Split on runs of blanks: "(stamp)" IFACE FRAME [R|T].
  std::vector<std::string_view> fields;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_blank(line[i])) ++i;
    std::size_t j = i;
    while (j < line.size() && !is_blank(line[j])) ++j;
    if (j > i) fields.push_back(line.substr(i, j - i));
    i = j;
  }
  if (fields.size() == 4 && (fields[3] == "R" || fields[3] == "T" || fields[3] == "r" || fields[3] == "t"))
    fields.pop_back();
  if (fields.size() != 3) {
    throw CandumpParseError("expected '(SECONDS.MICROSECONDS) IFACE ID#DATA', got " + quoted(line));
  }
  const std::string_view stamp = fields[0];
  const std::size_t dot = stamp.find('.');
  const bool shaped = stamp.size() >= 4 && stamp.front() == '(' && stamp.back() == ')' && dot != std::string_view::npos;
  const std::string_view secs = shaped ? stamp.substr(1, dot - 1) : std::string_view{};
  const std::string_view micros = shaped ? stamp.substr(dot + 1, stamp.size() - dot - 2) : std::string_view{};
  auto all_digits = [](std::string_view s) {
    for (char c : s) {
      if (c < '0' || c > '9') return false;
    }
    return !s.empty();
  };
  if (!shaped || !all_digits(secs) || secs.size() > 12 || micros.size() != 6 || !all_digits(micros)) {
    throw CandumpParseError("time stamp " + quoted(stamp) +
                            ": expected (SECONDS.MICROSECONDS), 6 digits of microseconds");
  }
  CandumpRecord r;
  r.time_us = std::stoll(std::string(secs)) * 1000000 + std::stoll(std::string(micros));
  r.interface = std::string(fields[1]);
  r.frame = parse_candump_frame(fields[2]);
  return r;
}

std::vector<CandumpRecord> read_candump_log(std::istream& in, const std::string& name) {
  std::vector<CandumpRecord> records;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    try {
      records.push_back(parse_candump_line(line));
    } catch (const CandumpParseError& e) {
      throw CandumpParseError(name + ":" + std::to_string(number) + ": " + e.what());
    }
  }
  if (in.bad()) throw std::runtime_error(name + ": read failed");
  return records;
}

std::vector<CandumpRecord> read_candump_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot open");
  return read_candump_log(in, path);
}

CandumpLogWriter::CandumpLogWriter(const std::string& path, std::string interface)
    : path_(path), interface_(std::move(interface)) {
  if (interface_.empty() || interface_.find_first_of(" \t\r\n") != std::string::npos) {
    throw std::invalid_argument("interface name " + quoted(interface_) + ": must be non-empty without white space");
  }
  out_.open(path, std::ios::out | std::ios::trunc);
  if (!out_) throw std::runtime_error(path + ": cannot open for writing");
}

void CandumpLogWriter::write(double time_s, const can::Frame& f) {
  const std::string line = format_candump_line(time_s, interface_, f);
  out_ << line << '\n';
  if (!out_) throw std::runtime_error(path_ + ": write failed");
  ++frames_;
}

void CandumpLogWriter::flush() {
  out_.flush();
  if (!out_) throw std::runtime_error(path_ + ": write failed");
}

}  // namespace dsarl::sim
