#!/usr/bin/env python3
"""tests/vm/gpio_bench.py - the controller's side of `ogm-sim bench` on gpio-sim lines

Peer-implementation test: ogm-sim's bench backend (hil/benchpins.c, libgpiod
v2) runs unchanged on a kernel gpio-sim chip (a driver we did not write,
built from Debian's kernel source); this script plays the controller. It
drives the controller's outputs through each line's sysfs `pull` (gpio-sim
turns a pull change on an input line into a real edge interrupt, kernel
timestamped like a pin's) and reads ogm-sim's outputs from sysfs `value`.
Writes are paced: after each one the script sleeps PACE_S, so irq_sim's
work item and the GPIO cdev's interrupt thread run before the next edge
(unpaced bursts can merge two edges into one, docs/vm.md). The expected
numbers are the plant's documented defaults (hil/plant.c
plant_params_default, docs/hil.md "Rig defaults"), and the final counts
come from ogm-sim's own summary.

  gpio_bench.py --sim OGM_SIM --sysfs DIR --chip DEV --wiring FILE --out DIR CHECK...
  CHECK: chip steps enable home shutter estop missing_edge

Run once by tests/vm/gpio.sh inside the VM (a Python start costs seconds
under TCG): each check starts its own ogm-sim bench and writes what it saw
to OUT/CHECK.log and 0 (pass) or 1 to OUT/CHECK.rc.
"""
import argparse
import contextlib
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import time

PACE_S = 0.0015      # per edge: a step period of >= 3 ms, below the pull-in rate
REVERSE_S = 0.010    # after a DIR change: slower than a reversal at 400 steps/s
SPR = 16000          # motor steps per revolution (axes 0..3)


def deg(d, spr=SPR):
    return int(round(d * spr / 360.0))  # plant.c deg(): lround


# plant_params_default: initial positions 30, 90, 40, 100, 45 degrees
INITIAL = [deg(30), deg(90), deg(40), deg(100), deg(45, 3200)]
HOME0_EDGE = deg(-2)  # camera arm: switch closed while pos <= -2 degrees
CONTROLLER_OUTPUTS = re.compile(r"^(step[0-4]|dir[0-4]|enable|shutter|trigger|led)$")


class Fail(Exception):
    pass


def expect(cond, what):
    print(("  ok   " if cond else "  FAIL ") + what)
    if not cond:
        raise Fail(what)


class Bench:
    """ogm-sim bench on the chip, and the controller's pins."""

    def __init__(self, args, faults=None, vcd=None):
        self.args = args
        self.faults = faults
        self.vcd = vcd
        self.wiring = {}  # pin -> (offset, active_low)
        with open(args.wiring) as f:
            for line in f:
                w = line.split("#")[0].split()
                if len(w) >= 2 and w[0] != "chip":
                    self.wiring[w[0]] = (int(w[1]), len(w) == 3)
        self.proc = None
        self.summary = {}
        self.fds = {}

    def path(self, pin, attr):
        return os.path.join(self.args.sysfs, "sim_gpio%d" % self.wiring[pin][0], attr)

    def fd(self, pin, attr, mode):
        """The attribute kept open: an open() per edge costs more than the
        edge under TCG."""
        key = (pin, attr)
        if key not in self.fds:
            self.fds[key] = os.open(self.path(pin, attr), mode)
        return self.fds[key]

    def set(self, pin, level, pace=PACE_S):
        assert CONTROLLER_OUTPUTS.match(pin)
        os.pwrite(self.fd(pin, "pull", os.O_WRONLY), b"pull-up" if level else b"pull-down", 0)
        if pace:
            time.sleep(pace)

    def get(self, pin):
        return int(os.pread(self.fd(pin, "value", os.O_RDONLY), 8, 0))

    def wait_value(self, pin, level, timeout_s):
        """Monotonic time at which pin's value read `level`, or None."""
        end = time.monotonic() + timeout_s
        while True:
            if self.get(pin) == level:
                return time.monotonic()
            if time.monotonic() > end:
                return None
            time.sleep(0.0002)

    def steps(self, axis, n):
        for _ in range(n):
            self.set("step%d" % axis, 1)
            self.set("step%d" % axis, 0)

    def direction(self, axis, level):
        self.set("dir%d" % axis, level, pace=REVERSE_S)

    def start(self):
        cmd = [self.args.sim, "bench", "--wiring", self.args.wiring]
        if self.faults:
            cmd += ["--faults", self.faults]
        if self.vcd:
            cmd += ["--vcd", self.vcd]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = ""
        end = time.monotonic() + 20
        while "running on" not in line:
            if not select.select([self.proc.stderr], [], [], max(0.0, end - time.monotonic()))[0]:
                raise Fail("ogm-sim bench did not start within 20 s")
            line = self.proc.stderr.readline()
            if not line:
                raise Fail("ogm-sim bench exited %s before running" % self.proc.wait())
        print("  " + line.strip())
        return time.monotonic()

    def stop(self):
        """SIGTERM right after the last edge (the bench must still count
        the edges queued before the signal); parses its per-axis summary."""
        self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=20)
        sys.stdout.write("".join("  | " + l + "\n" for l in out.splitlines()))
        if err.strip():
            sys.stdout.write("".join("  stderr: " + l + "\n" for l in err.splitlines()))
        expect(self.proc.returncode == 0, "ogm-sim bench exited 0 on SIGTERM (got %s)" % self.proc.returncode)
        rx = re.compile(r"axis (\d): pos (-?\d+), (\d+) steps, lost (-?\d+), (\d+) stalls, "
                        r"(\d+) dir-setup violations, (\d+) with drivers off")
        for l in out.splitlines():
            m = rx.match(l)
            if m:
                v = [int(x) for x in m.groups()]
                self.summary[v[0]] = dict(pos=v[1], steps=v[2], lost=v[3], stalls=v[4],
                                          setup=v[5], off=v[6])
        expect("GPIO write errors" not in out, "no GPIO write errors")

    def axis_is(self, axis, **want):
        got = self.summary.get(axis)
        expect(got is not None and all(got[k] == v for k, v in want.items()),
               "axis %d: %s (got %s)" % (axis, ", ".join("%s %d" % kv for kv in want.items()), got))

    def kill(self):
        if self.proc and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def check_chip(b):
    """gpioinfo shows the bench's claim on each wired line, as a board would."""
    b.start()
    out = subprocess.run(["gpioinfo", "-c", b.args.chip], capture_output=True, text=True, timeout=10).stdout
    print("".join("  | " + l + "\n" for l in out.splitlines()))
    for pin, (off, low) in b.wiring.items():
        m = re.search(r'line\s+%d:\s+"([^"]*)"\s+(.*)' % off, out)
        expect(m is not None and m.group(1) == pin, "line %d is named %s" % (off, pin))
        flags = m.group(2)
        expect('consumer="ogm-sim bench"' in flags, "line %d (%s) is held by ogm-sim bench" % (off, pin))
        want = "input" if CONTROLLER_OUTPUTS.match(pin) else "output"
        expect(flags.split()[0] == want, "line %d (%s) is an %s" % (off, pin, want))
        if CONTROLLER_OUTPUTS.match(pin):
            expect("edges=both" in flags, "line %d (%s) watches both edges" % (off, pin))
        expect(("active-low" in flags) == low, "line %d (%s) active-low %s" % (off, pin, low))
    b.stop()


