#!/usr/bin/env python3
# capture_metadata.py - metadata is exact under every link fault ogm-sim injects
#
# The rule: the positions, exposures, pass and polarizer angles and times
# that `ogm capture` records for a frame are those the controller reported
# for that frame. Each scenario runs a small capture against a fresh
# `ogm-sim serve --trigger-log` under one link fault (loss, corruption,
# duplication, controller reset, host silence, link drop) at a low and a
# high rate, resumes it (`--resume`, same simulator) while it stops with a
# resumable error, and then checks every manifest entry twice: against
# the plan (the rig's default degree -> step conversion, host/rig/rig.c)
# and against the simulator's own log of every camera trigger (the plant's
# true positions, the pin's length, polarizer, sample, analyzer, shutter).
# A stale status answer taken for a move's end (fixed in host/link/ctrl.c
# query()) shows as position_steps of the previous direction.
#
#   capture_metadata.py OGM_SIM OGM [--only SUBSTRING] [--keep DIR] [-j N]
#
# Exit 0 when every entry of every scenario matches, 1 with one line per
# mismatch naming scenario, entry and field.
import argparse
import concurrent.futures
import csv
import json
import math
import os
import random
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time

import ogmtest

# The rig's defaults (host/rig/rig.c): steps per turn per axis, camera arm.
STEPS_PER_REV = [16000, 16000, 16000, 16000, 3200]
CAMERA_THETA_DEG = 15.0

# A handful of directions, both exposures, every pass that moves the
# polarizer or the analyzer, a stage angle and an analyzer angle that are
# not 0 so that every axis and the polarizer's rounding are exercised.
DIRECTIONS = [(10, 0), (25, 90), (40, 200), (20, 300)]
EXPOSURES_US = [2500, 20000]
STAGE_DEG = 30.0
POLARIZER = {"crossed_deg": 90.0, "parallel_deg": 0.0, "analyzer_deg": 10.0}
SAMPLE, WHITE = "silk-red", "white"
PASSES = ["sample", "crossed", "white_crossed", "white"]
TRIGGERS = 2 + len(PASSES) * len(DIRECTIONS) * len(EXPOSURES_US)

SEEDS = [1, 2, 3]
MAX_RUNS = 6  # the first run and up to five resumes


def lround(x):
    """C lround(): half away from zero, as rig_deg_to_steps()."""
    return int(math.floor(abs(x) + 0.5)) * (1 if x >= 0 else -1)


def deg_to_steps(axis, deg):
    return lround(deg * STEPS_PER_REV[axis] / 360.0)


def pass_polarizer(name):
    """(light polarizer deg, analyzer in) of a pass, as capture sets them:
    the analyzer angle plus crossed_deg for the crossed passes, plus
    parallel_deg for the others; the analyzer is in for the polarized
    passes."""
    crossed = name in ("crossed", "white_crossed")
    light = POLARIZER["analyzer_deg"] + (
        POLARIZER["crossed_deg"] if crossed else POLARIZER["parallel_deg"]
    )
    return light, name not in ("sample", "white")


def expected_steps(name, theta, phi):
    light, _ = pass_polarizer(name)
    return [
        deg_to_steps(0, CAMERA_THETA_DEG),
        deg_to_steps(1, STAGE_DEG),
        deg_to_steps(2, theta),
        deg_to_steps(3, phi),
        lround(light * 1000 * STEPS_PER_REV[4] / 360000.0),
    ]


def plan_text(trigger):
    dirs = ", ".join("[%g, %g]" % d for d in DIRECTIONS)
    exps = ", ".join("%g" % (e / 1e6) for e in EXPOSURES_US)
    pol = ", ".join("%s: %g" % kv for kv in POLARIZER.items())
    return (
        "sample: %s\nwhite: %s\ncamera: {roi: [8, 8], trigger: %s}\n"
        "directions: [%s]\nexposures: [%s]\npasses: [dark, sample, crossed]\n"
        "stage_deg: %g\npolarizer: {%s}\n"
        % (SAMPLE, WHITE, trigger, dirs, exps, STAGE_DEG, pol)
    )


# ---- scenarios ------------------------------------------------------------


