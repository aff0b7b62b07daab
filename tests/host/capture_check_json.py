#!/usr/bin/env python3
# capture_check_json.py - `ogm capture --check --json` against ogm-sim
#
# Kind: our-code-only test (ogm against ogm-sim, both ours; the JSON is
# parsed by Python's json module). Each case checks the document's checks
# (name, ok, error), the plan's numbers, the bracket mapped to the camera's
# exposures and the devices' identities against what the plan and the
# simulator say, and the exit status (0 all ok, 1 a check failed, 2
# usage):
#  - offline: plan, output and paths only, no devices;
#  - with the simulated controller and camera: every check ok, each plan
#    exposure mapped to the one the camera reports, the camera's and the
#    controller's identity;
#  - an exposure beyond the camera's range: the camera check fails with
#    OGM_ERR_RANGE and the bracket says which exposure;
#  - the camera 'sim' without a simulator endpoint: OGM_ERR_NODEV;
#  - a user's non-empty directory as output: OGM_ERR_EXISTS, left as it was;
#  - a plan that does not load: still one JSON document, exit 1;
#  - --json without --check: usage, exit 2.
#
#   capture_check_json.py OGM_SIM OGM
import json
import os
import sys

import ogmtest
from ogmtest import fail, run, start_sim, stop_sim



def check_doc(what, args, rc_want, checks_want):
    """Run, parse, compare the checks: {name: (ok, error or None)}."""
    rc, out, err = run(args)
    if rc != rc_want:
        fail("%s: exit %d, want %d\n%s%s" % (what, rc, rc_want, out, err))
    try:
        doc = json.loads(out)
    except ValueError as e:
        fail("%s: stdout is not one JSON document (%s):\n%s" % (what, e,
                                                                out))
        return None
    got = {c["name"]: (c["ok"], c.get("error")) for c in doc["checks"]}
    if got != checks_want:
        fail("%s: checks %s, want %s" % (what, got, checks_want))
    if doc["ok"] != all(ok for ok, _ in checks_want.values()):
        fail("%s: ok %s with checks %s" % (what, doc["ok"], got))
    for c in doc["checks"]:
        if not c["ok"] and not c.get("message"):
            fail("%s: failed check %s without a message" % (what, c))
    return doc


def write_plan(path, exposures):
    with open(path, "w") as f:
        f.write("sample: silk-red\ncamera: {uri: sim, roi: [32, 24]}\n"
                "directions: [[10, 0], [30, 90]]\nexposures: [%s]\n"
                "passes: [dark, white, sample]\nkeep_brackets: true\n"
                % ", ".join(exposures))


def main():
    sim, ogm = sys.argv[1], sys.argv[2]
    with ogmtest.scratch("ogm-checkjson-") as d:
        p, link, ep = start_sim(sim, d)
        try:
            body(ogm, d, link, ep)
        finally:
            stop_sim(p)


def body(ogm, d, link, ep):
    plan = os.path.join(d, "plan.yaml")
    write_plan(plan, ["1/400", "1/50", "0.8"])
    out = os.path.join(d, "new")
    base = [ogm, "capture", "--check", "--json"]
    dev = ["--controller", "sim:" + link, "--sim", ep]

    doc = check_doc("offline", base + ["--offline", "-o", out, plan], 0,
                    {"plan": (True, None), "output": (True, None),
                     "paths": (True, None)})
    if doc:
        pl = doc["plan"]
        if pl["directions"] != 2 or pl["exposures_s"] != [
                0.0025, 0.02, 0.8] or pl["keep_brackets"] is not True \
                or pl["output"] != out or doc["devices"] != {}:
            fail("offline: plan section %s, devices %s" % (
                pl, doc["devices"]))
    if os.path.exists(out):
        fail("--check created the output directory")

    doc = check_doc("devices", base + dev + ["-o", out, plan], 0,
                    {"plan": (True, None), "output": (True, None),
                     "paths": (True, None), "controller": (True, None),
                     "camera": (True, None)})
    if doc:
        cam = doc["devices"].get("camera", {})
        ctl = doc["devices"].get("controller", {})
        if cam.get("uri") != "sim" or cam.get("driver") != "sim" or \
                not cam.get("max_exposure_us") or \
                cam.get("trigger") != "level" or not ctl.get("firmware"):
            fail("devices: identities %s" % doc["devices"])
        want = [{"plan_us": us, "camera_us": us, "within_range": True}
                for us in (2500, 20000, 800000)]
        if doc.get("bracket") != want:
            fail("devices: bracket %s, want %s" % (doc.get("bracket"),
                                                   want))
        top = cam.get("max_exposure_us", 0)
        # one exposure beyond the camera's range
        long_s = "%g" % ((top + 1e6) / 1e6)
        write_plan(plan, ["1/400", long_s])
        doc = check_doc("beyond the camera", base + dev + ["-o", out,
                                                           plan], 1,
                        {"plan": (True, None), "output": (True, None),
                         "paths": (True, None),
                         "controller": (True, None),
                         "camera": (False, "OGM_ERR_RANGE")})
        if doc and [b["within_range"] for b in doc.get("bracket", [])] \
                != [True, False]:
            fail("beyond the camera: bracket %s" % doc.get("bracket"))
        write_plan(plan, ["1/400", "1/50", "0.8"])

    check_doc("no endpoint", base + ["--controller", "sim:" + link,
                                     "-o", out, plan], 1,
              {"plan": (True, None), "output": (True, None),
               "paths": (True, None), "controller": (True, None),
               "camera": (False, "OGM_ERR_NODEV")})

    user = os.path.join(d, "user")
    os.mkdir(user)
    with open(os.path.join(user, "notes.txt"), "w") as f:
        f.write("mine\n")
    check_doc("user's directory", base + ["--offline", "-o", user,
                                          plan], 1,
              {"plan": (True, None), "output": (False, "OGM_ERR_EXISTS"),
               "paths": (True, None)})
    if os.listdir(user) != ["notes.txt"] or \
            open(os.path.join(user, "notes.txt")).read() != "mine\n":
        fail("the user's directory changed")

    bad = os.path.join(d, "bad.yaml")
    with open(bad, "w") as f:
        f.write("exposures: [fast]\n")
    check_doc("bad plan", base + ["--offline", bad], 1,
              {"plan": (False, "OGM_ERR_PARSE")})
    check_doc("missing plan", base + ["--offline",
                                      os.path.join(d, "nope.yaml")], 1,
              {"plan": (False, "OGM_ERR_NOT_FOUND")})

    rc, o, e = run([ogm, "capture", "--json", plan])
    if rc != 2 or "--json goes with --check" not in e:
        fail("--json without --check: exit %d\n%s%s" % (rc, o, e))


if __name__ == "__main__":
    ogmtest.main(main)
