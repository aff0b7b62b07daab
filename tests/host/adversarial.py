#!/usr/bin/env python3
"""adversarial.py - every command under misuse: nothing lost, nothing silently wrong

    adversarial.py OGM BENCH_GEN

Runs the real `ogm` binary (a black box) on a small generated import
dataset and a capture-like layout, case by case. Every case asserts the
exit status, a piece of the message, and that every input file is
byte-identical afterwards (a SHA-256 of every file under every input, and
the listing). The classes: outputs that equal, contain or lie inside an
input (also through symlinks, `..`, trailing slashes); --force over a
folder the command did not write; names that are not UTF-8 or that carry
markup; single-file outputs over existing files or their own inputs;
usage errors of every command; a disk that fills up (a 16 KiB tmpfs in
a private mount namespace); SIGKILL and SIGINT at
points in a run and the next run after it; two writers at once; `ogm
verify` on damaged datasets; every reader of a capture dataset on files
changed after capture (a manifest written here with hashlib). Prints one line per case; exits 1 if any
failed.
"""

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

OGM, GEN = sys.argv[1], sys.argv[2]
ROOT = tempfile.mkdtemp(prefix="ogm-adversarial-")
failures = []
count = 0


def tree_hash(path):
    """Listing and contents of everything under path (or the file)."""
    h = hashlib.sha256()
    if os.path.isfile(path) or os.path.islink(path):
        h.update(open(path, "rb").read())
        return h.hexdigest()
    for dp, dns, fns in sorted(os.walk(path)):
        dns.sort()
        for f in sorted(fns):
            p = os.path.join(dp, f)
            h.update(os.fsencode(os.path.relpath(p, path)) + b"\0")
            if os.path.islink(p):
                h.update(b"link:" + os.fsencode(os.readlink(p)))
            else:
                h.update(open(p, "rb").read())
    return h.hexdigest()


def run(args, env=None, timeout=120):
    e = dict(os.environ, OGM_NO_FSYNC="1")
    if env:
        e.update(env)
    p = subprocess.run([OGM] + args, capture_output=True, env=e,
                       timeout=timeout, cwd=ROOT)
    return p.returncode, (p.stdout + p.stderr).decode("utf-8", "replace")


def case(name, args, rc, words, keep, env=None, after=None):
    """Run `ogm ARGS`: want exit rc, words in the output, every path in
    keep byte-identical, and after() (if given) true."""
    global count
    count += 1
    before = {k: tree_hash(k) for k in keep}
    got, out = run(args, env)
    why = []
    if got != rc:
        why.append("exit %d, want %d" % (got, rc))
    for w in ([words] if isinstance(words, str) else words):
        if w not in out:
            why.append("no '%s' in the output" % w)
    for k in keep:
        if tree_hash(k) != before[k]:
            why.append("%s changed" % k)
    if after and not after():
        why.append("the state after it is wrong")
    if why:
        failures.append(name)
        print("FAIL %s: %s\n     ogm %s\n     %s" %
              (name, "; ".join(why), " ".join(args), out.strip()[-400:]))
    else:
        print("ok   %s" % name)


def at(*p):
    return os.path.join(ROOT, *p)


def setup():
    subprocess.run([GEN, at("in"), "16", "15", "8"], check=True,
                   capture_output=True)
    rc, out = run(["separate", at("in"), at("sep")])
    assert rc == 0, out
    rc, out = run(["analyze", at("in"), at("sep"), at("an")])
    assert rc == 0, out
    rc, out = run(["separate", at("in"), at("x-sep")])
    assert rc == 0, out
    rc, out = run(["analyze", at("in"), at("sep"), at("x-an")])
    assert rc == 0, out
    os.symlink(at("in"), at("inlink"))
    os.makedirs(at("mine"))
    open(at("mine", "thesis.tex"), "w").write("years of work\n")


def outputs_for(cmd, out, force=False):
    f = ["--force"] if force else []
    if cmd == "separate":
        return ["separate"] + f + [at("in"), out]
    if cmd == "analyze":
        return ["analyze"] + f + [at("in"), at("sep"), out]
    if cmd == "evaluate":
        return ["evaluate"] + f + ["--crossed", at("in"), "--sample",
                                   at("in"), at("sep"), out]
    return ["report"] + f + ["--separated", at("sep"), "--analysis",
                             at("an"), "--input", at("in"), out]


