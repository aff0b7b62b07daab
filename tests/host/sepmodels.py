#!/usr/bin/env python3
"""sepmodels.py - separation methods scored against exact truth

    sepmodels.py BIN test [SIZE]               the ctest (host.separate_models)
    sepmodels.py BIN table [SIZE] > table.md   the table of docs/separation.md
    sepmodels.py BIN bounds SIZE...            BOUNDS and TARGET_MET measured
                                               at the test's settings

Our-code-only test: there is no external implementation of this science to
compare with. The truth comes from an independent model generator,
tests/host/sepmodels.c (analytic Ward, GGX, fibre and Ashikhmin-Shirley
models written for this test, not ogm-sim's samples); every method of `ogm
separate --list-methods` runs on each model, and `ogm evaluate --truth`
scores it: relative RMSE (RMSE over the RMS of the true component; for a
component that is zero in truth, over the RMS of the true diffuse or
specular total, marked *) and bias per component.

test: every model at SNR 100 and 30 on the sparse grid (72 directions), and
ward-red and fibre-blue at SNR 100 on the paper's 648-direction grid, SIZE x
SIZE pixels (16; 8 under the sanitizers, to stay fast); asserts the paper
rule's and the envelope's scores against fixed upper bounds (so a regression
of either fails), that the envelope beats the paper rule on every component
with at least 3x lower geometric mean where it does so today (TARGET_MET,
and TARGET_MET_AT at one size; not on every case, see docs/separation.md),
that `--method paper` writes the same bytes as the default, and the
`--list-methods` output. The models in HELD_OUT were added after the
envelope's constants were chosen and are scored like the others (the table
marks them).
"""

import filecmp
import json
import math
import os
import subprocess
import sys
import tempfile

COMPONENTS = ["light_diffuse", "body_diffuse", "light_specular",
              "body_specular"]
CLASS = {"light_diffuse": "diffuse", "body_diffuse": "diffuse",
         "light_specular": "specular", "body_specular": "specular"}
METHODS = ["paper", "median-mad", "dichromatic", "dichromatic-median-mad",
           "envelope"]

# Upper bounds of rRMSE per model, method and component at the test's
# settings (sparse at SNR 100 and 30, paper grid at SNR 100 for
# PAPER_GRID_MODELS): the worst of the cases measured at 16 x 16 and 8 x 8
# (`sepmodels.py BIN bounds 16 8`), plus 25 % and 0.01, so that noise-free
# changes pass and regressions fail.
BOUNDS = {
    "ward-red": {
        "paper": {"light_diffuse": 8.381, "body_diffuse": 0.188, "light_specular": 0.487, "body_specular": 0.863},
        "envelope": {"light_diffuse": 0.181, "body_diffuse": 0.031, "light_specular": 0.052, "body_specular": 0.257},
    },
    "ggx-green": {
        "paper": {"light_diffuse": 0.544, "body_diffuse": 0.427, "light_specular": 0.497, "body_specular": 0.109},
        "envelope": {"light_diffuse": 0.056, "body_diffuse": 0.059, "light_specular": 0.172, "body_specular": 0.042},
    },
    "fibre-blue": {
        "paper": {"light_diffuse": 8.834, "body_diffuse": 0.461, "light_specular": 0.848, "body_specular": 1.163},
        "envelope": {"light_diffuse": 3.771, "body_diffuse": 0.287, "light_specular": 0.097, "body_specular": 0.327},
    },
    "as-orange": {
        "paper": {"light_diffuse": 3.883, "body_diffuse": 0.204, "light_specular": 0.119, "body_specular": 2.612},
        "envelope": {"light_diffuse": 1.26, "body_diffuse": 0.084, "light_specular": 0.112, "body_specular": 1.289},
    },
    "ward-purple": {
        "paper": {"light_diffuse": 4.813, "body_diffuse": 0.185, "light_specular": 0.124, "body_specular": 1.051},
        "envelope": {"light_diffuse": 0.204, "body_diffuse": 0.055, "light_specular": 0.07, "body_specular": 0.404},
    },
    "ct-yellow": {
        "paper": {"light_diffuse": 8.844, "body_diffuse": 0.283, "light_specular": 0.634, "body_specular": 0.16},
        "envelope": {"light_diffuse": 1.26, "body_diffuse": 0.07, "light_specular": 0.142, "body_specular": 0.085},
    },
    "satin-teal": {
        "paper": {"light_diffuse": 2.582, "body_diffuse": 0.232, "light_specular": 0.084, "body_specular": 1.034},
        "envelope": {"light_diffuse": 1.361, "body_diffuse": 0.14, "light_specular": 0.112, "body_specular": 1.204},
    },
    "ward-olive": {
        "paper": {"light_diffuse": 10.976, "body_diffuse": 0.305, "light_specular": 0.246, "body_specular": 0.707},
        "envelope": {"light_diffuse": 0.129, "body_diffuse": 0.022, "light_specular": 0.099, "body_specular": 0.295},
    },
    "fibre-magenta": {
        "paper": {"light_diffuse": 11.658, "body_diffuse": 0.224, "light_specular": 0.776, "body_specular": 1.015},
        "envelope": {"light_diffuse": 1.447, "body_diffuse": 0.061, "light_specular": 0.098, "body_specular": 0.228},
    },
}

