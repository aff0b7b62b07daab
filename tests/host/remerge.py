#!/usr/bin/env python3
# remerge.py - kept brackets (plan key keep_brackets) and `ogm remerge`
#
# Kind: peer-implementation test. The captured and the re-merged HDR images
# are compared by OpenImageIO (`idiff -fail 0 -warn 0`: every channel of
# every pixel equal, so bit for bit up to the sign of zero) and their
# pixels read by OpenImageIO (`oiiotool --dumpdata`), the kept brackets'
# attributes by `iinfo -v`; the capture runs through ogm-sim (our code on
# both ends of the link).
#
#  1. A capture with keep_brackets: true keeps raw/<pass>/tTTT_pPPP.exr for
#     every HDR image, records it in manifest.json with its checksum
#     (`ogm verify` checks it), with the frames' exposures, the sensor
#     model and the merge settings as ogm: attributes.
#  2. `ogm remerge` with the capture's settings gives the dataset's HDR
#     images bit for bit (the same integer frames, the same float dark
#     frames, the same doubles through the same merge).
#  3. With --margin 0.3 the result differs as predicted: the saturated
#     flag is set exactly where some channel is at or above the new
#     threshold in every frame, and a channel whose raw values all stay
#     clearly below the new threshold is unchanged bit for bit.
#  4. Resume covers the kept brackets: a deleted or damaged raw file makes
#     `ogm verify` fail naming it, and `ogm capture --resume` takes that
#     direction again (after which everything verifies and re-merges to
#     the dataset's images again).
#  5. Misuse: an existing user file or directory as OUT, OUT inside the
#     dataset, a damaged raw file, a dataset without kept brackets, bad
#     values, a missing dataset: a clear error, nothing of the user's
#     touched, no OUT left behind.
#
#   remerge.py OGM_SIM OGM
import os
import re
import sys

import ogmtest
from ogmtest import fail, run_merged as run, start_sim, stop_sim

ROI = (24, 16)
DIRS = [(10, 0), (30, 90), (45, 180)]
EXPOSURES = ["1/400", "1/50", "1/8"]
OWNER = 'Lab "B", ETH'  # a quote: plan.yaml must give it back on resume
COMMENTS = "silk, warp along x"


def write_plan(path, keep, dirs=DIRS):
    with open(path, "w") as f:
        f.write("sample: silk-red\ncamera: {uri: sim, roi: [%d, %d]}\n"
                "directions: [%s]\nexposures: [%s]\n"
                "passes: [dark, white, sample]\n%s"
                "owner: \"%s\"\ncomments: \"%s\"\n"
                % (ROI[0], ROI[1],
                   ", ".join("[%g, %g]" % d for d in dirs),
                   ", ".join(EXPOSURES),
                   "keep_brackets: true\n" if keep else "",
                   OWNER.replace('"', '\\"'), COMMENTS))


def read_all(paths):
    """{path: (channel names, {(x, y): [values]}, {ogm: attribute: text})}
    read by OpenImageIO, two processes for all the files."""
    rc, info = run(["iinfo", "-v"] + paths)
    rc2, dump = run(["oiiotool", "--dumpdata"] + paths)
    if rc or rc2:
        raise RuntimeError("iinfo/oiiotool: %s\n%s" % (info, dump))
    res, cur = {}, None
    for line in info.splitlines():
        m = re.match(r"(\S+) :\s+\d+ x", line)
        if m and m.group(1) in paths:
            cur = m.group(1)
            res[cur] = ([], {}, {})
            continue
        m = re.match(r"\s*channel list: (.*)", line)
        if m and cur:
            res[cur][0].extend(n.strip() for n in m.group(1).split(","))
        m = re.match(r"\s*(ogm:[A-Za-z0-9]+): (.*)", line)
        if m and cur:
            res[cur][2][m.group(1)] = m.group(2).strip().strip('"')
    for line in dump.splitlines():
        m = re.match(r"(\S+) :\s+\d+ x", line)
        if m and m.group(1) in paths:
            cur = m.group(1)
            continue
        m = re.match(r"\s*Pixel \((\d+), (\d+)\): (.*)", line)
        if m:
            res[cur][1][(int(m.group(1)), int(m.group(2)))] = [
                float(v) for v in m.group(3).split()]
    return res


def same(a, b):
    rc, out = run(["idiff", "-fail", "0", "-warn", "0", a, b])
    return rc == 0, out


