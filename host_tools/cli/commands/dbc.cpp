// dsarl dbc: the DBC file of one node's IDs (or every node's), classic or
// with the CAN FD snapshot, from the protocol's one definition.
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "dsarl/bus/dbc_writer.hpp"
#include "dsarl/runtime/can/can_protocol.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {
namespace {

struct DbcArgs {
  int node = 0;
  bool all_nodes = false;
  bool fd = false;
  std::string out;
};

int run_dbc(const DbcArgs& a) {
  const std::string text = sim::write_dbc({a.all_nodes ? sim::kAllNodes : a.node, a.fd});
  if (a.out.empty()) {
    std::cout << text;
    return 0;
  }
  std::ofstream f(a.out, std::ios::binary);
  if (!(f << text) || !f.flush()) throw std::runtime_error("dbc: cannot write " + a.out);
  return 0;
}

}  // namespace

Subcommand add_dbc(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand(
      "dbc", "write the DBC file of the CAN protocol (for CANdb++, SavvyCAN, cantools, canmatrix, Wireshark)");
  auto a = std::make_shared<DbcArgs>();
  auto* node = cmd->add_option("--node", a->node, "the robot whose IDs the file lists (node N adds N to every ID)")
                   ->check(CLI::Range(0, static_cast<int>(can::kMaxNode)))
                   ->capture_default_str();
  cmd->add_flag("--all-nodes", a->all_nodes, "one file with the IDs of all 16 nodes; message names end in _N")
      ->excludes(node);
  cmd->add_flag("--fd", a->fd,
                "the CAN FD snapshot: RobotMotion as one 24-byte frame, HumanTrack frames of 8 records, "
                "VFrameFormat StandardCAN_FD (the other messages stay classic)");
  cmd->add_option("--out", a->out, "write here (default: standard output)");
  return {cmd, [a] { return run_dbc(*a); }};
}

}  // namespace dsarl::cli