def on_triggers(rng, count, actions):
    """count faults at distinct triggers of the capture, each some time
    after the trigger command arrived (before, during or after its
    exposure: the trigger fires when the axes have settled), each one of
    actions."""
    ns = sorted(rng.sample(range(3, TRIGGERS - 2), count))
    return [
        "on cmd trigger %d +%dms %s"
        % (n, rng.choice([0, 1, 5, 150, 210]), rng.choice(actions))
        for n in ns
    ]


def scenarios():
    """(name, seed, trigger mode, fault lines) for each fault, rate, seed."""
    silent = ["host silent for %s" % t for t in ("1500ms", "3s", "8s")]
    drop = ["link drop for %s" % t for t in ("300ms", "2s", "7s")]
    kinds = [
        # per byte, each way
        ("loss", lambda r, p: ["link loss %g both" % p], (0.003, 0.01)),
        ("corrupt", lambda r, p: ["link corrupt %g both" % p], (0.003, 0.01)),
        ("dup", lambda r, p: ["link dup %g both" % p], (0.003, 0.01)),
        # events per capture
        ("reset", lambda r, n: on_triggers(r, n, ["reset"]), (1, 3)),
        # shorter than the 5 s dead-man (commands time out and are
        # retransmitted) and longer (the controller shuts down)
        ("silent", lambda r, n: on_triggers(r, n, silent), (1, 3)),
        ("drop", lambda r, n: on_triggers(r, n, drop), (1, 3)),
    ]
    out = []
    for kind, make, rates in kinds:
        for rate in rates:
            for seed in SEEDS:
                rng = random.Random("%s/%s/%d" % (kind, rate, seed))
                trigger = "pulse" if seed % 2 == 0 else "level"
                name = "%s-%g-s%d" % (kind, rate, seed)
                out.append((name, seed, trigger, make(rng, rate)))
    return out


# ---- running ----------------------------------------------------------------


def advance_rig_time(ep, us):
    """Run the simulator's clock on by us with nobody on the link, as an
    operator who waits before resuming: virtual time stands still between
    two runs of ogm, so a link drop would otherwise never end. Endpoint
    messages (docs/hil.md): u32 type, u32 len, payload; WAIT 0x10 {u64
    until_us} is answered by NOW 0x11 {u64 now_us, ...}, early when
    something happened, so it is asked again until the time is reached."""
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.settimeout(20)
    s.connect(ep)

    def recv(n):
        b = b""
        while len(b) < n:
            k = s.recv(n - len(b))
            if not k:
                raise RuntimeError("ogm-sim closed the endpoint")
            b += k
        return b

    def wait(until):
        s.sendall(struct.pack("<IIQ", 0x10, 8, until))
        while True:
            typ, n = struct.unpack("<II", recv(8))
            body = recv(n)
            if typ == 0x11:  # FRAMEs of an exposure in flight are skipped
                return struct.unpack_from("<Q", body)[0]

    now = wait(0)
    end = now + us
    while now < end:
        now = wait(end)
    s.close()


def run_capture(ogm, d, link, ep, faults):
    """The capture, resumed while it stops with a resumable error (exit
    status 1: the rig stopped it; anything else, a crash or a sanitizer
    report is a failure). Returns (exit status, runs, log text)."""
    ds = os.path.join(d, "ds")
    common = [ogm, "capture", "--controller", "sim:" + link, "--sim", ep,
              "-y", "--no-progress"]
    args = common + ["-o", ds]
    for f in faults:
        args += ["--sim-fault", f]
    args.append(os.path.join(d, "plan.yaml"))
    first = args
    text = ""
    for run in range(1, MAX_RUNS + 1):
        try:
            r = subprocess.run(args, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, timeout=120)
            rc, out = r.returncode, r.stdout
        except subprocess.TimeoutExpired as e:
            out = e.stdout or b""
            if isinstance(out, bytes):
                out = out.decode(errors="replace")
            rc = "timeout (120 s)"
        text += "=== run %d: exit %s\n%s" % (run, rc, out)
        if rc != 1 or "Sanitizer" in out or run == MAX_RUNS:
            return rc, run, text
        advance_rig_time(ep, 10000000)
        # the faults are loaded once the dataset exists
        has = os.path.exists(os.path.join(ds, "journal"))
        args = common + ["--resume", ds] if has else first
    return rc, MAX_RUNS, text


