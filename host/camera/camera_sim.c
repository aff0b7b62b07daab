/* camera_sim.c - the ogm-sim camera (common/sim_endpoint.h CAMERA messages)
 *
 * Over the host's one endpoint connection (simlink.h). The simulated
 * camera exposes only on the controller's trigger pin, like the rig's
 * machine-vision camera: camera_arm() sends ARM{seq, exposure, mode, ROI},
 * the controller fires, the sim renders and sends FRAME during a WAIT, and
 * camera_wait_frame() takes it from simlink's queue. One arm is
 * outstanding at a time (re-arming sends DISARM first), so any FRAME whose
 * seq is not the armed one is stale and discarded.
 *
 * Timeouts are in the sim's virtual time (clock.h).
 */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/internal.h"
#include "camera/pixfmt.h" // pixfmt_sensor_default
#include "link/clock.h"    // clock_now_us, clock_wait
#include "link/simlink.h"  // simlink_request, simlink_take_frame
#include "util/log.h"
#include "ogm_err.h"

struct simcam_host {
	struct simlink *sl;
	struct clock *clock;
	uint32_t readout_us;
	uint32_t roi_x, roi_y, roi_w, roi_h;
	int armed; /* an ARM is outstanding */
	struct camera_arming arm;
	uint32_t exposure_us;   /* the last exposure set, 0 none yet */
	int have_frame_no;      /* last_frame_no valid */
	uint32_t last_frame_no; /* for drop counting */
};

static int sim_info(struct camera *cam, struct simcam_host *h)
{
	uint8_t req[SIM_ENDPOINT_HEADER];
	struct simlink_msg ans = {0};
	struct sim_endpoint_camera_info ci;
	struct camera_sensor *s = &cam->info.sensor;
	int err;

	err = simlink_request(
	        h->sl, req,
	        sim_endpoint_enc_empty(req, SIM_ENDPOINT_CAMERA_INFO_GET), &ans,
	        NULL, 0);
	if (!err && (ans.type != SIM_ENDPOINT_CAMERA_INFO ||
	             sim_endpoint_dec_camera_info(&ci, ans.payload, ans.len)))
		err = OGM_ERR_FRAME;
	simlink_msg_clear(&ans);
	if (err)
		return camera_fail(cam, err,
		                   "camera sim: CAMERA_INFO failed: %s",
		                   ogm_strerror(err));
	if (ci.bit_depth < 8 || ci.bit_depth > 16 || !(ci.gain_e_per_dn > 0) ||
	    !ci.max_width || !ci.max_height)
		return camera_fail(cam, OGM_ERR_FORMAT,
		                   "camera sim: implausible CAMERA_INFO (%u "
		                   "bits, gain %g, %ux%u)",
		                   ci.bit_depth, ci.gain_e_per_dn, ci.max_width,
		                   ci.max_height);
	snprintf(cam->info.uri, sizeof(cam->info.uri), "sim");
	snprintf(cam->info.name, sizeof(cam->info.name), "%s", ci.name);
	snprintf(cam->info.driver, sizeof(cam->info.driver), "sim");
	cam->info.max_width = ci.max_width;
	cam->info.max_height = ci.max_height;
	cam->info.has_exposure_control = 1;
	cam->info.has_hw_trigger = 1;
	cam->info.has_raw = ci.response == SIM_ENDPOINT_RESPONSE_LINEAR;
	cam->info.min_exposure_us = ci.min_exposure_us;
	cam->info.max_exposure_us = ci.max_exposure_us;
	pixfmt_sensor_default(s, ci.bit_depth);
	s->gain_e_per_dn = ci.gain_e_per_dn;
	s->read_noise_dn = ci.read_noise_e / ci.gain_e_per_dn;
	s->black_level_dn = ci.black_level_dn;
	s->full_well_e = ci.full_well_e;
	s->dark_current_e_s = ci.dark_current_e_s;
	/* The ADC clips at 2^bits - 1, the well possibly earlier. */
	if (ci.full_well_e > 0 &&
	    ci.full_well_e / ci.gain_e_per_dn + ci.black_level_dn <
	            s->white_level_dn)
		s->white_level_dn =
		        ci.full_well_e / ci.gain_e_per_dn + ci.black_level_dn;
	s->measured = 1;
	if (ci.response != SIM_ENDPOINT_RESPONSE_LINEAR) {
		/* An 8-bit non-linear camera: the gain and read noise are
		 * the ADC's, behind the tone curve, so they say nothing
		 * about the codes; only the code range is known. Its frames
		 * go through a response curve (response.h), not hdr_merge. */
		pixfmt_sensor_default(s, 8);
		s->measured = 0;
	}
	h->readout_us = ci.readout_us;
	log_debug("camera sim: %s, %ux%u, %u bits, %.3g e-/DN, read noise "
	          "%.3g DN, black %g, white %g",
	          ci.name, ci.max_width, ci.max_height, ci.bit_depth,
	          s->gain_e_per_dn, s->read_noise_dn, s->black_level_dn,
	          s->white_level_dn);
	return OGM_OK;
}

