#!/usr/bin/env python3
"""Instruction counts and footprint of the Cortex-M images under QEMU.

  bench/mcu/mcu_report.py [--m4 DIR] [--m7 DIR] [--inputs DIR] [--json FILE]

DIR: a cross build (cmake --preset m4 / m7, or a host build's target/m4|m7);
--inputs: the host build's target_inputs/ (kernel reports with the MAC
counts). Runs measure_*.elf with `-icount shift=0` (SysTick: 40 instructions
a tick on mps2-an386/an500) and footprint_*.elf (the firmware core on one
snapshot's frames; stack painting since reset) and the
kernel reports' call-graph stack bound of decide(), reads section sizes with
arm-none-eabi-size, and prints Markdown tables. --json FILE also writes every
row printed, as a list of objects with the table's name and its fields
(kernel, model, precision, core, workspace, humans, instructions, flash,
static RAM, stack, ...), for scripts that track the figures.
Figures are QEMU instruction counts, not cycles or time.
"""
import argparse
import json
import os
import re
import subprocess
import sys

MACHINES = {"m4": "mps2-an386", "m7": "mps2-an500"}


def qemu(machine, elf):
    cmd = ["qemu-system-arm", "-M", machine, "-nographic", "-monitor", "none", "-serial", "none",
           "-semihosting-config", "enable=on,target=native", "-icount", "shift=0", "-kernel", elf]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    if r.returncode != 0:
        sys.exit(f"{elf} on {machine}: exit status {r.returncode}\n{r.stdout}{r.stderr}")
    return r.stdout + r.stderr  # semihosting output arrives on stderr


def macs(inputs, kernel, humans):
    with open(os.path.join(inputs, "kernels", kernel, kernel + "_report.json")) as f:
        report = json.load(f)
    for m in report["macs"]:
        if m["humans"] == humans:
            return m["naive"], m["executed"]
    sys.exit(f"{kernel}: no MAC count for {humans} humans")


def measure(cpu, build, inputs):
    rows = []
    for kernel in ("dsarl_q16_h16", "dsarl_q16_h16_hoisted", "dsarl_q8w16_h16", "dsarl_q8w16_h16_hoisted",
                   "dsarl_student_q16_h16", "dsarl_student_q16_h16_hoisted"):
        out = qemu(MACHINES[cpu], os.path.join(build, "tests", "target", f"measure_{kernel}.elf"))
        decide = {}
        layers = []
        for line in out.splitlines():
            f = line.split()
            if f and f[0] == "decide":
                decide[(f[1], int(f[2]))] = int(f[4])
            elif f and f[0] in ("layer", "op"):
                layers.append((f[1], int(f[2]), int(f[3]), int(f[4])))
        rows.append((kernel, decide, layers))
    return rows


def size(elf):
    out = subprocess.run(["arm-none-eabi-size", "-A", elf], capture_output=True, text=True, check=True).stdout
    s = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) >= 2 and f[0].startswith("."):
            s[f[0]] = int(f[1])
    return s


ROWS = []  # every table row printed, for --json


def kernel_fields(kernel):
    """dsarl_q16_h16[_hoisted] -> model, precision, capacity (humans the kernel holds)."""
    m = re.match(r"^([a-z_]+?)_(q16|q8w16|float)_h(\d+)", kernel)
    return {"model": m.group(1), "precision": m.group(2), "capacity": int(m.group(3))} if m else {}


