#!/usr/bin/env python3
# genicam.py - the genicam backend against Aravis' own GigE Vision camera
#
# Peer-implementation test: the camera side is Aravis 0.8's ArvGvFakeCamera
# speaking real GVCP/GVSP over 127.0.0.1, once as Aravis ships it
# (`arv-fake-gv-camera-0.8`) and once hosted by `ogm-sim serve --gige`
# (Aravis' device, our GenICam description and frame fill); arv-tool-0.8
# (Aravis' own client) reads back what ogm configured.
#
#   genicam.py OGM OGM_SIM [SUBTEST...]
#
# Subtests: list, camera, snap, trigger, software, format, demo.
# GVCP's port 3956 is the same for every fake camera, so ctest runs this
# under one RESOURCE_LOCK. Exit 0 when every check holds.
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import json

OGM, SIM = sys.argv[1], sys.argv[2]
WANT = sys.argv[3:] or ["list", "camera", "snap", "trigger", "software",
                        "format", "demo"]
FAILS = []
TMP = tempfile.mkdtemp(prefix="ogm-genicam-")


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        FAILS.append(what)


def run(*args, timeout=60):
    p = subprocess.run([OGM, *args], capture_output=True, text=True,
                       timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def wait_camera(proc):
    for _ in range(100):
        p = subprocess.run(["arv-tool-0.8", "-a", "127.0.0.1"],
                           capture_output=True, text=True, timeout=10)
        if p.returncode == 0 and "127.0.0.1" in p.stdout:
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.1)
    return False


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def aravis_fake():
    p = subprocess.Popen(["arv-fake-gv-camera-0.8", "-i", "127.0.0.1"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if not wait_camera(p):
        stop(p)
        raise SystemExit("arv-fake-gv-camera-0.8 did not come up")
    return p


def ogm_sim():
    d = tempfile.mkdtemp(dir=TMP)
    p = subprocess.Popen([SIM, "serve", "--link", d + "/l", "--socket",
                          d + "/s", "--gige", "127.0.0.1"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if not wait_camera(p):
        stop(p)
        raise SystemExit("ogm-sim --gige did not come up")
    return p


def arv_get(feature):
    p = subprocess.run(["arv-tool-0.8", "-a", "127.0.0.1", "control",
                        feature], capture_output=True, text=True, timeout=20)
    line = [l for l in p.stdout.splitlines() if l.startswith(feature)]
    return line[0].split("=", 1)[1].split()[0].strip() if line else None


def exr_attr_float(path, name):
    data = open(path, "rb").read()
    key = name.encode() + b"\0float\0"
    i = data.find(key)
    if i < 0:
        return None
    i += len(key)
    return struct.unpack("<if", data[i:i + 8])[1]


def t_list():
    cam = aravis_fake()
    try:
        rc, out, _ = run("list", "--json")
        doc = json.loads(out) if rc == 0 else {}
        cams = [c for c in doc.get("cameras", [])
                if c["uri"].startswith("genicam:")]
        check(rc == 0 and len(cams) == 1, "ogm list --json shows one "
              "genicam camera while the fake camera runs")
        if cams:
            c = cams[0]
            check(c["serial"] == "GV01" and "Mono16" in c["formats"]
                  and c["min_exposure_us"] == 10,
                  "list: serial GV01, Mono16, exposure from 10 us")
    finally:
        stop(cam)
    rc, out, _ = run("list", "--json")
    check(rc == 0 and not [c for c in json.loads(out)["cameras"]
                           if c["uri"].startswith("genicam:")],
          "ogm list --json shows no genicam camera once it stopped")


def t_camera():
    cam = aravis_fake()
    try:
        rc, out, _ = run("camera", "genicam:GV01", "--json")
        ctl = {c["name"]: c for c in json.loads(out)["controls"]} \
            if rc == 0 else {}
        check("ExposureTimeAbs" in ctl and "PixelFormat" in ctl and
              "Mono16" in ctl["PixelFormat"].get("choices", []),
              "ogm camera --json lists the GenICam features")
        rc, out, _ = run("camera", "genicam:GV01", "--set",
                         "ExposureTimeAbs=2500", "--get", "ExposureTimeAbs")
        check(rc == 0 and float(out) == 2500, "--set/--get ExposureTimeAbs")
        rc, _, err = run("camera", "genicam:GV01", "--set",
                         "PixelFormat=BayerRG16")
        check(rc == 1 and "not a choice" in err,
              "--set of a pixel format the camera lacks is refused")
        rc, _, err = run("camera", "genicam:GV01", "--get", "NoSuch")
        check(rc == 1 and "no feature 'NoSuch'" in err,
              "--get of an unknown feature names it")
    finally:
        stop(cam)


def t_snap():
    cam = ogm_sim()
    try:
        means = []
        for e in ("1/1000", "1/250"):
            out = os.path.join(TMP, "snap%s.exr" % e.replace("/", "_"))
            rc, so, se = run("snap", "genicam:127.0.0.1", "--exposure", e,
                             "--roi", "100,50,64,32", "-o", out)
            check(rc == 0 and "64x32x3, 16 bits" in so,
                  "snap %s: a 64x32 RGB frame (%s)" % (e, se.strip()))
            check(exr_attr_float(out, "ogmExposure") is not None and
                  abs(exr_attr_float(out, "ogmExposure") -
                      eval(e.replace("/", "./"))) < 1e-6,
                  "snap %s: exposure read back in the header" % e)
            means.append(out)
        check(arv_get("OffsetX") == "200" and arv_get("Width") == "128",
              "ROI 100,50,64,32 (Bayer superpixels) is OffsetX 200, "
              "Width 128 on the device")
        check(arv_get("ExposureAuto") == "Off" and
              arv_get("GainAuto") == "Off", "auto exposure and gain off")
        out = os.path.join(TMP, "snap1_1000.exr")
        rc, _, err = run("snap", "genicam:127.0.0.1", "--exposure", "0.01",
                         "-o", out)
        check(rc == 1 and "exists" in err, "snap never replaces a file")
        rc, so, _ = run("snap", "genicam:127.0.0.1", "--exposure", "0.01",
                        "--gain", "2", "-o", os.path.join(TMP, "g2.exr"))
        g = arv_get("Gain")
        check(rc == 0 and g is not None and abs(float(g) - 6.02) < 0.05,
              "gain 2x is Gain 6.02 dB on the device")
    finally:
        stop(cam)


def t_trigger():
    cam = aravis_fake()
    try:
        # a wired line is hardware-triggered: configuration as ogm left it
        rc, out, _ = run("list", "--json")
        rc, out, err = run("camera", "genicam:GV01?line=Line0", "--json")
        check(rc == 0 and json.loads(out)["hw_trigger"],
              "?line=Line0 makes a hardware-triggered camera")
        check(arv_get("TriggerMode") == "On" and
              arv_get("TriggerSelector") == "FrameStart",
              "TriggerSelector FrameStart, TriggerMode On after open")
        rc, _, err = run("camera", "genicam:GV01?lne=Line0")
        check(rc == 2 or (rc == 1 and "bad option" in err),
              "a misspelt URI option is refused")
    finally:
        stop(cam)


def t_software():
    cam = aravis_fake()
    try:
        # software trigger works ...
        rc, so, se = run("snap", "genicam:GV01", "--exposure", "0.001",
                         "--roi", "0,0,32,16", "-o",
                         os.path.join(TMP, "sw.exr"))
        check(rc == 0 and "exposure 1000 us (reported by the camera)" in so,
              "software trigger: a frame, exposure reported (%s)" % se)
        check(arv_get("TriggerSource") == "Software",
              "the camera was left on TriggerSource Software")
    finally:
        stop(cam)


def t_format():
    cam = aravis_fake()
    try:
        rc, _, err = run("snap", "genicam:GV01", "--exposure", "0.001",
                         "--roi", "0,0,8,8", "--gain", "2", "-o",
                         os.path.join(TMP, "fmt.exr"))
        check(rc == 1 and "Gain in dB" in err,
              "a camera with only GainRaw refuses gain 2 (unit unknown)")
        rc, out, _ = run("camera", "genicam:GV01", "--get", "PixelFormat")
        check(rc == 0 and out.strip() == "Mono16",
              "the most linear format is chosen: Mono16 over Bayer 8-bit")
    finally:
        stop(cam)


def t_demo():
    out = os.path.join(TMP, "demo")
    rc, so, se = run("demo", "--camera", "genicam", "--roi", "16", "-o", out,
                     timeout=600)
    check(rc == 0 and os.path.isdir(os.path.join(out, "separated")),
          "ogm demo --camera genicam runs through Aravis (%s)" %
          se.strip().splitlines()[-1:])


try:
    for name in WANT:
        globals()["t_" + name]()
finally:
    shutil.rmtree(TMP, ignore_errors=True)
print("%d failure(s)" % len(FAILS))
sys.exit(1 if FAILS else 0)
