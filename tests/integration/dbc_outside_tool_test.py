#!/usr/bin/python3
"""The generated DBCs in an outside tool: canmatrix (Debian's python3-canmatrix)
decodes real bus traffic, and agrees with `dsarl decode` on every signal.

For each (node, framing) in RUNS, `dsarl fil` runs one case over the in-process
bus and logs every frame; canmatrix loads `dsarl dbc --all-nodes [--fd]` and
decodes each frame of the log, and the physical value and the value-table
name of every signal must be what `dsarl decode` prints for that frame.

    dbc_outside_tool_test.py DSARL_PROGRAM SOURCE_DIR WORK_DIR
"""
import decimal
import logging
import re
import subprocess
import sys

logging.disable(logging.WARNING)  # canmatrix warns about formats it has no module for
import canmatrix  # noqa: E402
import canmatrix.formats  # noqa: E402

dsarl, src, work = sys.argv[1:4]
RUNS = [(0, False), (9, True), (15, False), (15, True)]  # (node, fd)
TOKEN = re.compile(r"(\w+)=(0x[0-9A-F]+|-?[0-9.]+)(?: (?:m/s|m|rad|us|ms)(?= |;|$))?(?: \((\w+(?:\+\w+)*)\))?")
HUMAN = ("HumanPx", "HumanPy", "HumanVx", "HumanVy", "HumanRadius")


def decode_text(log):
    """`dsarl decode` of the log: one dict per frame, signal -> (value, name)."""
    out = subprocess.run([dsarl, "decode", log], check=True, capture_output=True, text=True).stdout
    frames = []
    for line in out.splitlines():
        if re.match(r"^\d+\.\d{6} ", line):
            frames.append({})
            line = line.split(": ", 1)[1] if ": " in line else ""
        elif not line.startswith("    [") or not frames:
            continue  # the summary
        slot = re.match(r"^    \[(\d)\] (?:(?:RobotMotion|RobotGoal|RobotParams): )?(.*)$", line)
        suffix = ""
        if slot:
            line = slot.group(2)
            fd_human = "HumanPx=" in line or line.startswith("zero")
            suffix = "_" + slot.group(1) if fd_human else ""
            if line.startswith("zero"):
                for s in HUMAN:
                    frames[-1][s + suffix] = (decimal.Decimal(0), None)
                continue
        for name, value, label in TOKEN.findall(line):
            v = decimal.Decimal(int(value, 16)) if value.startswith("0x") else decimal.Decimal(value)
            frames[-1][name + suffix] = (v, label or None)
    return frames


def check_run(node, fd):
    log = f"{work}/node{node}{'_fd' if fd else ''}.log"
    dbc = f"{work}/all{'_fd' if fd else ''}.dbc"
    subprocess.run([dsarl, "dbc", "--all-nodes", "--out", dbc] + (["--fd"] if fd else []), check=True)
    # One case; the kernel values the nearest human only and calibrates on one
    # episode (cheap under ASan); the snapshots still carry all five humans.
    subprocess.run([dsarl, "fil", "--policy", f"{src}/weights/sarl_invisible.json", "--cases", "1", "--node",
                    str(node), "--max-humans", "1", "--calibration-episodes", "1", "--log", log, "--quiet"] +
                   (["--fd"] if fd else []), check=True, capture_output=True)
    db = canmatrix.formats.loadp_flat(dbc)
    expected = decode_text(log)
    lines = [l for l in open(log) if l.strip()]
    assert len(lines) == len(expected), f"{log}: {len(lines)} frames, dsarl decode printed {len(expected)}"
    failures, signals, names = [], 0, 0
    for line, want in zip(lines, expected):
        ident, data = line.split()[2].split("#", 1)
        is_fd = data.startswith("#")
        payload = bytes.fromhex(data[2:] if is_fd else data)
        frame = db.frame_by_id(canmatrix.ArbitrationId(int(ident, 16)))
        if frame is None:
            failures.append(f"{ident}: no frame in {dbc}")
            continue
        if frame.is_fd != is_fd:
            failures.append(f"{ident} {frame.name}: the DBC says fd={frame.is_fd}, the bus sent fd={is_fd}")
        # FD frames carry the smallest valid length that holds their records:
        # the absent slots are zero, as the padding slots are.
        got = frame.decode(payload.ljust(frame.size, b"\0") if is_fd else payload)
        if is_fd and "HumanPx_0" in got:
            for slot in range(8):  # slots past the payload: dsarl decode prints none
                for s in HUMAN:
                    want.setdefault(f"{s}_{slot}", (decimal.Decimal(0), None))
        if set(got) != set(want):
            failures.append(f"{ident} {frame.name}: canmatrix has {sorted(got)}, dsarl decode {sorted(want)}")
            continue
        for name, (value, label) in want.items():
            signals += 1
            d = got[name]
            if d.phys_value != value:
                failures.append(f"{ident} {frame.name}.{name}: canmatrix {d.phys_value}, dsarl decode {value}")
            named = d.named_value if d.named_value != d.phys_value else None
            names += label is not None
            if label is not None and str(named) != label:
                failures.append(f"{ident} {frame.name}.{name}: canmatrix names it {named}, dsarl decode {label}")
    if names == 0:
        failures.append("no signal with a value-table name was compared")
    print(f"node {node}{' FD' if fd else ''}: {len(lines)} frames, {signals} signals ({names} named): "
          f"{'agree' if not failures else f'{len(failures)} differences'}")
    for f in failures[:5]:
        print("  " + f)
    return not failures


ok = all([check_run(node, fd) for node, fd in RUNS])
print("dbc outside-tool test: " + ("passed" if ok else "FAILED"))
sys.exit(0 if ok else 1)