def check_steps(b):
    """Step counting per axis in both directions, DIR set up before STEP."""
    vcd = b.vcd
    b.start()
    b.set("enable", 1)
    plan = [(0, 1, 50), (0, 0, 20), (1, 1, 30), (1, 0, 10), (3, 0, 25)]
    for axis, d, n in plan:
        b.direction(axis, d)
        b.steps(axis, n)
    b.stop()
    b.axis_is(0, pos=INITIAL[0] + 30, steps=70, lost=0, stalls=0, setup=0, off=0)
    b.axis_is(1, pos=INITIAL[1] + 20, steps=40, lost=0, stalls=0, setup=0, off=0)
    b.axis_is(3, pos=INITIAL[3] - 25, steps=25, lost=0, stalls=0, setup=0, off=0)
    # The trace ogm-sim wrote from the kernel's timestamps: one rising step0
    # edge per step, time never going back, each step period >= 2 * PACE_S.
    ids, t, back, rises, last_rise, min_period = {}, 0, 0, 0, None, None
    with open(vcd) as f:
        for line in f:
            w = line.split()
            if w[:2] == ["$var", "wire"]:
                ids[w[3]] = w[4]
            elif line.startswith("#"):
                nt = int(line[1:])
                back += nt < t
                t = nt
            elif line[:1] == "1" and ids.get(line[1:].strip()) == "step0":
                rises += 1
                if last_rise is not None and (min_period is None or t - last_rise < min_period):
                    min_period = t - last_rise
                last_rise = t
    expect(back == 0, "VCD: time never goes back")
    expect(rises == 70, "VCD: %d rising step0 edges, 70 sent" % rises)
    expect(min_period is not None and min_period >= 2 * PACE_S * 1e6,
           "VCD: shortest step0 period %s us >= %d us (kernel timestamps)" % (min_period, 2 * PACE_S * 1e6))


def check_enable(b):
    """ENABLE: steps with the drivers off are counted, not turned; a
    controller that raised ENABLE and DIR before the bench started is seen."""
    b.set("enable", 1)
    b.set("dir0", 1)
    b.start()
    b.steps(0, 5)
    b.set("enable", 0)
    b.steps(0, 10)
    b.set("enable", 1)
    b.steps(0, 5)
    b.stop()
    b.axis_is(0, pos=INITIAL[0] + 10, steps=20, lost=10, off=10, stalls=0)


