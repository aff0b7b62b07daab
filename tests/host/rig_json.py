#!/usr/bin/env python3
"""rig_json.py - `ogm status --json` and `ogm list --json` as a program reads them

    rig_json.py OGM OGM_SIM

Against `ogm-sim serve` (the real firmware core, our code on both ends):
the JSON parses, has every field the text shows, and says what the rig
did — after `ogm home` every axis is homed and the shutter closed, after
`ogm move` the angle is the one asked for, after `ogm shutter open` the
shutter is open. The text and JSON forms agree on the state.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

OGM, SIM = sys.argv[1], sys.argv[2]
tmp = tempfile.mkdtemp(prefix="ogm-rigjson-")
fails = 0


def check(cond, what):
    global fails
    print(("ok   " if cond else "FAIL ") + what)
    fails += not cond


def ogm(*args):
    p = subprocess.run([OGM, *args, "--controller", "sim:" + tmp + "/l",
                        "--sim", tmp + "/s"], capture_output=True,
                       text=True, timeout=120)
    return p.returncode, p.stdout, p.stderr


sim = subprocess.Popen([SIM, "serve", "--link", tmp + "/l", "--socket",
                        tmp + "/s"], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
try:
    for _ in range(100):
        if os.path.exists(tmp + "/l") and os.path.exists(tmp + "/s"):
            break
        time.sleep(0.05)
    rc, out, err = ogm("status", "--json")
    check(rc == 0, "status --json exits 0 (%s)" % (err.strip()[-200:] if rc else "ok"))
    doc = json.loads(out) if rc == 0 else {}
    for key in ("controller", "firmware", "state", "axes", "shutter",
                "polarizer_deg", "estop", "time_s", "link"):
        check(key in doc, "status --json has '%s'" % key)
    check(len(doc.get("axes", [])) == 5, "five axes")
    rc, text, _ = ogm("status")
    check(rc == 0 and doc.get("state", "?") in text,
          "the text form shows the same state (%s)" % doc.get("state"))
    rc, _, err = ogm("home")
    check(rc == 0, "home (%s)" % (err.strip()[-200:] if rc else "ok"))
    rc, out, _ = ogm("status", "--json")
    doc = json.loads(out) if rc == 0 else {}
    check(all(a["homed"] for a in doc.get("axes", [{}])),
          "after home every axis is homed")
    check(doc.get("shutter", {}).get("open") is False,
          "the shutter is closed")
    rc, _, err = ogm("move", "theta_i=30")
    check(rc == 0, "move theta_i=30 (%s)" % (err.strip()[-200:] if rc else "ok"))
    rc, out, _ = ogm("status", "--json")
    doc = json.loads(out) if rc == 0 else {}
    el = [a for a in doc.get("axes", []) if a["axis"] == 2]
    check(el and abs(el[0]["deg"] - 30) < 0.05,
          "light elevation at 30 deg (%s)" % (el[0]["deg"] if el else None))
    rc, _, err = ogm("shutter", "open")
    check(rc == 0, "shutter open (%s)" % (err.strip()[-200:] if rc else "ok"))
    rc, out, _ = ogm("status", "--json")
    doc = json.loads(out) if rc == 0 else {}
    check(doc.get("shutter", {}).get("open") is True,
          "status --json says the shutter is open")
    p = subprocess.run([OGM, "list", "--json"], capture_output=True,
                       text=True, timeout=60)
    lst = json.loads(p.stdout) if p.returncode == 0 else {}
    check(isinstance(lst.get("controllers"), list) and
          isinstance(lst.get("cameras"), list),
          "list --json has controllers and cameras")
    p = subprocess.run([OGM, "status", "--jsn"], capture_output=True,
                       text=True, timeout=60)
    check(p.returncode == 2 and "Usage" in p.stderr and not p.stdout,
          "a misspelt option is a usage error on stderr")
finally:
    sim.terminate()
    sim.wait(timeout=10)
    shutil.rmtree(tmp, ignore_errors=True)
sys.exit(1 if fails else 0)
