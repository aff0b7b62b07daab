#!/usr/bin/env python3
# uvc_usbip.py - ogm-sim's UVC camera (hil/uvcdev.c) over its USB/IP wire
# (hil/usbip.c), driven by a USB/IP client written here
#
# Our-code-only test: both ends are ours (this client follows the kernel's
# Documentation/usb/usbip_protocol.rst and the UVC 1.10 layouts). The peer
# test of the same device is the VM tier (tests/vm/uvc.sh), where the
# kernel's vhci_hcd and uvcvideo drive it. This one runs on any build
# machine: devlist/import, the descriptors uvcvideo depends on, the
# controls (auto exposure refuses an exposure with "wrong state"), probe
# and commit, bulk frames (exact size, FID toggling, EOF), the exposure
# latency in frames against the truth file, linearity of the frame mean
# in exposure, CMD_UNLINK, and the ignore-exposure fault.
#
#   uvc_usbip.py OGM_SIM OGM
#
# `ogm shutter open` (over the sim's link) lights the scene, as a capture
# would; nothing else of ogm is used.
import os
import socket
import struct
import subprocess
import sys
import tempfile
import time

SIM, OGM = sys.argv[1], sys.argv[2]
TMP = tempfile.mkdtemp(prefix="ogm-uvc-")
fails = 0


def check(ok, what):
    global fails
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        fails += 1


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def wait_port(port):
    """Until ogm-sim listens on port (10 s at most)."""
    for _ in range(200):
        try:
            socket.create_connection(("127.0.0.1", port), 0.2).close()
            return
        except OSError:
            time.sleep(0.05)


