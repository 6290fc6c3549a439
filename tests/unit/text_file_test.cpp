// write_text_file: every output file of the CLI goes through it, so its two
// failure modes must be errors that name the file.
#include "dsarl/evaluation/text_file.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace {

std::string message_of(const std::string& path, const std::string& text) {
  try {
    dsarl::tools::write_text_file(path, text);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(TextFile, WritesAndReplacesTheWholeFile) {
  const auto path = std::filesystem::temp_directory_path() / ("dsarl_text_file_" + std::to_string(::getpid()));
  dsarl::tools::write_text_file(path.string(), "a much longer first version\n");
  dsarl::tools::write_text_file(path.string(), "second\n");
  std::stringstream got;
  got << std::ifstream(path).rdbuf();
  EXPECT_EQ(got.str(), "second\n");
  std::filesystem::remove(path);
}

TEST(TextFile, AMissingDirectoryIsAnErrorNamingThePath) {
  const std::string path = "/nonexistent_dsarl_dir/out.md";
  EXPECT_EQ(message_of(path, "x"), path + ": cannot open for writing (No such file or directory)");
}

// /dev/full opens but every write fails with ENOSPC, as a full disk does; the
// failure shows at the flush, which a check before close() would miss.
TEST(TextFile, AFullDiskIsAnErrorNamingThePath) {
  ASSERT_TRUE(std::filesystem::exists("/dev/full"));
  EXPECT_EQ(message_of("/dev/full", "short text"), "/dev/full: write failed");
}

}  // namespace
