/* ptpcam.h - the simulated rig's camera as a PTP still camera
 *
 * A generic PTP (ISO 15740) responder, as a DSLR or mirrorless camera
 * presents itself, so that libgphoto2 (and any PTP client) drives it:
 * sessions,
 * DeviceInfo, one storage, object handles/info, GetObject, DeleteObject,
 * InitiateCapture, and the device properties ExposureTime (0x500D, UINT32
 * enumeration in 1/10000 s, the usual 1/3-stop speeds 1/2000 s .. 30 s),
 * ExposureIndex (ISO), FNumber and ExposureProgramMode (manual), with the
 * events ObjectAdded and CaptureComplete.
 *
 * The responder is independent of its transport (struct ptpcam_wire):
 * PTP/IP on a TCP port (ptpip.h, the network interface of a camera) or
 * PTP over USB, the still-image class, as a USB/IP device (ptpusb.h, the
 * USB cable). A transport parses its containers into operations
 * (ptpcam_command, ptpcam_data_out) and carries the responder's data-in
 * phases, responses and events.
 *
 * The image is the simulator's (camctl.h): each exposure is an ARM of the
 * rig's camera model in pulse mode, so the scene, the shutter's open
 * fraction and the sensor noise are exactly those of the sim camera. Two
 * ways to release it:
 *  - InitiateCapture (software release): the exposure starts at the rig's
 *    current time and takes the speed set;
 *  - the controller's camera-trigger pin (external release, a remote
 *    release cable): the responder keeps one ARM queued at the current
 *    speed, so each rising edge exposes and adds an object.
 * Each frame becomes a Bayer DNG (dng.h: RGGB, the sensor's black level,
 * white level at the full well, `bits` significant bits) of 2x the frame
 * size per axis; the two greens of a 2x2 cell carry the frame's one green
 * value, so the superpixels of a RAW decoder are the sim camera's pixels.
 *
 * Time: exposures run on the rig's clock. With a host on the endpoint
 * socket that clock is the host's (it moves during its WAITs; the object
 * event is written before the NOW that ends the WAIT); with no endpoint
 * client the server runs the rig forward itself through a software-
 * released exposure (serve.c), so a bare gphoto2 client works too.
 *
 * Faults for tests (ptpcam_opts): busy (InitiateCapture answered
 * DeviceBusy n times), unplug when the n-th exposure (either release) is
 * taken, before its file exists (the transport's unplug: PTP/IP closes
 * its connections and refuses new ones for 3 s of wall time, then is
 * plugged in again; USB drops the USB/IP client), corrupt
 * (truncate) the n-th object, JPEG-only camera.
 */
#ifndef HIL_PTPCAM_H
#define HIL_PTPCAM_H

#include <poll.h>
#include <stddef.h>
#include <stdint.h>

struct simrig;
struct simrig_buf;

struct ptpcam_opts {
	int port;               /* TCP port on 127.0.0.1 (15740 standard) */
	int usb;                /* 1: USB over USB/IP on port, not PTP/IP
	                         * (for serve.c, which makes the transport) */
	uint32_t width, height; /* frame size in superpixels; 0 = sensor */
	int jpeg_only;          /* objects are JPEGs through a gamma curve */
	unsigned busy;          /* answer this many InitiateCaptures busy */
	unsigned drop_at;       /* unplug at this exposure (1..) */
	unsigned corrupt_at;    /* truncate this exposure's object (1..) */
};

struct ptpcam;

/* Parse one --ptp-fault KIND:N (busy:N, drop:N, corrupt:N) into o.
 * OGM_OK or OGM_ERR_INVAL. */
int ptpcam_fault_option(struct ptpcam_opts *o, const char *arg);

/* The responder, without its transport yet (ptpcam_attach: ptpip_new or
 * ptpusb_new make one for it). OGM_OK and *out, or OGM_ERR_NOMEM/INVAL
 * with the reason in err. */
int ptpcam_new(struct simrig *rig, const struct ptpcam_opts *o,
               struct ptpcam **out, char *err, size_t len);
void ptpcam_free(struct ptpcam *p);

/* The descriptors to poll (at most max) and, after poll(), their events.
 * ptpcam_pollfds returns the number filled. */
int ptpcam_pollfds(struct ptpcam *p, struct pollfd *fds, int max);
void ptpcam_handle(struct ptpcam *p, const struct pollfd *fds, int n);

/* Take the camera's own FRAME messages out of simrig's frame queue
 * (simrig_frames_out), turn them into objects and queue their events;
 * other frames stay. Call after every simrig_run(). */
void ptpcam_take_frames(struct ptpcam *p, struct simrig_buf *frames);
/* Write queued responses and events now (before a NOW goes out). */
void ptpcam_flush(struct ptpcam *p);

/* 1 and the rig time to run to while a software-released exposure is
 * under way (for serve.c when no host drives the clock). */
int ptpcam_exposing(const struct ptpcam *p, uint64_t *until_us);

/* ---- for the transports (ptpip.c, ptpusb.c) ---- */

/* What a transport does for the responder. Every data-in phase is
 * followed by its response. */
struct ptpcam_wire {
	void *ctx;
	void (*data)(void *ctx, uint16_t code, uint32_t tid, const uint8_t *d,
	             size_t n);
	void (*response)(void *ctx, uint16_t code, uint32_t tid,
	                 const uint32_t *params, int np);
	void (*event)(void *ctx, uint16_t code, uint32_t param);
	void (*unplug)(void *ctx); /* the drop fault: the cable is pulled */
	int (*pollfds)(void *ctx, struct pollfd *fds, int max);
	void (*handle)(void *ctx, const struct pollfd *fds, int n);
	void (*flush)(void *ctx);
	void (*free)(void *ctx);
};

/* The transport the responder talks through; ptpcam_free frees it. */
void ptpcam_attach(struct ptpcam *p, const struct ptpcam_wire *w);
/* An operation without a data-out phase (par: its five parameters, 0
 * where absent). */
void ptpcam_command(struct ptpcam *p, uint16_t code, uint32_t tid,
                    const uint32_t par[5]);
/* An operation whose data-out phase is complete (p1: its first
 * parameter). */
void ptpcam_data_out(struct ptpcam *p, uint16_t code, uint32_t tid, uint32_t p1,
                     const uint8_t *d, size_t n);
/* The host left (cable, reset): the session ends. */
void ptpcam_host_left(struct ptpcam *p);
/* 1 if the operation has a data-out phase (the host sends data). */
int ptpcam_has_data_out(uint16_t code);

/* Little-endian fields, as every PTP container has them. */
void ptpcam_put16(struct simrig_buf *b, uint32_t v);
void ptpcam_put32(struct simrig_buf *b, uint32_t v);
uint32_t ptpcam_get16(const uint8_t *p);
uint32_t ptpcam_get32(const uint8_t *p);

#endif /* HIL_PTPCAM_H */
