/* camctl.c - arming, trigger and frame timing of the simulated camera */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "camctl.h"
#include "common/number.h" // ogm_number_parse
#include "ogm_err.h"
#include "sample.h" // struct sample

#define PENDING_MAX 8 /* frames in readout at once */

struct pending {
	struct sim_endpoint_frame meta;
	struct simcam_scene scene;
	uint64_t ready_us;
};

struct camctl {
	struct camctl_params par;
	struct camctl_ops ops;
	void *ctx;
	struct sample *sample;
	struct sim_endpoint_arm q[SIM_ENDPOINT_ARM_QUEUE];
	unsigned qn;
	/* the exposure in progress */
	int exposing;
	struct sim_endpoint_arm cur;
	uint32_t cur_exposure_us;  /* exposure the camera applies */
	uint64_t start_us, end_us; /* end_us: pulse mode, else UINT64_MAX */
	uint64_t trig_start_us, trig_end_us; /* rig time */
	double integral0;
	struct simcam_scene scene;
	int trig_level;
	uint32_t last_exposure_us; /* for the stale fault; 0 none yet */
	uint32_t frame_no;
	struct pending pend[PENDING_MAX];
	unsigned npend;
	uint16_t *rgb;
	/* faults */
	uint32_t drop_n, late_n, stale_n;
	uint32_t other_n[CAMCTL_N_OTHER];
	uint64_t late_us;
	struct camctl_stats st;
};

void camctl_params_default(struct camctl_params *p)
{
	memset(p, 0, sizeof(*p));
	p->max_width = 512;
	p->max_height = 512;
	p->seed = 1;
	p->readout_us = 30000;
	sensor_model_default(&p->sensor, 14);
	simcam_optics_default(&p->optics);
}

static int parse_num(const char *s, double *out)
{
	return ogm_number_parse(s, out) ? OGM_ERR_INVAL : OGM_OK;
}

static int parse_colour(struct simcam_optics *o, const char *value)
{
	if (!strcmp(value, "default")) {
		simcam_optics_colour_default(o);
		return OGM_OK;
	}
	double m[9];
	if (!strcmp(value, "identity")) {
		for (int i = 0; i < 9; i++)
			m[i] = i % 4 == 0;
	} else {
		const char *p = value;
		for (int i = 0; i < 9; i++) {
			char *end;
			m[i] = strtod(p, &end);
			if (end == p || !isfinite(m[i]) ||
			    *end != (i == 8 ? 0 : ','))
				return OGM_ERR_INVAL;
			p = end + 1;
		}
	}
	o->has_colour = 1;
	for (int i = 0; i < 9; i++)
		o->colour[i / 3][i % 3] = m[i];
	return OGM_OK;
}

int camctl_option(struct camctl_params *p, const char *name, const char *value)
{
	static const char *const names[] = {
	        "gain",      "read-noise", "dark-current", "black",
	        "full-well", "prnu",       "dsnu",         "gamma"};
	struct sensor_model *m = &p->sensor;
	double *const dst[] = {&m->gain_e_per_dn, &m->read_noise_e,
	                       &m->dark_e_per_s,  &m->black_level_dn,
	                       &m->full_well_e,   &m->prnu,
	                       &m->dsnu_e,        &m->response_gamma};
	if (!name || !value)
		return OGM_ERR_INVAL;
	if (!strcmp(name, "colour"))
		return parse_colour(&p->optics, value);
	for (size_t i = 0; i < sizeof(names) / sizeof(names[0]); i++)
		if (!strcmp(name, names[i]))
			return parse_num(value, dst[i]);
	return OGM_ERR_NOT_FOUND;
}

struct camctl *camctl_new(const struct camctl_params *p,
                          const struct camctl_ops *ops, void *ctx)
{
	if (p->max_width <= 0 || p->max_height <= 0 ||
	    p->max_width > SIM_ENDPOINT_FRAME_DIM_MAX ||
	    p->max_height > SIM_ENDPOINT_FRAME_DIM_MAX ||
	    sensor_model_check(&p->sensor) != OGM_OK)
		return NULL;
	struct camctl *c = calloc(1, sizeof(*c));
	if (!c)
		return NULL;
	c->rgb = malloc((size_t)p->max_width * p->max_height * 3 *
	                sizeof(uint16_t));
	if (!c->rgb) {
		free(c);
		return NULL;
	}
	c->par = *p;
	c->ops = *ops;
	c->ctx = ctx;
	c->end_us = UINT64_MAX;
	return c;
}

void camctl_free(struct camctl *c)
{
	if (!c)
		return;
	free(c->rgb);
	free(c);
}