PAPER_GRID_MODELS = ("ward-red", "fibre-blue")

# Added after the envelope's constants were chosen (tests/host/sepmodels.c)
HELD_OUT = ("ct-yellow", "satin-teal", "ward-olive", "fibre-magenta")

# The (model, grid, SNR) cases where the envelope meets the issue's target
# (lower rRMSE than the paper rule on every component, geometric mean at
# least 3x lower) at both sizes; asserted there. Elsewhere it is not met
# (docs/separation.md says where and by how much) and only the bounds hold.
# Both from `sepmodels.py BIN bounds 16 8`.
TARGET_MET = {
    ("ward-red", "sparse", 100),
    ("ward-red", "sparse", 30),
    ("ward-red", "paper", 100),
    ("ggx-green", "sparse", 100),
    ("ggx-green", "sparse", 30),
    ("fibre-blue", "sparse", 100),
    ("fibre-blue", "sparse", 30),
    ("fibre-blue", "paper", 100),
    ("ward-purple", "sparse", 100),
    ("ward-purple", "sparse", 30),
    ("ct-yellow", "sparse", 100),
    ("ct-yellow", "sparse", 30),
    ("ward-olive", "sparse", 100),
    ("ward-olive", "sparse", 30),
    ("fibre-magenta", "sparse", 100),
    ("fibre-magenta", "sparse", 30),
}

# Cases met at one size only, asserted at that size: as-orange's sparse grid
# needs step 6 of the envelope (the band's light diffuse; at SNR 100 also
# step 7, the band's body colour for the specular), whose line is not found
# in 8 x 8 pixels; at SNR 30 it needs step 4's noise-weighted grey split.
TARGET_MET_AT = {
    16: {("as-orange", "sparse", 100), ("as-orange", "sparse", 30)},
}


ENV = dict(os.environ, OGM_NO_FSYNC="1")  # thousands of small files
# in memory where there is a tmpfs: the test writes ~20000 small files
TMP = "/dev/shm" if os.path.isdir("/dev/shm") and os.access(
    "/dev/shm", os.W_OK) else None


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, env=ENV, **kw)
    if r.returncode != 0:
        sys.exit(f"FAIL: {' '.join(cmd)}: exit {r.returncode}\n{r.stderr}")
    return r.stdout


def scores(ev):
    """{component: (rrmse, bias, starred)} and per channel from an
    evaluation.json."""
    t = ev["truth"]["ours"]
    out = {}
    for c in COMPONENTS:
        s = t[c]
        if s["relative_rmse"] is not None and s["rms_reference"] > 0:
            out[c] = (s["relative_rmse"], s["bias"], False)
        else:
            ref = t[CLASS[c]]["rms_reference"]
            out[c] = (s["rmse"] / ref if ref > 0 else float("nan"),
                      s["bias"], True)
    return out