def hdr_files(root):
    out = []
    for p in sorted(os.listdir(os.path.join(root, "hdr"))):
        for f in sorted(os.listdir(os.path.join(root, "hdr", p))):
            out.append("%s/%s" % (p, f))
    return out


def check_kept(ogm, ds):
    import json
    with open(os.path.join(ds, "manifest.json")) as f:
        man = json.load(f)
    if man["plan"].get("keep_brackets") is not True:
        fail("manifest plan.keep_brackets is %r" %
             man["plan"].get("keep_brackets"))
    info = read_all([os.path.join(ds, "raw", f) for f in hdr_files(ds)])
    for e in man["captures"]:
        raw = [f for f in e["files"] if f["path"].startswith("raw/")]
        want = "raw/%s/t%03d_p%03d.exr" % (e["pass"], round(e["theta_deg"]),
                                            round(e["phi_deg"]) % 360)
        if len(raw) != 1 or raw[0]["path"] != want or \
                len(raw[0]["sha256"]) != 64:
            fail("entry %s %g %g: raw files %s, want %s" % (
                e["pass"], e["theta_deg"], e["phi_deg"], raw, want))
            continue
        a = info[os.path.join(ds, want)][2]
        us = [int(re.search(r"exposure_us=(\d+)", a.get(
            "ogm:frame%02d" % i, "")).group(1)) for i in
            range(int(a.get("ogm:frames", 0)))]
        if us != [round(s * 1e6) for s in e["exposures_s"]]:
            fail("%s: frames' exposures %s, manifest %s" % (
                want, us, e["exposures_s"]))
        for k in ("ogm:gainEPerDn", "ogm:readNoiseDn", "ogm:blackLevelDn",
                  "ogm:whiteLevelDn", "ogm:saturationMargin",
                  "ogm:darkFrames", "ogm:cameraGain"):
            if k not in a:
                fail("%s: no %s (iinfo: %s)" % (want, k, a))
        if a.get("ogm:pass") != e["pass"]:
            fail("%s: ogm:pass %s" % (want, a.get("ogm:pass")))
    # the standard attributes that mean something, in every image
    imgs = [os.path.join(ds, r, f) for f in hdr_files(ds)
            for r in ("hdr", "raw")]
    rc, out = run(["iinfo", "-v"] + imgs)
    # OpenImageIO's names for EXR's owner and comments
    for key, val in (("Copyright", OWNER), ("ImageDescription", COMMENTS)):
        n = out.count('    %s: "%s"' % (key, val.replace('"', '\\"')))
        if n != len(imgs):
            fail("%s %r in %d of %d images:\n%s" % (key, val, n, len(imgs),
                                                   out[:2000]))
    if "capDate" in out:
        fail("an image has capDate (a resumed dataset would differ)")
    if out.count("pixel data origin: x=") != len(imgs):
        fail("not every image has the ROI's data window:\n%s" % out[:2000])
    rc, out = run([ogm, "verify", ds])
    if rc or "%d files" % sum(len(e["files"]) for e in man["captures"]) \
            not in out and "files match" not in out:
        fail("verify of the dataset: exit %d\n%s" % (rc, out))


def check_identical(ogm, ds, out, what, only=None):
    rc, text = run([ogm, "remerge", ds, "-o", out, "--no-progress"])
    if rc:
        fail("%s: remerge exit %d\n%s" % (what, rc, text))
        return
    files = hdr_files(ds)
    if hdr_files(out) != files:
        fail("%s: remerge wrote %s, dataset has %s" % (
            what, hdr_files(out), files))
    for f in only or files:
        ok, text = same(os.path.join(ds, "hdr", f),
                        os.path.join(out, "hdr", f))
        if not ok:
            fail("%s: hdr/%s differs from the re-merge:\n%s" % (what, f,
                                                                text))