def row(table, markdown, **fields):
    print(markdown)
    ROWS.append(dict(table=table, **fields))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--m4", default="build/m4")
    ap.add_argument("--m7", default="build/m7")
    ap.add_argument("--inputs", default="build/release/target_inputs")
    ap.add_argument("--json", help="also write every row printed to this file")
    a = ap.parse_args()

    print("### Instructions per decision (QEMU `-icount shift=0`, SysTick x 40; instructions, not cycles)\n")
    print("| core | kernel | humans | generated kernel | nominal MACs / instruction | hoisted MACs / instruction | per-action reference engine |")
    print("|---|---|---|---|---|---|---|")
    layer_tables = {}
    for cpu in ("m4", "m7"):
        build = getattr(a, cpu)
        if not os.path.isdir(build):
            print(f"| {cpu} | (no build at {build}) | | | | | |")
            continue
        for kernel, decide, layers in measure(cpu, build, a.inputs):
            layer_tables[(cpu, kernel)] = layers
            for humans in (5, 16):
                naive, executed = macs(a.inputs, kernel.replace("_hoisted", ""), humans)
                n = decide[("generated", humans)]
                ref = decide[("reference_per_action", humans)]
                form = "hoisted workspace" if kernel.endswith("_hoisted") else "compact workspace"
                name = kernel.replace("_hoisted", "")
                row("instructions", f"| {cpu.upper()} | {name} ({form}) | {humans} | {n / 1e6:.1f} M | {naive / n:.3f} | {executed / n:.3f} | {ref / 1e6:.1f} M |",
                    core=cpu, kernel=name, **kernel_fields(name), workspace=form.split()[0], humans=humans,
                    instructions=n, macs_nominal=naive, macs_executed=executed, reference_instructions=ref)
    print("\n### The float32 kernel (`dsarl codegen --precision float`) on the core's FPU\n")
    print("| core | kernel | humans | instructions per decision | executed MACs / instruction | vs q16 (hoisted workspace) |")
    print("|---|---|---|---|---|---|")
    for cpu in ("m4", "m7"):
        build = getattr(a, cpu)
        elf = os.path.join(build, "tests", "target", "measure_dsarl_float_h16.elf")
        if not os.path.isfile(elf):
            print(f"| {cpu.upper()} | (no image at {elf}) | | | | |")
            continue
        out = qemu(MACHINES[cpu], elf)
        q16 = dict(((h, n) for (kernel, decide, _) in measure(cpu, build, a.inputs) if kernel == "dsarl_q16_h16_hoisted"
                    for (engine, h), n in decide.items() if engine == "generated"))
        for line in out.splitlines():
            f = line.split()
            if len(f) >= 4 and f[0] == "decide" and f[1] == "float":
                humans, n = int(f[2]), int(f[3])
                _, executed = macs(a.inputs, "dsarl_float_h16", humans)
                row("float", f"| {cpu.upper()} | dsarl_float_h16 | {humans} | {n / 1e6:.1f} M | {executed / n:.3f} | {n / q16[humans]:.2f}x |",
                    core=cpu, kernel="dsarl_float_h16", **kernel_fields("dsarl_float_h16"), workspace="compact",
                    humans=humans, instructions=n, macs_executed=executed, q16_hoisted_instructions=q16[humans])
    print("\n### Layer kinds (M4): rows = one block of 4 actions x 5 humans, or the humans of per-decision and per-action work; q16_* and point_to_segment_dist: instructions per call\n")
    print("| kernel | layer | rows | MACs | instructions | MACs / instruction |")
    print("|---|---|---|---|---|---|")
    for (cpu, kernel), layers in layer_tables.items():
        if cpu != "m4" or kernel.endswith("_hoisted"):
            continue
        for name, rows, m, n in layers:
            ratio = f"{m / n:.3f}" if m else "-"
            row("layers", f"| {kernel} | {name} | {rows} | {m} | {n} | {ratio} |", core=cpu, kernel=kernel,
                **kernel_fields(kernel), workspace="compact", humans=16 if rows == 16 else 5, layer=name, rows=rows,
                macs=m, instructions=n)

    build = a.m4
    print("\n### Footprint (M4 image: firmware core + compact-workspace kernel + startup, one 16-human snapshot through on_frame, then on_period; arm-none-eabi-size; stack painted on QEMU, all of it since reset; decide()'s call-graph bound from the codegen report)\n")
    print("| kernel | flash (code + tables) | of which weights | static RAM (.data + .bss) | stack seen since reset | decide() stack bound (codegen) | RAM + stack seen |")
    print("|---|---|---|---|---|---|---|")
    tdir = os.path.join(build, "tests", "target")
    kernels = sorted(f[len("footprint_"):-4] for f in os.listdir(tdir) if f.startswith("footprint_") and f.endswith(".elf"))
    key = lambda k: (k.split("_")[0], k.split("_")[1], int(k.split("_h")[-1]))
    for kernel in sorted(kernels, key=key):
        elf = os.path.join(tdir, f"footprint_{kernel}.elf")
        s = size(elf)
        flash = s.get(".text", 0) + s.get(".ARM.exidx", 0) + s.get(".data", 0)
        ram = s.get(".data", 0) + s.get(".bss", 0)
        out = qemu(MACHINES["m4"], elf)
        stack = int(re.search(r"stack_since_reset_bytes (\d+)", out).group(1))
        with open(os.path.join(a.inputs, "kernels", kernel, kernel + "_report.json")) as f:
            footprint = json.load(f)["footprint"]
        bound = footprint.get("stack_bytes")
        bound_text = f"{bound:,} B" if isinstance(bound, int) else "not computed"
        row("footprint", f"| {kernel} | {flash:,} B | {footprint['weight_bytes']:,} B | {ram:,} B | {stack:,} B | {bound_text} | {ram + stack:,} B |",
            core="m4", kernel=kernel, **kernel_fields(kernel), workspace="compact", humans=16, flash_bytes=flash,
            weight_bytes=footprint["weight_bytes"], static_ram_bytes=ram, stack_seen_bytes=stack,
            stack_bound_bytes=bound if isinstance(bound, int) else None)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"source": "bench/mcu/mcu_report.py", "units": "QEMU -icount shift=0 instructions; bytes",
                       "rows": ROWS}, f, indent=1)
        print(f"\nwrote {a.json} ({len(ROWS)} rows)")

if __name__ == "__main__":
    main()
