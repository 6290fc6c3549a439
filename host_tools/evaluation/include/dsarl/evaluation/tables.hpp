// The paper's Tables 1 (invisible) and 2 (visible): every method over the 500
// test cases, with the paper's numbers beside ours, and the model cards.
#pragma once

#include <string>

namespace dsarl::tools {

struct TablesOptions {
  std::string weights_dir = "weights";  // looks for {cadrl,lstm_rl,sarl,dsarl}_{invisible,visible}.json
  std::string markdown_out;             // also write the tables as Markdown here (for the README)
  bool oracle_rows = true;              // SARL and DSARL also with the oracle lookahead
  bool write_cards = false;             // refresh the generated part of weights/NAME.md model cards
  unsigned cases = 500;
  bool progress = true;
};

// Prints the tables to stdout; returns the Markdown.
std::string make_tables(const TablesOptions& options);

}  // namespace dsarl::tools