def check_rule(ds, out, what, margin, white=None):
    """The saturated flag and the unchanged channels of a re-merge with
    another margin or white level, as the merge's rule (host/radiometry/
    hdr.c) predicts them: a sample is used while its raw value is below
    white - margin (white - black); a channel with none usable keeps the
    shortest exposure's value and flags the pixel; a channel whose raw
    values all stay clearly below both thresholds is merged from the same
    numbers with the same weights, so it is unchanged bit for bit. Returns
    (values changed, pixels flagged)."""
    files = hdr_files(ds)
    info = read_all([os.path.join(r, f) for f in files
                     for r in (os.path.join(ds, "raw"),
                               os.path.join(ds, "hdr"),
                               os.path.join(out, "hdr"))])
    changed = flagged = 0
    for f in files:
        rn, raw, a = info[os.path.join(ds, "raw", f)]
        hn, old, _ = info[os.path.join(ds, "hdr", f)]
        _, new, _ = info[os.path.join(out, "hdr", f)]
        w0, black = float(a["ogm:whiteLevelDn"]), float(
            a["ogm:blackLevelDn"])
        m0 = float(a["ogm:saturationMargin"])
        w = white if white else w0
        thr = w - margin * (w - black)
        guard = min(thr, w0 - m0 * (w0 - black)) - 0.1 * (w - black)
        nf = len(rn) // 3
        for xy, v in raw.items():
            sat = False
            for ch in "RGB":
                vals = [v[rn.index("f%02d.%s" % (k, ch))] for k in range(nf)]
                sat |= min(vals) >= thr
                i = hn.index(ch)
                if max(vals) < guard and old[xy][i] != new[xy][i]:
                    fail("%s: %s %s %s: all raw values %s below %g, yet "
                         "%r -> %r" % (what, f, xy, ch, vals, guard,
                                       old[xy][i], new[xy][i]))
                changed += old[xy][i] != new[xy][i]
            m = int(new[xy][hn.index("mask")])
            flagged += bool(m & 1)
            if bool(m & 1) != sat:
                fail("%s: %s %s: mask %d, saturated in every frame: %s" % (
                    what, f, xy, m, sat))
    print("%s: %d channel values changed, %d pixels flagged saturated" % (
        what, changed, flagged))
    return changed, flagged


def check_settings(ogm, ds, d):
    """Other settings: --margin 0.3 (values change; nothing saturates in
    every frame of this scene) and a lower white level (-s with the
    capture's other numbers), which flags pixels."""
    out = os.path.join(d, "r2")
    rc, text = run([ogm, "remerge", ds, "-o", out, "--margin", "0.3",
                    "--no-progress"])
    if rc:
        fail("remerge --margin 0.3: exit %d\n%s" % (rc, text))
        return
    changed, _ = check_rule(ds, out, "--margin 0.3", 0.3)
    if not changed:
        fail("--margin 0.3 changed nothing: the scene does not exercise it")
    first = os.path.join(ds, "raw", hdr_files(ds)[0])
    a = read_all([first])[first][2]
    sensor = "%s,%s,%s,%g" % (a["ogm:gainEPerDn"], a["ogm:readNoiseDn"],
                              a["ogm:blackLevelDn"], 700)
    out = os.path.join(d, "r4")
    rc, text = run([ogm, "remerge", ds, "-o", out, "-s", sensor,
                    "--no-progress"])
    if rc:
        fail("remerge -s %s: exit %d\n%s" % (sensor, rc, text))
        return
    changed, flagged = check_rule(ds, out, "white level 700",
                                  float(a["ogm:saturationMargin"]), 700)
    if not changed or not flagged:
        fail("white level 700: %d changed, %d flagged: the scene does not "
             "exercise it" % (changed, flagged))


def check_resume(ogm, link, ep, ds, d):
    victims = ["raw/sample/t030_p090.exr", "raw/white/t010_p000.exr"]
    os.unlink(os.path.join(ds, victims[0]))
    with open(os.path.join(ds, victims[1]), "r+b") as f:
        f.seek(-20, 2)
        b = f.read(1)
        f.seek(-20, 2)
        f.write(bytes([b[0] ^ 0x55]))
    rc, out = run([ogm, "verify", ds])
    if rc != 1 or victims[0] not in out:
        fail("verify with a deleted raw file: exit %d\n%s" % (rc, out))
    rc, out = run([ogm, "capture", "--controller", "sim:" + link, "--sim",
                   ep, "-y", "--no-progress", "--resume", ds])
    if rc:
        fail("resume after damaged raw files: exit %d\n%s" % (rc, out))
        return
    for v in victims:
        if not os.path.exists(os.path.join(ds, v)):
            fail("resume did not take %s again" % v)
    rc, out = run([ogm, "verify", ds])
    if rc:
        fail("verify after the resume: exit %d\n%s" % (rc, out))
    check_identical(ogm, ds, os.path.join(d, "r3"), "after the resume",
                    [v.replace("raw/", "") for v in victims])


def tree(path):
    """Every file under path with its bytes (a snapshot to compare)."""
    snap = {}
    for root, _, files in os.walk(path):
        for f in files:
            p = os.path.join(root, f)
            with open(p, "rb") as fh:
                snap[p] = fh.read()
    return snap