INPUTS = [at("in"), at("sep"), at("an"), at("mine")]


def overlap_cases():
    shapes = [("OUT is IN", lambda: at("in")),
              ("OUT is IN/", lambda: at("in") + "/"),
              ("OUT inside IN", lambda: at("in", "new")),
              ("OUT contains IN", lambda: ROOT),
              ("OUT a symlink to IN", lambda: at("inlink")),
              ("OUT IN via ..", lambda: at("sep", "..", "in")),
              ("OUT inside SEPARATED", lambda: at("sep", "x"))]
    for cmd in ("separate", "analyze", "evaluate", "report"):
        for label, out in shapes:
            if cmd == "separate" and label == "OUT inside SEPARATED":
                continue  # SEPARATED is not separate's input
            for force in (False, True):
                case("%s: %s%s" % (cmd, label, " --force" if force else ""),
                     outputs_for(cmd, out(), force), 1, "overlap", INPUTS,
                     after=lambda: not os.path.exists(at("in", "new")))


def force_cases():
    for cmd in ("separate", "analyze", "evaluate", "report"):
        case("%s: --force over a user's folder" % cmd,
             outputs_for(cmd, at("mine"), True), 1,
             "was not written by `ogm %s`" % cmd, INPUTS)
        case("%s: over a non-empty folder" % cmd,
             outputs_for(cmd, at("mine"), False), 1,
             "exists and is not empty", INPUTS)
        out = at("own-" + cmd)
        case("%s: a fresh output" % cmd, outputs_for(cmd, out), 0, "",
             [at("in"), at("sep"), at("an")],
             after=lambda o=out: os.path.exists(os.path.join(
                 o, ".ogm-output")))
        case("%s: --force over its own earlier output" % cmd,
             outputs_for(cmd, out, True), 0, "", [at("in"), at("sep")])
        other = "analyze" if cmd == "separate" else "separate"
        case("%s: --force over %s's output" % (cmd, other),
             outputs_for(cmd, at("x-an" if cmd == "separate" else "x-sep"),
                         True), 1,
             "was not written by `ogm %s`" % cmd,
             INPUTS + [at("x-an"), at("x-sep")])


def name_cases():
    for cmd in ("separate", "analyze", "evaluate", "report"):
        case("%s: an output name that is not UTF-8" % cmd,
             outputs_for(cmd, at("caf\udce9")), 1,
             "caf\\xe9: the name is not valid UTF-8", INPUTS,
             after=lambda: not os.path.exists(at("caf\udce9")))
    # markup in a file name of the input: escaped in the report
    shutil.copytree(at("in"), at("hostile"))
    csv = open(at("hostile", "directions.csv")).read()
    first = csv.splitlines()[1].split(",")[2]
    evil = "x<img src=x onerror=alert(1)>.exr"
    os.rename(at("hostile", first), at("hostile", evil))
    open(at("hostile", "directions.csv"), "w").write(csv.replace(first, evil))
    rc, out = run(["separate", at("hostile"), at("hostile-sep")])
    assert rc == 0, out
    rc, out = run(["analyze", at("hostile"), at("hostile-sep"),
                   at("hostile-an")])
    assert rc == 0, out
    case("report: markup in an input file name",
         ["report", "--theta", "0", "--phi", "0", "--separated",
          at("hostile-sep"), "--analysis", at("hostile-an"), "--input",
          at("hostile"), at("hostile-rep")], 0, "", [at("hostile")],
         after=lambda: (lambda h: "x&lt;img src=x onerror=alert(1)&gt;.exr" in h and
                        "<img src=x" not in h and
                        "Content-Security-Policy" in h)(
             open(at("hostile-rep", "index.html")).read()))
    shutil.copytree(at("in"), at("latin1"))
    csv = open(at("latin1", "directions.csv"), "rb").read()
    first = csv.splitlines()[1].split(b",")[2]
    os.rename(os.path.join(at("latin1").encode(), first),
              os.path.join(at("latin1").encode(), b"caf\xe9.exr"))
    open(at("latin1", "directions.csv"), "wb").write(
        csv.replace(first, b"caf\xe9.exr"))
    case("separate: a file name in directions.csv that is not UTF-8",
         ["separate", at("latin1"), at("latin1-sep")], 1,
         ["directions.csv:2:", "caf\\xe9.exr", "not valid UTF-8"],
         [at("latin1")], after=lambda: not os.path.exists(at("latin1-sep")))
    case("a control character in a name reaches the terminal escaped",
         ["separate", at("no\x1b]0;owned\x07such"), at("o")], 1,
         "no\\x1b]0;owned\\x07such", [])


