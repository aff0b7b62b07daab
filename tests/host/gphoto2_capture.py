#!/usr/bin/env python3
# gphoto2_capture.py - `ogm capture` with a DSLR that is unplugged mid-capture
#
# Peer-implementation test: the camera is ogm-sim's PTP/IP camera driven by
# the real libgphoto2 (ptp2 camlib, ptpip port) and its files decoded by
# LibRaw; the capture is the real `ogm capture` on the simulated rig, the
# camera released by the controller's trigger pin (remote release). The
# camera is unplugged when one exposure is taken (--ptp-fault drop:N): the
# capture must stop with the camera's disconnection (exit status 1, a
# resumable stop, the rig left safe), and `ogm capture --resume` after the
# camera is back must complete the dataset with every frame.
#
# Then a software-released capture (`trigger: software`, PTP InitiateCapture,
# no cable) with an 8 s exposure, longer than the controller's 5 s
# dead-man: the host must keep the rig alive while it waits for the camera
# (before the camera keepalive, the controller faulted "host silent" and
# the capture stopped), and every HDR image is written.
#
#   gphoto2_capture.py OGM_SIM OGM
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def start_sim(sim, prefix, *extra):
    """ogm-sim with a PTP/IP camera on a free port: (process, dir, port,
    link, endpoint, log file), its sockets there."""
    d = tempfile.mkdtemp(prefix=prefix)
    port = free_port()
    link, ep = os.path.join(d, "link"), os.path.join(d, "ep")
    log = open(os.path.join(d, "sim.log"), "w")
    p = subprocess.Popen([sim, "serve", "--link", link, "--socket", ep,
                          "-W", "64", "-H", "64", "--ptpip", str(port),
                          "--ptp-size", "16x16", *extra],
                         stdout=log, stderr=subprocess.STDOUT)
    for _ in range(250):
        if os.path.exists(link) and os.path.exists(ep):
            break
        time.sleep(0.02)
    return p, d, port, link, ep, log


def stop_sim(p, d, log, errs):
    """Stop start_sim's ogm-sim; its directory removed, or kept (and said
    in errs) when something failed."""
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=20)
    log.close()
    if not errs:
        shutil.rmtree(d)
    else:
        errs.append("kept " + d)


def long_software(sim, ogm):
    """The 8 s software-released capture: a list of errors."""
    p, d, port, link, ep, log = start_sim(sim, "ogm-gphoto2-long.")
    errs = []
    try:
        with open(os.path.join(d, "plan.yaml"), "w") as f:
            f.write('sample: silk-red\nwhite: white\n'
                    'camera: {uri: "gphoto2:ptpip:127.0.0.1:%d", roi: [16, 16],'
                    ' trigger: software, controls: {f-number: f/11}}\n'
                    'directions: [[10, 0], [25, 90]]\n'
                    'exposures: [0.0025, 8]\n'
                    'passes: [dark, white, sample]\n' % port)
        # the default trigger (level: the controller times a bulb
        # exposure) is refused by --check, naming the way out
        with open(os.path.join(d, "level.yaml"), "w") as f:
            f.write('camera: {uri: "gphoto2:ptpip:127.0.0.1:%d", '
                    'roi: [16, 16]}\nexposures: [0.0025]\n' % port)
        c = subprocess.run([ogm, "capture", "--check", "--controller",
                            "sim:" + link, "--sim", ep,
                            os.path.join(d, "level.yaml")],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, timeout=60)
        if c.returncode != 1 or "no level (bulb) mode" not in c.stdout:
            errs.append("--check of a level-trigger plan: exit %d, %s"
                        % (c.returncode, c.stdout.strip()[-200:]))
        # camera controls: a value the camera does not offer, and a name
        # it does not have, are refused by --check, named
        for ctl, want in (("f-number: f/9", "not one of its choices"),
                          ("nosuch: 1", "control nosuch"),
                          ("bulb: abc", "is not 0, 1, true or false")):
            with open(os.path.join(d, "ctl.yaml"), "w") as f:
                f.write('camera: {uri: "gphoto2:ptpip:127.0.0.1:%d", '
                        'roi: [16, 16], trigger: software, '
                        'controls: {%s}}\nexposures: [0.0025]\n'
                        % (port, ctl))
            c = subprocess.run([ogm, "capture", "--check", "--controller",
                                "sim:" + link, "--sim", ep,
                                os.path.join(d, "ctl.yaml")],
                               stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True,
                               timeout=60)
            if c.returncode != 1 or want not in c.stdout:
                errs.append("--check with controls {%s}: exit %d, %s"
                            % (ctl, c.returncode, c.stdout.strip()[-200:]))
        # `ogm camera --set` of a toggle: the whole value, 0 or 1 (atoi
        # took "abc" as 0 and set it)
        c = subprocess.run([ogm, "camera", "gphoto2:ptpip:127.0.0.1:%d" % port,
                            "--set", "bulb=abc"], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, timeout=60)
        if c.returncode != 1 or "wants 0 or 1, not 'abc'" not in c.stdout:
            errs.append("camera --set bulb=abc: exit %d, %s"
                        % (c.returncode, c.stdout.strip()[-200:]))
        ds = os.path.join(d, "ds")
        r = subprocess.run([ogm, "capture", "--controller", "sim:" + link,
                            "--sim", ep, "-y", "--no-progress", "-o", ds,
                            os.path.join(d, "plan.yaml")],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, timeout=120)
        if r.returncode != 0 or "Sanitizer" in r.stdout:
            errs.append("8 s software release: exit %d, expected 0"
                        % r.returncode)
        if "dead-man" in r.stdout:
            errs.append("8 s software release: the controller's dead-man "
                        "fired while the host waited for the camera")
        try:
            got = json.load(open(os.path.join(ds, "manifest.json")))
            got = got["camera"].get("controls", {}).get("f-number")
        except (OSError, ValueError, KeyError) as e:
            got = repr(e)
        if got != "f/11":  # read back from the camera through libgphoto2
            errs.append("manifest camera.controls f-number: %r, not f/11"
                        % got)
        hdr = [f for _, _, fs in os.walk(os.path.join(ds, "hdr")) for f in fs
               if f.endswith(".exr")]
        if len(hdr) != 4:  # 2 directions x (white, sample)
            errs.append("8 s software release: %d HDR images, expected 4"
                        % len(hdr))
        if errs:
            sys.stdout.write("=== 8 s software release\n%s" % r.stdout)
    finally:
        stop_sim(p, d, log, errs)
    return errs


