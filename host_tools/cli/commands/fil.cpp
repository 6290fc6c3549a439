// dsarl fil: firmware in the loop; its options and run are fil_command's,
// shared with the dsarl-fil program.
#include "fil_command.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {

Subcommand add_fil(CLI::App& dsarl) {
  const auto command = tools::add_fil_command(dsarl);
  return {dsarl.get_subcommand("fil"), [command] { return tools::run_fil_command(*command); }};
}

}  // namespace dsarl::cli