def geomean(sc):
    """Geometric mean of the four rRMSEs, each floored at 0.001 (an exact
    zero of a component that is zero in truth would make it 0)."""
    return math.exp(sum(math.log(max(sc[c][0], 1e-3)) for c in COMPONENTS)
                    / len(COMPONENTS))


def case(binp, tmp, model, size, snr, grid, methods):
    """Generates one model and scores every method: {method: (scores,
    seconds)}."""
    d = os.path.join(tmp, f"{model}-{snr}-{grid}")
    run([os.path.join(binp, "sepmodels"), model, d, str(size), str(snr),
         grid])
    res = {}
    for m in methods:
        out = os.path.join(d, "sep-" + m)
        run([os.path.join(binp, "ogm"), "-q", "separate", "--method", m,
             "--threads", "1", os.path.join(d, "sample"), "-o", out])
        with open(os.path.join(out, "summary.json")) as f:
            summ = json.load(f)
        assert summ["parameters"]["method"] == m, summ["parameters"]
        ev = os.path.join(d, "ev-" + m)
        run([os.path.join(binp, "ogm"), "-q", "evaluate", "--crossed",
             os.path.join(d, "crossed"), "--parallel",
             os.path.join(d, "parallel"), "--truth",
             os.path.join(d, "truth"), out, ev])
        with open(os.path.join(ev, "evaluation.json")) as f:
            evj = json.load(f)
        res[m] = (scores(evj), summ["timing_s"]["bands"], evj)
    return d, res


def models(binp):
    return run([os.path.join(binp, "sepmodels"), "--list"]).split()


def fmt(sc, c):
    v, _, star = sc[c]
    return f"{v:.3f}{'*' if star else ''}"


