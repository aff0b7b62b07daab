#!/usr/bin/env python3
# ptp_usbip.py - ogm-sim's PTP camera over USB (hil/ptpusb.c) on its USB/IP
# wire (hil/usbip.c), driven by the USB/IP client of uvc_usbip.py
#
# Our-code-only test: both ends are ours (the client speaks the
# still-image class's containers as libgphoto2's ptp2 camlib writes them).
# The peer test of the same device is the VM tier (tests/vm/ptp.sh), where
# the kernel's vhci_hcd and libgphoto2 over libusb drive it. This one runs
# on any build machine, also under ASan: devlist/import, the descriptors
# (interface 6/1/1, bulk IN/OUT and interrupt IN), a session, a property
# set through a data-out phase split over two transfers, a software
# release whose ObjectAdded event arrives on the interrupt endpoint while a
# bulk request waits, the DNG downloaded (read in 512-byte requests; a
# container that filled its last one would have to be followed by a
# zero-length packet, checked whenever that happens), the class requests Get Device
# Status, Cancel and Device Reset, and CMD_UNLINK of the waiting interrupt
# request.
#
#   ptp_usbip.py OGM_SIM OGM
import os
import struct
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import uvc_usbip  # noqa: E402  (its client and helpers)
from uvc_usbip import Client, check, free_port, wait_port  # noqa: E402

SIM = sys.argv[1]


stash = {}  # answers that came before the one waited for


def answer(c, seq):
    """The answer to request seq (cmd, status, data), keeping others: the
    interrupt endpoint's may come between a bulk request and its answer."""
    while seq not in stash:
        cmd, rseq, st, data = c.ret()
        stash[rseq] = (cmd, st, data)
    return stash.pop(seq)


def send(c, typ, code, tid, payload=b"", split=0):
    """A container on bulk OUT 0x02 (split: first transfer's length)."""
    b = struct.pack("<IHHI", 12 + len(payload), typ, code, tid) + payload
    parts = [b[:split], b[split:]] if split else [b]
    for part in parts:
        seq = c.submit(0x2, False, len(part), data=part)
        cmd, st, _ = answer(c, seq)
        assert cmd == 3 and st == 0, (cmd, st)


def command(c, code, tid, *params):
    send(c, 1, code, tid, b"".join(struct.pack("<I", p) for p in params))


def bulk_in(c, length):
    seq = c.submit(0x1, True, length)
    c.din[seq] = True
    cmd, st, data = answer(c, seq)
    assert cmd == 3 and st == 0, (cmd, st)
    return data


def container(c):
    """One container from bulk IN 0x81, in 512-byte reads: (type, code,
    tid, payload); a container that fills its last packet must be
    followed by a zero-length one."""
    b = bulk_in(c, 512)
    n = struct.unpack("<I", b[:4])[0]
    while len(b) < n:
        b += bulk_in(c, 512)
    if n % 512 == 0:
        check(bulk_in(c, 512) == b"",
              "zero-length packet after a %d-byte container" % n)
    typ, code, tid = struct.unpack("<HHI", b[4:12])
    return typ, code, tid, b[12:n]


def transaction(c, code, tid, *params):
    """Command, optional data-in, response: (data or None, rc, params)."""
    command(c, code, tid, *params)
    data = None
    typ, rc, rtid, pl = container(c)
    if typ == 2:
        data = pl
        typ, rc, rtid, pl = container(c)
    assert typ == 3 and rtid == tid, (typ, rtid, tid)
    return data, rc, pl


def descriptors(c):
    st, dd = c.control(0x80, 6, 0x0100, 0, 18)
    check(st == 0 and dd[4] == 0 and
          dd[8:12] == bytes([0x09, 0x12, 0x49, 0x4f]),
          "device descriptor: class per interface, 1209:4f49")
    st, cfg = c.control(0x80, 6, 0x0200, 0, 255)
    eps = [cfg[i:i + 7] for i in range(18, len(cfg), 7)]
    check(st == 0 and cfg[9 + 5:9 + 8] == bytes([6, 1, 1]) and
          [(e[2], e[3], e[4] | e[5] << 8) for e in eps] ==
          [(0x81, 2, 512), (0x02, 2, 512), (0x83, 3, 64)],
          "configuration: interface 6/1/1, bulk IN/OUT 512, interrupt IN")
    st, s = c.control(0x80, 6, 0x0302, 0x0409, 255)
    check(s[2::2].decode() == "ogm-sim PTP camera", "product string")


