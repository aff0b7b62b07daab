/* camera.h - the host's camera interface (V4L2, libcamera, simulator)
 *
 * One opaque handle per opened camera, whatever the backend. A camera is
 * named by a URI-like string:
 *   "v4l2:/dev/video0"   a V4L2 capture node (mmap streaming)
 *   "libcamera:<id>"     a libcamera camera id (as `ogm list` prints it);
 *                        "libcamera:" alone = the first camera
 *   "sim"                the ogm-sim camera endpoint (needs opts->sim)
 *
 * Two ways to take a frame:
 *  - software: camera_set_exposure() then camera_capture(); the backend
 *    makes sure the frame it returns was exposed with the requested time
 *    (V4L2 discards frames that may still carry the old exposure; libcamera
 *    checks each request's metadata and retakes a mismatching frame).
 *  - hardware trigger: camera_arm() (the camera waits for its trigger
 *    input), the controller fires when the axes are settled, then
 *    camera_wait_frame(). The frame carries the arm's sequence number and,
 *    where the backend knows them, the trigger's controller timestamps, so
 *    the caller matches it to the controller's trigger_done event.
 *
 * Waits go through the host clock (clock.h): with the simulator that is the
 * sim's virtual time, so timeouts are in rig time; with real cameras it is
 * CLOCK_MONOTONIC. Timeouts should come from camera_frame_timeout_us().
 *
 * Every function returns OGM_OK (0) or a negative enum ogm_err; the reason
 * of a failure is text in the handle, camera_errmsg() (camera_open, which
 * fails before there is a handle, writes it into the caller's msg
 * buffer). The backends print nothing but log-channel warnings about
 * conditions they survived (a dropped frame retaken).
 */
#ifndef OGM_CAMERA_H
#define OGM_CAMERA_H

#include <stddef.h>
#include <stdint.h>

struct camera;  /* opaque; camera_open() / camera_free() */
struct clock;   /* link/clock.h: the host timebase */
struct simlink; /* link/simlink.h: the ogm-sim endpoint connection */

/* Pixel formats a backend can be asked for. Whatever the sensor delivers,
 * frames reach the caller as interleaved uint16 samples (struct
 * camera_frame); the format only says what is negotiated with the device. */
enum camera_pixfmt {
	CAMERA_FMT_AUTO = 0, /* best linear format the device has: raw
	                        Bayer/grey 16 > 12 > 10 > 8 bit, then
	                        RGB24/YUYV (non-linear, see below) */
	CAMERA_FMT_GREY,     /* monochrome raw, any bit depth */
	CAMERA_FMT_BAYER,    /* raw Bayer, any order/bit depth; demosaiced to
	                        RGB by 2x2 superpixels (half resolution per
	                        axis, G = mean of the two greens): linear */
	CAMERA_FMT_RGB,      /* already RGB (RGB24, RGB48, sim) */
	CAMERA_FMT_YUYV,     /* 4:2:2 YUV, converted to RGB */
};

/* What the sample values mean. */
enum camera_encoding {
	CAMERA_ENC_LINEAR = 0, /* raw sensor DN: proportional to light plus
	                          the black level; the HDR merge uses these */
	CAMERA_ENC_NONLINEAR,  /* processed 8-bit codes (RGB24, YUYV decoded
	                          with BT.601): the camera applied a tone
	                          curve we do not know. Merge them through a
	                          response curve from `ogm calibrate`
	                          (response.h); never as if linear. */
};

/* Trigger modes for camera_arm(). */
enum camera_trigger {
	CAMERA_TRIGGER_NONE = 0, /* free run / software: the next frame */
	CAMERA_TRIGGER_PULSE,    /* a trigger edge starts a timed exposure
	                            of arm->exposure_us */
	CAMERA_TRIGGER_LEVEL,    /* the exposure lasts as long as the trigger
	                            level (bulb); exposure_us is the nominal */
};

