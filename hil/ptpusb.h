/* ptpusb.h - PTP over USB, the USB transport of the PTP camera
 * (ptpcam.h), as a USB/IP device (usbip.h)
 *
 * A still-image-class device (interface class 6, subclass 1, protocol
 * 1: PTP), as a DSLR or mirrorless body presents itself on its USB cable:
 * 1209:4f49 "ogm-sim PTP camera", high speed, one configuration, one
 * interface with a bulk IN (0x81), a bulk OUT (0x02) and an interrupt IN
 * (0x83) endpoint and no class-specific descriptors. Attached through
 * vhci_hcd, libgphoto2 reaches it with libusb through the kernel's USB
 * stack (usbfs), as it reaches a camera.
 *
 * The still-image class's containers: on bulk OUT the command (u32
 * length, u16 type 1, u16 code, u32 transaction id, up to five u32
 * parameters) and the data-out phase (type 2), on bulk IN the data-in
 * phase (type 2) and the response (type 3), each its own transfer (a
 * zero-length packet after one that fills its last 512-byte packet), on
 * the interrupt endpoint the events (type 4). Class requests: Cancel
 * (0x64) drops the transaction's queued data, Device Reset (0x66) ends
 * the session, Get Device Status (0x67) answers OK; Get Extended Event
 * Data (0x65) stalls (no such data). The drop fault closes the USB/IP
 * connection (vhci_hcd sees the device unplugged).
 */
#ifndef HIL_PTPUSB_H
#define HIL_PTPUSB_H

#include <stddef.h>

struct ptpcam;
struct ptpcam_wire;

/* Serve USB/IP on 127.0.0.1:port (1..65535, busid 1-1) and fill *w for
 * the responder cam; verbose > 1 logs every control request. OGM_OK, or
 * OGM_ERR_IO/NOMEM with the reason in err. */
int ptpusb_new(struct ptpcam *cam, int port, int verbose, struct ptpcam_wire *w,
               char *err, size_t len);

#endif /* HIL_PTPUSB_H */