def session(c):
    info, rc, _ = transaction(c, 0x1001, 0)
    check(rc == 0x2001 and info is not None and b"o\0g\0m\0" in info,
          "GetDeviceInfo before a session: data-in phase, then OK")
    _, rc, _ = transaction(c, 0x1004, 1)
    check(rc == 0x2003, "GetStorageIDs without a session: SessionNotOpen")
    _, rc, _ = transaction(c, 0x1002, 2, 1)
    check(rc == 0x2001, "OpenSession")
    # SetDevicePropValue(ExposureTime) = 100 (1/100 s): header and value
    # in two transfers, as a host splitting a data container does
    command(c, 0x1016, 3, 0x500D)
    send(c, 2, 0x1016, 3, struct.pack("<I", 100), split=6)
    typ, rc, tid, _ = container(c)
    check(typ == 3 and rc == 0x2001 and tid == 3,
          "SetDevicePropValue through a split data-out phase")
    v, rc, _ = transaction(c, 0x1015, 4, 0x500D)
    check(rc == 0x2001 and v == struct.pack("<I", 100),
          "GetDevicePropValue reads the speed back")


def capture(c):
    ev = c.submit(0x3, True, 24)  # waits for an event meanwhile
    c.din[ev] = True
    _, rc, _ = transaction(c, 0x100E, 5, 0, 0)
    check(rc == 0x2001, "InitiateCapture (the interrupt request waiting "
          "does not hold up the bulk endpoint)")
    cmd, st, e = answer(c, ev)
    code, handle = (struct.unpack("<IHHII", e)[2::2]
                    if len(e) == 16 else (None, None))
    check(cmd == 3 and code == 0x4002,
          "ObjectAdded on the interrupt endpoint")
    ev = c.submit(0x3, True, 24)
    c.din[ev] = True
    cmd, st, e = answer(c, ev)
    check(len(e) == 16 and
          struct.unpack("<H", e[6:8])[0] == 0x400D, "then CaptureComplete")
    oi, rc, _ = transaction(c, 0x1008, 6, handle)
    size = struct.unpack("<I", oi[8:12])[0] if oi else 0
    dng, rc, _ = transaction(c, 0x1009, 7, handle)
    check(rc == 0x2001 and dng is not None and len(dng) == size and
          dng[:4] in (b"II*\0", b"MM\0*"),
          "GetObject: the %d-byte DNG of ObjectInfo" % size)


def class_requests(c):
    st, s = c.control(0xa1, 0x67, 0, 0, 4)
    check(st == 0 and s == bytes([4, 0, 0x01, 0x20]),
          "Get Device Status: OK")
    st, _ = c.control(0xa1, 0x65, 0, 0, 6)
    check(st == -32, "Get Extended Event Data stalls (none)")
    # Cancel of a transaction whose data the host will not read
    command(c, 0x1001, 8)
    time.sleep(0.1)
    st, _ = c.control(0x21, 0x64, 0, 0, 0, struct.pack("<HI", 0x4001, 8))
    _, rc, _ = transaction(c, 0x1015, 9, 0x500D)
    check(st == 0 and rc == 0x2001, "Cancel drops the queued data-in phase")
    st, _ = c.control(0x21, 0x66, 0, 0, 0)
    _, rc, _ = transaction(c, 0x1004, 10)
    check(st == 0 and rc == 0x2003, "Device Reset ends the session")
    ev = c.submit(0x3, True, 24)
    time.sleep(0.2)
    c.seq += 1
    c.s.sendall(struct.pack(">IIIIII", 2, c.seq, 0x10002, 0, 3, ev) +
                b"\0" * 24)
    cmd, st, _ = answer(c, c.seq)
    check(cmd == 4 and st == -104 and ev not in stash,
          "CMD_UNLINK of the waiting interrupt request: -ECONNRESET")


def main():
    port = free_port()
    d = uvc_usbip.TMP
    p = subprocess.Popen([SIM, "serve", "--link", d + "/l", "--socket",
                          d + "/s", "-W", "32", "-H", "24", "--usbip-ptp",
                          str(port)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_port(port)
        c = Client(port)
        code, st, n, dev, ifs = c.devlist()
        check(code == 5 and n == 1 and ifs == bytes([6, 1, 1, 0]),
              "devlist: one device, a still-image interface 6/1/1")
        c = Client(port)
        code, st, dev = c.import_()
        check(code == 3 and st == 0, "import 1-1")
        descriptors(c)
        session(c)
        capture(c)
        class_requests(c)
        c.s.close()
    finally:
        p.terminate()
        err = p.communicate(timeout=10)[1].decode()
    check(p.returncode == 0 and "client left" in err and
          "Sanitizer" not in err, "ogm-sim saw the client leave, exit 0")
    print("ptp_usbip: %d failure(s)" % uvc_usbip.fails)
    sys.exit(1 if uvc_usbip.fails else 0)


main()
