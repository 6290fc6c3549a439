// Writing an output file of the CLI tools: one place that checks that the
// file opened and that every byte reached it, so a full disk or a bad path
// is an error naming the file, never a silently short file.
#pragma once

#include <string>

namespace dsarl::tools {

// Replaces `path` with `text`. Throws std::runtime_error("PATH: ...") when the
// file cannot be opened or the write (including the final flush) fails.
void write_text_file(const std::string& path, const std::string& text);

}  // namespace dsarl::tools
