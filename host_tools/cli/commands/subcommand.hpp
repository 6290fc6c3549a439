// The subcommands of `dsarl`, one file each. Every add_X registers its
// options on the program's parser (in `dsarl --help` order, main.cpp) and
// returns what runs once the command line picked it.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace dsarl::cli {

struct Subcommand {
  CLI::App* app;             // parsed() says the command line chose it
  std::function<int()> run;  // the exit code; bad input throws (main reports it)
};

Subcommand add_eval(CLI::App& dsarl);
Subcommand add_fil(CLI::App& dsarl);
Subcommand add_sim(CLI::App& dsarl);
Subcommand add_codegen(CLI::App& dsarl);
Subcommand add_compare(CLI::App& dsarl);
Subcommand add_value(CLI::App& dsarl);
Subcommand add_tables(CLI::App& dsarl);
Subcommand add_study(CLI::App& dsarl);
Subcommand add_train(CLI::App& dsarl);
Subcommand add_distill(CLI::App& dsarl);
Subcommand add_slim_checkpoint(CLI::App& dsarl);
Subcommand add_import_crowdnav(CLI::App& dsarl);
Subcommand add_decode(CLI::App& dsarl);
Subcommand add_dbc(CLI::App& dsarl);

// Before parsing: `dsarl train` re-executes itself without ASLR (train.cpp).
void reexec_for_training(int argc, char** argv);

}  // namespace dsarl::cli
