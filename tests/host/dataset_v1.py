#!/usr/bin/env python3
# dataset_v1.py - a dataset of the previous format version still reads
#
# Kind: peer-implementation test. A demo dataset (format_version 2) is
# turned into what an earlier ogm wrote (format_version 1) by OpenImageIO's
# oiiotool: every image rewritten with the attribute names of then
# (exposures, pass, lightPolarizerDeg, analyzerIn without the ogm: prefix)
# and at the origin (no data window for the ROI), the manifest's version,
# checksums and sizes rewritten to match. Then:
#  - `ogm verify` accepts it (every checksum, the version);
#  - `ogm separate` of it gives the same images as of the original
#    (OpenImageIO's idiff, every pixel equal);
#  - a manifest of version 3 (a newer ogm's) or 0 is refused with
#    OGM_ERR_VERSION naming the versions this ogm reads, and nothing is
#    written.
#
#   dataset_v1.py OGM
import hashlib
import json
import os
import shutil
import sys

import ogmtest
from ogmtest import fail, run

# (new name, old name, oiiotool type)
RENAMES = [("ogm:pass", "pass", "string"),
           ("ogm:lightPolarizerDeg", "lightPolarizerDeg", "float"),
           ("ogm:analyzerIn", "analyzerIn", "int")]


def attrs(path):
    rc, out, _ = run(["iinfo", "-v", path])
    a = {}
    for line in out.splitlines():
        k, _, v = line.strip().partition(": ")
        a[k] = v.strip('"')
    return a, out


def to_v1(path):
    """The image as an earlier ogm wrote it, in place."""
    a, info = attrs(path)
    w, h = [int(x) for x in info.split(":", 1)[1].split(",")[0].split("x")]
    args = ["oiiotool", path]
    if "ogm:exposures" in a:
        vals = a["ogm:exposures"].split(", ")
        args += ["--eraseattrib", "ogm:exposures",
                 "--attrib:type=float[%d]" % len(vals), "exposures",
                 ",".join(vals)]
    for new, old, t in RENAMES:
        if new in a:
            args += ["--eraseattrib", new, "--attrib:type=" + t, old, a[new]]
    tmp = path + ".v1.exr"
    args += ["--origin", "+0+0", "--fullsize", "%dx%d+0+0" % (w, h), "-d",
             "float", "-o", tmp]
    rc, out, err = run(args)
    if rc:
        raise RuntimeError("oiiotool: %s%s" % (out, err))
    os.replace(tmp, path)


def main():
    ogm = sys.argv[1]
    os.environ["OGM_NO_FSYNC"] = "1"
    with ogmtest.scratch("ogm-v1-") as d:
        ds = ogmtest.small_demo(ogm, d)
        if not ds:
            return
        v1 = os.path.join(d, "v1")
        shutil.copytree(ds, v1)
        os.unlink(os.path.join(v1, ".ogm-lock"))
        mp = os.path.join(v1, "manifest.json")
        man = json.load(open(mp))
        if man["format_version"] != 2:
            fail("a new dataset has format_version %s" %
                 man["format_version"])
        recs = [f for e in man["captures"] for f in e["files"]] + \
            [dk for dk in man.get("dark_frames", [])]
        for r in recs:
            p = os.path.join(v1, r["path"])
            to_v1(p)
            data = open(p, "rb").read()
            r["sha256"] = hashlib.sha256(data).hexdigest()
            r["size"] = len(data)
        a, _ = attrs(os.path.join(v1, recs[0]["path"]))
        if "ogm:pass" in a or "pass" not in a:
            fail("the rewrite left %s" % a)
        man["format_version"] = 1
        json.dump(man, open(mp, "w"), indent=2, sort_keys=True)

        rc, o, e = run([ogm, "verify", v1])
        if rc:
            fail("verify of a version-1 dataset: exit %d\n%s%s" % (rc, o, e))
        s_new, s_old = os.path.join(d, "s_new"), os.path.join(d, "s_old")
        for src, out in ((ds, s_new), (v1, s_old)):
            rc, o, e = run([ogm, "separate", src, "-o", out, "--no-progress"])
            if rc:
                fail("separate %s: exit %d\n%s%s" % (src, rc, o, e))
                return
        for f in ("body_diffuse.exr", "light_diffuse.exr"):
            rc, o, e = run(["idiff", "-fail", "0", "-warn", "0",
                            os.path.join(s_new, f), os.path.join(s_old, f)])
            if rc:
                fail("%s differs between the versions:\n%s" % (f, o))

        for bad in (3, 0):
            man["format_version"] = bad
            json.dump(man, open(mp, "w"), indent=2, sort_keys=True)
            out = os.path.join(d, "s_bad%d" % bad)
            rc, o, e = run([ogm, "separate", v1, "-o", out])
            if rc != 1 or "OGM_ERR_VERSION" not in e or "1..2" not in e or \
                    os.path.exists(out):
                fail("format_version %d: exit %d\n%s%s" % (bad, rc, o, e))
            rc, o, e = run([ogm, "verify", v1])
            if rc != 1 or "OGM_ERR_VERSION" not in e:
                fail("verify of format_version %d: exit %d\n%s%s" % (
                    bad, rc, o, e))


if __name__ == "__main__":
    ogmtest.main(main)