def check_misuse(ogm, ds, plain, d):
    user = os.path.join(d, "user.txt")
    with open(user, "w") as f:
        f.write("the user's\n")
    udir = os.path.join(d, "udir")
    os.mkdir(udir)
    with open(os.path.join(udir, "notes"), "w") as f:
        f.write("keep\n")
    before = tree(d)
    cases = [
        ("OUT is a user's file", [ds, "-o", user], 1, "exists"),
        ("OUT is a user's directory", [ds, "-o", udir], 1, "not empty"),
        ("OUT inside the dataset", [ds, "-o", os.path.join(ds, "again")], 1,
         "inside"),
        ("OUT is the dataset", [ds, "-o", ds], 1, ""),
        ("no kept brackets", [plain, "-o", os.path.join(d, "x1")], 1,
         "keeps no brackets"),
        ("unknown pass", [ds, "--pass", "crossed", "-o",
                          os.path.join(d, "x2")], 1, "of pass crossed"),
        ("missing dataset", [os.path.join(d, "nope"), "-o",
                             os.path.join(d, "x3")], 1, "nope"),
        ("missing profile", [ds, "-p", os.path.join(d, "nope.json"), "-o",
                             os.path.join(d, "x4")], 1, "nope.json"),
        ("bad margin", [ds, "--margin", "0.9", "-o", os.path.join(d, "x5")],
         2, "--margin"),
        ("margin not a number", [ds, "--margin", "abc", "-o",
                                 os.path.join(d, "x6")], 2, "--margin"),
        ("bad sensor", [ds, "-s", "1,2,3", "-o", os.path.join(d, "x7")], 2,
         "--sensor"),
        ("no OUT", [ds], 2, "-o OUT"),
    ]
    for what, args, want, text in cases:
        rc, out = run([ogm, "remerge"] + args)
        if rc != want or text not in out:
            fail("%s: exit %d (want %d, '%s')\n%s" % (what, rc, want, text,
                                                      out))
    for x in ("x1", "x2", "x3", "x4", "x5", "x6", "x7", "again"):
        if os.path.exists(os.path.join(d, x)) or \
                os.path.exists(os.path.join(ds, x)):
            fail("a refused remerge left %s" % x)
    if tree(d) != before:
        fail("a refused remerge changed files under %s" % d)
    # a raw file changed after the capture: refused, no OUT
    victim = os.path.join(ds, "raw/sample/t010_p000.exr")
    keep = open(victim, "rb").read()
    with open(victim, "r+b") as f:
        f.seek(-20, 2)
        f.write(bytes([keep[-20] ^ 1]))
    rc, out = run([ogm, "remerge", ds, "-o", os.path.join(d, "x8")])
    if rc != 1 or "t010_p000.exr" not in out or \
            os.path.exists(os.path.join(d, "x8")):
        fail("a damaged raw file: exit %d\n%s" % (rc, out))
    with open(victim, "wb") as f:
        f.write(keep)


def main():
    sim, ogm = sys.argv[1], sys.argv[2]
    os.environ["OGM_NO_FSYNC"] = "1"
    with ogmtest.scratch("ogm-remerge-") as d:
        p, link, ep = start_sim(sim, d)
        try:
            plan = os.path.join(d, "plan.yaml")
            write_plan(plan, True)
            ds = os.path.join(d, "ds")
            rc, out = run([ogm, "capture", "--controller", "sim:" + link,
                           "--sim", ep, "-y", "--no-progress", "-o", ds, plan])
            if rc:
                fail("capture with keep_brackets: exit %d\n%s" % (rc, out))
                return
            check_kept(ogm, ds)
            check_identical(ogm, ds, os.path.join(d, "r1"), "first capture")
            check_settings(ogm, ds, d)
            check_resume(ogm, link, ep, ds, d)
            plain_plan = os.path.join(d, "plain.yaml")
            write_plan(plain_plan, False, DIRS[:1])
            plain = os.path.join(d, "plain")
            rc, out = run([ogm, "capture", "--controller", "sim:" + link,
                           "--sim", ep, "-y", "--no-progress", "-o", plain,
                           plain_plan])
            if rc or os.path.exists(os.path.join(plain, "raw")):
                fail("capture without keep_brackets: exit %d, raw/ %s\n%s" % (
                    rc, os.path.exists(os.path.join(plain, "raw")), out))
            mis = os.path.join(d, "misuse")
            os.mkdir(mis)
            check_misuse(ogm, ds, plain, mis)
        finally:
            stop_sim(p)


if __name__ == "__main__":
    ogmtest.main(main)
