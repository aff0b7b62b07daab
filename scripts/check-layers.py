#!/usr/bin/env python3
"""check-layers.py - which part of the tree may include which

    scripts/check-layers.py [ROOT]      (ROOT: the source tree, default ..)

The programs share only protocol/ and common/ (docs/architecture.md):

    protocol/        includes only protocol/
    common/          common/, protocol/
    firmware/ core   protocol/, the core (firmware/*.h) and its contracts
                     (firmware/board/) -- never a port
    firmware/PORT/   the above and its own folder
    hil/             hil/, common/, protocol/, firmware/ (core, board/ and
                     the sim/ port it runs the core on)
    host/            host/, common/, protocol/ -- never hil/ or firmware/

tests/ and bench/ may include anything. An `#include "X"` is resolved the
way the compiler would find it: the includer's own folder first, then every
header in the tree whose path ends in X. It is a violation when every
candidate lies in a part the includer may not use. Prints `FILE:LINE:
message` per violation and exits 1 if there is any.
"""

import os
import re
import subprocess
import sys

ROOT = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else
                       os.path.join(os.path.dirname(__file__), ".."))
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')
PORTS = ("sim", "stm32f4", "template")


def part(rel):
    """The layering part a repo-relative path belongs to."""
    top = rel.split("/", 1)[0]
    if top == "firmware":
        sub = rel.split("/")
        if len(sub) > 2 and sub[1] in PORTS:
            return "firmware/" + sub[1]
        return "firmware"  # core and board/ contracts
    return top


def allowed(src):
    p = part(src)
    if p == "protocol":
        return {"protocol"}
    if p == "common":
        return {"common", "protocol"}
    if p == "firmware":
        return {"firmware", "protocol"}
    if p.startswith("firmware/"):
        return {"firmware", p, "protocol"}
    if p == "hil":
        return {"hil", "common", "protocol", "firmware", "firmware/sim"}
    if p == "host":
        return {"host", "common", "protocol"}
    return None  # tests, bench, ...: unrestricted


def tracked_files():
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, check=True,
                             capture_output=True, text=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        out = [os.path.relpath(os.path.join(d, f), ROOT)
               for d, _, fs in os.walk(ROOT) for f in fs]
    return [f for f in out if f.endswith((".c", ".cpp", ".h", ".hpp", ".h.in"))]


def main():
    files = tracked_files()
    headers = [f[:-3] if f.endswith(".h.in") else f for f in files
               if f.endswith((".h", ".hpp", ".h.in"))]
    problems = []
    for src in files:
        ok = allowed(src)
        if ok is None:
            continue
        with open(os.path.join(ROOT, src), encoding="utf-8") as fh:
            lines = fh.readlines()
        for no, line in enumerate(lines, 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            inc = m.group(1)
            own = os.path.normpath(os.path.join(os.path.dirname(src), inc))
            if own in headers:
                cands = [own]
            else:
                cands = [h for h in headers if h == inc or h.endswith("/" + inc)]
            if not cands:
                continue  # a system or generated header outside the tree
            parts = {part(c) for c in cands}
            if not parts & ok:
                problems.append(f"{src}:{no}: includes \"{inc}\" from "
                                f"{', '.join(sorted(parts))}/, which "
                                f"{part(src)}/ may not use")
    for p in problems:
        print("layers:", p)
    if problems:
        print(f"layers: {len(problems)} problem(s)")
        return 1
    print(f"layers: {len(files)} files keep to the include rules")
    return 0


if __name__ == "__main__":
    sys.exit(main())
