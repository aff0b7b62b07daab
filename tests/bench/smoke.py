#!/usr/bin/env python3
"""bench.smoke: bench/run --quick must produce complete, sane results.

    smoke.py BUILD_DIR OUT_DIR

Runs the benchmark in --quick mode on BUILD_DIR's tools (no rebuild) and
checks results.json: every section present, every measured time, size and
rate a positive finite number, the in-memory reference and `ogm separate`
agree (to 1e-6 relative, no differing sample), the decode-pass count is
the measured one, every target carries a verdict, and results.md has
each section's table. Exits non-zero with the first problem found.
"""
import json
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def fail(msg):
    print("bench.smoke: FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


def pos(obj, path):
    """obj[path...] must be a positive finite number."""
    v = obj
    for k in path.split("."):
        if not isinstance(v, dict) or k not in v:
            fail("missing %s" % path)
        v = v[k]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or \
            not math.isfinite(v) or v <= 0:
        fail("%s = %r is not a positive number" % (path, v))
    return v


def check_sep_point(p, where):
    for k in ("size", "directions", "input_mb", "decoded_mb", "floor_s",
              "floor_rss_mb", "ogm_s", "ogm_rss_mb", "ogm_vs_floor", "ref_s",
              "ref_rss_mb", "ogm_vs_ref", "ogm_passes_s.validation",
              "ogm_passes_s.bands", "ogm_passes_s.finish",
              "ref_parts_s.load_s",
              "ref_parts_s.compute_s", "ref_parts_s.write_s", "encode_s",
              "output_mb", "floor_plus_encode_s", "ogm_vs_floor_plus_encode",
              "encode_vs_floor"):
        pos(p, k)
    if p.get("output_compression") != "rle":
        fail("%s: outputs written with %r, ogm separate's default is rle" %
             (where, p.get("output_compression")))
    # OUT holds the 2N images bench_encode wrote again with the same codec
    # (the same bytes), plus the two diffuse images and summary.json
    enc = pos(p, "encode_written_mb")
    if not enc <= p["output_mb"] <= enc + 1.0:
        fail("%s: OUT is %r MB, its 2N images re-encoded %r MB" %
             (where, p["output_mb"], enc))
    if abs(p["floor_plus_encode_s"] - p["floor_s"] - p["encode_s"]) > 1e-9:
        fail("%s: floor + encode is not their sum" % where)
    a = p.get("agreement")
    if not isinstance(a, dict):
        fail("%s: no agreement check" % where)
    n = p["directions"]
    if a.get("files") != 2 * n + 2:
        fail("%s: compared %r files, expected %d" % (where, a.get("files"),
                                                     2 * n + 2))
    if a.get("samples") != (4 * n + 4) * p["size"] ** 2:
        fail("%s: compared %r samples" % (where, a.get("samples")))
    if not (a.get("max_rel", 1) <= 1e-6 and a.get("differing", 1) == 0):
        fail("%s: ogm separate and the in-memory reference differ: %r" %
             (where, a))


def main():
    if len(sys.argv) != 3:
        fail("usage: smoke.py BUILD_DIR OUT_DIR")
    build, out = sys.argv[1], sys.argv[2]
    rc = subprocess.run([sys.executable, os.path.join(ROOT, "bench", "run"),
                         "--quick", "--no-build", "--runs", "1",
                         "--build-dir", build, "--out", out]).returncode
    if rc:
        fail("bench/run --quick exited %d" % rc)
    with open(os.path.join(out, "results.json")) as f:
        r = json.load(f)
    if r.get("mode") != "quick" or r.get("format") != "ogm-bench":
        fail("wrong mode/format")
    for k in ("machine.nproc", "machine.ram_mb", "bench_wall_s"):
        pos(r, k)
    s = r.get("separation") or fail("no separation section")
    ps = s.get("passes", {})
    # one open (and decode) per input, when strace could count them
    if ps.get("opens_per_input") not in (None, 1):
        fail("ogm separate opened an input %r times, want 1" %
             ps.get("opens_per_input"))
    if not isinstance(ps.get("decode_passes"), int) or ps["decode_passes"] < 1:
        fail("decode passes %r" % ps)
    pos(s, "decode_threads")
    check_sep_point(s["main"], "separation.main")
    for key, want in (("scaling_directions", 3), ("scaling_size", 3)):
        pts = s.get(key) or []
        if len(pts) != want:
            fail("%s has %d points, want %d" % (key, len(pts), want))
        for i, p in enumerate(pts):
            check_sep_point(p, "%s[%d]" % (key, i))
    dirs = [p["directions"] for p in s["scaling_directions"]]
    if dirs != sorted(dirs) or len(set(dirs)) != len(dirs):
        fail("direction series %r" % dirs)
    pos(s, "rss_spread_over_directions")
    m = r.get("merge") or fail("no merge section")
    for p in [m["main"]] + m["scaling_size"] + m["scaling_directions"]:
        for k in ("size", "brackets", "valid_fraction", "process_rss_mb",
                  "ogm_vs_opencv_speed", "opencv_vs_ogm_rmse"):
            pos(p, k)
        for meth in ("ogm", "observed", "opencv"):
            for k in ("seconds", "mpix_per_s", "rel_rmse", "rmse_dn_per_s"):
                pos(p, meth + "." + k)
    if len(m["scaling_size"]) != 3:
        fail("merge size series")
    br = [p["brackets"] for p in m["scaling_directions"]]
    if br != [9, 18, 36]:
        fail("merge direction series %r, want [9, 18, 36]" % br)
    a = r.get("acquisition") or fail("no acquisition section")
    for k in ("directions", "exposures", "exposure_s", "readout_s",
              "motion_floor_s", "travel_s", "travel_naive_s", "settle_s",
              "floor_s", "model_ordered_s", "model_naive_s"):
        pos(a["model"], k)
    mo = a["model"]
    if not mo["motion_floor_s"] <= mo["travel_s"] <= mo["travel_naive_s"]:
        fail("motion floor %.3f, ordered %.3f, naive %.3f out of order" %
             (mo["motion_floor_s"], mo["travel_s"], mo["travel_naive_s"]))
    for k in ("sample_pass_rig_s", "sample_pass_exposure_s", "frames",
              "directions", "wall_s"):
        pos(a["simulated_fixed"], k)
    if a["simulated_fixed"]["directions"] != mo["directions"]:
        fail("simulated capture measured %d directions, plan has %d" %
             (a["simulated_fixed"]["directions"], mo["directions"]))
    if abs(a["simulated_fixed"]["sample_pass_exposure_s"] -
           mo["exposure_s"]) > 1e-3 * mo["exposure_s"]:
        fail("simulated fixed exposure differs from the plan's")
    # rig time cannot beat the floor (it is a lower bound)
    if pos(a, "fixed_vs_floor") < 1.0:
        fail("simulated capture below its floor: %r" % a["fixed_vs_floor"])
    ad = a.get("simulated_adaptive") or fail("no adaptive runs")
    for x in ad:
        pos(x, "sample_pass_exposure_s")
        pos(x, "exposure_vs_fixed")
    t = r.get("targets") or []
    if len(t) != 8:
        fail("%d targets, want 8" % len(t))
    for x in t:
        if not isinstance(x.get("met"), bool) or not x.get("target"):
            fail("target without a verdict: %r" % x)
        pos(x, "measured")
    with open(os.path.join(out, "results.md")) as f:
        md = f.read()
    for h in ("## Targets", "## 1. Separation", "## 2. HDR merge",
              "## 3. Acquisition"):
        if h not in md:
            fail("results.md lacks %r" % h)
    print("bench.smoke: ok (%d separation points, %d merge points, "
          "%.1f s)" % (1 + len(s["scaling_directions"]) +
                       len(s["scaling_size"]), 1 + len(m["scaling_size"]),
                       r["bench_wall_s"]))


main()
