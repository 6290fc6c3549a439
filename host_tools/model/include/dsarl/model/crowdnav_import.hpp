// Import of a CrowdNav SARL / OM-SARL value network: the `state_dict` that
// CrowdNav writes with torch.save (crowd_nav/policy/sarl.py ValueNetwork,
// keys mlp1.{0,2}, mlp2.{0,2}, attention.{0,2,4}, mlp3.{0,2,4,6}, each
// .weight and .bias) becomes one of our Models (weights/SCHEMA.md).
//
// Only the zip format of torch.save (PyTorch >= 1.6, the default since) is
// read. The pickle inside is interpreted by a small reader of its own that
// accepts exactly what a state_dict needs (dicts, strings, tensors); anything
// else is a ModelError, never code execution or a crash.
//
// Note on the attention softmax: CrowdNav computes exp(a_i)·[a_i != 0] / sum
// without subtracting the maximum; our networks subtract the maximum first.
// Both are the same function for non-zero scores (CrowdNav never pads humans,
// so its mask does not apply in practice).
//
// Built only with libtorch (target dsarl_crowdnav_import); this header does not
// include libtorch.
#pragma once

#include <string>

#include "dsarl/model/model.hpp"

namespace dsarl::model {

// Reads `pth_path` (a torch.save'd CrowdNav SARL state_dict) and returns a
// validated Model: policy sarl, with_local_map = with_om (input 61 with the
// occupancy map, 13 without), CrowdNav's 81 actions (include_stop), oracle
// lookahead (query_env = true), gamma 0.9, CrowdNav's default world, and
// provenance.source "imported-crowdnav". Throws ModelError with one line that
// starts with the file path and names the problem (for tensors, the tensor:
// "tensors.mlp2.2.weight: shape [40, 100], expected [50, 100]").
Model import_crowdnav_sarl(const std::string& pth_path, bool with_om);

}  // namespace dsarl::model
