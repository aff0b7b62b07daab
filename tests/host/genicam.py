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
# Subtests: list, camera, snap, trigger, software, format, lost, faults,
# hwtrigger, check, demo. GVCP's port 3956 is the same for every camera on a host, and every
# Aravis client on it (any `ogm list`) finds and opens every camera there:
# the script runs itself in a network namespace of its own (unshare -rn,
# its own loopback), so that neither other tests nor other programs on the
# machine see its cameras or show it theirs. Where user namespaces are not
# allowed it runs on the host's loopback (ctest's RESOURCE_LOCK gvcp keeps
# the suite's own listing test apart then). Exit 0 when every check holds.
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import json



def isolate():
    """Re-run in a private network namespace (see the header)."""
    if os.environ.get("OGM_GENICAM_NETNS") == "1":
        subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
        return
    try:
        ok = subprocess.run(["unshare", "-rn", "true"],
                            stderr=subprocess.DEVNULL).returncode == 0
    except OSError:
        ok = False
    if not ok:
        print("note: no network namespace (unshare -rn refused): the "
              "cameras are on the host's loopback")
        return
    env = dict(os.environ, OGM_GENICAM_NETNS="1")
    sys.stdout.flush()
    os.execvpe("unshare", ["unshare", "-rn", sys.executable,
                           os.path.abspath(__file__), *sys.argv[1:]], env)


isolate()
OGM, SIM = sys.argv[1], sys.argv[2]
WANT = sys.argv[3:] or ["list", "camera", "snap", "trigger", "software",
                        "format", "lost", "faults", "hwtrigger", "check",
                        "demo"]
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