static int sim_open(struct camera *cam, const char *path)
{
	struct simcam_host *h;
	int err;

	if (path[0])
		return camera_fail(cam, OGM_ERR_INVAL,
		                   "camera sim: takes no path (got 'sim:%s')",
		                   path);
	if (!cam->opts.sim || !cam->opts.clock)
		return camera_fail(cam, OGM_ERR_NODEV,
		                   "camera sim: needs the ogm-sim connection "
		                   "and its clock (run against `ogm-sim "
		                   "serve`)");
	h = calloc(1, sizeof(*h));
	if (!h)
		return camera_fail(cam, OGM_ERR_NOMEM,
		                   "camera sim: out of memory");
	h->sl = cam->opts.sim;
	h->clock = cam->opts.clock;
	cam->priv = h;
	err = sim_info(cam, h);
	if (err) {
		free(h);
		cam->priv = NULL;
		return err;
	}
	h->roi_w = cam->info.max_width;
	h->roi_h = cam->info.max_height;
	return OGM_OK;
}

static int sim_disarm(struct simcam_host *h)
{
	uint8_t req[SIM_ENDPOINT_HEADER];
	struct simlink_msg ans = {0};
	int err;

	err = simlink_request(h->sl, req,
	                      sim_endpoint_enc_empty(req, SIM_ENDPOINT_DISARM),
	                      &ans, NULL, 0);
	simlink_msg_clear(&ans);
	simlink_drop_frames(h->sl);
	h->armed = 0;
	return err;
}

static void sim_close(struct camera *cam)
{
	struct simcam_host *h = cam->priv;

	if (!h)
		return;
	if (h->armed)
		sim_disarm(h);
	free(h);
}

static int sim_set_roi(struct camera *cam, uint32_t x, uint32_t y, uint32_t w,
                       uint32_t h_)
{
	struct simcam_host *h = cam->priv;

	h->roi_x = x;
	h->roi_y = y;
	h->roi_w = w;
	h->roi_h = h_;
	return OGM_OK;
}

/* The sim centres its ROI; an off-centre one is cut from the full frame. */
static int roi_centred(const struct camera *cam, const struct simcam_host *h)
{
	return h->roi_x == (cam->info.max_width - h->roi_w) / 2 &&
	       h->roi_y == (cam->info.max_height - h->roi_h) / 2;
}

static int sim_set_format(struct camera *cam, enum camera_pixfmt fmt)
{
	if (fmt == CAMERA_FMT_AUTO || fmt == CAMERA_FMT_RGB)
		return OGM_OK;
	return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
	                   "camera sim: delivers RGB only");
}

static int sim_set_gain(struct camera *cam, double gain)
{
	if (gain == 1.0)
		return OGM_OK;
	return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
	                   "camera sim: fixed gain (asked for %g)", gain);
}

