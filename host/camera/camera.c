/* camera.c - camera handle and dispatch to the V4L2, libcamera and sim
 * backends (camera_internal.h)
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "camera/camera_internal.h"
#include "camera/camera_libcamera.h" // camera_lc_*
#include "util/log.h"
#include "ogm_err.h"

static const struct camera_ops *const backends[] = {
        &camera_v4l2_ops,
        &camera_libcamera_ops,
        &camera_sim_ops,
};

#define N_BACKENDS (sizeof(backends) / sizeof(backends[0]))

int64_t camera_monotonic_us(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

void camera_sensor_default(struct camera_sensor *s, unsigned bit_depth)
{
	memset(s, 0, sizeof(*s));
	if (bit_depth < 8 || bit_depth > 16)
		bit_depth = 16;
	s->bit_depth = bit_depth;
	s->white_level_dn = (double)((1u << bit_depth) - 1);
	s->black_level_dn = 0;
	s->read_noise_dn = 1.0;
	s->gain_e_per_dn = 1.0;
	s->measured = 0;
}

int camera_list(struct camera_info *out, size_t max, size_t *count)
{
	size_t total = 0;

	if (!count || (max && !out))
		return OGM_ERR_INVAL;
	for (size_t b = 0; b < N_BACKENDS; b++) {
		size_t found = 0;
		size_t room = total < max ? max - total : 0;
		int err;

		if (!backends[b]->list)
			continue;
		err = backends[b]->list(room ? out + total : NULL, room,
		                        &found);
		if (err)
			log_warn("camera: listing %s cameras failed: %s",
			         backends[b]->scheme, ogm_strerror(err));
		else
			total += found;
	}
	*count = total;
	return OGM_OK;
}

int camera_open(const char *uri, const struct camera_open_opts *opts,
                struct camera **out)
{
	const struct camera_ops *ops = NULL;
	const char *path = "";
	struct camera *cam;
	int err;

	if (!uri || !out)
		return OGM_ERR_INVAL;
	for (size_t b = 0; b < N_BACKENDS; b++) {
		size_t n = strlen(backends[b]->scheme);
		if (!strncmp(uri, backends[b]->scheme, n) &&
		    (uri[n] == ':' || uri[n] == '\0')) {
			ops = backends[b];
			path = uri[n] ? uri + n + 1 : "";
			break;
		}
	}
	if (!ops) {
		log_error("camera: unknown camera '%s' (expected v4l2:/dev/"
		          "videoN, libcamera:ID or sim)",
		          uri);
		return OGM_ERR_INVAL;
	}
	cam = calloc(1, sizeof(*cam));
	if (!cam)
		return OGM_ERR_NOMEM;
	cam->ops = ops;
	if (opts)
		cam->opts = *opts;
	if (!cam->opts.buffers)
		cam->opts.buffers = 4;
	err = ops->open(cam, path);
	if (err) {
		free(cam);
		return err;
	}
	cam->base = cam->info.sensor;
	cam->gain = 1.0;
	*out = cam;
	return OGM_OK;
}

void camera_free(struct camera *cam)
{
	if (!cam)
		return;
	cam->ops->close(cam);
	free(cam);
}

int camera_get_info(const struct camera *cam, struct camera_info *info)
{
	if (!cam || !info)
		return OGM_ERR_INVAL;
	*info = cam->info;
	return OGM_OK;
}

int camera_set_roi(struct camera *cam, uint32_t x, uint32_t y, uint32_t w,
                   uint32_t h)
{
	if (!cam)
		return OGM_ERR_INVAL;
	if (!w)
		w = cam->info.max_width;
	if (!h)
		h = cam->info.max_height;
	if (x == UINT32_MAX)
		x = (cam->info.max_width -
		     (w < cam->info.max_width ? w : cam->info.max_width)) /
		    2;
	if (y == UINT32_MAX)
		y = (cam->info.max_height -
		     (h < cam->info.max_height ? h : cam->info.max_height)) /
		    2;
	if ((uint64_t)x + w > cam->info.max_width ||
	    (uint64_t)y + h > cam->info.max_height) {
		log_error("camera: ROI %ux%u+%u+%u outside the %ux%u sensor", w,
		          h, x, y, cam->info.max_width, cam->info.max_height);
		return OGM_ERR_RANGE;
	}
	return cam->ops->set_roi(cam, x, y, w, h);
}

/* The noise model at analogue gain g: fewer electrons per DN, and the
 * read noise (referred to the sensor input, where most of it arises) more
 * DN. Black and white levels are ADC properties and stay. */