def start_sim(*extra):
    port = free_port()
    truth = os.path.join(TMP, "truth%d.csv" % port)
    p = subprocess.Popen([SIM, "serve", "--link", TMP + "/l%d" % port,
                          "--socket", TMP + "/s%d" % port, "-W", "32",
                          "-H", "24", "--usbip", str(port), "--uvc-truth",
                          truth] + list(extra),
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_port(port)
    subprocess.run([OGM, "shutter", "open", "--controller",
                    "sim:" + TMP + "/l%d" % port, "--sim",
                    TMP + "/s%d" % port], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return p, port, truth


class Client:
    def __init__(self, port):
        self.s = socket.create_connection(("127.0.0.1", port), 5)
        self.s.settimeout(10)
        self.seq = 0

    def recv(self, n):
        b = b""
        while len(b) < n:
            k = self.s.recv(n - len(b))
            if not k:
                raise EOFError("server closed")
            b += k
        return b

    def devlist(self):
        self.s.sendall(struct.pack(">HHI", 0x0111, 0x8005, 0))
        ver, code, st, n = struct.unpack(">HHII", self.recv(12))
        dev = self.recv(312)
        ifs = self.recv(4 * dev[311])
        return code, st, n, dev, ifs

    def import_(self, busid=b"1-1"):
        self.s.sendall(struct.pack(">HHI", 0x0111, 0x8003, 0) +
                       busid.ljust(32, b"\0"))
        ver, code, st = struct.unpack(">HHI", self.recv(8))
        dev = self.recv(312) if st == 0 else b""
        return code, st, dev

    def submit(self, ep, din, length, setup=b"\0" * 8, data=b""):
        self.seq += 1
        h = struct.pack(">IIIII", 1, self.seq, 0x10002, 1 if din else 0,
                        ep)
        h += struct.pack(">iiiii", 0, length, 0, 0, 0) + setup
        self.s.sendall(h + data)
        return self.seq

    def ret(self):
        h = self.recv(48)
        cmd, seq, _, _, _, status, alen = struct.unpack(">IIIIIii",
                                                         h[:28])
        data = b""
        if cmd == 3 and status == 0 and alen and self.din.get(seq):
            data = self.recv(alen)
        return cmd, seq, status, data

    din = {}

    def control(self, rtype, req, value, index, length, data=b""):
        setup = struct.pack("<BBHHH", rtype, req, value, index,
                            length if rtype & 0x80 else len(data))
        din = bool(rtype & 0x80)
        seq = self.submit(0, din, length if din else len(data), setup,
                          data)
        self.din[seq] = din
        cmd, rseq, status, data = self.ret()
        assert cmd == 3 and rseq == seq, (cmd, rseq, seq)
        return status, data

    def get(self, req, entity, iface, cs, length):
        return self.control(0xa1, req, cs << 8, entity << 8 | iface,
                            length)

    def set(self, entity, iface, cs, data):
        return self.control(0x21, 0x01, cs << 8, entity << 8 | iface, 0,
                            data)


def descriptors(c):
    st, dd = c.control(0x80, 6, 0x0100, 0, 18)
    check(st == 0 and len(dd) == 18 and dd[4] == 0xef and
          dd[8:12] == bytes([0x09, 0x12, 0x48, 0x4f]),
          "device descriptor: class 0xef (IAD), 1209:4f48")
    st, cfg = c.control(0x80, 6, 0x0200, 0, 9)
    total = struct.unpack("<H", cfg[2:4])[0]
    st, cfg = c.control(0x80, 6, 0x0200, 0, total)
    check(st == 0 and len(cfg) == total, "configuration read whole (%d "
          "bytes)" % total)
    d, i = {}, 0
    while i < len(cfg):
        n, t = cfg[i], cfg[i + 1]
        sub = cfg[i + 2] if n > 2 else 0
        d.setdefault((t, sub), []).append(cfg[i:i + n])
        i += n
    check(i == total, "descriptor lengths add up to wTotalLength")
    ct = d.get((0x24, 2), [b""])[0]
    check(len(ct) == 18 and ct[15] == 0x0a,
          "camera terminal: auto-exposure mode + exposure time absolute")
    pu = [x for x in d.get((0x24, 5), []) if len(x) == 12]
    check(len(pu) == 1 and pu[0][8:10] == b"\0\x02",
          "processing unit 10+n bytes (bmVideoStandards), gain bit 9")
    fmts = d.get((0x24, 4), [])
    check([f[5:9] for f in fmts] == [b"RG16", b"Y16 ", b"YUY2"] and
          all(f[21] == 16 for f in fmts),
          "formats RG16, Y16, YUYV at 16 bits per pixel")
    frames = d.get((0x24, 5), [])
    frames = [f for f in frames if len(f) == 38]
    sizes = sorted({struct.unpack("<HH", f[5:9]) for f in frames})
    check(sizes == [(32, 24), (64, 48)], "frame sizes %s" % sizes)
    ep = d.get((5, 0x81), [b""])
    check(any(len(e) == 7 and e[3] == 2 and e[4:6] == b"\0\x02"
              for e in d.get((5, 0x81), []) + d.get((5, 2), [])) or
          b"\x07\x05\x81\x02\x00\x02\x00" in cfg,
          "bulk IN endpoint 0x81, 512-byte packets")
    st, s = c.control(0x80, 6, 0x0302, 0x0409, 255)
    check(st == 0 and s[2:].decode("utf-16-le") == "ogm-sim UVC camera",
          "product string")


def controls(c):
    st, info = c.get(0x86, 1, 0, 4, 1)
    check(st == 0 and info[0] & 3 == 3, "exposure: GET_INFO get+set")
    st, mn = c.get(0x82, 1, 0, 4, 4)
    st2, mx = c.get(0x83, 1, 0, 4, 4)
    check(struct.unpack("<I", mn)[0] == 1 and
          struct.unpack("<I", mx)[0] == 10000,
          "exposure range 1..10000 (100 us units)")
    st, ae = c.get(0x81, 1, 0, 2, 1)
    check(st == 0 and ae[0] == 8, "auto exposure on as shipped")
    st, _ = c.set(1, 0, 4, struct.pack("<I", 40))
    st2, code = c.get(0x81, 0, 0, 2, 1)
    check(st == -32 and code == b"\x02",
          "exposure under auto: stall, request error 'wrong state'")
    st, _ = c.set(1, 0, 2, b"\x01")
    st2, ae = c.get(0x81, 1, 0, 2, 1)
    check(st == 0 and ae[0] == 1, "auto exposure off (manual)")
    st, _ = c.set(1, 0, 4, struct.pack("<I", 20000))
    check(st == -32, "exposure above the maximum refused")
    st, _ = c.set(2, 0, 4, struct.pack("<H", 32))
    st2, g = c.get(0x81, 2, 0, 4, 2)
    check(st == 0 and struct.unpack("<H", g)[0] == 32, "gain 32 set")
    c.set(2, 0, 4, struct.pack("<H", 16))


def commit(c, fmt, frame):
    probe = struct.pack("<HBBI", 1, fmt, frame, 333333).ljust(34, b"\0")
    st, _ = c.set(0, 1, 1, probe)
    st2, cur = c.get(0x81, 0, 1, 1, 34)
    size, payload = struct.unpack("<II", cur[18:26])
    check(st == 0 and len(cur) == 34 and cur[2] == fmt and
          payload <= 16384, "probe format %d frame %d: %d bytes, payload "
          "%d" % (fmt, frame, size, payload))
    st, _ = c.set(0, 1, 2, cur)
    return size


def read_frame(c, size):
    """Bulk payloads until EOF: (fid, data)."""
    data, fid = b"", None
    while True:
        seq = c.submit(0x1, True, 16384)
        c.din[seq] = True
        cmd, rseq, st, p = c.ret()
        assert cmd == 3 and st == 0 and p[0] == 2, (cmd, st, p[:2])
        fid = p[1] & 1 if fid is None else fid
        assert p[1] & 1 == fid, "FID changed inside a frame"
        data += p[2:]
        if p[1] & 2:
            return fid, data


def mean16(data):
    v = struct.unpack("<%dH" % (len(data) // 2), data)
    return sum(v) / len(v)


def streaming(c, truth):
    c.set(1, 0, 4, struct.pack("<I", 10))  # 1 ms before streaming
    size = commit(c, 1, 1)
    check(size == 64 * 48 * 2, "RG16 64x48 is 6144 bytes")
    fids, means = [], []
    for _ in range(3):
        fid, data = read_frame(c, size)
        fids.append(fid)
        check(len(data) == size, "frame exactly %d bytes" % size)
        means.append(mean16(data))
    check(fids[0] != fids[1] != fids[2], "FID toggles per frame")
    c.set(1, 0, 4, struct.pack("<I", 40))  # 4 ms while streaming
    after = [mean16(read_frame(c, size)[1]) for _ in range(4)]
    # black 1024: signal ratio 4 once the change took effect
    r = [(m - 1024) / (means[-1] - 1024) for m in after]
    check(all(abs(x - 1) < 0.05 for x in r[:2]) and
          all(abs(x - 4) < 0.2 for x in r[2:]),
          "latency 2: two frames at 1 ms, then 4x the signal (%s)" %
          ", ".join("%.2f" % x for x in r))
    # stop: CLEAR_FEATURE(HALT) on 0x81, a pending request unlinked
    st, _ = c.control(0x02, 0x01, 0, 0x81, 0)
    check(st == 0, "CLEAR_FEATURE(ENDPOINT_HALT) acknowledged")
    seq = c.submit(0x1, True, 16384)
    time.sleep(0.2)
    c.seq += 1
    c.s.sendall(struct.pack(">IIIIII", 2, c.seq, 0x10002, 0, 1, seq) +
                b"\0" * 24)
    cmd, rseq, st, _ = c.ret()
    check(cmd == 4 and rseq == c.seq and st == -104,
          "CMD_UNLINK of a waiting request: RET_UNLINK -ECONNRESET, and "
          "the request is never answered")
    rows = [l.split(",") for l in open(truth).read().split()[1:]]
    exp = [int(r[4]) for r in rows]
    check(exp[:5] == [1000] * 5 and exp[5:7] == [4000] * 2 and
          rows[5][6] == "4000",
          "truth: frames 0-4 at 1000 us, 5-6 at 4000 us (%s)" % exp)


def fault():
    p, port, truth = start_sim("--uvc-fault", "ignore-exposure")
    try:
        c = Client(port)
        c.import_()
        c.set(1, 0, 2, b"\x01")
        c.set(1, 0, 4, struct.pack("<I", 50))
        st, cur = c.get(0x81, 1, 0, 4, 4)
        size = commit(c, 2, 2)
        check(size == 32 * 24 * 2, "Y16 32x24 is 1536 bytes")
        for _ in range(3):
            read_frame(c, size)
        rows = [l.split(",") for l in open(truth).read().split()[1:]]
        check(struct.unpack("<I", cur)[0] == 50 and
              all(r[4] == "10000" and r[6] == "5000" for r in rows),
              "ignore-exposure: reports 50 (5 ms), frames stay at 10 ms")
    finally:
        p.terminate()
        p.wait(10)


def main():
    p, port, truth = start_sim("--uvc-latency", "2")
    try:
        c = Client(port)
        code, st, n, dev, ifs = c.devlist()
        check(code == 5 and st == 0 and n == 1 and
              dev[256:259] == b"1-1" and
              struct.unpack(">I", dev[296:300])[0] == 3 and
              ifs == bytes([0x0e, 1, 0, 0, 0x0e, 2, 0, 0]),
              "devlist: one high-speed device 1-1, VC + VS interfaces")
        c = Client(port)
        code, st, _ = c.import_(b"9-9")
        check(code == 3 and st != 0, "import of an unknown busid refused")
        c = Client(port)
        code, st, dev = c.import_()
        check(code == 3 and st == 0 and
              struct.unpack(">HH", dev[300:304]) == (0x1209, 0x4f48),
              "import 1-1")
        descriptors(c)
        controls(c)
        streaming(c, truth)
    finally:
        p.terminate()
        p.wait(10)
    fault()
    print("uvc_usbip: %d failure(s)" % fails)
    sys.exit(1 if fails else 0)


if __name__ == "__main__":
    main()