void camctl_set_sample(struct camctl *c, struct sample *s)
{
	c->sample = s;
}

int camctl_arm(struct camctl *c, const struct sim_endpoint_arm *a)
{
	if (a->mode != SIM_ENDPOINT_TRIG_PULSE &&
	    a->mode != SIM_ENDPOINT_TRIG_LEVEL)
		return OGM_ERR_INVAL;
	if (a->exposure_us == 0 && a->mode == SIM_ENDPOINT_TRIG_PULSE)
		return OGM_ERR_INVAL;
	if (a->width > (uint32_t)c->par.max_width ||
	    a->height > (uint32_t)c->par.max_height ||
	    (a->width == 0) != (a->height == 0))
		return OGM_ERR_INVAL;
	if (c->qn == SIM_ENDPOINT_ARM_QUEUE)
		return OGM_ERR_BUSY;
	c->q[c->qn++] = *a;
	c->st.armed++;
	return OGM_OK;
}

void camctl_disarm(struct camctl *c)
{
	c->qn = 0;
}

unsigned camctl_armed(const struct camctl *c)
{
	return c->qn;
}

static void start_exposure(struct camctl *c, uint64_t t)
{
	c->cur = c->q[0];
	memmove(c->q, c->q + 1, (c->qn - 1) * sizeof(c->q[0]));
	c->qn--;
	uint32_t e = c->cur.exposure_us;
	if (c->stale_n && c->last_exposure_us &&
	    c->cur.mode == SIM_ENDPOINT_TRIG_PULSE) {
		c->stale_n--;
		if (e != c->last_exposure_us)
			c->st.stale++;
		e = c->last_exposure_us; /* the update never reached it */
	}
	c->cur_exposure_us = e;
	c->exposing = 1;
	c->start_us = c->trig_start_us = t;
	c->trig_end_us = t;
	c->end_us = c->cur.mode == SIM_ENDPOINT_TRIG_PULSE ? t + e : UINT64_MAX;
	c->integral0 = c->ops.shutter_integral(c->ctx, t);
	memset(&c->scene, 0, sizeof(c->scene));
	c->ops.scene(c->ctx, &c->scene, t);
	c->ops.strobe(c->ctx, 1, t);
}

static void end_exposure(struct camctl *c, uint64_t t)
{
	c->exposing = 0;
	c->end_us = UINT64_MAX;
	c->ops.strobe(c->ctx, 0, t);
	uint64_t used = t - c->start_us;
	if (c->cur.mode == SIM_ENDPOINT_TRIG_PULSE)
		c->last_exposure_us = c->cur_exposure_us;
	c->frame_no++;
	if (c->drop_n) {
		c->drop_n--;
		c->st.dropped++;
		return;
	}
	if (c->npend == PENDING_MAX) {
		c->st.dropped++; /* readout overrun */
		return;
	}
	struct pending *p = &c->pend[c->npend++];
	double open =
	        used ? (c->ops.shutter_integral(c->ctx, t) - c->integral0) /
	                        (double)used
	             : 0;
	p->scene = c->scene;
	p->scene.exposure_s = (double)used / 1e6;
	p->scene.shutter_open = open < 0 ? 0 : open > 1 ? 1 : open;
	p->ready_us = t + c->par.readout_us;
	if (c->late_n) {
		c->late_n--;
		c->st.late++;
		p->ready_us += c->late_us;
	}
	struct sim_endpoint_frame *m = &p->meta;
	memset(m, 0, sizeof(*m));
	m->seq = c->cur.seq;
	m->exposure_us = (uint32_t)used;
	m->trig_start_us = c->ops.ctrl_time(c->ctx, c->trig_start_us);
	m->trig_end_us =
	        c->ops.ctrl_time(c->ctx, c->trig_level ? t : c->trig_end_us);
	m->width = c->cur.width ? c->cur.width : (uint32_t)c->par.max_width;
	m->height = c->cur.height ? c->cur.height : (uint32_t)c->par.max_height;
	m->channels = 3;
	m->bit_depth = (uint32_t)sensor_output_bits(&c->par.sensor);
	m->frame_no = c->frame_no;
}

void camctl_trigger(struct camctl *c, int level, uint64_t t_us)
{
	level = !!level;
	if (level == c->trig_level)
		return;
	c->trig_level = level;
	if (level) {
		c->st.triggers++;
		if (c->exposing || !c->qn) {
			c->st.unarmed++; /* busy or not armed: no exposure */
			return;
		}
		start_exposure(c, t_us);
		return;
	}
	if (!c->exposing)
		return;
	c->trig_end_us = t_us;
	if (c->cur.mode == SIM_ENDPOINT_TRIG_LEVEL)
		end_exposure(c, t_us);
}

