/* ptpcam.h - the simulated rig's camera as a PTP still camera over PTP/IP
 *
 * A generic PTP (ISO 15740) responder on a TCP port, as a DSLR or
 * mirrorless camera with a network interface presents itself, so that
 * libgphoto2's ptpip port (and any PTP/IP client) drives it: sessions,
 * DeviceInfo, one storage, object handles/info, GetObject, DeleteObject,
 * InitiateCapture, and the device properties ExposureTime (0x500D, UINT32
 * enumeration in 1/10000 s, the usual 1/3-stop speeds 1/2000 s .. 30 s),
 * ExposureIndex (ISO), FNumber and ExposureProgramMode (manual), with the
 * events ObjectAdded and CaptureComplete on the event connection.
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
 * taken, before its file exists (connections closed and refused for 3 s of
 * wall time, then plugged in again), corrupt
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

/* Listen on 127.0.0.1:port. OGM_OK and *out, or OGM_ERR_IO/NOMEM/INVAL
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

#endif /* HIL_PTPCAM_H */