/* The sensor's noise model, for noise-optimal HDR weights (hdr.h). All in
 * DN (digital numbers of the delivered samples, i.e. after any shift to
 * bit_depth). */
struct camera_sensor {
	double gain_e_per_dn;    /* conversion gain: electrons per DN */
	double read_noise_dn;    /* read noise standard deviation, DN */
	double black_level_dn;   /* offset of a dark pixel, DN */
	double white_level_dn;   /* largest value the ADC / full well gives */
	double full_well_e;      /* full well capacity, electrons (0 unknown) */
	double dark_current_e_s; /* dark current, e-/s (0 unknown) */
	unsigned bit_depth;      /* significant bits per sample, 8..16 */
	int measured;            /* 1: from the device (sim CAMERA_INFO) or a
	                          calibration; 0: defaults derived from the
	                          bit depth only (see camera_sensor_default) */
};

/* What a camera is, for `ogm list` and for the manifest. */
struct camera_info {
	char uri[160];   /* what camera_open() accepts */
	char name[96];   /* model / card name */
	char driver[32]; /* "v4l2:<driver>", "libcamera", "sim" */
	uint32_t max_width, max_height; /* full sensor/frame size */
	int has_exposure_control;       /* manual exposure time is settable */
	int has_hw_trigger; /* camera_arm() with PULSE/LEVEL works */
	int pulse_only;     /* ...PULSE only: a remote release has no level
	                       (bulb) mode, the camera times its exposure */
	int has_raw;        /* a linear raw format is available */
	uint32_t min_exposure_us, max_exposure_us; /* 0 = unknown */
	double min_gain, max_gain; /* analogue gain multipliers; 0 = unknown */
	char serial[64];           /* device serial number; "" = unknown */
	/* What the device can deliver, for `ogm list`: space-separated
	 * "FORMAT:WxH" items in the backend's names ("BayerRG16:2048x1536
	 * Mono16:2048x1536"), as many as fit; "" = not known before opening. */
	char formats[512];
	struct camera_sensor sensor;
};

/* One device control, for `ogm camera` (bring-up): the backend's own name
 * and vocabulary (V4L2 control names, GenICam feature names, gphoto2
 * widget names), so what users know from v4l2-ctl, arv-tool and gphoto2
 * applies. All values are text in the backend's units (unit says which). */
enum camera_control_type {
	CAMERA_CTRL_INT = 0,
	CAMERA_CTRL_FLOAT,
	CAMERA_CTRL_BOOL,
	CAMERA_CTRL_ENUM, /* one of choices */
	CAMERA_CTRL_STRING,
	CAMERA_CTRL_COMMAND, /* set with any value to execute */
};

struct camera_control {
	char name[64];
	enum camera_control_type type;
	char value[128];       /* current value; "" for COMMAND */
	char min[32], max[32]; /* numeric range; "" = not known */
	char step[32];         /* increment; "" = not known / any */
	char unit[16];         /* "us", "dB", "1/10000 s", ... or "" */
	char choices[2048];    /* ENUM: the choices, '\n'-separated */
	int writable;          /* settable now (not read-only/locked) */
	char origin[16]; /* where value comes from, where the backend cannot
	                    read it back from the device (libcamera):
	                    "metadata" (the last frame's), "sent", "default";
	                    "" = read from the device */
};

/* Options for camera_open(); zero-initialise, then set what you need. */
struct camera_open_opts {
	struct clock *clock; /* timebase for waits; NULL = CLOCK_MONOTONIC
	                         (never NULL for "sim") */
	struct simlink *sim; /* the ogm-sim connection for "sim" */
	int allow_no_exposure_control; /* the plan accepts a camera whose
	                                  exposure cannot be set manually
	                                  (e.g. vivid); otherwise such a
	                                  device is refused with
	                                  OGM_ERR_NOT_SUPPORTED */
	unsigned buffers;              /* V4L2/libcamera buffers; 0 = 4 */
	uint32_t readout_us; /* sensor readout time for timeouts; 0 = the
	                         backend's estimate from the frame interval */
	/* Called at least every CAMERA_KEEPALIVE_US of a frame wait: a
	 * camera can take longer than the controller's dead-man (a long
	 * exposure, a slow card), and the rig must hear from the host
	 * meanwhile. Non-zero (an ogm_err, reason in msg) ends the wait with
	 * that error. NULL: waits are not interrupted. */
	int (*keepalive)(void *ctx, char *msg, size_t len);
	void *keepalive_ctx;
};