int camctl_exposure(const struct camctl *c, struct sim_endpoint_arm *arm,
                    uint32_t *exposure_us, uint64_t *start_us)
{
	if (!c->exposing)
		return 0;
	*arm = c->cur;
	*exposure_us =
	        c->cur.mode == SIM_ENDPOINT_TRIG_PULSE ? c->cur_exposure_us : 0;
	*start_us = c->start_us;
	return 1;
}

uint64_t camctl_next_event_us(const struct camctl *c)
{
	uint64_t t = c->exposing ? c->end_us : UINT64_MAX;
	for (unsigned i = 0; i < c->npend; i++)
		if (c->pend[i].ready_us < t)
			t = c->pend[i].ready_us;
	return t;
}

static void deliver(struct camctl *c, unsigned i)
{
	struct pending p = c->pend[i];
	memmove(c->pend + i, c->pend + i + 1,
	        (c->npend - i - 1) * sizeof(c->pend[0]));
	c->npend--;
	/* The noise is seeded by the ARM's seq, not by frame_no: the host
	 * numbers an exposure by what it is (pass, direction, exposure,
	 * retake), so a capture killed and resumed any number of times gets
	 * the same pixels as an uninterrupted one, although this camera's
	 * frame counter also counted the frames of the killed runs. */
	int r = c->sample
	                ? simcam_capture(c->sample, &c->par.optics,
	                                 &c->par.sensor, &p.scene,
	                                 (int)p.meta.width, (int)p.meta.height,
	                                 c->par.seed, p.meta.seq, c->rgb)
	                : OGM_ERR_INVAL;
	if (r != OGM_OK) {
		c->st.render_errors++;
		return;
	}
	c->st.frames++;
	c->ops.frame(c->ctx, &p.meta, c->rgb);
}

void camctl_advance_to(struct camctl *c, uint64_t t_us)
{
	for (;;) {
		uint64_t te = c->exposing ? c->end_us : UINT64_MAX;
		unsigned best = c->npend;
		uint64_t tr = UINT64_MAX;
		for (unsigned i = 0; i < c->npend; i++)
			if (c->pend[i].ready_us < tr) {
				tr = c->pend[i].ready_us;
				best = i;
			}
		if (te <= t_us && te <= tr)
			end_exposure(c, te);
		else if (tr <= t_us)
			deliver(c, best);
		else
			return;
	}
}

void camctl_fault_drop(struct camctl *c, uint32_t n)
{
	c->drop_n += n;
}

void camctl_fault_late(struct camctl *c, uint32_t n, uint64_t late_us)
{
	c->late_n += n;
	c->late_us = late_us;
}

int camctl_take_late(struct camctl *c, uint64_t *late_us)
{
	if (!c->late_n)
		return 0;
	c->late_n--;
	c->st.late++;
	*late_us = c->late_us;
	return 1;
}

void camctl_fault_other(struct camctl *c, enum camctl_other f, uint32_t n)
{
	c->other_n[f] += n;
}

int camctl_take_other(struct camctl *c, enum camctl_other f)
{
	if (!c->other_n[f])
		return 0;
	c->other_n[f]--;
	return 1;
}

void camctl_fault_stale(struct camctl *c, uint32_t n)
{
	c->stale_n += n;
}

void camctl_info(const struct camctl *c, struct sim_endpoint_camera_info *i)
{
	const struct sensor_model *m = &c->par.sensor;
	memset(i, 0, sizeof(*i));
	strcpy(i->name, "ogm-sim camera");
	i->gain_e_per_dn = (float)m->gain_e_per_dn;
	i->read_noise_e = (float)m->read_noise_e;
	i->full_well_e = (float)m->full_well_e;
	i->dark_current_e_s = (float)m->dark_e_per_s;
	i->black_level_dn = (uint32_t)(sensor_output_black(m) + 0.5);
	i->bit_depth = (uint32_t)sensor_output_bits(m);
	i->max_width = (uint32_t)c->par.max_width;
	i->max_height = (uint32_t)c->par.max_height;
	i->response = m->response_8bit ? SIM_ENDPOINT_RESPONSE_8BIT
	                               : SIM_ENDPOINT_RESPONSE_LINEAR;
	i->readout_us = c->par.readout_us;
	i->min_exposure_us = 10;
	i->max_exposure_us = 60000000;
}

void camctl_stats(const struct camctl *c, struct camctl_stats *s)
{
	*s = c->st;
}