def read_triggers(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    ints = [k for k in rows[0] if k != "sample"] if rows else []
    for r in rows:
        for k in ints:
            r[k] = int(r[k])
        r["pos"] = [r["pos%d" % a] for a in range(5)]
    return rows


# ---- checking ------------------------------------------------------------------


def check_entry(e, triggers, errs):
    """Every field of one manifest entry against the plan and against the
    triggers inside its time interval."""
    where = "%s t%g p%g" % (e.get("pass"), e.get("theta_deg"), e.get("phi_deg"))

    def bad(field, text):
        errs.append("entry %s: %s: %s" % (where, field, text))

    name = e["pass"]
    want_pos = expected_steps(name, e["theta_deg"], e["phi_deg"])
    got_pos = e.get("position_steps")
    if got_pos != want_pos:
        bad("position_steps", "recorded %s, plan %s" % (got_pos, want_pos))
    got_exp = [lround(x * 1e6) for x in e.get("exposures_s", [])]
    if got_exp != EXPOSURES_US:
        bad("exposures_s", "recorded %s us, plan %s us" % (got_exp, EXPOSURES_US))
    light, ana_in = pass_polarizer(name)
    pol = e.get("polarizer", {})
    # the angle the controller reported (its position in steps), which is
    # the plan's within half a step of the polarizer axis
    step_deg = 360.0 / STEPS_PER_REV[4]
    got_light = pol.get("light_deg")
    if got_light is None or not got_pos or \
            abs(got_light - got_pos[4] * step_deg) > 1e-9:
        bad("polarizer.light_deg", "recorded %s, the controller reported %s"
            % (got_light, got_pos[4] * step_deg if got_pos else None))
    elif abs(got_light - light) > step_deg / 2 + 1e-9:
        bad("polarizer.light_deg", "recorded %s, plan %g" % (got_light, light))
    if pol.get("analyzer") != ("in" if ana_in else "out"):
        bad("polarizer.analyzer", "recorded %s, plan %s"
            % (pol.get("analyzer"), "in" if ana_in else "out"))
    if abs(pol.get("analyzer_deg", math.nan) - POLARIZER["analyzer_deg"]) > 1e-9:
        bad("polarizer.analyzer_deg", "recorded %s, plan %g"
            % (pol.get("analyzer_deg"), POLARIZER["analyzer_deg"]))

    if len(e.get("rig_time_us", [])) != 2:
        bad("rig_time_us", "recorded %s, want [start, end]" % e.get("rig_time_us"))
        return
    t0, t1 = e["rig_time_us"]
    mine = [t for t in triggers if t0 <= t["t_on_us"] and t["t_off_us"] <= t1]
    if len(mine) != len(got_exp):
        bad("triggers", "%d exposures recorded, %d triggers in rig time "
            "[%d, %d] (lengths %s us)" % (len(got_exp), len(mine), t0, t1,
                                         [t["length_us"] for t in mine]))
    lengths = sorted(t["length_us"] for t in mine)
    if lengths != sorted(got_exp):
        bad("exposures_s", "recorded %s us, trigger lengths %s us"
            % (got_exp, [t["length_us"] for t in mine]))
    sample = WHITE if name.startswith("white") else SAMPLE
    half_step = 360000.0 / STEPS_PER_REV[4] / 2  # mdeg
    for t in mine:
        at = "trigger at %d us" % t["t_on_us"]
        if t["pos"] != got_pos:
            bad("position_steps", "recorded %s, plant at the %s %s"
                % (got_pos, at, t["pos"]))
        if not t["seq"]:
            bad("exposures_s", "the camera took no exposure on the %s" % at)
        elif t["exposure_us"] != t["length_us"]:
            bad("exposures_s", "the %s lasted %d us, the camera exposed %d us"
                % (at, t["length_us"], t["exposure_us"]))
        d = (t["polarizer_mdeg"] - (got_light or 0) * 1000) % 360000
        if min(d, 360000 - d) > half_step:
            bad("polarizer.light_deg", "recorded %s, plant at the %s %g"
                % (got_light, at, t["polarizer_mdeg"] / 1000))
        if t["sample"] != sample:
            bad("pass", "'%s' needs the %s on the stage, the %s saw '%s'"
                % (name, sample, at, t["sample"]))
        if t["analyzer_in"] != int(ana_in):
            bad("polarizer.analyzer", "recorded %s, the %s saw it %s"
                % (pol.get("analyzer"), at, "in" if t["analyzer_in"] else "out"))
        elif ana_in and t["analyzer_mdeg"] != lround(POLARIZER["analyzer_deg"] * 1000):
            bad("polarizer.analyzer_deg", "recorded %s, the %s saw %g"
                % (pol.get("analyzer_deg"), at, t["analyzer_mdeg"] / 1000))
        if t["shutter_ppm"] != 1000000:
            bad("pass", "the shutter was %.1f %% open at the %s"
                % (t["shutter_ppm"] / 1e4, at))


def check_dataset(d, errs):
    with open(os.path.join(d, "ds", "manifest.json")) as f:
        entries = json.load(f)["captures"]
    triggers = read_triggers(os.path.join(d, "triggers.csv"))
    want = {(p, float(t), float(ph)) for p in PASSES for t, ph in DIRECTIONS}
    have = {(e["pass"], e["theta_deg"], e["phi_deg"]) for e in entries}
    for k in sorted(want - have):
        errs.append("entry %s t%g p%g: missing from the manifest" % k)
    for k in sorted(have - want):
        errs.append("entry %s t%g p%g: not in the plan" % k)
    if len(entries) != len(have):
        errs.append("manifest: %d entries for %d directions"
                    % (len(entries), len(have)))
    for e in entries:
        check_entry(e, triggers, errs)
    # the intervals of different entries must not share a trigger
    spans = sorted(tuple(e["rig_time_us"]) for e in entries)
    for a, b in zip(spans, spans[1:]):
        if b[0] < a[1]:
            errs.append("manifest: rig_time_us %s and %s overlap" % (list(a), list(b)))
    return len(entries), len(triggers)


def run_scenario(sim, ogm, top, sc):
    name, seed, trigger, faults = sc
    d = os.path.join(top, name)
    os.makedirs(d)
    with open(os.path.join(d, "plan.yaml"), "w") as f:
        f.write(plan_text(trigger))
    t = time.monotonic()
    errs = []
    p, link, ep = ogmtest.start_sim(sim, d, [
        "--seed", str(seed), "-W", "64", "-H", "64",
        "--trigger-log", os.path.join(d, "triggers.csv")])
    try:
        rc, runs, text = run_capture(ogm, d, link, ep, faults)
    finally:
        src = ogmtest.stop_sim(p)
    with open(os.path.join(d, "capture.log"), "w") as f:
        f.write(text)
    n = ntrig = 0
    if src != 0:
        errs.append("ogm-sim exited %s (see sim.log)" % src)
    if rc != 0:
        errs.append("capture did not complete in %d runs: exit %s (see "
                    "capture.log)" % (runs, rc))
    else:
        n, ntrig = check_dataset(d, errs)
    info = "%-16s %-5s runs %d, %2d entries, %3d triggers, %.1f s  [%s]" % (
        name, trigger, runs, n, ntrig, time.monotonic() - t, "; ".join(faults))
    return name, d, errs, info


def main():
    ap = argparse.ArgumentParser(
        description="ogm capture's metadata under every link fault of ogm-sim")
    ap.add_argument("sim")
    ap.add_argument("ogm")
    ap.add_argument("--only", help="scenarios whose name contains this")
    ap.add_argument("--keep", help="work directory to keep (default: a "
                    "temporary one, kept only on failure)")
    ap.add_argument("-j", type=int, default=2, help="scenarios at once")
    a = ap.parse_args()
    scs = [s for s in scenarios() if not a.only or a.only in s[0]]
    top = a.keep or tempfile.mkdtemp(prefix="ogm-capmeta-")
    if a.keep:
        shutil.rmtree(top, ignore_errors=True)
        os.makedirs(top)
    t0 = time.monotonic()
    failed = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.j) as ex:
        futs = [ex.submit(run_scenario, a.sim, a.ogm, top, s) for s in scs]
        for fu in futs:
            name, d, errs, info = fu.result()
            print(("FAIL " if errs else "ok   ") + info, flush=True)
            for e in errs:
                print("  %s: %s" % (name, e))
            if errs:
                failed.append(name)
    print("%d scenarios, %d failed, %.1f s" % (len(scs), len(failed),
                                                time.monotonic() - t0))
    if failed:
        print("work directory kept: %s" % top)
        return 1
    if not a.keep:
        shutil.rmtree(top)
    return 0


if __name__ == "__main__":
    sys.exit(main())