#define CAMERA_KEEPALIVE_US 100000

/* Arm for one hardware-triggered (or, with NONE, the next) frame. */
struct camera_arming {
	uint32_t seq;         /* caller's tag, echoed in the frame */
	uint32_t exposure_us; /* exposure to use */
	enum camera_trigger mode;
};

/* One frame. camera_wait_frame()/camera_capture() fill it and allocate
 * data; the caller owns it and releases it with camera_frame_clear(). */
struct camera_frame {
	uint16_t *data; /* width*height*channels samples, row-major,
	                         channels interleaved (RGB order) */
	uint32_t width, height;
	uint32_t channels;  /* 1 (grey) or 3 (RGB) */
	uint32_t bit_depth; /* significant bits: values < 1 << bit_depth */
	enum camera_encoding encoding;
	uint32_t seq;             /* the arm's seq (sim, arm+wait) or the
	                         backend's frame counter (software capture) */
	uint32_t driver_seq;      /* the driver's own sequence number */
	uint32_t exposure_us;     /* exposure actually used, as reported by the
	                         device (requested value where the device
	                         reports none: see exposure_reported) */
	int exposure_reported;    /* 1: exposure_us comes from the device */
	int64_t timestamp_us;     /* host clock time the frame was completed */
	int64_t trigger_start_us; /* controller time of the trigger start */
	int64_t trigger_end_us;   /* ... and end; both -1 where unknown */
};

/* Backend counters, for logs and tests. */
struct camera_stats {
	uint64_t frames;    /* frames returned to the caller */
	uint64_t discarded; /* frames thrown away as possibly carrying an
	                         old exposure, or with a wrong exposure */
	uint64_t drops;     /* frames the driver lost (sequence gaps) */
	uint64_t retakes;   /* frames retaken after a mismatch */
	uint64_t timeouts;
};

/* List the cameras of every backend into out[0..max) and *count (which may
 * exceed max: the number found). Backends that find nothing, or are not
 * usable here (no /dev/video*, libcamera without cameras), are skipped
 * with an info log saying so; OGM_OK even when nothing is found. The sim
 * camera is not listed (it is not discoverable). */
int camera_list(struct camera_info *out, size_t max, size_t *count);

/* Open a camera by URI. *out is set on success only. Errors:
 * OGM_ERR_INVAL (bad URI/options), OGM_ERR_NODEV (no such device),
 * OGM_ERR_NOT_SUPPORTED (e.g. no manual exposure and
 * !allow_no_exposure_control), OGM_ERR_CAMERA; the reason goes into msg
 * (len bytes; may be NULL/0), e.g. "v4l2: /dev/video9: No such file or
 * directory". */
int camera_open(const char *uri, const struct camera_open_opts *opts,
                struct camera **out, char *msg, size_t len);
/* Stop streaming, release buffers and the device. NULL is a no-op. */
void camera_free(struct camera *cam);

/* Why the last call on cam failed ("v4l2: /dev/video0: VIDIOC_DQBUF:
 * ..."): text in the handle, valid until the handle's next call; never
 * NULL (empty before any failure). Meaningful only right after a call
 * returned an error. */
const char *camera_errmsg(const struct camera *cam);

/* Static info of the opened camera (incl. the sensor noise model). */
int camera_get_info(const struct camera *cam, struct camera_info *info);

