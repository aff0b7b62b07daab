#!/usr/bin/env python3
"""check-source.py - the naming and file-header rules of host/ and common/

    scripts/check-source.py [ROOT]      (ROOT: the source tree, default ..)

The rules (docs/architecture.md, "Names"), in the spirit of curl's checksrc:
  1. Every C/C++ source and header starts with a header comment
     `/* NAME - summary` (or `// NAME - summary`), NAME the file's own name
     (optionally with its folder: `board/gpio.h`).
  2. A module is one .c (+ .h) and its name is the file's name. Every symbol
     a host/ file exports (a non-static function or variable defined at file
     scope) starts with `NAME_` (or is NAME itself); in common/, the library
     both programs link, with `ogm_NAME_`. Commands are host/cli/cmd_X.c and
     export cmd_X...; host/cli/main.c exports only main.
  3. A folder's internal.h is included only by files of that folder.
  4. No function is longer than MAX_FUNCTION_LINES lines (its body, from
     the line of its opening brace to the closing one), so that a function
     fits a screen or two and is split along its real seams. Data tables
     are not functions and have no limit.

Prints one line per violation, `FILE:LINE: message`, and exits 1 if there
is any. It reads sources only (the format stage runs before any build), so
it recognises definitions by their clang-formatted shape: a declarator at
column 0 at brace depth 0, not `static`, not a prototype.
"""

import os
import re
import sys

ROOT = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else
                       os.path.join(os.path.dirname(__file__), ".."))
CHECKED = ("host", "common")
SOURCES = (".c", ".cpp")
HEADERS = (".h", ".hpp", ".h.in")

MAX_FUNCTION_LINES = 120

problems = []


def report(path, line, msg):
    problems.append(f"{os.path.relpath(path, ROOT)}:{line}: {msg}")


def strip_comments_and_strings(text):
    """The text with comments, string and character literals blanked
    (newlines kept, so line numbers stay right)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(c + re.sub(r"[^\n]", " ", text[i + 1:j - 1]) + c)
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


# A declarator at column 0: type words, then NAME( or NAME[ / NAME = / NAME;
DEF_FN = re.compile(r"^(?!static\b|typedef\b|extern\b|struct\s+\w+\s*\{|"
                    r"enum\b|union\b|#|namespace\b|template\b|using\b)"
                    r"[A-Za-z_][\w\s\*,]*?\b([A-Za-z_]\w*)\s*\(")
DEF_VAR = re.compile(r"^(?!static\b|typedef\b|extern\b|#|namespace\b|"
                     r"using\b|template\b|return\b)(?:const\s+)?"
                     r"(?:struct\s+|enum\s+|unsigned\s+)?\w+[\s\*]+"
                     r"(?:const\s+)?([A-Za-z_]\w*)\s*(?:\[[^\]]*\])*\s*(=|;)")


def exported_symbols(path):
    """(line, name) of every non-static file-scope definition."""
    text = strip_comments_and_strings(open(path, encoding="utf-8").read())
    lines = text.split("\n")
    depth = 0
    extern_c = set()  # depths that are `extern "C" {` blocks
    found = []
    pending = None  # a function declarator waiting for its `{` or `;`
    for no, line in enumerate(lines, 1):
        if depth == 0 or depth in extern_c:
            m = DEF_FN.match(line) if line[:1].strip() else None
            if m and "::" not in line and not line.startswith(("if", "for", "while", "switch", "return")):
                pending = (no, m.group(1))
            elif line[:1].strip():
                v = DEF_VAR.match(line)
                if v and "(" not in line:
                    found.append((no, v.group(1)))
        for ch in line:
            if ch == "{":
                if pending and (depth == 0 or depth in extern_c):
                    found.append(pending)
                    pending = None
                if re.search(r'extern\s+"C"\s*\{', line) and depth == 0:
                    extern_c.add(depth + 1)
                depth += 1
            elif ch == "}":
                extern_c.discard(depth)
                depth -= 1
            elif ch == ";" and pending and depth in (0, *extern_c):
                pending = None  # a prototype, not a definition
    return found


FN_START = re.compile(r"^(?:static\s+)?(?:inline\s+)?[A-Za-z_][\w\s\*,]*?"
                      r"\b([A-Za-z_]\w*)\s*\(")


def check_lengths(path):
    """Every function body (a `{` at column 0 after a declarator at column
    0) up to its `}` at column 0."""
    text = strip_comments_and_strings(open(path, encoding="utf-8").read())
    lines = text.split("\n")
    name, start = None, 0
    for no, line in enumerate(lines, 1):
        m = FN_START.match(line)
        if m and not line.rstrip().endswith(";"):
            name = m.group(1)
        elif line.startswith("{") and name:
            start = no
        elif line.startswith("}") and start:
            if no - start + 1 > MAX_FUNCTION_LINES:
                report(path, start, f"function '{name}' is {no - start + 1}"
                       f" lines (at most {MAX_FUNCTION_LINES}): split it "
                       "along its seams")
            name, start = None, 0


def check_header_comment(path):
    name = os.path.basename(path)
    if name.endswith(".in"):
        name = name[:-3]
    first = open(path, encoding="utf-8").readline()
    m = re.match(r"^(?:/\*|//) ((?:[\w.-]+/)?[\w.+-]+) - \S", first)
    if not m or os.path.basename(m.group(1)) != name:
        report(path, 1, f"no header comment '/* {name} - summary'")


def check_exports(path, folder, base):
    for line, sym in exported_symbols(path):
        if folder == "common":
            ok = sym == "ogm_" + base or sym.startswith("ogm_" + base + "_")
            want = f"ogm_{base}_"
        elif path.endswith(os.path.join("cli", "main.c")):
            ok, want = sym == "main", "main (nothing else)"
        else:
            ok = sym == base or sym.startswith(base + "_")
            want = f"{base}_"
        if not ok:
            report(path, line, f"exported '{sym}' does not start with "
                   f"'{want}' (make it static, or move it to the module "
                   f"it belongs to)")


INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def check_internal_includes(path):
    here = os.path.dirname(os.path.relpath(path, os.path.join(ROOT, "host")))
    for no, line in enumerate(open(path, encoding="utf-8"), 1):
        m = INCLUDE.match(line)
        if not m or os.path.basename(m.group(1)) != "internal.h":
            continue
        target = os.path.dirname(m.group(1))
        if target and target != here:
            report(path, no, f"includes {m.group(1)}: a folder's internal.h "
                   "is for that folder only")


def main():
    for top in CHECKED:
        for dirpath, _, files in os.walk(os.path.join(ROOT, top)):
            for f in sorted(files):
                path = os.path.join(dirpath, f)
                if not f.endswith(SOURCES + HEADERS):
                    continue
                check_header_comment(path)
                if path.startswith(os.path.join(ROOT, "host")):
                    check_internal_includes(path)
                if f.endswith(SOURCES):
                    check_exports(path, top, os.path.splitext(f)[0])
                    check_lengths(path)
    for p in problems:
        print("source:", p)
    if problems:
        print(f"source: {len(problems)} problem(s)")
        return 1
    print("source: host/ and common/ follow the naming, header and length rules")
    return 0


if __name__ == "__main__":
    sys.exit(main())
