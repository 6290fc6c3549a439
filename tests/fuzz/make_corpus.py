#!/usr/bin/env python3
"""Writes the fuzz targets' small seed corpora (checked in; rerun to regenerate):
corpus/weights/: tiny but valid weights files of each policy (weights/SCHEMA.md),
so the loader's deep paths are reached in a few thousand runs, plus a few
broken ones; corpus/frames/: fixed pseudo-random inputs for the frame target."""
import json
import random
from pathlib import Path

here = Path(__file__).resolve().parent
SELF, HUMAN = 6, 7
JOINT = SELF + HUMAN


def mlp(t, prefix, n_in, dims):
    for k, d in enumerate(dims):
        t[f"{prefix}.{2 * k}.weight"] = [d, n_in]
        t[f"{prefix}.{2 * k}.bias"] = [d]
        n_in = d


def model(policy, local_map):
    arch = {"policy": policy, "self_dim": SELF, "human_dim": HUMAN, "with_local_map": local_map is not None}
    shapes = {}
    input_dim = JOINT
    if local_map:
        arch["local_map"] = {"cell_num": local_map[0], "cell_size": 1.0, "channels": local_map[1]}
        input_dim += local_map[0] ** 2 * local_map[1]
    arch["input_dim"] = input_dim
    if policy == "cadrl":
        arch["mlp"] = [3, 1]
        mlp(shapes, "value_network", JOINT, arch["mlp"])
    elif policy == "lstm_rl":
        h = 2
        arch["lstm_hidden"], arch["mlp"] = h, [2, 1]
        shapes.update({"lstm.weight_ih_l0": [4 * h, JOINT], "lstm.weight_hh_l0": [4 * h, h],
                       "lstm.bias_ih_l0": [4 * h], "lstm.bias_hh_l0": [4 * h]})
        mlp(shapes, "mlp", SELF + h, arch["mlp"])
    else:
        e = 2
        arch.update({"with_global_state": True, "mlp1": [3, e], "mlp2": [e] if policy == "dsarl" else [2, 1],
                     "attention": [2, 1], "mlp3": [2, 1]})
        mlp(shapes, "mlp1", input_dim, arch["mlp1"])
        mlp(shapes, "mlp2", e, arch["mlp2"])
        mlp(shapes, "attention", 2 * e, arch["attention"])
        if policy == "dsarl":
            arch["attention2"] = [2, 1]
            mlp(shapes, "attention2", 2 * arch["mlp2"][-1], arch["attention2"])
        mlp(shapes, "mlp3", SELF + arch["mlp2"][-1], arch["mlp3"])
    rng = random.Random(policy)
    tensors = {}
    for name, shape in sorted(shapes.items()):
        n = 1
        for d in shape:
            n *= d
        tensors[name] = {"shape": shape, "data": [round(rng.uniform(-1, 1), 3) for _ in range(n)]}
    return {"format": "dsarl-weights", "version": 1, "architecture": arch,
            "action_space": {"kinematics": "holonomic", "speed_samples": 2, "rotation_samples": 3,
                             "include_stop": True, "count": 7},
            "lookahead": "constant_velocity", "gamma": 0.9,
            "env": {"time_step": 0.25, "human_num": 2, "reward": {"kind": "paper"}},
            "provenance": {"source": "random-init", "seed": 7, "schedule": {"il_epochs": 1}},
            "tensors": tensors}


def main():
    w = here / "corpus" / "weights"
    w.mkdir(parents=True, exist_ok=True)
    seeds = {"cadrl": model("cadrl", None), "lstm_rl": model("lstm_rl", None),
             "sarl": model("sarl", (1, 1)), "dsarl": model("dsarl", (2, 3))}
    for name, m in seeds.items():
        (w / f"{name}.json").write_text(json.dumps(m, separators=(",", ":")) + "\n")
    bad = json.loads(json.dumps(seeds["dsarl"]))
    bad["tensors"]["mlp3.2.bias"]["shape"] = [2]
    (w / "bad_shape.json").write_text(json.dumps(bad, separators=(",", ":")) + "\n")
    (w / "truncated.json").write_text(json.dumps(seeds["cadrl"])[:200])
    (w / "not_object.json").write_text("[1, 2, 3]\n")
    # The first finding (an uncaught out_of_range from a number beyond double), kept as a regression seed.
    (w / "number_overflow.json").write_text(json.dumps(seeds["cadrl"], separators=(",", ":")).replace('"gamma":0.9', '"gamma":1e400') + "\n")
    f = here / "corpus" / "frames"
    f.mkdir(parents=True, exist_ok=True)
    rng = random.Random(2026)
    for i in range(8):
        # op 2 (a whole valid snapshot) up front, then random ops
        data = bytes([i, 0, 0, 2, 1]) + bytes(rng.randrange(256) for _ in range(64 + 48 * i))
        (f / f"seed{i}.bin").write_bytes(data)


if __name__ == "__main__":
    main()
