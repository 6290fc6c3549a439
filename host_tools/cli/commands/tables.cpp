// dsarl tables: the paper's Tables 1 and 2 from ORCA and every trained model.
#include <memory>

#include "dsarl/evaluation/tables.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {
namespace {

struct TablesArgs {
  tools::TablesOptions tables;
  bool no_oracle = false, quiet = false;
};

int run(TablesArgs& a) {
  a.tables.oracle_rows = !a.no_oracle;
  a.tables.progress = !a.quiet;
  tools::make_tables(a.tables);
  return 0;
}

}  // namespace

Subcommand add_tables(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand(
      "tables",
      "the paper's Tables 1 and 2: ORCA and every trained model over the test cases, beside the paper's numbers");
  auto a = std::make_shared<TablesArgs>();
  tools::TablesOptions& t = a->tables;
  cmd->add_option("--weights", t.weights_dir, "folder with {cadrl,lstm_rl,sarl,dsarl}_{invisible,visible}.json")
      ->check(CLI::ExistingDirectory)
      ->capture_default_str();
  cmd->add_option("--markdown", t.markdown_out, "also write the tables as Markdown to this file");
  cmd->add_option("--cases", t.cases, "test cases per row")->check(CLI::Range(1u, 500u))->capture_default_str();
  cmd->add_flag("--no-oracle", a->no_oracle, "skip the oracle-lookahead rows of SARL and DSARL");
  cmd->add_flag(
      "--cards", t.write_cards,
      "refresh the generated part of each model card (weights/NAME.md) with its rows; the hand-written rest is kept");
  cmd->add_flag("--quiet", a->quiet, "no progress line");
  return {cmd, [a] { return run(*a); }};
}

}  // namespace dsarl::cli