def control_cases():
    """A control sequence in any path or option value a command echoes
    reaches the terminal escaped, whatever the command and the error."""
    evil = at("no\x1b]0;owned\x07such")
    a = at("in", "t000_p000.exr")
    runs = [
        ("analyze", ["analyze", evil, at("sep"), "-o", at("o")]),
        ("evaluate", ["evaluate", at("sep"), "--dataset", evil, "-o",
                      at("o")]),
        ("report", ["report", "--separated", evil, "--analysis", at("an"),
                    "-o", at("o")]),
        ("merge", ["merge", "-e", "0.01", "-o", at("m.exr"), evil]),
        ("normalize", ["normalize", evil, a, "-o", at("n.exr")]),
        ("calibrate", ["calibrate", "-o", at("r.txt"), evil, a]),
        ("verify", ["verify", evil]),
        ("remerge", ["remerge", evil, "-o", at("o")]),
        ("an option value", ["separate", "--threads", "\x1b[2J", at("in"),
                             "-o", at("o")]),
        ("a global option", ["--x\x1b[2J", "separate"]),
    ]
    for what, args in runs:
        global count
        count += 1
        rc, out = run(args)
        raw = [c for c in ("\x1b", "\x07") if c in out]
        if rc == 0 or raw or "\\x1b" not in out:
            failures.append("control sequence: " + what)
            print("FAIL control sequence, %s: exit %d, raw %s\n     %r" %
                  (what, rc, raw, out.strip()[-300:]))
        else:
            print("ok   control sequence escaped: " + what)


def single_file_cases():
    a = at("in", "t000_p000.exr")
    b = at("in", "t015_p000.exr")
    open(at("keep.exr"), "w").write("not an image: the user's\n")
    case("normalize: OUT an existing file", ["normalize", a, b,
                                             at("keep.exr")], 1,
         "exists", [at("in"), at("keep.exr")])
    case("normalize: OUT is SAMPLE", ["normalize", a, b, a], 1,
         "is the input", [at("in")])
    case("normalize: OUT is WHITE via ..", ["normalize", a, b,
                                            at("sep", "..", "in",
                                               "t015_p000.exr")], 1,
         "is the input", [at("in")])
    case("merge: -o an existing file", ["merge", "-e", "0.01", "-o",
                                        at("keep.exr"), a], 1, "exists",
         [at("in"), at("keep.exr")])
    case("merge: -o is a frame", ["merge", "-e", "0.01", "-o", a, a], 1,
         "is the input", [at("in")])
    case("calibrate: -o an existing file", ["calibrate", "-o",
                                            at("keep.exr"), a, b], 1,
         "exists", [at("in"), at("keep.exr")])
    case("normalize: OUT not UTF-8", ["normalize", a, b, at("x\udcff.exr")],
         1, "not valid UTF-8", [at("in")])


def usage_cases():
    for cmd in ("separate", "evaluate", "analyze", "report", "merge",
                "normalize", "calibrate", "capture", "verify", "status",
                "home", "move", "shutter", "polarizer", "list", "demo",
                "stop"):
        case("%s: an unknown option" % cmd, [cmd, "--no-such-option"], 2,
             "", INPUTS)
    for cmd in ("separate", "analyze", "normalize", "merge", "verify"):
        case("%s: missing arguments" % cmd, [cmd], 2, "Usage", INPUTS)
    case("an unknown command", ["separat"], 2, "unknown command", INPUTS)
    # one ROI spelling (N or WxH) and one parser: every malformed one is a
    # usage error, before anything is created
    for bad in ("16abc", "0", "64x", "x16", "16x12x3", "-16", "99999",
                "1e2", ""):
        case("demo: --roi '%s'" % bad, ["demo", "--roi", bad, "-o",
             at("roi-out")], 2, "--roi N or WxH", INPUTS,
             after=lambda: not os.path.exists(at("roi-out")))
        case("capture: --roi '%s'" % bad, ["capture", "--check", "--roi",
             bad], 2, "--roi N or WxH", INPUTS)


