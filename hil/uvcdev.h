/* uvcdev.h - the simulated rig's camera as a USB Video Class camera,
 * served over USB/IP (usbip.h)
 *
 * A UVC 1.10 device as the kernel's uvcvideo driver binds it: a
 * VideoControl interface with a camera terminal (auto-exposure mode:
 * manual or aperture priority, the shipped default; exposure time
 * absolute in 100 us units, 1..10000), a processing unit (gain, 16..128
 * where 16 is unity) and a streaming output terminal; a VideoStreaming
 * interface with one bulk endpoint (512-byte packets, high speed) and
 * three uncompressed formats: 16-bit Bayer RGGB ("RG16"), 16-bit grey
 * ("Y16 ") and YUYV, each at the full sensor (2W x 2H device pixels for a
 * rig camera of W x H) and a centred half-size crop, with frame intervals
 * 1/30, 1/10 and 1 s. Probe/commit negotiation; streaming starts at
 * COMMIT and ends at CLEAR_FEATURE(ENDPOINT_HALT), the way a bulk UVC
 * device learns the host stopped. Payloads are at most 16 KiB with the
 * 2-byte header (FID toggling per frame, EOF on the last).
 *
 * Each frame is rendered from the simulated scene at the rig's current
 * state (simrig_render_now) with the sensor model and noise: raw formats
 * through a 16-bit ADC of the rig's full well, read noise and dark current
 * (black level 1024 DN), conversion gain divided by the gain control;
 * YUYV through the model's 8-bit response and BT.601 limited range. A
 * 2x2 cell of device pixels is one rig camera pixel: Bayer RGGB with the
 * two greens from two independent renders; Y16 the green.
 *
 * Like a real sensor, a new exposure takes effect `latency` frames after
 * the SET_CUR (the frames in flight keep the old one); with auto exposure
 * on, the camera picks 20 ms and refuses SET_CUR of the exposure (stall,
 * request error code "wrong state", EACCES in the application). The fault
 * ignore_exposure accepts and reports every exposure but never applies
 * it. Frames are paced in wall-clock time at max(frame interval,
 * exposure). The truth file gets one CSV line per frame begun: what it
 * really had (frame,format,width,height,exposure_us,gain,requested_us).
 */
#ifndef HIL_UVCDEV_H
#define HIL_UVCDEV_H

#include <poll.h>
#include <stddef.h>

struct simrig;
struct uvcdev;

struct uvcdev_opts {
	int port;            /* TCP port on 127.0.0.1 */
	unsigned latency;    /* frames before a new exposure takes effect */
	int ignore_exposure; /* fault: exposure changes are never applied */
	const char *truth;   /* CSV of every frame's true exposure, or NULL */
	int verbose;         /* >1: log every control request on stderr */
};

/* OGM_OK, or an error with the reason in err (port taken, no memory). */
int uvcdev_new(struct simrig *rig, const struct uvcdev_opts *o,
               struct uvcdev **out, char *err, size_t errlen);
void uvcdev_free(struct uvcdev *d);
/* For serve.c's poll loop (usbip.h). */
int uvcdev_pollfds(struct uvcdev *d, struct pollfd *fds, int max);
void uvcdev_handle(struct uvcdev *d, const struct pollfd *fds, int n);
int uvcdev_timeout_ms(const struct uvcdev *d);

#endif /* HIL_UVCDEV_H */
