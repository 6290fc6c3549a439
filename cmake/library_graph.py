#!/usr/bin/env python3
"""The graph of the project's own libraries, from its CMake files.

Reads every CMakeLists.txt and *.cmake under the repository (build trees
excepted), takes the libraries that add_library() names literally (dsarl_*)
and the target_link_libraries() edges between them, and prints one line per
edge: "dsarl_codegen -> dsarl_model (PUBLIC)  codegen/CMakeLists.txt".

  library_graph.py            print the edges, then check
  library_graph.py --mermaid  print the graph as a Mermaid flowchart, then check
  library_graph.py --check    check only (one summary line)

The check fails (exit 1) when the graph has a cycle, for example a library
that links one that links it back, naming the cycle. Edges inside if() blocks
count as well: every configuration must be a DAG. Names made of variables
(${target}) and generator expressions are not followed.
"""

import argparse
import os
import re
import sys

PREFIX = "dsarl_"
SKIP_DIRS = {".git", "build", "out", "_deps"}
KEYWORDS = {"PUBLIC", "PRIVATE", "INTERFACE", "LINK_PUBLIC", "LINK_PRIVATE", "LINK_INTERFACE_LIBRARIES"}
LIBRARY_KINDS = {"STATIC", "SHARED", "MODULE", "OBJECT", "INTERFACE", "ALIAS", "IMPORTED", "GLOBAL", "EXCLUDE_FROM_ALL"}


def cmake_files(root):
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d not in SKIP_DIRS and not d.startswith("build"))
        for name in sorted(filenames):
            if name == "CMakeLists.txt" or name.endswith(".cmake"):
                yield os.path.join(dirpath, name)


def strip_comments(text):
    """CMake text without # comments (line and bracket), quoted strings kept."""
    text = re.sub(r"#\[(=*)\[.*?\]\1\]", " ", text, flags=re.S)
    out = []
    for line in text.splitlines():
        in_quote = False
        cut = len(line)
        for i, ch in enumerate(line):
            if ch == '"' and (i == 0 or line[i - 1] != "\\"):
                in_quote = not in_quote
            elif ch == "#" and not in_quote:
                cut = i
                break
        out.append(line[:cut])
    return "\n".join(out)


def commands(text):
    """(name, [arguments]) for every command call, arguments split on blanks."""
    for m in re.finditer(r"\b([A-Za-z_][A-Za-z0-9_]*)\s*\(", text):
        depth, i = 1, m.end()
        while i < len(text) and depth:
            depth += {"(": 1, ")": -1}.get(text[i], 0)
            i += 1
        body = text[m.end():i - 1]
        args = [a.strip('"') for a in re.findall(r'"[^"]*"|[^\s"]+', body)]
        yield m.group(1).lower(), args


def read_graph(root):
    libraries = {}  # name -> file that adds it
    links = []  # (from, to, scope, file)
    for path in cmake_files(root):
        with open(path, encoding="utf-8") as f:
            text = strip_comments(f.read())
        rel = os.path.relpath(path, root)
        for name, args in commands(text):
            if name == "add_library" and args and args[0].startswith(PREFIX) and "$" not in args[0]:
                libraries.setdefault(args[0], rel)
            elif name == "target_link_libraries" and args and args[0].startswith(PREFIX):
                scope = "PUBLIC"  # the plain signature
                for item in args[1:]:
                    if item in KEYWORDS:
                        scope = item
                    elif item.startswith(PREFIX) and "$" not in item:
                        links.append((args[0], item, scope, rel))
    edges = sorted({(a, b, s, f) for a, b, s, f in links if a in libraries and b in libraries})
    return libraries, edges


def find_cycle(libraries, edges):
    """A cycle as a list of names (first == last), or None."""
    succ = {lib: sorted({b for a, b, _, _ in edges if a == lib}) for lib in libraries}
    state = {}  # 1: on the path, 2: done
    path = []

    def visit(lib):
        state[lib] = 1
        path.append(lib)
        for nxt in succ[lib]:
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[lib] = 2
        return None

    for lib in sorted(libraries):
        if lib not in state:
            found = visit(lib)
            if found:
                return found
    return None


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=os.path.dirname(here), help="repository root (default: this script's ../)")
    parser.add_argument("--check", action="store_true", help="print only a summary line; exit 1 on a cycle")
    parser.add_argument("--mermaid", action="store_true", help="print the graph as a Mermaid flowchart")
    args = parser.parse_args()

    libraries, edges = read_graph(args.root)
    if not libraries:
        print(f"library_graph: no add_library({PREFIX}...) under {args.root}", file=sys.stderr)
        return 1
    if args.mermaid:
        print("flowchart BT")
        for lib in sorted(libraries):
            if not any(lib in (a, b) for a, b, _, _ in edges):
                print(f"  {lib}")
        for a, b, scope, _ in edges:
            print(f"  {a} -->|{scope}| {b}")
    elif not args.check:
        for a, b, scope, path in edges:
            print(f"{a} -> {b} ({scope})  {path}")

    cycle = find_cycle(libraries, edges)
    if cycle:
        where = {(a, b): f for a, b, _, f in edges}
        steps = ", ".join(f"{a} -> {b} in {where[(a, b)]}" for a, b in zip(cycle, cycle[1:]))
        kind = "links back" if len(cycle) == 3 else "cycle"
        print(f"library_graph: error: {kind}: {' -> '.join(cycle)} ({steps})", file=sys.stderr)
        return 1
    if args.check:
        print(f"library_graph: {len(libraries)} libraries, {len(edges)} links between them, no cycle")
    return 0


if __name__ == "__main__":
    sys.exit(main())