static void apply_gain(struct camera *cam)
{
	cam->info.sensor = cam->base;
	cam->info.sensor.gain_e_per_dn = cam->base.gain_e_per_dn / cam->gain;
	cam->info.sensor.read_noise_dn = cam->base.read_noise_dn * cam->gain;
}

int camera_set_format(struct camera *cam, enum camera_pixfmt fmt)
{
	int err;

	if (!cam || fmt < CAMERA_FMT_AUTO || fmt > CAMERA_FMT_YUYV)
		return OGM_ERR_INVAL;
	err = cam->ops->set_format(cam, fmt);
	if (err)
		return err;
	/* a new format may have another bit depth and sensor model */
	cam->base = cam->info.sensor;
	apply_gain(cam);
	return OGM_OK;
}

int camera_set_gain(struct camera *cam, double gain)
{
	int err;

	if (!cam || !(gain > 0) || !isfinite(gain))
		return OGM_ERR_INVAL;
	err = cam->ops->set_gain(cam, gain);
	if (err)
		return err;
	cam->gain = gain;
	apply_gain(cam);
	return OGM_OK;
}

int camera_set_exposure(struct camera *cam, uint32_t exposure_us,
                        uint32_t *actual_us)
{
	uint32_t actual = exposure_us;
	int err;

	if (!cam || !exposure_us)
		return OGM_ERR_INVAL;
	err = cam->ops->set_exposure(cam, exposure_us, &actual);
	if (err)
		return err;
	cam->exposure_us = actual;
	if (actual_us)
		*actual_us = actual;
	return OGM_OK;
}

int camera_arm(struct camera *cam, const struct camera_arming *arm)
{
	if (!cam || !arm || !arm->exposure_us ||
	    arm->mode < CAMERA_TRIGGER_NONE || arm->mode > CAMERA_TRIGGER_LEVEL)
		return OGM_ERR_INVAL;
	return cam->ops->arm(cam, arm);
}

int camera_wait_frame(struct camera *cam, int64_t timeout_us,
                      struct camera_frame *frame)
{
	int err;

	if (!cam || !frame || timeout_us < 0)
		return OGM_ERR_INVAL;
	memset(frame, 0, sizeof(*frame));
	frame->trigger_start_us = frame->trigger_end_us = -1;
	err = cam->ops->wait(cam, timeout_us, frame);
	if (err == OGM_ERR_TIMEOUT)
		cam->stats.timeouts++;
	if (err) {
		camera_frame_clear(frame);
		return err;
	}
	cam->stats.frames++;
	return OGM_OK;
}

int camera_capture(struct camera *cam, struct camera_frame *frame)
{
	struct camera_arming arm;
	int err;

	if (!cam || !frame)
		return OGM_ERR_INVAL;
	if (!cam->exposure_us) {
		log_error("camera: capture before an exposure was set");
		return OGM_ERR_STATE;
	}
	arm.seq = cam->next_seq++;
	arm.exposure_us = cam->exposure_us;
	arm.mode = CAMERA_TRIGGER_NONE;
	err = camera_arm(cam, &arm);
	if (err)
		return err;
	return camera_wait_frame(
	        cam, camera_frame_timeout_us(cam, cam->exposure_us), frame);
}

int64_t camera_frame_timeout_us(const struct camera *cam, uint32_t exposure_us)
{
	int64_t over;

	if (!cam)
		return 0;
	over = cam->opts.readout_us ? cam->opts.readout_us
	                            : cam->ops->overhead_us(cam, exposure_us);
	/* The backend may have to let a few frames pass (old exposure,
	 * retakes): allow three frame times, plus a fixed margin for
	 * scheduling. */
	return 3 * ((int64_t)exposure_us + over) + 500000;
}

void camera_get_stats(const struct camera *cam, struct camera_stats *st)
{
	if (!cam || !st)
		return;
	*st = cam->stats;
}

