// dsarl import-crowdnav: a CrowdNav SARL / OM-SARL .pth to a weights file (libtorch).
#include <cstdio>
#include <memory>
#include <string>

#include "program_exit.hpp"
#include "subcommand.hpp"
#ifdef DSARL_HAVE_TORCH
#include "dsarl/model/crowdnav_import.hpp"
#endif

namespace dsarl::cli {
namespace {

struct ImportArgs {
  std::string pth, policy, out;
};

int run(const ImportArgs& a) {
#ifdef DSARL_HAVE_TORCH
  const model::Model m = model::import_crowdnav_sarl(a.pth, a.policy == "om-sarl");
  model::save_model(a.out, m);
  std::printf("imported %s (%s, input %d, %zu tensors); wrote %s\n", a.pth.c_str(), a.policy.c_str(),
              m.arch.input_dim(), m.tensors.size(), a.out.c_str());
  return 0;
#else
  (void)a;
  std::fprintf(
      stderr,
      "dsarl: error: import-crowdnav: this build has no libtorch (apt-get install libtorch-dev, then rebuild)\n");
  return tools::kExitUsage;
#endif
}

}  // namespace

Subcommand add_import_crowdnav(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand(
      "import-crowdnav",
      "convert a CrowdNav SARL / OM-SARL model (torch.save'd state_dict, e.g. rl_model.pth) to a weights file");
  auto a = std::make_shared<ImportArgs>();
  cmd->add_option("MODEL.pth", a->pth,
                  "CrowdNav's saved value network (torch.save(model.state_dict()), zip format, PyTorch >= 1.6)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--policy", a->policy,
                  "sarl: plain SARL (input 13); om-sarl: SARL with the occupancy map, with_om = true (input 61)")
      ->required()
      ->check(CLI::IsMember({"sarl", "om-sarl"}));
  cmd->add_option("--out", a->out, "weights file to write (e.g. weights/sarl_crowdnav.json)")->required();
  cmd->footer(
      "The weights file gets CrowdNav's 81 actions (stop included), oracle lookahead (query_env = true), gamma 0.9 "
      "and CrowdNav's default world. CrowdNav's attention softmax masks exact-zero scores and does not subtract the "
      "maximum; ours subtracts it (the same values for non-zero scores).");
  return {cmd, [a] { return run(*a); }};
}

}  // namespace dsarl::cli