static int sim_set_exposure(struct camera *cam, uint32_t us, uint32_t *actual)
{
	if ((cam->info.min_exposure_us && us < cam->info.min_exposure_us) ||
	    (cam->info.max_exposure_us && us > cam->info.max_exposure_us))
		return camera_fail(
		        cam, OGM_ERR_RANGE,
		        "camera sim: exposure %u us outside %u..%u us", us,
		        cam->info.min_exposure_us, cam->info.max_exposure_us);
	((struct simcam_host *)cam->priv)->exposure_us = us;
	*actual = us;
	return OGM_OK;
}

static int sim_arm(struct camera *cam, const struct camera_arming *arm)
{
	struct simcam_host *h = cam->priv;
	uint8_t req[SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PAYLOAD_MAX];
	struct sim_endpoint_arm a;
	struct simlink_msg ans = {0};
	char text[SIM_ENDPOINT_TEXT_MAX + 1] = "";
	int err;

	if (arm->mode == CAMERA_TRIGGER_NONE)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "camera sim: exposes only on the "
		                   "controller's trigger (arm with PULSE or "
		                   "LEVEL)");
	if (h->armed) {
		err = sim_disarm(h);
		if (err)
			return camera_fail(cam, err, "camera sim: DISARM: %s",
			                   simlink_errmsg(h->sl));
	}
	a.seq = arm->seq;
	a.exposure_us = arm->exposure_us;
	a.mode = arm->mode == CAMERA_TRIGGER_LEVEL ? SIM_ENDPOINT_TRIG_LEVEL
	                                           : SIM_ENDPOINT_TRIG_PULSE;
	if (roi_centred(cam, h)) {
		a.width = h->roi_w;
		a.height = h->roi_h;
	} else {
		a.width = a.height = 0;
	}
	err = simlink_request(h->sl, req, sim_endpoint_enc_arm(req, &a), &ans,
	                      text, sizeof(text));
	simlink_msg_clear(&ans);
	if (err)
		return camera_fail(cam, err, "camera sim: ARM refused: %s%s%s",
		                   ogm_strerror(err), text[0] ? ": " : "",
		                   text);
	h->armed = 1;
	h->arm = *arm;
	return OGM_OK;
}

/* Copy (and if needed crop) a FRAME's pixels into frame->data. */
static int take_pixels(struct camera *cam, const struct simcam_host *h,
                       const struct sim_endpoint_frame *f,
                       struct camera_frame *frame)
{
	uint32_t x0 = 0, y0 = 0, w = f->width, hh = f->height;
	size_t n;

	if (f->width != h->roi_w || f->height != h->roi_h) {
		if (f->width != cam->info.max_width ||
		    f->height != cam->info.max_height)
			return camera_fail(cam, OGM_ERR_FORMAT,
			                   "camera sim: frame %ux%u, expected "
			                   "%ux%u",
			                   f->width, f->height, h->roi_w,
			                   h->roi_h);
		x0 = h->roi_x;
		y0 = h->roi_y;
		w = h->roi_w;
		hh = h->roi_h;
	}
	n = (size_t)w * hh * 3;
	frame->data = malloc(n * sizeof(uint16_t));
	if (!frame->data)
		return camera_fail(
		        cam, OGM_ERR_NOMEM,
		        "camera sim: out of memory for a %ux%u frame", w, hh);
	for (uint32_t y = 0; y < hh; y++) {
		size_t src = ((size_t)(y + y0) * f->width + x0) * 3;
		uint16_t *dst = frame->data + (size_t)y * w * 3;
		for (size_t i = 0; i < (size_t)w * 3; i++)
			dst[i] = sim_endpoint_frame_px(f, src + i);
	}
	frame->width = w;
	frame->height = hh;
	return OGM_OK;
}

/* Exposures match when within 1% or 100 us (the sim's own rounding). */
static int exposure_matches(uint32_t want, uint32_t got)
{
	uint32_t d = want > got ? want - got : got - want;
	return d <= 100 || d * 100u <= want;
}

