#!/usr/bin/env python3
"""sepmodels.py - separation methods scored against exact truth

    sepmodels.py BIN test                      the ctest (host.separate_models)
    sepmodels.py BIN table [SIZE] > table.md   the table of docs/separation.md

Our-code-only test: there is no external implementation of this science to
compare with. The truth comes from an independent model generator,
tests/host/sepmodels.c (analytic Ward, GGX, fibre and Ashikhmin-Shirley
models written for this test, not ogm-sim's samples); every method of `ogm
separate --list-methods` runs on each model, and `ogm evaluate --truth`
scores it: relative RMSE (RMSE over the RMS of the true component; for a
component that is zero in truth, over the RMS of the true diffuse or
specular total, marked *) and bias per component.

test: every model at SNR 100 and 30 on the sparse grid (72 directions), and
ward-red and fibre-blue at SNR 100 on the paper's 648-direction grid, 16 x
16 pixels; asserts the
paper rule's and the envelope's scores against fixed upper bounds (so a
regression of either fails), that the envelope beats the paper rule on
every component with at least 3x lower geometric mean where it does so
today (TARGET_MET; not on every case, see docs/separation.md), that `--method
paper` writes the same bytes as the default, and the `--list-methods`
output.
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
# settings (16 x 16; sparse at SNR 100 and 30, paper grid at SNR 100): the
# worst of the three cases measured when the test was written (all five
# models on all three), plus 25 %
# and 0.01, so that noise-free changes pass and regressions fail.
BOUNDS = {
    "ward-red": {
        "paper": {"light_diffuse": 8.362, "body_diffuse": 0.187, "light_specular": 0.486, "body_specular": 0.862},
        "envelope": {"light_diffuse": 1.339, "body_diffuse": 0.085, "light_specular": 0.052, "body_specular": 0.257},
    },
    "ggx-green": {
        "paper": {"light_diffuse": 0.556, "body_diffuse": 0.426, "light_specular": 0.559, "body_specular": 0.108},
        "envelope": {"light_diffuse": 0.01, "body_diffuse": 0.062, "light_specular": 0.186, "body_specular": 0.06},
    },
    "fibre-blue": {
        "paper": {"light_diffuse": 8.834, "body_diffuse": 0.461, "light_specular": 0.848, "body_specular": 1.159},
        "envelope": {"light_diffuse": 3.875, "body_diffuse": 0.546, "light_specular": 0.324, "body_specular": 0.753},
    },
    "as-orange": {
        "paper": {"light_diffuse": 3.886, "body_diffuse": 0.203, "light_specular": 0.159, "body_specular": 2.612},
        "envelope": {"light_diffuse": 1.315, "body_diffuse": 0.085, "light_specular": 0.172, "body_specular": 1.283},
    },
    "ward-purple": {
        "paper": {"light_diffuse": 5.554, "body_diffuse": 0.185, "light_specular": 0.27, "body_specular": 1.036},
        "envelope": {"light_diffuse": 1.514, "body_diffuse": 0.116, "light_specular": 0.068, "body_specular": 0.412},
    },
}

PAPER_GRID_MODELS = ("ward-red", "fibre-blue")

# The (model, grid, SNR) cases where the envelope meets the target
# (lower rRMSE than the paper rule on every component, geometric mean at
# least 3x lower); asserted there. Elsewhere it is not met (docs/
# separation.md says where and by how much) and only the bounds hold.
TARGET_MET = {
    ("ward-red", "sparse", 100), ("ward-red", "sparse", 30),
    ("ward-red", "paper", 100), ("ggx-green", "sparse", 100),
    ("ggx-green", "sparse", 30), ("ggx-green", "paper", 100),
    ("fibre-blue", "paper", 100), ("ward-purple", "sparse", 100),
    ("ward-purple", "paper", 100),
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
             "--threads", "1", os.path.join(d, "sample"), out])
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
    t3 = []
    with tempfile.TemporaryDirectory(dir=TMP) as tmp:
        for model in models(binp):
            for snr, grid in cases:
                _, res = case(binp, tmp, model, size, snr, grid, METHODS)
                for m in METHODS:
                    sc = res[m][0]
                    bias = " / ".join(f"{sc[c][1]:+.4f}" for c in COMPONENTS)
                    print(f"| {model} | {grid} | {snr} | {m} | " +
                          " | ".join(fmt(sc, c) for c in COMPONENTS) +
                          f" | {geomean(sc):.3f} | {bias} |")
                if grid == "paper" and snr == 100:
                    t3.append((model, res))
    print()
    print("| model | truth diffuse | truth specular | polarized diffuse | "
          "polarized specular | paper diffuse | paper specular | envelope "
          "diffuse | envelope specular |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for model, res in t3:
        ep, ee = res["paper"][2], res["envelope"][2]
        tr = ep["truth"]["table3"]
        print(f"| {model} | {tr['diffuse']:.4f} | {tr['specular']:.4f} | "
              f"{ep['table3']['polarized']['diffuse']:.4f} | "
              f"{ep['table3']['polarized']['specular']:.4f} | "
              f"{ep['table3']['ours']['diffuse']:.4f} | "
              f"{ep['table3']['ours']['specular']:.4f} | "
              f"{ee['table3']['ours']['diffuse']:.4f} | "
              f"{ee['table3']['ours']['specular']:.4f} |")


def test(binp):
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
        for model in models(binp):
            worst = {}
            for snr, grid in ((100, "sparse"), (30, "sparse"),
                              (100, "paper")):
                # the 648-direction grid (~11000 files a model) for two
                # models only, so the test stays fast under asan; the
                # docs' table has it for all
                if grid == "paper" and model not in PAPER_GRID_MODELS:
                    continue
                d, res = case(binp, tmp, model, 16, snr, grid,
                              ["paper", "envelope"])
                p, e = res["paper"][0], res["envelope"][0]
                line = f"{model} {grid} SNR {snr}:"
                for c in COMPONENTS:
                    line += f" {c} {p[c][0]:.3f}->{e[c][0]:.3f}"
                    if (model, grid, snr) in TARGET_MET and \
                            not e[c][0] < p[c][0]:
                        failures.append(f"{line}: envelope not better "
                                        f"on {c}")
                    for m in ("paper", "envelope"):
                        k = (m, c)
                        worst[k] = max(worst.get(k, 0), res[m][0][c][0])
                ratio = geomean(p) / geomean(e)
                print(f"{line} geo-mean ratio {ratio:.1f}")
                if (model, grid, snr) in TARGET_MET and ratio < 3:
                    failures.append(f"{line}: geometric mean only "
                                    f"{ratio:.2f}x lower")
                if grid == "paper" and model == "ward-red":
                    # --method paper is the default, byte for byte
                    dflt = os.path.join(d, "sep-default")
                    run([ogm, "-q", "separate", "--threads", "1",
                         os.path.join(d, "sample"), dflt])
                    same = compare_trees(dflt, os.path.join(d, "sep-paper"))
                    if not same:
                        failures.append(f"{model}: --method paper differs "
                                        f"from the default")
            for (m, c), v in sorted(worst.items()):
                b = BOUNDS.get(model, {}).get(m, {}).get(c)
                if b is None:
                    failures.append(f"{model} {m} {c}: no bound "
                                    f"(measured {v:.4f})")
                elif v > b:
                    failures.append(f"{model} {m} {c}: rRMSE {v:.4f} > "
                                    f"bound {b}")
            print(f"{model} worst: " + ", ".join(
                f"{m}/{c} {v:.4f}" for (m, c), v in sorted(worst.items())))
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
        test(sys.argv[1])
    elif len(sys.argv) >= 3 and sys.argv[2] == "table":
        table(sys.argv[1], int(sys.argv[3]) if len(sys.argv) > 3 else 32)
    else:
        sys.exit(__doc__)