# Every number-valued option of every file command, with the arguments that
# make the command run otherwise: (command words before, option, words after)
NUMBER_OPTIONS = [
    (["separate"], o, [at("in"), "-o", at("num-out")])
    for o in ("--k", "--grey-tol", "--chroma-k", "--mem-mb", "--threads")
] + [
    (["analyze"], o, [at("in"), at("sep"), "-o", at("num-out")])
    for o in ("--theta", "--phi", "--fig-phi", "--bins", "--threads")
] + [
    (["evaluate", "--crossed", at("in"), "--sample", at("in")], o,
     [at("sep"), "-o", at("num-out")])
    for o in ("--theta", "--phi", "--threads")
] + [
    (["report", "--separated", at("sep"), "--analysis", at("an")], o,
     ["-o", at("num-out")])
    for o in ("--theta", "--phi", "--relight-size", "--relight-budget")
] + [
    (["merge", "-o", at("num-out.exr")], o,
     [at("in", "t000_p000.exr")])
    for o in ("--dark-count", "--margin", "--min-snr")
] + [
    (["normalize", "-o", at("num-out.exr")], o,
     [at("in", "t000_p000.exr"), at("in", "t010_p000.exr")])
    for o in ("--min-white", "--max-dark")
] + [
    (["calibrate", "-o", at("num-out.json")], o,
     [at("in", "t000_p000.exr"), at("in", "t010_p000.exr")])
    for o in ("--lambda", "--samples", "--refine")
] + [
    (["remerge", "-o", at("num-out")], o, [at("in")])
    for o in ("--margin", "--min-snr")
] + [(["capture", "--check"], "--progress-every", [])]


def number_cases():
    """A number option's value is the whole argument, one finite number in
    the option's range: trailing text, blanks, hex, nan, an empty string
    and out-of-range values are usage errors naming the option, before
    anything is written -- atoi() and atof() took "2abc" as 2 and "" as 0
    (a valid margin)."""
    for pre, opt, post in NUMBER_OPTIONS:
        for bad in ("2abc", " 2", "0x10", "nan", "", "-1e9", "1e13"):
            # a new output name per case: nothing may be created there
            global count
            new = at("num-out-%d" % count)
            args = [a.replace(at("num-out"), new)
                    for a in pre + [opt, bad] + post]
            case("%s %s '%s'" % (pre[0], opt, bad), args, 2, [opt, "bad"],
                 INPUTS, after=lambda: not any(
                     n.startswith(os.path.basename(new))
                     for n in os.listdir(ROOT)))


def enospc_cases():
    """A real full filesystem: a 16 KiB tmpfs mounted over the output's
    folder in a private mount namespace (unshare -rm: no root needed where
    user namespaces are allowed). The check of what is left runs inside
    the namespace, since the tmpfs goes with it."""
    global count
    full = at("full")
    os.makedirs(full)
    for cmd in ("separate", "analyze", "evaluate", "report"):
        count += 1
        name = "%s: the disk fills up" % cmd
        out = os.path.join(full, "out-" + cmd)
        keep = [at("in"), at("sep"), at("an")]
        before = {k: tree_hash(k) for k in keep}
        script = ('d="$1"; shift; mount -t tmpfs -o size=16k none "$d" || '
                  'exit 99; "$@"; echo "rc=$?"; ls -A "$d"')
        argv = outputs_for(cmd, out)
        p = subprocess.run(["unshare", "-rm", "sh", "-c", script, "sh",
                            full, OGM] + argv[:1] + argv[1:],
                           capture_output=True, cwd=ROOT,
                           env=dict(os.environ, OGM_NO_FSYNC="1"))
        text = (p.stdout + p.stderr).decode("utf-8", "replace")
        shell = p.stdout.decode("utf-8", "replace")  # rc= and the listing
        if p.returncode == 99 or "rc=" not in shell:
            failures.append(name)
            print("FAIL %s: cannot mount a tmpfs here: %s" % (name, text))
            continue
        rc = int(shell.split("rc=")[1].split()[0])
        listing = shell.split("rc=")[1].split("\n", 1)[1].split()
        why = []
        if rc != 1:
            why.append("exit %d, want 1" % rc)
        if "No space left on device" not in text:
            why.append("the message does not say the disk is full")
        if listing:
            why.append("left in the full folder: %s" % listing)
        why += ["%s changed" % k for k in keep if tree_hash(k) != before[k]]
        if why:
            failures.append(name)
            print("FAIL %s: %s\n     %s" % (name, "; ".join(why),
                                           text.strip()[-300:]))
        else:
            print("ok   %s" % name)