def ogm_sim(*extra):
    """ogm-sim serving its camera over GigE Vision (and its own link and
    endpoint, in sim_sockets afterwards)."""
    d = tempfile.mkdtemp(dir=TMP)
    global sim_sockets
    sim_sockets = ["--controller", "sim:" + d + "/l", "--sim", d + "/s"]
    # 256x128 superpixels (512x256 device pixels): an off-centre ROI is
    # cut from a whole rendered view, which under ASan on a loaded machine
    # took longer than the frame timeout at the default 512x512
    p = subprocess.Popen([SIM, "serve", "--link", d + "/l", "--socket",
                          d + "/s", "-W", "256", "-H", "128", "--gige",
                          "127.0.0.1", *extra],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if not wait_camera(p):
        stop(p)
        raise SystemExit("ogm-sim --gige did not come up")
    return p


def controller():
    """A second ogm-sim as the rig's controller (the camera is another
    one's): its link and endpoint sockets, and the process."""
    d = tempfile.mkdtemp(dir=TMP)
    p = subprocess.Popen([SIM, "serve", "--link", d + "/l", "--socket",
                          d + "/s"], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    for _ in range(200):
        if os.path.exists(d + "/l") and os.path.exists(d + "/s"):
            break
        time.sleep(0.05)
    return p, ["--controller", "sim:" + d + "/l", "--sim", d + "/s"]


def plan(name, uri, extra=""):
    path = os.path.join(TMP, name + ".yaml")
    with open(path, "w") as f:
        f.write("sample: silk-red\ncamera:\n  uri: %s\n  roi: [16, 16]\n"
                "%sdirections: {theta: {from: 10, to: 60, step: 10}, "
                "phi: {from: 0, to: 90, step: 90}}\n"
                "exposures: [1/400, 1/50]\npasses: [dark, white]\n"
                % (uri, extra))
    return path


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
            check(exr_attr_float(out, "ogm:exposure") is not None and
                  abs(exr_attr_float(out, "ogm:exposure") -
                      eval(e.replace("/", "./"))) < 1e-6,
                  "snap %s: exposure read back in the header" % e)
            means.append(out)
        # the ROI's place on the sensor, as OpenImageIO reads it (one
        # iinfo for both: it takes 2 s to start here)
        info = subprocess.run(["iinfo", "-v", *means], text=True,
                              stdout=subprocess.PIPE).stdout
        origins = [l for l in info.splitlines() if "data origin" in l]
        check(len(origins) == 2 and all("x=100, y=50" in l
                                        for l in origins),
              "snap: the data window at the ROI's 100,50 (%s)" % origins)
        check(arv_get("OffsetX") == "200" and arv_get("Width") == "128",
              "ROI 100,50,64,32 (Bayer superpixels) is OffsetX 200, "
              "Width 128 on the device")
        check(arv_get("ExposureAuto") == "Off" and
              arv_get("GainAuto") == "Off", "auto exposure and gain off")
        out = os.path.join(TMP, "snap1_1000.exr")
        rc, _, err = run("snap", "genicam:127.0.0.1", "--exposure", "0.01",
                         "-o", out)
        check(rc == 1 and "exists" in err, "snap never replaces a file")
        rc, so, se = run("snap", "genicam:127.0.0.1", "--exposure", "0.01",
                         "--gain", "2", "-o", os.path.join(TMP, "g2.exr"))
        g = arv_get("Gain")
        check(rc == 0 and g is not None and abs(float(g) - 6.02) < 0.05,
              "gain 2x is Gain 6.02 dB on the device (%s, %s)" %
              (g, se.strip().splitlines()[-1:]))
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


def t_lost():
    """The camera (its whole ogm-sim) killed mid-capture: a safe stop
    naming the camera; with the camera back, --resume completes."""
    ctl, link = controller()
    cam = ogm_sim()
    out = os.path.join(TMP, "lost")
    try:
        # a progress line per direction (the default is one a minute)
        p = subprocess.Popen([OGM, "capture", *link, "-y", "--no-progress",
                              "--progress-every", "0.001",
                              "-o", out, plan("lost", "genicam:127.0.0.1")],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
        err = []
        for line in p.stderr:
            err.append(line)
            if " 3/12 " in line and cam.poll() is None:
                cam.kill()  # the camera is gone, as if unplugged
                cam.wait()
        p.wait(120)
        msg = "".join(err)
        check(p.returncode == 1 and "OGM_ERR_DISCONNECTED" in msg and
              "shutter closed" in msg and "--resume" in msg,
              "camera lost mid-capture: a safe stop, resumable (%s)" %
              (err[-1:] and err[-1].strip()))
        cam = ogm_sim()
        rc, so, se = run("capture", *link, "-y", "--no-progress",
                         "--resume", out, timeout=120)
        done = [l for l in so.splitlines() if "already done" in l]
        check(rc == 0 and done and "already done before: 0)" not in done[0],
              "--resume with the camera back completes the rest (%s)" %
              (done or se.strip().splitlines()[-1:]))
        rc, _, se = run("verify", out)
        check(rc == 0, "the resumed dataset verifies (%s)" % se.strip())
    finally:
        stop(cam)
        stop(ctl)


def t_hwtrigger():
    """?line=Line0 armed by a capture (pulse, then level): what ogm set,
    read back by arv-tool; the camera's ogm-sim does not see the
    controller's trigger output, so no frame comes: a frame timeout."""
    ctl, link = controller()
    cam = ogm_sim()
    try:
        # one mode: each run waits out the capture's retakes (~15 s)
        for trig, act, mode in (("pulse", "RisingEdge", "Timed"),):
            t0 = time.time()
            rc, _, se = run("capture", *link, "-y", "--no-progress", "-o",
                            os.path.join(TMP, "hw-" + trig),
                            plan("hw-" + trig, "genicam:127.0.0.1?line=Line0",
                                 "  trigger: %s\n" % trig), timeout=180)
            check(rc == 1 and "never came: retaking" in se and
                  "shutter closed" in se,
                  "trigger %s: no frame on an unwired line is a frame "
                  "timeout (%.0f s: %s)" % (trig, time.time() - t0,
                                           se.strip().splitlines()[-1:]))
            got = [arv_get(f) for f in ("TriggerSelector", "TriggerMode",
                                        "TriggerSource",
                                        "TriggerActivation",
                                        "ExposureMode")]
            check(got == ["FrameStart", "On", "Line0", act, mode],
                  "trigger %s: FrameStart/On/Line0/%s/%s on the device "
                  "(%s)" % (trig, act, mode, got))
    finally:
        stop(cam)
        stop(ctl)


def t_check():
    """capture --check opens the controller and the camera."""
    ctl, link = controller()
    cam = ogm_sim()
    try:
        out = os.path.join(TMP, "chk")
        rc, so, se = run("capture", "--check", *link, "-o", out,
                         plan("chk", "genicam:OGMSIM01"))
        check(rc == 0 and "controller ok" in so and
              "camera genicam:OGMSIM01" in so and "ROI 16x16 of 256x128"
              in so and not os.path.exists(out),
              "capture --check: the camera checked, nothing written")
        long = plan("chk-long", "genicam:127.0.0.1").replace(".yaml", "")
        with open(long + ".yaml") as f:
            text = f.read().replace("[1/400, 1/50]", "[1/400, 100]")
        with open(long + ".yaml", "w") as f:
            f.write(text)
        rc, _, se = run("capture", "--check", *link, "-o", out,
                        long + ".yaml")
        check(rc == 1 and "exposure 100000000 us outside" in se,
              "capture --check: an exposure beyond the camera's range")
        rc, _, se = run("capture", "--check", *link, "-o", out,
                        plan("chk-none", "genicam:NOSUCH"))
        check(rc == 1 and "OGM_ERR_NODEV" in se,
              "capture --check: a missing camera is an error")
        rc, so, _ = run("capture", "--check", "--offline", "-o", out,
                        plan("chk-off", "genicam:NOSUCH"))
        check(rc == 0 and "camera" not in so,
              "capture --check --offline: the files only")
    finally:
        stop(cam)
        stop(ctl)


def white_means(outs):
    """Mean of each white HDR image of some captures: {out: {file: mean}}
    (one OpenImageIO run for all: it takes 2 s to start here)."""
    import re
    paths = {out: sorted(os.path.join(root, f) for root, _, files in
                         os.walk(os.path.join(out, "hdr"))
                         for f in files if f.endswith(".exr"))
             for out in outs}
    every = [q for out in outs for q in paths[out]]
    text = subprocess.run(["iinfo", "--stats", *every], capture_output=True,
                          text=True).stdout if every else ""
    blocks = {}
    for block in re.split(r"^(?=\S.* : )", text, flags=re.M)[1:]:
        blocks[block.split(" : ", 1)[0]] = block
    means = {}
    for out in outs:
        means[out] = {}
        for q in paths[out]:
            m = re.search(r"Stats Avg: ([-0-9.e]+) ([-0-9.e]+) ([-0-9.e]+)",
                          blocks.get(q, ""))
            if m:
                means[out][os.path.relpath(q, os.path.join(out, "hdr"))] = \
                    sum(float(x) for x in m.groups()) / 3
    return means


def t_faults():
    """Frames that are not the trigger's, from ogm-sim's camera by the fault
    script, each for frames of the first white directions; every capture
    completes and its HDR images match a capture without faults:
    - "camera late 1.5s 2": frames later than the wait for them are
      discarded, never taken for the next exposure. Aravis' fake camera
      serves one trigger at a time (a trigger sent while it fills a frame
      waits), so the late frame always comes before the retake's: this
      passed before the quiet wait too; it shows the wait leaves every
      image right.
    - "camera repeat": a frame repeating the previous one (its pixels and
      camera time stamp) under a new frame id, as a frame of an earlier
      trigger handed over after the arm: discarded as exposed before its
      trigger, then retaken. Before that rule it was taken, and that
      direction's HDR image was off (this check failed).
    - "camera pixfmt": a frame whose GVSP leader names Mono8 while
      BayerRG16 is set: refused, naming both formats, and retaken."""
    runs = (("clean", None, None),
            ("late", "on cmd move 2 camera late 1.5s 2\n", None),
            ("repeat", "on cmd move 2 camera repeat 1\n",
             "was exposed"),
            ("pixfmt", "on cmd move 2 camera pixfmt 1\n",
             "frame in pixel format Mono8 (0x01080001), not the BayerRG16 "
             "set: retaking"))
    outs = {}
    for name, faults, want in runs:
        extra = []
        if faults:
            fp = os.path.join(TMP, name + ".faults")
            with open(fp, "w") as f:
                f.write(faults)
            extra = ["--faults", fp]
        sim = ogm_sim(*extra)
        out = os.path.join(TMP, "faults-" + name)
        try:
            rc, so, se = run("capture", *sim_sockets, "-y", "--no-progress",
                             "-o", out, plan("faults-" + name,
                                             "genicam:127.0.0.1"),
                             timeout=300)
        finally:
            stop(sim)
        check(rc == 0, "capture %s completes (rc %d: %s)" %
              (name, rc, se.strip().splitlines()[-1:]))
        if want:
            check(want in se, "capture %s: the frame is refused (%s)" %
                  (name, [l for l in se.splitlines() if "warning" in l
                          and "profile" not in l]))
        outs[name] = out
    means = white_means(list(outs.values()))
    clean = means[outs["clean"]]
    for name, _, _ in runs[1:]:
        got = means[outs[name]]
        bad = [(k, clean[k], got.get(k)) for k in clean
               if not got.get(k) or abs(got[k] - clean[k]) > 0.03 * clean[k]]
        check(clean and len(got) == len(clean) and not bad,
              "capture %s: its HDR images match the clean capture's within "
              "3 %% (%d images; differing: %s)" % (name, len(clean),
                                                   bad[:3]))


def t_demo():
    # 96 directions x 3 exposures (the default plan's 648 x 6 took 72 s
    # natively, 142 s under ASan); --plan is the option a user has too
    small = os.path.join(TMP, "demo.yaml")
    with open(small, "w") as f:
        f.write("directions: {theta: {from: 0, to: 75, step: 15}, "
                "phi: {from: 0, to: 315, step: 45}}\n"
                "exposures: [1/400, 1/50, 1/8]\n")
    out = os.path.join(TMP, "demo")
    rc, so, se = run("demo", "--camera", "genicam", "--roi", "16", "--plan",
                     small, "-o", out, timeout=600)
    check(rc == 0 and os.path.isdir(os.path.join(out, "separated")) and
          "capture: 96 directions" in so,
          "ogm demo --camera genicam runs through Aravis (rc %d: %s)" %
          (rc, [l for l in se.splitlines() if "error" in l or
                "cannot" in l][-3:] or se.strip().splitlines()[-1:]))


try:
    for name in WANT:
        globals()["t_" + name]()
finally:
    shutil.rmtree(TMP, ignore_errors=True)
print("%d failure(s)" % len(FAILS))
sys.exit(1 if FAILS else 0)
