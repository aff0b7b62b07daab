/* camera.c - the camera handle: picks a backend by the URI's scheme and
 * forwards to its operations (internal.h)
 *
 * What is common to every backend is done here once: argument checks,
 * the centred-ROI arithmetic, the gain's effect on the noise model,
 * software capture as arm + wait, timeouts and the statistics.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "camera/internal.h"
#include "camera/pixfmt.h" // pixfmt_sensor_default
#include "util/log.h"
#include "ogm_err.h"

/* Every call starts with no reason and ends with one when it failed: a
 * backend that returns an error without text (a propagated timeout) gets
 * the error's name, so camera_errmsg() never shows an older failure. */
static void begin(struct camera *cam)
{
	cam->errmsg[0] = 0;
}

static int done(struct camera *cam, int err)
{
	if (err && !cam->errmsg[0])
		camera_fail(cam, err, "camera: %s", ogm_strerror(err));
	return err;
}

static const struct camera_ops *const backends[] = {
        &camera_v4l2_ops,    &camera_libcamera_ops, &camera_sim_ops,
        &camera_genicam_ops, &camera_gphoto2_ops,
};

#define N_BACKENDS (sizeof(backends) / sizeof(backends[0]))

void camera_sensor_default(struct camera_sensor *s, unsigned bit_depth)
{
	pixfmt_sensor_default(s, bit_depth);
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
                struct camera **out, char *msg, size_t len)
{
	const struct camera_ops *ops = NULL;
	const char *path = "";
	struct camera *cam;
	int err;

	if (!uri || !out)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "camera: no camera given");
	for (size_t b = 0; b < N_BACKENDS; b++) {
		size_t n = strlen(backends[b]->scheme);
		if (!strncmp(uri, backends[b]->scheme, n) &&
		    (uri[n] == ':' || uri[n] == '\0')) {
			ops = backends[b];
			path = uri[n] ? uri + n + 1 : "";
			break;
		}
	}
	if (!ops)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_INVAL,
		        "camera: unknown camera '%s' (expected "
		        "v4l2:/dev/videoN, libcamera:ID, genicam:ID or sim)",
		        uri);
	cam = calloc(1, sizeof(*cam));
	if (!cam)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "camera: out of memory");
	cam->ops = ops;
	if (opts)
		cam->opts = *opts;
	if (!cam->opts.buffers)
		cam->opts.buffers = 4;
	err = done(cam, ops->open(cam, path));
	if (err) {
		ogm_errmsg_set(msg, len, err, "%s", cam->errmsg);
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

const char *camera_errmsg(const struct camera *cam)
{
	return cam ? cam->errmsg : "camera: no camera";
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
	begin(cam);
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
	    (uint64_t)y + h > cam->info.max_height)
		return camera_fail(cam, OGM_ERR_RANGE,
		                   "camera: ROI %ux%u+%u+%u outside the %ux%u "
		                   "sensor",
		                   w, h, x, y, cam->info.max_width,
		                   cam->info.max_height);
	return done(cam, cam->ops->set_roi(cam, x, y, w, h));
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

	if (!cam)
		return OGM_ERR_INVAL;
	begin(cam);
	if (fmt < CAMERA_FMT_AUTO || fmt > CAMERA_FMT_YUYV)
		return camera_fail(cam, OGM_ERR_INVAL,
		                   "camera: unknown pixel format %d", (int)fmt);
	err = cam->ops->set_format(cam, fmt);
	if (err)
		return done(cam, err);
	/* a new format may have another bit depth and sensor model */
	cam->base = cam->info.sensor;
	apply_gain(cam);
	return OGM_OK;
}

int camera_set_gain(struct camera *cam, double gain)
{
	int err;

	if (!cam)
		return OGM_ERR_INVAL;
	begin(cam);
	if (!(gain > 0) || !isfinite(gain))
		return camera_fail(cam, OGM_ERR_INVAL, "camera: gain %g", gain);
	err = cam->ops->set_gain(cam, gain);
	if (err)
		return done(cam, err);
	cam->gain = gain;
	apply_gain(cam);
	return OGM_OK;
}