def signal_cases():
    global count
    for sig in (signal.SIGKILL, signal.SIGINT, signal.SIGTERM):
        for delay in (0.05, 0.3):
            count += 1
            name = "separate: %s after %g s, then again" % (
                signal.Signals(sig).name, delay)
            out = at("sig-%d-%g" % (sig, delay))
            before = tree_hash(at("in"))
            p = subprocess.Popen([OGM, "separate", "--threads", "1",
                                  at("in"), out], cwd=ROOT,
                                 stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL,
                                 env=dict(os.environ, OGM_NO_FSYNC="1"))
            time.sleep(delay)
            p.send_signal(sig)
            p.wait()
            why = []
            if os.path.exists(out) and not os.path.exists(
                    os.path.join(out, "summary.json")):
                why.append("a half output after the signal")
            rc, o = run(["separate", at("in"), out]) if not \
                os.path.exists(out) else (0, "")
            if rc != 0:
                why.append("the next run failed: " + o[-200:])
            left = [f for f in os.listdir(ROOT)
                    if f.startswith(os.path.basename(out) + ".")]
            if left:
                why.append("leftovers %s" % left)
            if tree_hash(at("in")) != before:
                why.append("the input changed")
            if why:
                failures.append(name)
                print("FAIL %s: %s" % (name, "; ".join(why)))
            else:
                print("ok   %s" % name)


def concurrency_cases():
    global count
    count += 1
    name = "separate: two runs into one OUT at once"
    out = at("race")
    ps = [subprocess.Popen([OGM, "separate", at("in"), out], cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           env=dict(os.environ, OGM_NO_FSYNC="1"))
          for _ in range(2)]
    rcs = sorted(p.wait() for p in ps)
    ok = rcs[0] == 0 and os.path.exists(os.path.join(out, "summary.json"))
    left = [f for f in os.listdir(ROOT) if f.startswith("race.")]
    if not ok or left:
        failures.append(name)
        print("FAIL %s: exits %s, leftovers %s" % (name, rcs, left))
    else:
        print("ok   %s (exits %s)" % (name, rcs))


def verify_cases():
    ds = at("ds")
    os.makedirs(os.path.join(ds, "files"))
    blobs = {}
    for i in range(4):
        rel = "files/f%d.bin" % i
        data = os.urandom(1000 + i)
        open(os.path.join(ds, rel), "wb").write(data)
        blobs[rel] = data
    import json
    man = {"format": "ogm-dataset", "format_version": 1,
           "software": {"name": "ogm", "version": "t", "build": "t"},
           "created": "2026-12-17T00:00:00Z", "captures": [
               {"pass": "sample", "theta_deg": 10.0 * i, "phi_deg": 0.0,
                "files": [{"path": rel, "sha256":
                           hashlib.sha256(d).hexdigest(), "size": len(d)}]}
               for i, (rel, d) in enumerate(sorted(blobs.items()))]}
    json.dump(man, open(os.path.join(ds, "manifest.json"), "w"))
    case("verify: an intact dataset", ["verify", ds], 0, "4 files match",
         [ds])
    # the success line on stdout names the path too: encoded as well
    evil = ds + "\x1b]0;owned\x07"
    os.symlink(ds, evil)
    case("verify: a control sequence in the path of an intact dataset",
         ["verify", evil], 0, ["4 files match", "\\x1b]0;owned\\x07"],
         [ds])
    rc, out = run(["verify", evil])
    if "\x1b" in out:
        failures.append("verify: raw control sequence on stdout")
        print("FAIL verify: raw control sequence on stdout: %r" % out)
    os.unlink(evil)
    f0 = os.path.join(ds, "files/f0.bin")
    data = bytearray(blobs["files/f0.bin"])
    data[10] ^= 1
    open(f0, "wb").write(data)
    case("verify: one flipped bit", ["verify", ds], 1,
         "files/f0.bin: SHA-256 differs", [ds])
    open(os.path.join(ds, "files/f1.bin"), "ab").write(b"x")
    case("verify: a file grew", ["verify", ds], 1,
         "files/f1.bin: 1002 bytes, the manifest says 1001", [ds])
    os.remove(os.path.join(ds, "files/f2.bin"))
    case("verify: a file gone, every problem listed", ["verify", ds], 1,
         ["files/f2.bin: missing", "files/f0.bin", "files/f1.bin"], [ds])
    open(os.path.join(ds, "manifest.json"), "w").write("{\"format\": ")
    case("verify: a broken manifest", ["verify", ds], 1, "manifest", [ds])
    case("verify: no dataset", ["verify", at("nothing")], 1, "nothing",
         [])


