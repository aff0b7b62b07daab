#!/usr/bin/env python3
"""demo-compare.py - are two `ogm demo` output trees the same measurement?

    scripts/demo-compare.py OLD NEW

For checking that a change of the code's structure changed no output: the
two trees must hold the same files with the same bytes, except what
differs between any two runs of the same binary or between two builds:
- the build id (8 hex digits after "build", in EXR attributes, JSON and
  HTML; OLD's is replaced by NEW's before comparing),
- wall-clock times ("utc", "created", "timing_s", the report's
  "separation time", the journal's times), the demo's directory name, the
  simulator's temporary socket path,
- and the SHA-256 of files that differ only by the above.
Output-directory markers (.ogm-output) are reported, not compared. Prints
every difference that remains and exits 1 if there is any.
"""
import os
import re
import sys

old, new = sys.argv[1], sys.argv[2]


def build_id(root):
    for dp, _, fs in os.walk(root):
        for f in fs:
            if f == "summary.json":
                m = re.search(rb'"build": "([0-9a-f]{8})"',
                              open(os.path.join(dp, f), "rb").read())
                if m:
                    return m.group(1)
    sys.exit(f"no build id found under {root}")


def files(root):
    out = set()
    for dp, _, fs in os.walk(root):
        for f in fs:
            out.add(os.path.relpath(os.path.join(dp, f), root))
    return out


VOLATILE = [
    rb'"(utc|created)": "[^"]*"',
    rb'"timing_s": \{[^}]*\}',
    rb'"wall_s": [0-9.e+-]+',
    rb'<tr><th>separation time</th><td>[^<]*</td></tr>',
    rb'/tmp/ogm-sim-[A-Za-z0-9]+/',
    rb"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ",
    rb"\b[0-9a-f]{64}\b",
]


def normal(data, root, bid, newbid):
    data = data.replace(bid, newbid)
    name = re.escape(os.path.basename(root.rstrip("/")).encode())
    data = re.sub(rb'(?<=["/ >])' + name + rb'(?=[/"<])', b"DEMO", data)
    for v in VOLATILE:
        data = re.sub(v, b"<volatile>", data)
    return data


def main():
    bo, bn = build_id(old), build_id(new)
    fo, fn = files(old), files(new)
    markers = {f for f in fn ^ fo if os.path.basename(f) == ".ogm-output"}
    bad = [f"only in {old}: {f}" for f in sorted(fo - fn - markers)]
    bad += [f"only in {new}: {f}" for f in sorted(fn - fo - markers)]
    same = 0
    for f in sorted(fo & fn):
        a = open(os.path.join(old, f), "rb").read()
        b = open(os.path.join(new, f), "rb").read()
        if a == b or a.replace(bo, bn) == b:
            same += 1
            continue
        if normal(a, old, bo, bn) == normal(b, new, bn, bn):
            same += 1
            continue
        bad.append(f"differs: {f}")
    for line in bad:
        print(line)
    print(f"{same} files the same (build {bo.decode()} -> {bn.decode()}), "
          f"{len(bad)} differences, {len(markers)} output markers only in "
          "one tree")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
