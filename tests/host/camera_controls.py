#!/usr/bin/env python3
# camera_controls.py - `ogm camera` on the sim camera's controls
#
# Our-code-only test: ogm-sim's camera through ogm's sim backend (the V4L2
# controls are checked against vivid in the VM tier, tests/vm/guest.sh).
#
#   camera_controls.py OGM OGM_SIM
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

OGM, SIM = sys.argv[1], sys.argv[2]
FAILS = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        FAILS.append(what)


def run(*args):
    p = subprocess.run([OGM, "camera", "sim", "--sim", EP, *args],
                       capture_output=True, text=True, timeout=60)
    return p.returncode, p.stdout, p.stderr


tmp = tempfile.mkdtemp(prefix="ogm-ctl-")
EP = os.path.join(tmp, "ep")
sim = subprocess.Popen([SIM, "serve", "--link", os.path.join(tmp, "l"),
                        "--socket", EP], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
try:
    for _ in range(200):
        if os.path.exists(EP):
            break
        time.sleep(0.05)
    rc, out, err = run("--json")
    ctl = {c["name"]: c for c in json.loads(out)["controls"]} if rc == 0 \
        else {}
    check(set(ctl) == {"exposure_time", "gain", "pixel_format",
                       "sensor_bits"}, "the sim camera's four controls "
          "(%s)" % err.strip())
    if ctl:
        e = ctl["exposure_time"]
        check(e["writable"] and e["unit"] == "us" and e["min"] == "10",
              "exposure_time: writable, in us, from 10")
        check(not ctl["gain"]["writable"] and ctl["gain"]["value"] == "1",
              "gain: fixed at 1")
        check(ctl["pixel_format"]["choices"] == ["RGB16"],
              "pixel_format: RGB16 only")
    rc, out, _ = run("--set", "exposure_time=2500", "--get",
                     "exposure_time")
    check(rc == 0 and out.strip() == "2500", "exposure_time set, read back")
    rc, _, err = run("--set", "exposure_time=5")
    check(rc == 1 and "outside 10.." in err, "exposure below range refused")
    rc, _, err = run("--set", "gain=2")
    check(rc == 1 and "fixed at 1" in err, "gain 2 refused")
    rc, _, err = run("--get", "nosuch")
    check(rc == 1 and "no control 'nosuch'" in err, "unknown control named")
finally:
    sim.terminate()
    sim.wait(10)
    shutil.rmtree(tmp, ignore_errors=True)
print("%d failure(s)" % len(FAILS))
sys.exit(1 if FAILS else 0)
