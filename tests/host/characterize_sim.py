#!/usr/bin/env python3
# characterize_sim.py - `ogm characterize` end to end against `ogm-sim
# serve`, and the profile it writes used by `ogm capture`
#
# Kind: our-code-only. The truth is the simulator's own record of its
# sensor (`ogm-sim serve --camera-truth`), which the measurement never
# sees: ogm gets frames over the sim endpoint and the rig over the
# controller link, exactly as on a real rig.
#
#  1. For a noisy 12-bit and a clean 16-bit sensor: ogm characterize
#     through the rig; profile.json against the truth (K and read noise
#     within 2 %, black within 0.5 DN, full well within 2 %, dark current
#     within 10 %, PRNU within 10 %), the plots are PNG files.
#  2. A capture whose plan names the profile (camera.profile): the dataset
#     holds a byte-identical copy recorded in manifest.json with its
#     SHA-256, the manifest's camera sensor is the profile's, ogm verify
#     passes and then finds a changed copy; a resume keeps the copy.
#  3. A capture without a profile warns, once, that the merge weights are
#     uncalibrated.
#  4. The 8-bit camera (`ogm-sim serve --8bit`): refused by a capture
#     without a profile, captured through the response curve of a
#     response-only profile (the sim's gamma 2.2 curve, as `ogm calibrate
#     --profile` writes it), recorded and verified like a linear one.
#  5. ogm characterize --chart (`ogm-sim serve --colour default`): the
#     fitted matrix is the inverse of the simulator's camera matrix, mean
#     CIEDE2000 after < 1 and before > 3, the per-patch table printed.
#
#   characterize_sim.py OGM_SIM OGM
import hashlib
import json
import os
import sys
import tempfile
import time

import ogmtest
from ogmtest import fail, run_merged as run, stop_sim

SETS = {
    # name: serve options, truth checked against
    "noisy12": ["--bits", "12", "--gain", "5", "--read-noise", "12",
                "--dark-current", "20", "--prnu", "0.01", "--dsnu", "3"],
    "clean16": ["--bits", "16", "--gain", "0.3125", "--read-noise", "1.5",
                "--dark-current", "0.5", "--prnu", "0.005"],
}


def start_sim(sim, d, opts):
    return ogmtest.start_sim(sim, d, [
        "-W", "128", "-H", "96", "--camera-truth",
        os.path.join(d, "truth.json")] + opts)


def rel(a, b):
    return abs(a / b - 1)


def check_profile(name, prof, truth):
    k = truth["k_dn_per_e"]
    for c, ch in enumerate(prof["channel"]):
        where = "%s channel %d" % (name, c)
        checks = [
            ("K", rel(ch["K_dn_per_e"], k) < 0.02),
            ("read noise", rel(ch["read_noise_e"], truth["read_noise_e"])
             < 0.02),
            ("black", abs(ch["black_level_dn"] - truth["black_level_dn"])
             < 0.5),
            ("full well", rel(ch["full_well_e"], truth["saturation_e"])
             < 0.02),
            ("dark current", rel(ch["dark_current_e_s"],
                                 truth["dark_current_e_s"]) < 0.10),
            ("PRNU", rel(ch["prnu_pct"], 100 * truth["prnu"]) < 0.10),
        ]
        for what, ok in checks:
            if not ok:
                fail("%s: %s off: profile %s, truth %s" % (where, what, ch,
                                                           truth))
    if prof["bit_depth"] != truth["output_bits"]:
        fail("%s: bit depth %s, truth %s" % (name, prof["bit_depth"],
                                            truth["output_bits"]))


def write_plan(path, profile, flat=False):
    cam = "{uri: sim, roi: [%s]%s%s}" % (
        "128, 96" if flat else "64, 48",
        ", profile: %s" % profile if profile else "",
        ", flat_field: true" if flat else "")
    with open(path, "w") as f:
        f.write("sample: silk-red\ncamera: %s\n"
                "directions: [[20, 0], [30, 90]]\n"
                "exposures: [1/400, 1/50]\npasses: [dark, white, sample]\n"
                "%s" % (cam, "keep_brackets: true\n" if flat else ""))


def sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def check_maps(name, out_dir, prof):
    """The profile's per-pixel maps: next to it, as recorded."""
    maps = prof.get("maps")
    if prof.get("version") != 2 or not maps or maps.get("frames") != 8:
        fail("%s: profile version %s, maps %s" % (name, prof.get("version"),
                                                  maps))
        return
    for k in ("dark", "prnu"):
        f = os.path.join(out_dir, maps[k]["file"])
        if not os.path.exists(f) or sha(f) != maps[k]["sha256"]:
            fail("%s: %s map %s missing or not as recorded" % (name, k, f))
        elif open(f, "rb").read(4) != b"\x76\x2f\x31\x01":
            fail("%s: %s is not an EXR file" % (name, f))


def check_flat_capture(ogm, d, link, ep, prof_path, prof):
    """camera.flat_field: the maps copied into the dataset, recorded in
    the manifest with their checksums, verified; ogm remerge (kept
    brackets) applies them as the capture did: the same HDR images."""
    plan = os.path.join(d, "plan_ff.yaml")
    write_plan(plan, os.path.relpath(prof_path, d), flat=True)
    ds = os.path.join(d, "ds_ff")
    rc, out = capture(ogm, link, ep, plan, ds)
    if rc or "flat field" not in out:
        fail("capture with camera.flat_field: exit %d\n%s" % (rc, out))
        return
    rec = json.load(open(os.path.join(ds, "manifest.json")))[
        "camera_profile"]
    maps = rec.get("maps", [])
    if rec.get("flat_field") is not True or [m.get("path") for m in maps] \
            != [prof["maps"]["dark"]["file"], prof["maps"]["prnu"]["file"]]:
        fail("manifest camera_profile of a flat-field capture: %s" % rec)
        return
    for m in maps:
        if sha(os.path.join(ds, m["path"])) != m["sha256"]:
            fail("the dataset's %s is not as recorded" % m["path"])
    rc, out = run([ogm, "verify", ds])
    if rc:
        fail("ogm verify of a flat-field dataset: %d\n%s" % (rc, out))
    rm = os.path.join(d, "ds_ff_remerge")
    rc, out = run([ogm, "remerge", ds, "-o", rm, "--no-progress"])
    if rc:
        fail("remerge of a flat-field dataset: %d\n%s" % (rc, out))
        return
    hdr = os.path.join(ds, "hdr")
    for p in sorted(os.listdir(hdr)):
        for f in sorted(os.listdir(os.path.join(hdr, p))):
            rc, out = run(["idiff", "-fail", "0", "-warn", "0",
                           os.path.join(hdr, p, f),
                           os.path.join(rm, "hdr", p, f)])
            if rc:
                fail("remerge of hdr/%s/%s differs:\n%s" % (p, f, out))
    with open(os.path.join(ds, maps[1]["path"]), "ab") as f:
        f.write(b" ")
    rc, out = run([ogm, "verify", ds])
    if rc != 1 or maps[1]["path"] not in out:
        fail("ogm verify misses a changed PRNU map: %d\n%s" % (rc, out))


def capture(ogm, link, ep, plan, ds, resume=False):
    args = [ogm, "capture", "--controller", "sim:" + link, "--sim", ep,
            "-y", "--no-progress"]
    if resume:
        return run(args + ["--resume", ds])
    return run(args + ["-o", ds, plan])