int camera_set_exposure(struct camera *cam, uint32_t exposure_us,
                        uint32_t *actual_us)
{
	uint32_t actual = exposure_us;
	int err;

	if (!cam)
		return OGM_ERR_INVAL;
	begin(cam);
	if (!exposure_us)
		return camera_fail(cam, OGM_ERR_INVAL, "camera: exposure 0 us");
	err = cam->ops->set_exposure(cam, exposure_us, &actual);
	if (err)
		return done(cam, err);
	cam->exposure_us = actual;
	if (actual_us)
		*actual_us = actual;
	return OGM_OK;
}

int camera_arm(struct camera *cam, const struct camera_arming *arm)
{
	if (!cam)
		return OGM_ERR_INVAL;
	begin(cam);
	if (!arm || !arm->exposure_us || arm->mode < CAMERA_TRIGGER_NONE ||
	    arm->mode > CAMERA_TRIGGER_LEVEL)
		return camera_fail(cam, OGM_ERR_INVAL,
		                   "camera: arm without an exposure or with an "
		                   "unknown trigger mode");
	return done(cam, cam->ops->arm(cam, arm));
}

int camera_wait_frame(struct camera *cam, int64_t timeout_us,
                      struct camera_frame *frame)
{
	int err;

	if (!cam)
		return OGM_ERR_INVAL;
	begin(cam);
	if (!frame || timeout_us < 0)
		return camera_fail(cam, OGM_ERR_INVAL,
		                   "camera: wait without a frame or timeout");
	memset(frame, 0, sizeof(*frame));
	frame->trigger_start_us = frame->trigger_end_us = -1;
	err = cam->ops->wait(cam, timeout_us, frame);
	if (err == OGM_ERR_TIMEOUT)
		cam->stats.timeouts++;
	if (err) {
		camera_frame_clear(frame);
		return done(cam, err);
	}
	cam->stats.frames++;
	return OGM_OK;
}

int camera_capture(struct camera *cam, struct camera_frame *frame)
{
	struct camera_arming arm;
	int err;

	if (!cam)
		return OGM_ERR_INVAL;
	begin(cam);
	if (!frame)
		return camera_fail(cam, OGM_ERR_INVAL,
		                   "camera: capture without a frame");
	if (!cam->exposure_us)
		return camera_fail(
		        cam, OGM_ERR_STATE,
		        "camera: capture before an exposure was set");
	arm.seq = cam->next_seq++;
	arm.exposure_us = cam->exposure_us;
	arm.mode = CAMERA_TRIGGER_NONE;
	err = camera_arm(cam, &arm);
	if (err)
		return err;
	return camera_wait_frame(
	        cam, camera_frame_timeout_us(cam, cam->exposure_us), frame);
}

int camera_controls(struct camera *cam, struct camera_control *out, size_t max,
                    size_t *count)
{
	if (!cam || !count || (max && !out))
		return OGM_ERR_INVAL;
	begin(cam);
	if (!cam->ops->controls)
		return done(cam, camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                             "%s: the backend has no controls",
		                             cam->ops->scheme));
	if (max)
		memset(out, 0, max * sizeof(*out));
	return done(cam, cam->ops->controls(cam, out, max, count));
}

int camera_get_control(struct camera *cam, const char *name,
                       struct camera_control *out)
{
	if (!cam || !name || !out)
		return OGM_ERR_INVAL;
	begin(cam);
	if (!cam->ops->get_control)
		return done(cam, camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                             "%s: the backend has no controls",
		                             cam->ops->scheme));
	memset(out, 0, sizeof(*out));
	return done(cam, cam->ops->get_control(cam, name, out));
}

int camera_set_control(struct camera *cam, const char *name, const char *value)
{
	if (!cam || !name || !value)
		return OGM_ERR_INVAL;
	begin(cam);
	if (!cam->ops->set_control)
		return done(cam, camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                             "%s: the backend has no controls",
		                             cam->ops->scheme));
	return done(cam, cam->ops->set_control(cam, name, value));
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
