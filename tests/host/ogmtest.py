"""ogmtest.py - what the Python tests of `ogm` share.

A test collects its failures (fail()) instead of stopping at the first, so
one run shows every broken case; works in a scratch directory that is
removed when everything passed and kept for a look otherwise; and runs
ogm-sim as a server on two sockets in that directory. main() wraps a test's
own main: it prints the count and gives the exit status ctest reads.

    import ogmtest
    from ogmtest import fail, run

    def main():
        with ogmtest.scratch("ogm-x-") as d:
            rc, out, err = run([...])
            if rc:
                fail("...")

    if __name__ == "__main__":
        ogmtest.main(main)
"""

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

failures = []


def fail(text):
    failures.append(text)
    print("FAIL: " + text)


def run(args, timeout=300, env=None):
    """Run a command: (exit status, stdout, stderr)."""
    r = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, timeout=timeout, env=env)
    return r.returncode, r.stdout, r.stderr


def run_merged(args, timeout=300, env=None):
    """Run a command with stderr into stdout: (exit status, output)."""
    r = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True, timeout=timeout, env=env)
    return r.returncode, r.stdout


@contextlib.contextmanager
def scratch(prefix):
    """A temporary directory, removed on success, kept (and named) on failure
    or on an exception."""
    d = tempfile.mkdtemp(prefix=prefix)
    ok = False
    try:
        yield d
        ok = not failures
    finally:
        if ok:
            shutil.rmtree(d)
        else:
            print("kept for a look: " + d)


def start_sim(sim, d, extra=()):
    """`ogm-sim serve` with its link and sim-endpoint sockets in d (log in
    d/sim.log): (process, link path, endpoint path) once both exist."""
    link, ep = os.path.join(d, "link"), os.path.join(d, "ep")
    with open(os.path.join(d, "sim.log"), "w") as log:
        p = subprocess.Popen([sim, "serve", "--link", link, "--socket", ep] +
                             list(extra), stdout=log, stderr=subprocess.STDOUT)
    for _ in range(250):
        if os.path.exists(link) and os.path.exists(ep):
            return p, link, ep
        if p.poll() is not None:
            break
        time.sleep(0.02)
    p.kill()
    p.wait()
    raise RuntimeError("ogm-sim did not start (see %s/sim.log)" % d)


def stop_sim(p):
    """SIGTERM, as a user stops it; its exit status (None if it had to be
    killed)."""
    p.send_signal(signal.SIGTERM)
    try:
        return p.wait(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
        return None


def small_demo(ogm, d, extra=()):
    """`ogm demo` of three directions x three exposures on a 16-pixel ROI
    into d/demo (extra: more demo options): its dataset's path, or None
    after fail()."""
    plan = os.path.join(d, "plan.yaml")
    with open(plan, "w") as f:
        f.write("directions: [[15, 180], [30, 90], [45, 0]]\n"
                "exposures: [1/400, 1/50, 1/8]\n")
    demo = os.path.join(d, "demo")
    rc, o, e = run([ogm, "demo", "--plan", plan, "--roi", "16"] +
                   list(extra) + ["-o", demo])
    if rc:
        fail("demo: exit %d\n%s%s" % (rc, o, e))
        return None
    return os.path.join(demo, "dataset")


def main(body):
    """Run the test's body, print the failure count, exit 1 on any."""
    body()
    print("%d failures" % len(failures))
    sys.exit(1 if failures else 0)