def make_capture(ds):
    """A capture-dataset layout from the import data: reflectance/sample
    and reflectance/crossed, with a manifest.json whose sizes and SHA-256
    are computed here (hashlib), not by ogm."""
    import json
    caps = []
    rows = open(at("in", "directions.csv")).read().splitlines()
    for pas in ("sample", "crossed"):
        d = os.path.join(ds, "reflectance", pas)
        os.makedirs(d)
        open(os.path.join(d, "directions.csv"), "w").write(
            "\n".join(rows) + "\n")
    for line in rows[1:]:
        t, ph, f = line.split(",")
        for pas in ("sample", "crossed"):
            rel = "reflectance/%s/%s" % (pas, f)
            shutil.copy(at("in", f), os.path.join(ds, rel))
            data = open(os.path.join(ds, rel), "rb").read()
            caps.append({"pass": pas, "theta_deg": float(t),
                         "phi_deg": float(ph), "files": [
                             {"path": rel, "size": len(data), "sha256":
                              hashlib.sha256(data).hexdigest()}]})
    json.dump({"format": "ogm-dataset", "format_version": 1,
               "software": {"name": "ogm", "version": "t", "build": "t"},
               "created": "2026-12-17T00:00:00Z", "captures": caps},
              open(os.path.join(ds, "manifest.json"), "w"))
    return [line.split(",")[2] for line in rows[1:]]


def readers(ds, sep, an, out):
    """Every command that reads a capture dataset, reading DS."""
    s = os.path.join(ds, "reflectance", "sample")
    return {
        "separate": ["separate", ds, out],
        "separate median-mad": ["separate", "--threshold", "median-mad",
                                ds, out],
        "separate of the pass folder": ["separate", s, out],
        "analyze": ["analyze", ds, sep, out],
        "evaluate": ["evaluate", "--dataset", ds, sep, out],
        "report": ["report", "--separated", sep, "--analysis", an,
                   "--input", ds, out],
    }


def damage(path, how):
    """Changes a file in place: a flipped bit in its last chunk (the
    decoder fails), a changed header byte (it still decodes), one byte
    more (another size)."""
    data = bytearray(open(path, "rb").read())
    if how == "pixels":
        data[-12] ^= 0x10
    elif how == "header":
        i = data.find(b"ogm")
        assert i > 0, path
        data[i + 1] ^= 0x20
    else:
        data += b"\0"
    open(path, "wb").write(data)