def main():
    sim, ogm = sys.argv[1], sys.argv[2]
    # exposure 1 is the backend's test exposure at open; 9 is in the
    # sample pass (2 dark frames + 4 directions x 2 exposures each pass)
    p, d, port, link, ep, log = start_sim(sim, "ogm-gphoto2-capture.",
                                          "--ptp-fault", "drop:9")
    errs = []
    try:
        with open(os.path.join(d, "plan.yaml"), "w") as f:
            f.write('sample: silk-red\nwhite: white\n'
                    'camera: {uri: "gphoto2:ptpip:127.0.0.1:%d", roi: [16, 16],'
                    ' trigger: pulse}\n'
                    'directions: [[10, 0], [25, 90], [40, 200], [20, 300]]\n'
                    'exposures: [0.0025, 0.02]\n'
                    'passes: [dark, white, sample]\n' % port)
        ds = os.path.join(d, "ds")
        common = [ogm, "capture", "--controller", "sim:" + link, "--sim", ep,
                  "-y", "--no-progress"]
        r1 = subprocess.run(common + ["-o", ds, os.path.join(d, "plan.yaml")],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, timeout=120)
        if r1.returncode != 1 or "Sanitizer" in r1.stdout:
            errs.append("first run: exit %d, expected 1 (a resumable stop)"
                        % r1.returncode)
        if "disconnected" not in r1.stdout and "gone" not in r1.stdout:
            errs.append("first run did not name the camera's disconnection")
        time.sleep(3.5)  # the camera is plugged in again after 3 s
        r2 = subprocess.run(common + ["--resume", ds], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, timeout=120)
        if r2.returncode != 0 or "Sanitizer" in r2.stdout:
            errs.append("resume: exit %d, expected 0" % r2.returncode)
        else:
            m = json.load(open(os.path.join(ds, "manifest.json")))
            files = json.dumps(m)
            for want in ("t010_p000", "t040_p200", "t020_p300"):
                if files.count(want) < 2:  # white and sample
                    errs.append("manifest lacks %s in both passes" % want)
        if errs:
            sys.stdout.write("=== run 1\n%s=== resume\n%s" % (r1.stdout, r2.stdout))
    finally:
        stop_sim(p, d, log, errs)
    errs += long_software(sim, ogm)
    for e in errs:
        print("gphoto2_capture: " + e)
    return 1 if errs else 0


if __name__ == "__main__":
    sys.exit(main())
