#!/usr/bin/python3
"""Make a CrowdNav SARL state_dict and CrowdNav's own values for some inputs.

Used by tests/integration/crowdnav_import_test.cpp. The network below is
CrowdNav's SARL ValueNetwork written out from
/work/shared/reference/crowdnav.md section 2 (crowd_nav/policy/sarl.py and
cadrl.py's mlp()), with CrowdNav's layer names, so its state_dict keys are the
ones `torch.save(model.state_dict(), 'rl_model.pth')` writes in CrowdNav.

  make_crowdnav_sarl.py --with-om 0|1 --pth OUT.pth --rows ROWS.json
                        --expected EXPECTED.json [--seed N] [--corrupt KIND]

ROWS.json: [batch][humans][input_dim] input rows (what `dsarl value --input`
reads). EXPECTED.json: {"input_dim", "values": [batch], "attention":
[batch][humans]} from CrowdNav's forward pass. --corrupt saves a broken
state_dict instead (wrong_shape: mlp2.2.weight is [40, 100]; missing: no
mlp3.6.bias; extra: an extra key; not_dict: a list of tensors; not_tensor:
a string in place of a tensor).

Needs python3 with torch (Debian: /usr/bin/python3 + python3-torch). Exit
code 3 if torch cannot be imported, so the caller can skip.
"""

import argparse
import json
import sys

try:
    import torch
    import torch.nn as nn
except ImportError as e:  # pragma: no cover
    print("make_crowdnav_sarl.py: cannot import torch: %s" % e, file=sys.stderr)
    sys.exit(3)


def mlp(input_dim, mlp_dims, last_relu=False):
    """CrowdNav cadrl.py mlp(): Linear layers with ReLU between them."""
    layers = []
    mlp_dims = [input_dim] + mlp_dims
    for i in range(len(mlp_dims) - 1):
        layers.append(nn.Linear(mlp_dims[i], mlp_dims[i + 1]))
        if i != len(mlp_dims) - 2 or last_relu:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class ValueNetwork(nn.Module):
    """CrowdNav sarl.py ValueNetwork (policy.config [sarl] defaults)."""

    def __init__(self, input_dim, self_state_dim=6, mlp1_dims=(150, 100), mlp2_dims=(100, 50),
                 attention_dims=(100, 100, 1), mlp3_dims=(150, 100, 100, 1), with_global_state=True):
        super().__init__()
        self.self_state_dim = self_state_dim
        self.global_state_dim = mlp1_dims[-1]
        self.mlp1 = mlp(input_dim, list(mlp1_dims), last_relu=True)
        self.mlp2 = mlp(mlp1_dims[-1], list(mlp2_dims))
        self.with_global_state = with_global_state
        if with_global_state:
            self.attention = mlp(mlp1_dims[-1] * 2, list(attention_dims))
        else:
            self.attention = mlp(mlp1_dims[-1], list(attention_dims))
        mlp3_input_dim = mlp2_dims[-1] + self.self_state_dim
        self.mlp3 = mlp(mlp3_input_dim, list(mlp3_dims))
        self.attention_weights = None

    def forward(self, state):
        size = state.shape
        self_state = state[:, 0, :self.self_state_dim]
        mlp1_output = self.mlp1(state.view((-1, size[2])))
        mlp2_output = self.mlp2(mlp1_output)

        if self.with_global_state:
            global_state = torch.mean(mlp1_output.view(size[0], size[1], -1), 1, keepdim=True)
            global_state = global_state.expand((size[0], size[1], self.global_state_dim)).\
                contiguous().view(-1, self.global_state_dim)
            attention_input = torch.cat([mlp1_output, global_state], dim=1)
        else:
            attention_input = mlp1_output
        scores = self.attention(attention_input).view(size[0], size[1], 1).squeeze(dim=2)

        # masked softmax, no max subtraction (CrowdNav sarl.py L50-53)
        scores_exp = torch.exp(scores) * (scores != 0).float()
        weights = (scores_exp / torch.sum(scores_exp, dim=1, keepdim=True)).unsqueeze(2)
        self.attention_weights = weights[0, :, 0].data.cpu().numpy()

        features = mlp2_output.view(size[0], size[1], -1)
        weighted_feature = torch.sum(torch.mul(weights, features), dim=1)

        joint_state = torch.cat([self_state, weighted_feature], dim=1)
        value = self.mlp3(joint_state)
        return value, weights[:, :, 0]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--with-om", type=int, choices=[0, 1], required=True)
    ap.add_argument("--pth", required=True)
    ap.add_argument("--rows")
    ap.add_argument("--expected")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--humans", type=int, default=5)
    ap.add_argument("--corrupt", choices=["wrong_shape", "missing", "extra", "not_dict", "not_tensor"])
    a = ap.parse_args()

    torch.manual_seed(a.seed)
    input_dim = 13 + (16 * 3 if a.with_om else 0)
    model = ValueNetwork(input_dim)
    # A trained SARL attends and has values of order 0.1-1: sharpen the
    # (default-init, nearly uniform) attention and scale the value layer so the
    # test sees clearly non-uniform weights and values that differ.
    with torch.no_grad():
        model.attention[4].weight.mul_(40.0)
        model.mlp3[6].weight.mul_(10.0)
    model.eval()

    sd = model.state_dict()
    if a.corrupt is None:
        torch.save(sd, a.pth)
    elif a.corrupt == "wrong_shape":
        sd["mlp2.2.weight"] = torch.zeros(40, 100)
        torch.save(sd, a.pth)
    elif a.corrupt == "missing":
        del sd["mlp3.6.bias"]
        torch.save(sd, a.pth)
    elif a.corrupt == "extra":
        sd["mlp4.0.weight"] = torch.zeros(3, 3)
        torch.save(sd, a.pth)
    elif a.corrupt == "not_dict":
        torch.save(list(sd.values()), a.pth)
    elif a.corrupt == "not_tensor":
        sd["mlp1.0.bias"] = "hello"
        torch.save(sd, a.pth)

    if a.rows is None or a.expected is None:
        return 0

    # Rows in the range of real rotated joint states (dg, v_pref, theta,
    # radius, vx, vy, px1, py1, vx1, vy1, radius1, da, radius_sum), and for
    # OM-SARL an occupancy map part (0/1 occupancy, velocities in [-1, 1]).
    g = torch.Generator().manual_seed(a.seed + 1)
    rows = torch.rand(a.batch, a.humans, input_dim, generator=g) * 8.0 - 4.0
    if a.with_om:
        om = rows[:, :, 13:].view(a.batch, a.humans, 16, 3)
        om[:, :, :, 0] = (torch.rand(a.batch, a.humans, 16, generator=g) < 0.3).float()
        om[:, :, :, 1:] = (torch.rand(a.batch, a.humans, 16, 2, generator=g) * 2.0 - 1.0) * om[:, :, :, 0:1]
    with torch.no_grad():
        values, weights = model(rows)
    with open(a.rows, "w") as f:
        json.dump(rows.tolist(), f)
    with open(a.expected, "w") as f:
        json.dump({"input_dim": input_dim,
                   "values": values[:, 0].tolist(),
                   "attention": weights.tolist()}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
