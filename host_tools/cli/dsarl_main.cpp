// dsarl: the project's command-line tool. Each subcommand (commands/, one
// file each) is a thin layer over a library function in host_tools/,
// codegen/ or firmware_sim/.
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands/options.hpp"
#include "commands/subcommand.hpp"
#include "program_exit.hpp"

namespace {

using dsarl::cli::Subcommand;
using dsarl::tools::kExitUsage;

// CLI11 would only say "A subcommand is required" for a mistyped one.
bool is_unknown_command(const CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return false;
  std::string names;
  bool known = false;
  for (const CLI::App* sub : app.get_subcommands({})) {
    names += (names.empty() ? "" : ", ") + sub->get_name();
    known = known || sub->get_name() == argv[1];
  }
  if (known) return false;
  std::fprintf(stderr, "dsarl: error: unknown command '%s' (allowed: %s)\nRun 'dsarl --help' for usage.\n", argv[1],
               names.c_str());
  return true;
}

// -1 when the command line parsed; else the exit code (0 after --help or --version).
int parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "dsarl: error: %s\nRun 'dsarl %s--help' for the allowed options.\n", e.what(),
                 app.get_subcommands().empty() ? "" : (app.get_subcommands().front()->get_name() + " ").c_str());
    return kExitUsage;
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  dsarl::cli::reexec_for_training(argc, argv);
  CLI::App app{"dsarl: DSARL crowd navigation, from the crowd world to microcontroller kernels"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("dsarl ") + DSARL_VERSION);
  // In `dsarl --help` order.
  const std::vector<Subcommand> commands = {dsarl::cli::add_eval(app),
                                            dsarl::cli::add_fil(app),
                                            dsarl::cli::add_sim(app),
                                            dsarl::cli::add_codegen(app),
                                            dsarl::cli::add_compare(app),
                                            dsarl::cli::add_value(app),
                                            dsarl::cli::add_tables(app),
                                            dsarl::cli::add_study(app),
                                            dsarl::cli::add_train(app),
                                            dsarl::cli::add_distill(app),
                                            dsarl::cli::add_slim_checkpoint(app),
                                            dsarl::cli::add_import_crowdnav(app),
                                            dsarl::cli::add_decode(app),
                                            dsarl::cli::add_dbc(app)};
  if (is_unknown_command(app, argc, argv)) return kExitUsage;
  if (const int code = parse(app, argc, argv); code >= 0) return code;
  try {
    for (const Subcommand& c : commands) {
      if (c.app->parsed()) return c.run();
    }
  } catch (const std::exception&
               e) {  // usage: a bad option value, config, weights file (naming the field) or an unconvertible model
    std::fprintf(stderr, "dsarl: error: %s\n", e.what());
    return dsarl::tools::is_usage_error(e) ? kExitUsage : dsarl::cli::kExitFailure;
  }
  return dsarl::cli::kExitFailure;
}
