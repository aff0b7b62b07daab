#!/usr/bin/env python3
# spellings.py - one spelling per concept: -o OUT for every output, --roi
# for every region; the old spellings still work, with a one-line note
#
# Kind: our-code-only test (ogm's commands on a small demo dataset).
# For separate, analyze, evaluate, report and normalize: -o OUT writes OUT
# without any deprecation note; OUT as the last argument (the spelling of
# earlier versions) writes the same result and says once on stderr that it
# is deprecated; -o together with a positional OUT is a usage error (exit
# 2) that writes nothing. For analyze, --region/--fig-region give the same
# analysis as --roi/--fig-roi, with the note. The results of both spellings
# are compared (analysis.json, the separation's images byte for byte).
#
#   spellings.py OGM
import json
import os
import sys

import ogmtest
from ogmtest import fail, run

NOTE = "is deprecated"


def both(what, new, old, out_new, out_old):
    """new (with -o) and old (positional OUT) spellings of one command."""
    rc, o, e = run(new)
    if rc or NOTE in e or not os.path.exists(out_new):
        fail("%s -o: exit %d, note %s\n%s%s" % (what, rc, NOTE in e, o, e))
    rc, o, e = run(old)
    notes = [l for l in e.splitlines() if NOTE in l]
    if rc or len(notes) != 1 or "use -o OUT" not in notes[0] or \
            not os.path.exists(out_old):
        fail("%s with OUT last: exit %d, notes %s\n%s%s" % (what, rc, notes,
                                                            o, e))
    # -o and a positional OUT: which one was meant is unclear
    extra = out_new + "-both"
    rc, o, e = run(new + [extra])
    if rc != 2 or os.path.exists(extra):
        fail("%s with -o and OUT: exit %d, %s\n%s" % (what, rc,
                                                     os.path.exists(extra),
                                                     e))


def same_file(a, b):
    with open(a, "rb") as fa, open(b, "rb") as fb:
        return fa.read() == fb.read()


def main():
    ogm = sys.argv[1]
    os.environ["OGM_NO_FSYNC"] = "1"
    with ogmtest.scratch("ogm-spellings-") as d:
        ds = ogmtest.small_demo(ogm, d, ["--polarized"])
        if not ds:
            return
        p = lambda name: os.path.join(d, name)

        both("separate", [ogm, "separate", ds, "-o", p("s1")],
             [ogm, "separate", ds, p("s2")], p("s1"), p("s2"))
        for f in ("body_diffuse.exr", "light_diffuse.exr"):
            if os.path.exists(p("s2")) and not same_file(
                    os.path.join(p("s1"), f), os.path.join(p("s2"), f)):
                fail("separate: %s differs between the spellings" % f)

        both("analyze", [ogm, "analyze", ds, p("s1"), "-o", p("a1"),
                         "--roi", "2,2,8,8", "--fig-roi", "4,4,6,6"],
             [ogm, "analyze", ds, p("s1"), p("a2"), "--roi", "2,2,8,8",
              "--fig-roi", "4,4,6,6"], p("a1"), p("a2"))
        rc, o, e = run([ogm, "analyze", ds, p("s1"), "-o", p("a3"),
                        "--region", "2,2,8,8", "--fig-region", "4,4,6,6"])
        notes = [l for l in e.splitlines() if NOTE in l]
        if rc or len(notes) != 2 or "use --roi" not in notes[0] or \
                "use --fig-roi" not in notes[1]:
            fail("analyze --region: exit %d, notes %s\n%s" % (rc, notes, e))
        else:
            j1 = json.load(open(os.path.join(p("a1"), "analysis.json")))
            j3 = json.load(open(os.path.join(p("a3"), "analysis.json")))
            for k in ("table2",):
                if j1.get(k) != j3.get(k):
                    fail("analyze: %s differs between --roi and --region"
                         % k)

        both("evaluate", [ogm, "evaluate", "--dataset", ds, p("s1"), "-o",
                          p("e1")],
             [ogm, "evaluate", "--dataset", ds, p("s1"), p("e2")], p("e1"),
             p("e2"))

        both("report", [ogm, "report", "--separated", p("s1"), "--analysis",
                        p("a1"), "-o", p("r1")],
             [ogm, "report", "--separated", p("s1"), "--analysis", p("a1"),
              p("r2")], p("r1"), p("r2"))

        smp = os.path.join(ds, "hdr", "sample", "t030_p090.exr")
        wht = os.path.join(ds, "hdr", "white", "t030_p090.exr")
        both("normalize", [ogm, "normalize", smp, wht, "-o", p("n1.exr")],
             [ogm, "normalize", smp, wht, p("n2.exr")], p("n1.exr"),
             p("n2.exr"))


if __name__ == "__main__":
    ogmtest.main(main)