/* Region of interest in frame pixels (for raw Bayer, 2x2 superpixels:
 * info.max_width/max_height are already in those). w,h 0 = full size;
 * x,y UINT32_MAX = centred. Applies from the next arm. OGM_ERR_RANGE if it
 * does not fit. The ROI is cut in software (the sim cuts a centred ROI
 * itself). */
int camera_set_roi(struct camera *cam, uint32_t x, uint32_t y, uint32_t w,
                   uint32_t h);
/* Negotiate a pixel format; OGM_ERR_NOT_SUPPORTED if the device has none
 * of that family. Resets the ROI to the full frame and the sensor model to
 * the new format's (set the ROI afterwards). */
int camera_set_format(struct camera *cam, enum camera_pixfmt fmt);
/* Analogue gain as a multiplier (1.0 = unity); the sensor model's
 * gain_e_per_dn is divided by it. OGM_ERR_NOT_SUPPORTED/RANGE. */
int camera_set_gain(struct camera *cam, double gain);
/* Manual exposure for software captures, microseconds. The value the
 * device will actually use (after its quantisation, e.g. V4L2's 100 us
 * units) is stored in *actual_us if not NULL. */
int camera_set_exposure(struct camera *cam, uint32_t exposure_us,
                        uint32_t *actual_us);

/* Arm for a frame (see the file comment). Re-arming replaces the previous
 * arm. OGM_ERR_NOT_SUPPORTED for PULSE/LEVEL on a camera without a
 * hardware trigger input (generic V4L2 and libcamera have none). */
int camera_arm(struct camera *cam, const struct camera_arming *arm);
/* Wait up to timeout_us (host clock) for the armed frame. OGM_ERR_TIMEOUT
 * when none came; OGM_ERR_DROPPED when the frame came but is unusable: the
 * device reported another exposure than armed (sim; libcamera after its
 * retakes) — the caller retakes. OGM_ERR_DISCONNECTED when the device
 * went away (V4L2 ENODEV). The arm is consumed by a frame or DROPPED. */
int camera_wait_frame(struct camera *cam, int64_t timeout_us,
                      struct camera_frame *frame);
/* Software capture with the current exposure: arm(NONE) + wait, with the
 * timeout from camera_frame_timeout_us(). */
int camera_capture(struct camera *cam, struct camera_frame *frame);

/* Bring-up (`ogm camera`): the device's controls into out[0..max) and
 * *count (which may exceed max: the number there is). A backend without
 * controls of its own gives OGM_ERR_NOT_SUPPORTED. */
int camera_controls(struct camera *cam, struct camera_control *out, size_t max,
                    size_t *count);
/* One control by name (as camera_controls names it), with its current
 * value. OGM_ERR_NOT_FOUND for an unknown name. */
int camera_get_control(struct camera *cam, const char *name,
                       struct camera_control *out);
/* Set one control from text ("1000", "On", "1/400"); OGM_ERR_NOT_FOUND,
 * OGM_ERR_RANGE (out of range / not a choice), OGM_ERR_STATE (read-only
 * or locked, e.g. exposure under auto exposure). Bring-up only: capture
 * sets exposure, gain and format through the calls above. */
int camera_set_control(struct camera *cam, const char *name, const char *value);

/* A sensible wait for one frame of exposure_us: exposure + readout + the
 * frames the backend may have to discard + margin, in microseconds. */
int64_t camera_frame_timeout_us(const struct camera *cam, uint32_t exposure_us);

void camera_get_stats(const struct camera *cam, struct camera_stats *st);

/* Free frame->data and zero the struct. NULL/empty is a no-op. */
void camera_frame_clear(struct camera_frame *frame);

/* A sensor model for a camera that reports none: white level 2^bits - 1,
 * black 0, read noise 1 DN, gain 1 e-/DN; measured = 0. Calibrate
 * (photon transfer) or take the sim's CAMERA_INFO for real numbers. */
void camera_sensor_default(struct camera_sensor *s, unsigned bit_depth);

#endif /* OGM_CAMERA_H */
