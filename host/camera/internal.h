/* internal.h - what camera.c shares with its backends
 *
 * Library-internal to camera/ (never included from outside it): the
 * backend operations table and the handle's common part. Each backend
 * file defines one struct camera_ops (camera_v4l2.c, camera_libcamera.cpp,
 * camera_sim.c); camera.c picks one by the URI's scheme, checks
 * arguments, keeps the statistics and does what is common (software ROI,
 * timeouts), then calls it. Backends never call camera.c: what they
 * share is in pixfmt.h.
 */
#ifndef OGM_CAMERA_INTERNAL_H
#define OGM_CAMERA_INTERNAL_H

#ifdef __cplusplus
extern "C" {
#endif

#include "camera/camera.h"
#include "common/errmsg.h" // ogm_errmsg_set (camera_fail)
#include "ogm_err.h"       // ogm_strerror (camera_keepalive)

struct camera_ops {
	const char *scheme; /* URI prefix before ':' ("v4l2", ...) */
	/* Append found cameras (see camera_list); may be NULL. */
	int (*list)(struct camera_info *out, size_t max, size_t *count);
	/* Open `path` (the URI after "scheme:"); fill cam->info and
	 * cam->priv. On error the backend has freed what it allocated. */
	int (*open)(struct camera *cam, const char *path);
	void (*close)(struct camera *cam);
	int (*set_roi)(struct camera *cam, uint32_t x, uint32_t y, uint32_t w,
	               uint32_t h);
	int (*set_format)(struct camera *cam, enum camera_pixfmt fmt);
	int (*set_gain)(struct camera *cam, double gain);
	int (*set_exposure)(struct camera *cam, uint32_t us, uint32_t *actual);
	int (*arm)(struct camera *cam, const struct camera_arming *arm);
	/* Fill frame (zeroed, trigger times -1) with the armed frame; on
	 * error camera.c releases whatever frame->data holds. */
	int (*wait)(struct camera *cam, int64_t timeout_us,
	            struct camera_frame *frame);
	/* Readout + per-frame overhead estimate, us (timeouts). */
	int64_t (*overhead_us)(const struct camera *cam, uint32_t exposure_us);
	/* Bring-up (camera_controls & co.); each may be NULL (then
	 * OGM_ERR_NOT_SUPPORTED). camera.c has checked the arguments. */
	int (*controls)(struct camera *cam, struct camera_control *out,
	                size_t max, size_t *count);
	int (*get_control)(struct camera *cam, const char *name,
	                   struct camera_control *out);
	int (*set_control)(struct camera *cam, const char *name,
	                   const char *value);
};

struct camera {
	const struct camera_ops *ops;
	void *priv;                   /* the backend's state */
	struct camera_open_opts opts; /* copy of the open options */
	struct camera_info info;
	struct camera_stats stats;
	struct camera_sensor base; /* sensor model at unity gain */
	double gain;               /* analogue gain set (1 = unity) */
	uint32_t exposure_us;      /* current software exposure */
	uint32_t next_seq;         /* seq for software captures */
	char errmsg[256];          /* reason of the last failure:
	                              camera_errmsg() */
};

/* The reason of a failure into cam->errmsg, where it is detected (also
 * while opening: camera_open hands it to its caller); returns err. */
#define camera_fail(cam, err, ...)                                             \
	ogm_errmsg_set((cam)->errmsg, sizeof((cam)->errmsg), (err), __VA_ARGS__)

/* For the backends' wait loops: the options' keepalive (OGM_OK, or its
 * error with the reason in cam->errmsg), and the end of the next step of
 * a wait until deadline (host clock) so that it runs at least every
 * CAMERA_KEEPALIVE_US. Inline: camera.c calls the backends through their
 * ops, so the backends must not call camera.c back. */
static inline int camera_keepalive(struct camera *cam)
{
	char why[200];
	int err;

	if (!cam->opts.keepalive)
		return OGM_OK;
	why[0] = 0;
	err = cam->opts.keepalive(cam->opts.keepalive_ctx, why, sizeof why);
	if (err)
		return camera_fail(cam, err, "while waiting for a frame: %s",
		                   why[0] ? why : ogm_strerror(err));
	return OGM_OK;
}

static inline uint64_t camera_wait_step(const struct camera *cam, uint64_t now,
                                        uint64_t deadline)
{
	if (cam->opts.keepalive && deadline > now + CAMERA_KEEPALIVE_US)
		return now + CAMERA_KEEPALIVE_US;
	return deadline;
}

extern const struct camera_ops camera_v4l2_ops;      /* camera_v4l2.c */
extern const struct camera_ops camera_libcamera_ops; /* ...libcamera.cpp */
extern const struct camera_ops camera_sim_ops;       /* camera_sim.c */
extern const struct camera_ops camera_genicam_ops;   /* camera_genicam.c */
extern const struct camera_ops camera_gphoto2_ops;   /* camera_gphoto2.c */

#ifdef __cplusplus
}
#endif

#endif /* OGM_CAMERA_INTERNAL_H */