def check_capture(ogm, d, link, ep, prof_path, prof):
    plan = os.path.join(d, "plan.yaml")
    write_plan(plan, os.path.relpath(prof_path, d))
    ds = os.path.join(d, "ds")
    rc, out = capture(ogm, link, ep, plan, ds)
    if rc:
        fail("capture with a profile: exit %d\n%s" % (rc, out))
        return
    if "uncalibrated" in out:
        fail("capture with a profile warns of uncalibrated weights")
    copy = os.path.join(ds, "camera_profile.json")
    src = open(prof_path, "rb").read()
    if not os.path.exists(copy) or open(copy, "rb").read() != src:
        fail("the dataset's camera_profile.json is not the profile")
        return
    man = json.load(open(os.path.join(ds, "manifest.json")))
    rec = man.get("camera_profile", {})
    if (rec.get("path") != "camera_profile.json" or
            rec.get("sha256") != hashlib.sha256(src).hexdigest() or
            rec.get("size") != len(src)):
        fail("manifest camera_profile record: %s" % rec)
    sensor = man["camera"]["sensor"]
    ch = prof["channel"]
    k = sum(c["K_dn_per_e"] for c in ch) / len(ch)
    if rel(sensor["gain_e_per_dn"], 1 / k) > 1e-6 or rel(
            sensor["black_level_dn"],
            sum(c["black_level_dn"] for c in ch) / len(ch)) > 1e-6:
        fail("manifest camera sensor is not the profile's: %s" % sensor)
    rc, out = run([ogm, "verify", ds])
    if rc:
        fail("ogm verify of an intact dataset: %d\n%s" % (rc, out))
    rc, out = capture(ogm, link, ep, plan, ds, resume=True)
    if rc or open(copy, "rb").read() != src:
        fail("resume of a complete dataset: exit %d, copy kept: %s\n%s" %
             (rc, open(copy, "rb").read() == src, out))
    with open(copy, "ab") as f:
        f.write(b" ")
    rc, out = run([ogm, "verify", ds])
    if rc != 1 or "camera_profile.json" not in out:
        fail("ogm verify misses a changed profile copy: %d\n%s" % (rc, out))


def check_no_profile(ogm, d, link, ep):
    plan = os.path.join(d, "plan0.yaml")
    write_plan(plan, None)
    rc, out = capture(ogm, link, ep, plan, os.path.join(d, "ds0"))
    n = out.count("merge weights are uncalibrated")
    if rc or n != 1:
        fail("capture without a profile: exit %d, %d warnings (want 1)\n%s"
             % (rc, n, out))
    man = json.load(open(os.path.join(d, "ds0", "manifest.json")))
    if "camera_profile" in man:
        fail("a capture without a profile records one")


def check_8bit(sim, ogm):
    import math
    with tempfile.TemporaryDirectory(prefix="ogm-char8-") as d:
        p, link, ep = start_sim(sim, d, ["--8bit"])
        try:
            plan0 = os.path.join(d, "plan0.yaml")
            write_plan(plan0, None)
            rc, out = capture(ogm, link, ep, plan0, os.path.join(d, "ds0"))
            if rc != 1 or "calibrate --profile" not in out:
                fail("8-bit camera without a profile: exit %d\n%s" % (rc,
                                                                      out))
            g = [2.2 * math.log(max(z, 0.5) / 128.0) for z in range(256)]
            prof = {"format": "ogm-camera-profile", "version": 1,
                    "camera": "sim", "name": "", "mode": "files",
                    "format_name": "8-bit", "gain": 1.0,
                    "date": "2026-12-17T00:00:00Z", "width": 64,
                    "height": 48, "bit_depth": 8, "channels": 3,
                    "temperature_c": None, "channel": [],
                    "response": [g, g, g]}
            with open(os.path.join(d, "cam8.json"), "w") as f:
                json.dump(prof, f)
            plan = os.path.join(d, "plan.yaml")
            write_plan(plan, "cam8.json")
            ds = os.path.join(d, "ds")
            rc, out = capture(ogm, link, ep, plan, ds)
            if rc or "response curve" not in out:
                fail("8-bit capture through the response: exit %d\n%s" %
                     (rc, out))
                return
            rc, out = run([ogm, "verify", ds])
            if rc:
                fail("8-bit dataset does not verify: %s" % out)
            man = json.load(open(os.path.join(ds, "manifest.json")))
            if "camera_profile" not in man:
                fail("8-bit dataset records no profile")
        finally:
            stop_sim(p)


