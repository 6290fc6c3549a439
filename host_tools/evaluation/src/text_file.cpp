#include "dsarl/evaluation/text_file.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace dsarl::tools {

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot open for writing (" + std::strerror(errno) + ")");
  out << text;
  out.close();  // the close flushes: a failure there is a failed write too
  if (out.fail()) throw std::runtime_error(path + ": write failed");
}

}  // namespace dsarl::tools