def table(binp, size):
    cases = [(snr, grid) for grid in ("paper", "sparse") for snr in (100, 30)]
    print(f"| model | grid | SNR | method | light diffuse | body diffuse | "
          f"light specular | body specular | geo. mean | bias ld / bd / ls "
          f"/ bs |")
    print("|---|---|---:|---|---:|---:|---:|---:|---:|---|")
    t3, verdicts = [], []
    with tempfile.TemporaryDirectory(dir=TMP) as tmp:
        for model in models(binp):
            for snr, grid in cases:
                _, res = case(binp, tmp, model, size, snr, grid, METHODS)
                for m in METHODS:
                    sc = res[m][0]
                    bias = " / ".join(f"{sc[c][1]:+.4f}" for c in COMPONENTS)
                    name = model + (" (held out)" if model in HELD_OUT
                                    else "")
                    print(f"| {name} | {grid} | {snr} | {m} | " +
                          " | ".join(fmt(sc, c) for c in COMPONENTS) +
                          f" | {geomean(sc):.3f} | {bias} |")
                if grid == "paper" and snr == 100:
                    t3.append((model, res))
                verdicts.append((model, grid, snr, res["paper"][0],
                                 res["envelope"][0]))
    print()
    print("| model | truth diffuse | truth specular | polarized diffuse | "
          "polarized specular | paper diffuse | paper specular | envelope "
          "diffuse | envelope specular |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for model, res in t3:
        ep, ee = res["paper"][2], res["envelope"][2]
        tr = ep["truth"]["table3"]
        print(f"| {model}{' (held out)' if model in HELD_OUT else ''} | "
              f"{tr['diffuse']:.4f} | {tr['specular']:.4f} | "
              f"{ep['table3']['polarized']['diffuse']:.4f} | "
              f"{ep['table3']['polarized']['specular']:.4f} | "
              f"{ep['table3']['ours']['diffuse']:.4f} | "
              f"{ep['table3']['ours']['specular']:.4f} | "
              f"{ee['table3']['ours']['diffuse']:.4f} | "
              f"{ee['table3']['ours']['specular']:.4f} |")
    print()
    ok = [v for v in verdicts if met(v[3], v[4])]
    print(f"target met on {len(ok)} of {len(verdicts)} cases; not on:")
    for model, grid, snr, p, e in verdicts:
        if met(p, e):
            continue
        worse = [f"{c.replace('_', ' ')} {e[c][0]:.3f} vs {p[c][0]:.3f}"
                 for c in COMPONENTS if not e[c][0] < p[c][0]]
        print(f"- {model}, {grid} grid, SNR {snr}: " +
              (f"not lower on {', '.join(worse)}; " if worse else "") +
              f"geometric mean {geomean(p) / geomean(e):.1f}x lower "
              f"({geomean(e):.3f} vs {geomean(p):.3f})")


def test_cases(binp):
    """The test's (model, grid, SNR) cases."""
    for model in models(binp):
        for snr, grid in ((100, "sparse"), (30, "sparse"), (100, "paper")):
            # the 648-direction grid (~11000 files a model) for two
            # models only, so the test stays fast under asan; the docs'
            # table has it for all
            if grid == "paper" and model not in PAPER_GRID_MODELS:
                continue
            yield model, grid, snr


def met(p, e):
    """Whether the envelope meets the issue's target against the paper
    rule on one case: lower on every component, geometric mean >= 3x
    lower."""
    return all(e[c][0] < p[c][0] for c in COMPONENTS) and \
        geomean(p) >= 3 * geomean(e)


def measure(binp, size, tmp, failures):
    """Runs the paper rule and the envelope on every test case: {case:
    (paper scores, envelope scores)}; the byte comparison of --method
    paper with the default on the first paper-grid case."""
    ogm = os.path.join(binp, "ogm")
    out = {}
    for model, grid, snr in test_cases(binp):
        d, res = case(binp, tmp, model, size, snr, grid,
                      ["paper", "envelope"])
        p, e = res["paper"][0], res["envelope"][0]
        out[(model, grid, snr)] = (p, e)
        print(f"{model} {grid} SNR {snr}:" + "".join(
            f" {c} {p[c][0]:.3f}->{e[c][0]:.3f}" for c in COMPONENTS) +
            f" geo-mean ratio {geomean(p) / geomean(e):.1f}"
            f"{'' if met(p, e) else ' (target not met)'}", flush=True)
        if grid == "paper" and model == PAPER_GRID_MODELS[0]:
            # --method paper is the default, byte for byte
            dflt = os.path.join(d, "sep-default")
            run([ogm, "-q", "separate", "--threads", "1",
                 os.path.join(d, "sample"), "-o", dflt])
            if not compare_trees(dflt, os.path.join(d, "sep-paper")):
                failures.append(f"{model}: --method paper differs from "
                                f"the default")
    return out


def worst_of(results):
    """{model: {method: {component: worst rRMSE}}} over the cases."""
    worst = {}
    for (model, _, _), (p, e) in results.items():
        for m, sc in (("paper", p), ("envelope", e)):
            w = worst.setdefault(model, {}).setdefault(m, {})
            for c in COMPONENTS:
                w[c] = max(w.get(c, 0), sc[c][0])
    return worst


def bounds(binp, sizes):
    """Prints BOUNDS (the worst over the sizes' cases + 25 % + 0.01) and
    TARGET_MET (met at every size) for pasting into this file."""
    allres = []
    with tempfile.TemporaryDirectory(dir=TMP) as tmp:
        for size in sizes:
            sub = os.path.join(tmp, str(size))
            os.makedirs(sub)
            allres.append(measure(binp, size, sub, []))
    worst = {}
    for res in allres:
        for model, ms in worst_of(res).items():
            for m, cs in ms.items():
                for c, v in cs.items():
                    w = worst.setdefault(model, {}).setdefault(m, {})
                    w[c] = max(w.get(c, 0), v)
    print("BOUNDS = {")
    for model, ms in worst.items():
        print(f'    "{model}": {{')
        for m, cs in ms.items():
            print(f'        "{m}": {{' + ", ".join(
                f'"{c}": {math.ceil((v * 1.25 + 0.01) * 1000) / 1000}'
                for c, v in cs.items()) + "},")
        print("    },")
    print("}")
    cases = [k for k in allres[0] if all(met(*r[k]) for r in allres)]
    print("TARGET_MET = {\n    " + ",\n    ".join(
        f'("{m}", "{g}", {n})' for m, g, n in cases) + ",\n}")
    print("TARGET_MET_AT = {")
    for size, res in zip(sizes, allres):
        only = [k for k in res if met(*res[k]) and k not in cases]
        if only:
            print(f"    {size}: {{" + ", ".join(
                f'("{m}", "{g}", {n})' for m, g, n in only) + "},")
    print("}")


def test(binp, size):
    ogm = os.path.join(binp, "ogm")
    names = run([ogm, "separate", "--list-methods"])
    assert names == "\n".join(METHODS) + "\n", repr(names)
    for bad, says in ((["--method", "nope"], "unknown --method 'nope'"),
                      (["--method", "envelope", "--color-split", "min-rgb"],
                       "not both")):
        r = subprocess.run([ogm, "separate"] + bad + ["in", "out"],
                           capture_output=True, text=True, env=ENV)
        assert r.returncode == 2 and says in r.stderr, (bad, r.stderr)
    failures = []
    with tempfile.TemporaryDirectory(dir=TMP) as tmp:
        results = measure(binp, size, tmp, failures)
    for (model, grid, snr), (p, e) in results.items():
        if met(p, e) or ((model, grid, snr) not in TARGET_MET and
                         (model, grid, snr) not in
                         TARGET_MET_AT.get(size, ())):
            continue
        failures.append(f"{model} {grid} SNR {snr}: target no longer met "
                        f"(" + ", ".join(f"{c} {p[c][0]:.3f}->{e[c][0]:.3f}"
                                         for c in COMPONENTS) +
                        f"; geometric mean {geomean(p):.3f}->"
                        f"{geomean(e):.3f})")
    for model, ms in worst_of(results).items():
        for m, cs in ms.items():
            for c, v in cs.items():
                b = BOUNDS.get(model, {}).get(m, {}).get(c)
                if b is None:
                    failures.append(f"{model} {m} {c}: no bound "
                                    f"(measured {v:.4f})")
                elif v > b:
                    failures.append(f"{model} {m} {c}: rRMSE {v:.4f} > "
                                    f"bound {b}")
        print(f"{model} worst: " + ", ".join(
            f"{m}/{c} {v:.4f}" for m, cs in ms.items()
            for c, v in cs.items()))
    if failures:
        sys.exit("FAIL:\n  " + "\n  ".join(failures))
    print("PASS")


def compare_trees(a, b):
    """Every file of a equal in bytes to b's (summary.json: all but the
    timing and the output path)."""
    for root, _, files in os.walk(a):
        for f in files:
            if f == ".ogm-output":  # the writer's pid
                continue
            pa = os.path.join(root, f)
            pb = os.path.join(b, os.path.relpath(pa, a))
            if f == "summary.json":
                ja, jb = (json.load(open(p)) for p in (pa, pb))
                for j in (ja, jb):
                    j.pop("timing_s", None)
                if ja != jb:
                    return False
            elif not filecmp.cmp(pa, pb, shallow=False):
                return False
    return True


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[2] == "test":
        test(sys.argv[1], int(sys.argv[3]) if len(sys.argv) > 3 else 16)
    elif len(sys.argv) >= 4 and sys.argv[2] == "bounds":
        bounds(sys.argv[1], [int(a) for a in sys.argv[3:]])
    elif len(sys.argv) >= 3 and sys.argv[2] == "table":
        table(sys.argv[1], int(sys.argv[3]) if len(sys.argv) > 3 else 32)
    else:
        sys.exit(__doc__)