def inv3(m):
    a, b, c = m[0]
    d, e, f = m[1]
    g, h, i = m[2]
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return [[(e * i - f * h) / det, (c * h - b * i) / det,
             (b * f - c * e) / det],
            [(f * g - d * i) / det, (a * i - c * g) / det,
             (c * d - a * f) / det],
            [(d * h - e * g) / det, (b * g - a * h) / det,
             (a * e - b * d) / det]]


def check_chart(sim, ogm):
    """ogm characterize --chart on the simulator's camera colour matrix:
    the fitted matrix is the inverse of the camera's (truth), mean
    CIEDE2000 after < 1 (before > 3), the table in the output."""
    with tempfile.TemporaryDirectory(prefix="ogm-chart-") as d:
        p, link, ep = start_sim(sim, d, ["--colour", "default"])
        try:
            out_dir = os.path.join(d, "char")
            rc, out = run([ogm, "characterize", "--controller", "sim:" + link,
                           "--sim", ep, "-o", out_dir, "--points", "24",
                           "--fpn-frames", "8", "--chart", "--plate",
                           "0.95"])
            print(out)
            if rc:
                fail("characterize --chart: exit %d" % rc)
                return
            prof = json.load(open(os.path.join(out_dir, "profile.json")))
            truth = json.load(open(os.path.join(d, "truth.json")))
            want = inv3(truth["colour_matrix"])
            got = prof.get("colour_matrix")
            if not got or max(abs(got[i][j] - want[i][j]) for i in range(3)
                              for j in range(3)) > 0.03:
                fail("chart matrix %s, inverse of the camera's %s" %
                     (got, want))
            de = prof.get("chart_delta_e2000", {})
            before = sum(de.get("before", [0])) / 24
            after = sum(de.get("after", [99])) / 24
            if not (before > 3 and after < 1):
                fail("chart dE2000 mean before %.2f after %.2f" %
                     (before, after))
            if "dark skin" not in out or "before   after" not in out:
                fail("characterize --chart prints no per-patch table")
        finally:
            stop_sim(p)


def main():
    sim, ogm = sys.argv[1], sys.argv[2]
    for name, opts in SETS.items():
        with tempfile.TemporaryDirectory(prefix="ogm-char-") as d:
            p, link, ep = start_sim(sim, d, opts)
            try:
                out_dir = os.path.join(d, "char")
                t0 = time.time()
                rc, out = run([ogm, "characterize", "--controller",
                               "sim:" + link, "--sim", ep, "-o", out_dir,
                               "--points", "24", "--fpn-frames", "8"])
                print("%s: ogm characterize %.1f s, exit %d" %
                      (name, time.time() - t0, rc))
                print(out)
                if rc:
                    fail("%s: ogm characterize exit %d" % (name, rc))
                    continue
                prof_path = os.path.join(out_dir, "profile.json")
                prof = json.load(open(prof_path))
                truth = json.load(open(os.path.join(d, "truth.json")))
                check_profile(name, prof, truth)
                check_maps(name, out_dir, prof)
                for png in ("ptc.png", "snr.png", "linearity.png"):
                    b = open(os.path.join(out_dir, png), "rb").read(8)
                    if b != b"\x89PNG\r\n\x1a\n":
                        fail("%s: %s is not a PNG" % (name, png))
                if name == "noisy12":
                    check_capture(ogm, d, link, ep, prof_path, prof)
                    check_flat_capture(ogm, d, link, ep, prof_path, prof)
                    check_no_profile(ogm, d, link, ep)
            finally:
                stop_sim(p)
    check_8bit(sim, ogm)
    check_chart(sim, ogm)


if __name__ == "__main__":
    ogmtest.main(main)
