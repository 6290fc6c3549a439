#!/usr/bin/python3
"""python-can (Debian's python3-can) reads a candump -L capture of the vcan
suite: every line must come back as one message with the same timestamp, ID,
FD flag and payload as the text says. Prints one summary line; exit 1 on any
difference. usage: python_can_reads_capture.py CAPTURE [NODE]"""
import re
import sys

import can

LINE = re.compile(r"^\((\d+\.\d+)\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#(#[0-9A-F])?([0-9A-F]*)$")


def main():
    path = sys.argv[1]
    node = int(sys.argv[2]) if len(sys.argv) > 2 else None
    with open(path) as f:
        lines = [l.rstrip("\n") for l in f if l.strip()]
    messages = list(can.LogReader(path))
    if len(messages) != len(lines):
        print(f"python-can: {len(messages)} messages from {len(lines)} lines of {path}")
        return 1
    commands = 0
    for k, (text, m) in enumerate(zip(lines, messages)):
        t = LINE.match(text)
        if not t:
            print(f"line {k + 1} is not a candump -L line: {text}")
            return 1
        stamp, _, ident, fd, data = t.groups()
        want = (float(stamp), int(ident, 16), fd is not None, bytes.fromhex(data))
        got = (m.timestamp, m.arbitration_id, m.is_fd, bytes(m.data))
        if abs(want[0] - got[0]) > 1e-6 or want[1:] != got[1:]:
            print(f"line {k + 1}: {text} read as {got}")
            return 1
        # VelocityCommand of the node: type 0x02 in the ID's high nibbles (PROTOCOL.md), 8 bytes.
        if node is not None and m.arbitration_id == 0x020 | node and len(m.data) == 8:
            commands += 1
    print(f"python-can {can.__version__}: {len(messages)} messages, identical to the capture's text"
          + (f", {commands} velocity commands of node {node}" if node is not None else ""))
    return 0 if node is None or commands > 0 else 1


sys.exit(main())