void camera_frame_clear(struct camera_frame *frame)
{
	if (!frame)
		return;
	free(frame->data);
	memset(frame, 0, sizeof(*frame));
}

/* ---- libcamera backend: glue over camera_libcamera.h ---------------- */

struct lc_state {
	struct camera_lc *lc;
	uint32_t roi[4]; /* x, y, w, h; w 0 = full */
	double gain;
	int armed;
	struct camera_arming arm;
};

static int lc_open(struct camera *cam, const char *path)
{
	struct lc_state *s = calloc(1, sizeof(*s));
	int err;

	if (!s)
		return OGM_ERR_NOMEM;
	err = camera_lc_open(path, cam->opts.buffers,
	                     cam->opts.allow_no_exposure_control, &s->lc,
	                     &cam->info);
	if (err) {
		free(s);
		return err;
	}
	s->gain = 1.0;
	cam->priv = s;
	return OGM_OK;
}

static void lc_close(struct camera *cam)
{
	struct lc_state *s = cam->priv;

	if (!s)
		return;
	camera_lc_free(s->lc);
	free(s);
}

static int lc_set_roi(struct camera *cam, uint32_t x, uint32_t y, uint32_t w,
                      uint32_t h)
{
	struct lc_state *s = cam->priv;

	s->roi[0] = x;
	s->roi[1] = y;
	s->roi[2] = w;
	s->roi[3] = h;
	return OGM_OK;
}

static int lc_set_format(struct camera *cam, enum camera_pixfmt fmt)
{
	struct lc_state *s = cam->priv;

	memset(s->roi, 0, sizeof(s->roi));
	return camera_lc_set_format(s->lc, fmt, &cam->info);
}

static int lc_set_gain(struct camera *cam, double gain)
{
	((struct lc_state *)cam->priv)->gain = gain;
	return OGM_OK;
}

static int lc_set_exposure(struct camera *cam, uint32_t us, uint32_t *actual)
{
	if ((cam->info.min_exposure_us && us < cam->info.min_exposure_us) ||
	    (cam->info.max_exposure_us && us > cam->info.max_exposure_us)) {
		log_error("libcamera: exposure %u us outside %u..%u us", us,
		          cam->info.min_exposure_us, cam->info.max_exposure_us);
		return OGM_ERR_RANGE;
	}
	*actual = us;
	return OGM_OK;
}

static int lc_arm(struct camera *cam, const struct camera_arming *arm)
{
	struct lc_state *s = cam->priv;

	if (arm->mode != CAMERA_TRIGGER_NONE) {
		log_error("libcamera: no hardware trigger input; use software "
		          "capture (trigger: none)");
		return OGM_ERR_NOT_SUPPORTED;
	}
	s->arm = *arm;
	s->armed = 1;
	return OGM_OK;
}

/* Frames a capture may take before the pipeline applies new controls. */
#define LC_MAX_RETAKES 8

static int lc_wait(struct camera *cam, int64_t timeout_us,
                   struct camera_frame *frame)
{
	struct lc_state *s = cam->priv;
	int err;

	if (!s->armed) {
		log_error("libcamera: wait without an arm");
		return OGM_ERR_STATE;
	}
	s->armed = 0;
	err = camera_lc_capture(s->lc, s->arm.exposure_us, s->gain, s->roi,
	                        timeout_us, LC_MAX_RETAKES, frame, &cam->stats);
	if (err)
		return err;
	frame->seq = s->arm.seq;
	frame->timestamp_us = camera_monotonic_us();
	return OGM_OK;
}

static int64_t lc_overhead(const struct camera *cam, uint32_t exposure_us)
{
	(void)cam;
	/* Retakes while the pipeline catches up: a few more exposures. */
	return 3 * (int64_t)exposure_us + 200000;
}

const struct camera_ops camera_libcamera_ops = {
        .scheme = "libcamera",
        .list = camera_lc_list,
        .open = lc_open,
        .close = lc_close,
        .set_roi = lc_set_roi,
        .set_format = lc_set_format,
        .set_gain = lc_set_gain,
        .set_exposure = lc_set_exposure,
        .arm = lc_arm,
        .wait = lc_wait,
        .overhead_us = lc_overhead,
};