def check_home(b):
    """Homing the camera arm: going negative, home0 (active-low on the wire)
    closes exactly at the step that reaches -2 degrees, opens one step back."""
    b.start()
    expect(b.get("home0") == 1, "home0 open at start (active-low: line high)")
    b.set("enable", 1)
    b.direction(0, 0)
    n_close = INITIAL[0] - HOME0_EDGE
    b.steps(0, n_close - 1)
    time.sleep(0.2)
    expect(b.get("home0") == 1, "home0 still open after %d steps" % (n_close - 1))
    b.steps(0, 1)
    expect(b.wait_value("home0", 0, 2) is not None, "home0 closed (line low) after step %d" % n_close)
    b.direction(0, 1)
    b.steps(0, 1)
    expect(b.wait_value("home0", 1, 2) is not None, "home0 open again one step back")
    b.stop()
    b.axis_is(0, pos=HOME0_EDGE + 1, steps=n_close + 1, lost=0, stalls=0, setup=0)


def check_shutter(b):
    """The sense line follows the shutter after its 20 ms travel, drops at
    once when it closes, and never rises for a pulse shorter than the travel."""
    b.start()
    expect(b.get("shutter_sense") == 0, "shutter_sense low at start")
    t0 = time.monotonic()
    b.set("shutter", 1, pace=0)
    t1 = b.wait_value("shutter_sense", 1, 2)
    expect(t1 is not None, "shutter_sense rose")
    dt = (t1 - t0) * 1e3
    expect(20.0 <= dt < 320.0, "shutter_sense after %.1f ms (open travel 20 ms)" % dt)
    t0 = time.monotonic()
    b.set("shutter", 0, pace=0)
    t1 = b.wait_value("shutter_sense", 0, 2)
    expect(t1 is not None and t1 - t0 < 0.3, "shutter_sense fell %.1f ms after closing" % (((t1 or t0) - t0) * 1e3))
    time.sleep(0.05)  # blade fully closed (15 ms)
    b.set("shutter", 1, pace=0.005)
    b.set("shutter", 0, pace=0)
    expect(b.wait_value("shutter_sense", 1, 0.2) is None, "a 5 ms shutter pulse never raises shutter_sense")
    b.stop()


def check_estop(b):
    """A scripted e-stop (--faults 'at 3s estop for 1s') drives the line."""
    t_run = b.start()
    expect(b.get("estop") == 0, "estop released at start")
    t1 = b.wait_value("estop", 1, 10)
    expect(t1 is not None, "estop pressed")
    t2 = b.wait_value("estop", 0, 5)
    expect(t2 is not None, "estop released")
    print("  estop pressed %.3f s after the bench started, held %.3f s" % (t1 - t_run, t2 - t1))
    expect(2.0 <= t1 - t_run <= 4.0, "pressed about 3 s after the start")
    expect(0.8 <= t2 - t1 <= 1.6, "held about 1 s")
    b.stop()


def check_missing_edge(b):
    """A stalled motor (--faults 'stall camera'): every step on axis 0 is
    seen and lost, the position stays, the home switch can never close;
    axis 1 turns normally."""
    b.start()
    b.set("enable", 1)
    b.direction(0, 0)
    b.steps(0, 100)
    b.direction(1, 1)
    b.steps(1, 20)
    b.stop()
    b.axis_is(0, pos=INITIAL[0], steps=100, lost=-100, off=0)
    b.axis_is(1, pos=INITIAL[1] + 20, steps=20, lost=0, stalls=0)


CHECKS = ["chip", "steps", "enable", "home", "shutter", "estop", "missing_edge"]
FAULTS = {"estop": "at 3s estop for 1s\n", "missing_edge": "stall camera\n"}


def run_check(args, check, tmp):
    fpath = None
    if check in FAULTS:
        fpath = os.path.join(tmp, check + ".faults")
        with open(fpath, "w") as f:
            f.write(FAULTS[check])
    b = Bench(args, faults=fpath, vcd=os.path.join(tmp, "bench.vcd") if check == "steps" else None)
    for pin in b.wiring:  # the controller's outputs low, as at power-up
        if CONTROLLER_OUTPUTS.match(pin):
            b.set(pin, 0, pace=0)
    t0 = time.monotonic()
    try:
        globals()["check_" + check](b)
        return 0
    except Fail:
        return 1
    except Exception as e:  # a broken check fails, the others still run
        print("  FAIL %s: %r" % (check, e))
        return 1
    finally:
        b.kill()
        for fd in b.fds.values():
            os.close(fd)
        print("  %s: %.1f s" % (check, time.monotonic() - t0))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim", required=True, help="ogm-sim binary")
    ap.add_argument("--sysfs", required=True, help="the chip's sysfs dir (with sim_gpioN/)")
    ap.add_argument("--chip", required=True, help="the chip's /dev path (for gpioinfo)")
    ap.add_argument("--wiring", required=True, help="the bench wiring file")
    ap.add_argument("--out", required=True, help="directory for CHECK.log and CHECK.rc")
    ap.add_argument("checks", nargs="+", choices=CHECKS)
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="gpio-")
    os.makedirs(args.out, exist_ok=True)
    for check in args.checks:
        with open(os.path.join(args.out, check + ".log"), "w") as log:
            with contextlib.redirect_stdout(log):
                rc = run_check(args, check, tmp)
        with open(os.path.join(args.out, check + ".rc"), "w") as f:
            f.write("%d\n" % rc)
        print("gpio_bench: %s %s" % (check, "passed" if rc == 0 else "FAILED"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
