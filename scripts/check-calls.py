#!/usr/bin/env python3
"""check-calls.py - no circles in the call graph between files

    scripts/check-calls.py BUILD_DIR [LIBRARY...]

For each static library of the program parts (default: ogm_host,
ogm_common, ogm_hil, ogm_simcam_core, ogm_simcam, ogm_fw_sim, ogm_protocol)
it reads every object file's defined and undefined symbols (`nm`) and draws
an edge A -> B when A's object calls (or references) a symbol B's object
defines. A strongly connected component of more than one file is a circle:
two modules that, directly or through others, call each other. It prints
each circle with the edges that close it and exits 1 if there is any.

Calls from the firmware core into a port's implementation of the board/
contracts (clock_now_us, gpio_read, ...) are not module calls: the core
calls the contract, and the port's interrupt entry calling the core is the
other side of that contract, so the port's own objects are left out.
"""

import collections
import json
import os
import re
import subprocess
import sys

DEFAULT = ["ogm_host", "ogm_common", "ogm_hil", "ogm_simcam_core",
           "ogm_simcam", "ogm_fw_sim", "ogm_protocol"]
PORT_FILES = ("sim_port.c",)  # ogm_fw_sim: the core (../*.c) + its port


def objects(build, lib):
    """The library's object files the current build makes (an object left
    by a source that moved away is not in compile_commands.json)."""
    with open(os.path.join(build, "compile_commands.json")) as f:
        cmds = json.load(f)
    tag = os.sep + "CMakeFiles" + os.sep + lib + ".dir" + os.sep
    out = []
    for c in cmds:
        m = re.search(r"-o (\S+)", c["command"])
        if m and tag in os.sep + m.group(1):
            out.append(os.path.join(c["directory"], m.group(1)))
    return sorted(out)


def module_name(obj, lib):
    rel = obj.split(lib + ".dir" + os.sep, 1)[1][:-2]  # strip ".o"
    return rel.replace("__" + os.sep, "")


def symbols(obj):
    out = subprocess.run(["nm", "-P", obj], check=True, capture_output=True,
                         text=True).stdout
    defined, undefined = set(), set()
    for line in out.splitlines():
        f = line.split()
        if len(f) < 2:
            continue
        if f[1] in "TDBRCVW":
            defined.add(f[0])
        elif f[1] == "U":
            undefined.add(f[0])
    return defined, undefined


def circles(graph):
    """Tarjan's strongly connected components of size > 1."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def main():
    if len(sys.argv) < 2:
        print(__doc__.strip().split("\n")[2].strip(), file=sys.stderr)
        return 2
    build, libs = sys.argv[1], sys.argv[2:] or DEFAULT
    found = 0
    for lib in libs:
        objs = [o for o in objects(build, lib)
                if module_name(o, lib) not in PORT_FILES]
        if not objs:
            print(f"calls: {lib}: no object files under {build}")
            return 2
        defs, undefs = {}, {}
        for o in objs:
            m = module_name(o, lib)
            d, u = symbols(o)
            undefs[m] = u
            for s in d:
                defs[s] = m
        graph = collections.defaultdict(set)
        why = collections.defaultdict(list)
        for m, us in undefs.items():
            graph[m]
            for s in us:
                d = defs.get(s)
                if d and d != m:
                    graph[m].add(d)
                    why[(m, d)].append(s)
        for comp in circles(graph):
            found += 1
            print(f"calls: circle in {lib}: {' '.join(comp)}")
            for a in comp:
                for b in sorted(graph[a] & set(comp)):
                    print(f"calls:   {a} -> {b} "
                          f"({', '.join(sorted(why[(a, b)])[:4])})")
    if found:
        print(f"calls: {found} circle(s)")
        return 1
    print(f"calls: no circles in {', '.join(libs)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