static int handle_frame(struct camera *cam, struct simcam_host *h,
                        const struct simlink_msg *m, struct camera_frame *frame)
{
	struct sim_endpoint_frame f;
	int err;

	if (sim_endpoint_dec_frame(&f, m->payload, m->len)) {
		log_warn("camera sim: malformed FRAME (%u bytes) ignored",
		         m->len);
		cam->stats.discarded++;
		return 1;
	}
	if (h->have_frame_no && f.frame_no != h->last_frame_no + 1)
		cam->stats.drops += f.frame_no - h->last_frame_no - 1;
	h->have_frame_no = 1;
	h->last_frame_no = f.frame_no;
	if (f.seq != h->arm.seq) {
		log_debug("camera sim: stale frame seq %u (armed %u) dropped",
		          f.seq, h->arm.seq);
		cam->stats.discarded++;
		return 1;
	}
	h->armed = 0;
	if (!exposure_matches(h->arm.exposure_us, f.exposure_us)) {
		/* The retake is the caller's; the log keeps what was off. */
		log_warn("camera sim: frame %u exposed %u us, armed %u us: "
		         "dropped (retake)",
		         f.seq, f.exposure_us, h->arm.exposure_us);
		cam->stats.discarded++;
		return camera_fail(cam, OGM_ERR_DROPPED,
		                   "camera sim: frame %u exposed %u us, armed "
		                   "%u us",
		                   f.seq, f.exposure_us, h->arm.exposure_us);
	}
	err = take_pixels(cam, h, &f, frame);
	if (err)
		return err;
	frame->channels = 3;
	frame->bit_depth = f.bit_depth;
	frame->encoding =
	        cam->info.has_raw ? CAMERA_ENC_LINEAR : CAMERA_ENC_NONLINEAR;
	frame->seq = f.seq;
	frame->driver_seq = f.frame_no;
	frame->exposure_us = f.exposure_us;
	frame->exposure_reported = 1;
	frame->timestamp_us = (int64_t)clock_now_us(h->clock);
	frame->trigger_start_us = (int64_t)f.trig_start_us;
	frame->trigger_end_us = (int64_t)f.trig_end_us;
	return OGM_OK;
}

static int sim_wait(struct camera *cam, int64_t timeout_us,
                    struct camera_frame *frame)
{
	struct simcam_host *h = cam->priv;
	uint64_t deadline = clock_now_us(h->clock) + (uint64_t)timeout_us;

	if (!h->armed)
		return camera_fail(cam, OGM_ERR_STATE,
		                   "camera sim: wait without an arm");
	for (;;) {
		struct simlink_msg m = {0};
		int err;

		while (simlink_take_frame(h->sl, &m) == 1) {
			err = handle_frame(cam, h, &m, frame);
			simlink_msg_clear(&m);
			if (err <= 0)
				return err;
		}
		uint64_t now = clock_now_us(h->clock);
		if (now >= deadline)
			break;
		if ((err = camera_keepalive(cam)))
			return err;
		err = clock_wait(h->clock, NULL, 0,
		                 camera_wait_step(cam, now, deadline));
		if (err < 0)
			return err;
	}
	return camera_fail(cam, OGM_ERR_TIMEOUT,
	                   "camera sim: no frame for seq %u within %lld us",
	                   h->arm.seq, (long long)timeout_us);
}

static int64_t sim_overhead(const struct camera *cam, uint32_t exposure_us)
{
	const struct simcam_host *h = cam->priv;
	(void)exposure_us;
	return h->readout_us ? h->readout_us : 100000;
}

/* ---- controls (`ogm camera`): what the simulated camera has ----------- */

enum { SIM_CTL_EXPOSURE, SIM_CTL_GAIN, SIM_CTL_FORMAT, SIM_CTL_BITS, SIM_NCTL };