def dataset_verify_cases():
    """Rule 3: every reader checks a capture dataset's files against its
    manifest as it reads them, names the file, and writes nothing."""
    ds = at("cap")
    files = make_capture(ds)
    sep, an = at("cap-sep"), at("cap-an")
    rc, out = run(["separate", ds, sep])
    assert rc == 0, out
    rc, out = run(["analyze", ds, sep, an])
    assert rc == 0, out
    keep = [ds, sep, an]
    for name, args in readers(ds, sep, an, at("cap-out")).items():
        case("%s: an intact capture dataset" % name, args, 0, "", keep,
             after=lambda: os.path.isdir(at("cap-out")))
        shutil.rmtree(at("cap-out"))
    # separate and analyze read every sample file; evaluate reads the
    # crossed pass too; report reads the one panel direction (Table 2's)
    victim = {"separate": files[3], "separate median-mad": files[5],
              "separate of the pass folder": files[0],
              "analyze": files[len(files) // 2],
              "evaluate": "crossed/" + files[2]}
    for how, words in (("pixels", "SHA-256 differs from the manifest"),
                       ("header", "SHA-256 differs from the manifest"),
                       ("size", "bytes, the manifest says")):
        for name, args in readers(ds, sep, an, at("cap-out")).items():
            if name == "report":
                continue
            v = victim[name]
            rel = v if "/" in v else "sample/" + v
            path = os.path.join(ds, "reflectance", rel)
            orig = open(path, "rb").read()
            damage(path, how)
            case("%s: a file changed after capture (%s)" % (name, how),
                 args, 1, [words, os.path.basename(path)], keep,
                 after=lambda: not os.path.exists(at("cap-out")))
            if how == "header":
                case("%s --no-verify: the same file is used" % name,
                     args[:1] + ["--no-verify"] + args[1:], 0, "", keep,
                     after=lambda: os.path.isdir(at("cap-out")))
                shutil.rmtree(at("cap-out"), ignore_errors=True)
            open(path, "wb").write(orig)
    csv = os.path.join(ds, "reflectance", "sample", "directions.csv")
    orig = open(csv).read()
    lines = orig.splitlines()
    open(csv, "w").write("\n".join(lines[:3] + lines[4:]) + "\n")
    case("separate: a row deleted from directions.csv",
         ["separate", ds, at("cap-out")], 1,
         ["records reflectance/sample/" + lines[3].split(",")[2],
          "does not list"], keep)
    extra = os.path.join(ds, "reflectance", "sample", "extra.exr")
    shutil.copy(at("in", files[0]), extra)
    open(csv, "w").write(orig + "77.5,33,extra.exr\n")
    case("separate: a file added after capture",
         ["separate", ds, at("cap-out")], 1,
         ["extra.exr: not recorded in", "manifest.json"], keep)
    os.remove(extra)
    open(csv, "w").write(orig)
    man = os.path.join(ds, "manifest.json")
    morig = open(man).read()
    open(man, "w").write(morig[:len(morig) // 2])
    case("analyze: a broken manifest", ["analyze", ds, sep, at("cap-out")],
         1, "manifest.json", keep)
    case("analyze --no-verify: a broken manifest is not read",
         ["analyze", "--no-verify", ds, sep, at("cap-out")], 0, "", keep)
    shutil.rmtree(at("cap-out"), ignore_errors=True)
    open(man, "w").write(morig)
    # normalize: two files of the dataset, one of them changed
    a = os.path.join(ds, "reflectance", "sample", files[1])
    b = os.path.join(ds, "reflectance", "crossed", files[1])
    case("normalize: two files of a dataset", ["normalize", a, b,
         at("cap-n.exr")], 0, "", keep)
    orig = open(b, "rb").read()
    damage(b, "header")
    case("normalize: the white file changed after capture",
         ["normalize", a, b, at("cap-n2.exr")], 1,
         ["crossed/" + files[1], "SHA-256 differs"], keep,
         after=lambda: not os.path.exists(at("cap-n2.exr")))
    case("normalize --no-verify", ["normalize", "--no-verify", a, b,
         at("cap-n2.exr")], 0, "", keep)
    open(b, "wb").write(orig)
    # report reads the input panel's file from the dataset
    rc, out = run(["report", "--separated", sep, "--analysis", an,
                   "--input", ds, at("cap-rep")])
    assert rc == 0, out
    shutil.rmtree(at("cap-rep"))
    for f in files:
        p = os.path.join(ds, "reflectance", "sample", f)
        damage(p, "header")
    case("report: the input panel's file changed after capture",
         ["report", "--separated", sep, "--analysis", an, "--input", ds,
          at("cap-rep")], 1, "SHA-256 differs from the manifest", keep,
         after=lambda: not os.path.exists(at("cap-rep")))
    case("verify: finds the same damage", ["verify", ds], 1,
         "SHA-256 differs", keep)


def main():
    try:
        setup()
        overlap_cases()
        force_cases()
        name_cases()
        control_cases()
        single_file_cases()
        usage_cases()
        number_cases()
        enospc_cases()
        signal_cases()
        concurrency_cases()
        verify_cases()
        dataset_verify_cases()
    finally:
        shutil.rmtree(ROOT, ignore_errors=True)
    print("%d cases, %d failed" % (count, len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
