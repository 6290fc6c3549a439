// dsarl decode: a candump -L bus log, frame by frame, and a summary.
#include <iostream>
#include <memory>
#include <string>

#include "dsarl/evaluation/decode.hpp"
#include "dsarl/runtime/can/can_protocol.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {
namespace {

struct DecodeArgs {
  std::string path;
  tools::DecodeOptions options;
};

}  // namespace

Subcommand add_decode(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand(
      "decode",
      "print a candump -L bus log frame by frame (message, node, signals with units, CRC checks) and a summary");
  auto a = std::make_shared<DecodeArgs>();
  cmd->add_option("LOG", a->path, "candump -L log, e.g. from the simulated bus or `candump -L can0 > LOG`")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--node", a->options.node, "only this node's frames (0..15; error frames are always shown)")
      ->check(CLI::Range(0, static_cast<int>(can::kMaxNode)));
  return {cmd, [a] {
            tools::decode_log(a->path, std::cout, a->options);
            return 0;
          }};
}

}  // namespace dsarl::cli