static void sim_control(const struct camera *cam, int i,
                        struct camera_control *c)
{
	const struct simcam_host *h = cam->priv;
	const struct camera_info *ci = &cam->info;

	memset(c, 0, sizeof *c);
	switch (i) {
	case SIM_CTL_EXPOSURE: /* per frame: the next one uses it */
		snprintf(c->name, sizeof c->name, "exposure_time");
		c->type = CAMERA_CTRL_INT;
		if (h->exposure_us)
			snprintf(c->value, sizeof c->value, "%u",
			         h->exposure_us);
		snprintf(c->min, sizeof c->min, "%u", ci->min_exposure_us);
		snprintf(c->max, sizeof c->max, "%u", ci->max_exposure_us);
		snprintf(c->step, sizeof c->step, "1");
		snprintf(c->unit, sizeof c->unit, "us");
		c->writable = 1;
		break;
	case SIM_CTL_GAIN:
		snprintf(c->name, sizeof c->name, "gain");
		c->type = CAMERA_CTRL_FLOAT;
		snprintf(c->value, sizeof c->value, "1");
		snprintf(c->min, sizeof c->min, "1");
		snprintf(c->max, sizeof c->max, "1");
		break;
	case SIM_CTL_FORMAT:
		snprintf(c->name, sizeof c->name, "pixel_format");
		c->type = CAMERA_CTRL_ENUM;
		snprintf(c->value, sizeof c->value, "RGB16");
		snprintf(c->choices, sizeof c->choices, "RGB16");
		break;
	default:
		snprintf(c->name, sizeof c->name, "sensor_bits");
		c->type = CAMERA_CTRL_INT;
		snprintf(c->value, sizeof c->value, "%u", ci->sensor.bit_depth);
		break;
	}
}

static int sim_controls(struct camera *cam, struct camera_control *out,
                        size_t max, size_t *count)
{
	for (int i = 0; i < SIM_NCTL && (size_t)i < max; i++)
		sim_control(cam, i, &out[i]);
	*count = SIM_NCTL;
	return OGM_OK;
}

static int sim_find(struct camera *cam, const char *name,
                    struct camera_control *c)
{
	for (int i = 0; i < SIM_NCTL; i++) {
		sim_control(cam, i, c);
		if (!strcmp(c->name, name))
			return OGM_OK;
	}
	return camera_fail(cam, OGM_ERR_NOT_FOUND,
	                   "camera sim: no control '%s' (exposure_time, gain, "
	                   "pixel_format, sensor_bits)",
	                   name);
}

static int sim_get_control(struct camera *cam, const char *name,
                           struct camera_control *out)
{
	return sim_find(cam, name, out);
}

static int sim_set_control(struct camera *cam, const char *name,
                           const char *value)
{
	struct camera_control c;
	char *end = NULL;
	unsigned long v;
	uint32_t actual;
	int err = sim_find(cam, name, &c);

	if (err)
		return err;
	if (!c.writable)
		return strcmp(value, c.value)
		               ? camera_fail(cam, OGM_ERR_RANGE,
		                             "camera sim: %s is fixed at %s",
		                             name, c.value)
		               : OGM_OK;
	errno = 0;
	v = strtoul(value, &end, 10);
	if (errno || end == value || *end || v > UINT32_MAX)
		return camera_fail(cam, OGM_ERR_RANGE,
		                   "camera sim: exposure_time wants whole "
		                   "microseconds, not '%s'",
		                   value);
	return sim_set_exposure(cam, (uint32_t)v, &actual);
}

const struct camera_ops camera_sim_ops = {
        .scheme = "sim",
        .list = NULL,
        .open = sim_open,
        .close = sim_close,
        .set_roi = sim_set_roi,
        .set_format = sim_set_format,
        .set_gain = sim_set_gain,
        .set_exposure = sim_set_exposure,
        .arm = sim_arm,
        .wait = sim_wait,
        .overhead_us = sim_overhead,
        .controls = sim_controls,
        .get_control = sim_get_control,
        .set_control = sim_set_control,
};
