/* simrig.c - firmware core + plant + camera + faults, in virtual time */
#include <errno.h>
#include <math.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "faultscript.h"
#include "ogm_err.h"
#include "ogm_frame.h" // ogm_frame_decoder: counting host commands
#include "sample.h"
#include "sim_port.h"
#include "simrig.h"
#include "vcd.h"
#include "common/version.h" // OGM_VERSION

/* The rig at a camera trigger's rising edge; the trigger log writes it
 * with the falling edge. */
struct trigger_rec {
	int high;
	uint64_t t_on, ctrl_on;
	int32_t pos[PLANT_NAXES];
	int32_t polarizer_mdeg;
	uint32_t shutter_ppm;
	char sample[SIM_ENDPOINT_NAME_MAX + 1];
	int analyzer_in;
	int32_t analyzer_mdeg;
	uint32_t seq;         /* the ARM the camera took, 0 none */
	uint32_t mode;        /* its SIM_ENDPOINT_TRIG_* */
	uint32_t exposure_us; /* the camera's own (pulse mode) */
};

struct simrig {
	struct simrig_opts o;
	struct plant *plant;
	struct camctl *cam;
	struct faultscript *fs;
	struct vcd *vcd;
	int vcd_id[BOARD_PIN_COUNT];
	FILE *tlog; /* trigger log, or NULL */
	int tlog_err;
	struct trigger_rec trig;
	struct sample *sample;
	char sample_name[SIM_ENDPOINT_NAME_MAX + 1];
	int analyzer_in;
	int32_t analyzer_mdeg;
	struct simrig_buf link_out;   /* controller -> host bytes */
	struct simrig_buf frames_out; /* encoded FRAME messages */
	uint32_t flags;               /* NOW flags gathered during a run */
	/* link faults */
	double p_corrupt[2], p_loss[2], p_dup[2]; /* [0] rx, [1] tx */
	int host_silent;
	int link_down;
	unsigned link_epoch;
	uint64_t rng[2]; /* per direction, like the probabilities */
	/* host command counting for "on cmd" faults */
	struct ogm_frame_decoder cmd_dec;
	int last_cmd_seq;
	/* counters */
	uint64_t rx_bytes, tx_bytes;
	uint32_t frames;
	uint32_t resets_seen; /* sim_resets() at the last check */
};

/* --- byte queues ------------------------------------------------------ */

int simrig_buf_put(struct simrig_buf *b, const void *data, size_t n)
{
	if (!n)
		return OGM_OK; /* data may be NULL then (an empty queue's) */
	if (b->len + n > b->cap) {
		size_t cap = b->cap ? b->cap : 4096;
		while (cap < b->len + n)
			cap *= 2;
		uint8_t *d = realloc(b->data, cap);
		if (!d)
			return OGM_ERR_NOMEM;
		b->data = d;
		b->cap = cap;
	}
	memcpy(b->data + b->len, data, n);
	b->len += n;
	return OGM_OK;
}

void simrig_buf_consume(struct simrig_buf *b, size_t n)
{
	if (n >= b->len) {
		b->len = 0;
		return;
	}
	memmove(b->data, b->data + n, b->len - n);
	b->len -= n;
}

void simrig_buf_free(struct simrig_buf *b)
{
	free(b->data);
	memset(b, 0, sizeof(*b));
}

/* --- defaults ----------------------------------------------------------- */

void simrig_opts_default(struct simrig_opts *o)
{
	memset(o, 0, sizeof(*o));
	plant_params_default(&o->plant);
	camctl_params_default(&o->cam);
	o->sample = "white";
	o->seed = 1;
}

void simrig_axis_config(int axis, struct ogm_msg_config_axis *c)
{
	struct plant_params p;
	plant_params_default(&p);
	const struct plant_axis_params *x = &p.axis[axis];
	int32_t spr = x->steps_per_rev;
	memset(c, 0, sizeof(*c));
	c->axis = (uint8_t)axis;
	c->flags = OGM_AXIS_F_ENABLED |
	           (x->continuous ? OGM_AXIS_F_CONTINUOUS : 0);
	c->steps_per_rev = (uint32_t)spr;
	/* host/rig/rig.c: arms -1..90 / 85 deg, azimuth -1..350, others +-360 */
	double lo = -1, hi = axis == OGM_AXIS_CAMERA     ? 90
	                     : axis == OGM_AXIS_LIGHT_EL ? 85
	                     : axis == OGM_AXIS_LIGHT_AZ ? 350
	                                                 : 360;
	if (x->continuous)
		lo = -360;
	c->min_pos = (int32_t)lround(lo * spr / 360.0);
	c->max_pos = (int32_t)lround(hi * spr / 360.0);
	c->max_speed = axis == OGM_AXIS_POLARIZER ? 3200 : 4000;
	c->max_accel = axis == OGM_AXIS_POLARIZER ? 6400 : 8000;
	c->home_dir = -1;
	c->home_offset = x->switch_edge;
	c->home_travel = (uint32_t)lround(
	        (x->continuous || axis == OGM_AXIS_LIGHT_AZ ? 370 : 100) * spr /
	        360.0);
	c->home_fast = 2000;
	c->home_slow = 200;
	c->home_backoff = (uint32_t)lround(spr / 360.0);
}

int simrig_plant_option(struct plant_params *p, int backlash, const char *arg)
{
	char *end;
	unsigned long v = strtoul(arg, &end, 10), n = 3;
	if (end == arg || arg[0] == '-')
		return OGM_ERR_INVAL;
	if (backlash) {
		if (*end || v > 1000)
			return OGM_ERR_INVAL;
	} else {
		if (*end == ':') {
			const char *c = end + 1;
			n = strtoul(c, &end, 10);
			if (end == c || n < 1 || n > 100)
				return OGM_ERR_INVAL;
		}
		if (*end || v < 1 || v > 1000000)
			return OGM_ERR_INVAL;
	}
	for (int a = 0; a < PLANT_NAXES; a++) {
		if (backlash) {
			p->axis[a].backlash = (int32_t)v;
		} else {
			p->axis[a].bounce_us = (uint32_t)v;
			p->axis[a].bounce_count = (uint32_t)n;
		}
	}
	return OGM_OK;
}

void simrig_safety_config(struct ogm_msg_config_safety *c)
{
	memset(c, 0, sizeof(*c));
	c->collision_mdeg = 0;
	c->deadman_ms = 5000;
	c->settle_us = 200000;
	c->shutter_timeout_ms = 500;
}

/* --- callbacks from the core, plant and camera ---------------------------- */

static const char *pin_name(int pin, char *buf, size_t n)
{
	static const char *const fixed[] = {
	        [BOARD_PIN_ENABLE] = "enable",
	        [BOARD_PIN_SHUTTER] = "shutter",
	        [BOARD_PIN_TRIGGER] = "trigger",
	        [BOARD_PIN_LED] = "led",
	        [BOARD_PIN_ESTOP] = "estop",
	        [BOARD_PIN_SHUTTER_SENSE] = "shutter_sense",
	        [BOARD_PIN_STROBE] = "strobe",
	};
	if (pin < BOARD_PIN_DIR0)
		snprintf(buf, n, "step%d", pin - BOARD_PIN_STEP0);
	else if (pin < BOARD_PIN_ENABLE)
		snprintf(buf, n, "dir%d", pin - BOARD_PIN_DIR0);
	else if (pin >= BOARD_PIN_HOME0 && pin < BOARD_PIN_ESTOP)
		snprintf(buf, n, "home%d", pin - BOARD_PIN_HOME0);
	else
		snprintf(buf, n, "%s", fixed[pin]);
	return buf;
}

static void trace(struct simrig *r, int pin, int level, uint64_t t)
{
	if (r->vcd)
		vcd_change(r->vcd, r->vcd_id[pin], level, t);
}

/* --- trigger log ----------------------------------------------------- */

static const char trigger_log_header[] =
        "t_on_us,t_off_us,ctrl_on_us,ctrl_off_us,length_us,pos0,pos1,pos2,"
        "pos3,pos4,polarizer_mdeg,shutter_ppm,sample,analyzer_in,"
        "analyzer_mdeg,seq,exposure_us\n";

/* Taken after the camera saw the edge, so it tells whether the camera
 * started an exposure on it. */
static void trigger_rise(struct simrig *r, uint64_t t)
{
	struct trigger_rec *x = &r->trig;
	struct sim_endpoint_arm arm;
	uint64_t start;
	uint32_t e;

	memset(x, 0, sizeof(*x));
	x->high = 1;
	x->t_on = t;
	x->ctrl_on = sim_ctrl_time_us(t);
	for (int a = 0; a < PLANT_NAXES; a++)
		x->pos[a] = plant_pos(r->plant, a);
	x->polarizer_mdeg = plant_polarizer_mdeg(r->plant);
	x->shutter_ppm = (uint32_t)lround(plant_shutter_open(r->plant) * 1e6);
	snprintf(x->sample, sizeof(x->sample), "%s", r->sample_name);
	x->analyzer_in = r->analyzer_in;
	x->analyzer_mdeg = r->analyzer_mdeg;
	if (camctl_exposure(r->cam, &arm, &e, &start) && start == t) {
		x->seq = arm.seq;
		x->mode = arm.mode;
		x->exposure_us = e;
	}
}

/* A reset drops the pin too (sim_port.c), before the controller's clock
 * restarts: both edges are in the same boot's clock. */
static void trigger_fall(struct simrig *r, uint64_t t)
{
	struct trigger_rec *x = &r->trig;
	uint64_t len, e;

	if (!x->high)
		return; /* the log was opened while the pin was high */
	x->high = 0;
	len = t - x->t_on;
	/* level mode: the camera exposes while the pin is high */
	e = !x->seq                              ? 0
	    : x->mode == SIM_ENDPOINT_TRIG_LEVEL ? len
	                                         : x->exposure_us;
	if (fprintf(r->tlog,
	            "%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%" PRIu64
	            ",%" PRId32 ",%" PRId32 ",%" PRId32 ",%" PRId32 ",%" PRId32
	            ",%" PRId32 ",%" PRIu32 ",%s,%d,%" PRId32 ",%" PRIu32
	            ",%" PRIu64 "\n",
	            x->t_on, t, x->ctrl_on, sim_ctrl_time_us(t), len, x->pos[0],
	            x->pos[1], x->pos[2], x->pos[3], x->pos[4],
	            x->polarizer_mdeg, x->shutter_ppm, x->sample,
	            x->analyzer_in, x->analyzer_mdeg, x->seq, e) < 0)
		r->tlog_err = 1;
}

static int trigger_log_open(struct simrig *r, const char *path, char *err,
                            size_t errlen)
{
	r->tlog = fopen(path, "w");
	if (!r->tlog) {
		snprintf(err, errlen, "%s: cannot create the trigger log: %s",
		         path, strerror(errno));
		return OGM_ERR_IO;
	}
	/* a line per trigger, readable while the sim runs */
	setvbuf(r->tlog, NULL, _IOLBF, 0);
	if (fputs(trigger_log_header, r->tlog) < 0)
		r->tlog_err = 1;
	return OGM_OK;
}

int simrig_close_trigger_log(struct simrig *r)
{
	int e = r->tlog_err;
	if (r->tlog && fclose(r->tlog))
		e = 1;
	r->tlog = NULL;
	r->tlog_err = 0;
	return e ? OGM_ERR_IO : OGM_OK;
}

static void on_output(void *ctx, enum board_pin pin, int level, uint64_t t)
{
	struct simrig *r = ctx;
	trace(r, pin, level, t);
	if (pin != BOARD_PIN_TRIGGER) {
		plant_output(r->plant, pin, level, t);
		return;
	}
	camctl_trigger(r->cam, level, t);
	if (r->tlog && level)
		trigger_rise(r, t);
	else if (r->tlog)
		trigger_fall(r, t);
}

static void on_input(void *ctx, enum board_pin pin, int level, uint64_t t)
{
	struct simrig *r = ctx;
	trace(r, pin, level, t);
	sim_pin_set(pin, level);
}

static double steps_deg(const struct simrig *r, int axis)
{
	const struct plant_axis_params *x = &r->o.plant.axis[axis];
	return plant_pos(r->plant, axis) * 360.0 /
	       (x->steps_per_rev ? x->steps_per_rev : 1);
}

static void cam_scene(void *ctx, struct simcam_scene *sc, uint64_t t)
{
	struct simrig *r = ctx;
	(void)t;
	sc->theta_c_deg = steps_deg(r, OGM_AXIS_CAMERA);
	sc->phi_c_deg = 0;
	sc->theta_i_deg = steps_deg(r, OGM_AXIS_LIGHT_EL);
	sc->phi_i_deg = steps_deg(r, OGM_AXIS_LIGHT_AZ);
	sc->stage_deg = steps_deg(r, OGM_AXIS_STAGE);
	sc->light_pol_deg = plant_polarizer_mdeg(r->plant) / 1000.0;
	sc->analyzer_in = r->analyzer_in;
	sc->analyzer_deg = r->analyzer_mdeg / 1000.0;
}

static double cam_shutter(void *ctx, uint64_t t)
{
	struct simrig *r = ctx;
	return plant_shutter_integral(r->plant, t);
}

static void cam_strobe(void *ctx, int level, uint64_t t)
{
	struct simrig *r = ctx;
	trace(r, BOARD_PIN_STROBE, level, t);
	sim_pin_set(BOARD_PIN_STROBE, level);
}

static void cam_frame(void *ctx, const struct sim_endpoint_frame *m,
                      const uint16_t *rgb)
{
	struct simrig *r = ctx;
	uint8_t hdr[SIM_ENDPOINT_HEADER + SIM_ENDPOINT_FRAME_META];
	size_t n = (size_t)m->width * m->height * m->channels;
	sim_endpoint_enc_frame_meta(hdr, m);
	if (simrig_buf_put(&r->frames_out, hdr, sizeof(hdr)))
		return;
	size_t off = r->frames_out.len;
	/* grow once, then write little-endian in place */
	if (simrig_buf_put(&r->frames_out, rgb, 2 * n)) {
		r->frames_out.len = off - sizeof(hdr);
		return;
	}
	uint8_t *p = r->frames_out.data + off;
	for (size_t i = 0; i < n; i++) {
		p[2 * i] = (uint8_t)rgb[i];
		p[2 * i + 1] = (uint8_t)(rgb[i] >> 8);
	}
	r->frames++;
	r->flags |= SIM_ENDPOINT_NOW_FRAME;
}

static uint64_t cam_ctrl_time(void *ctx, uint64_t t)
{
	(void)ctx;
	return sim_ctrl_time_us(t);
}

/* --- link faults -------------------------------------------------------- */

static uint64_t rnd(struct simrig *r, int d)
{
	/* xorshift64*: deterministic per seed, good enough for fault odds */
	uint64_t *x = &r->rng[d];
	*x ^= *x >> 12;
	*x ^= *x << 25;
	*x ^= *x >> 27;
	return *x * 2685821657736338717ull;
}

static int chance(struct simrig *r, int d, double p)
{
	return p > 0 && (double)(rnd(r, d) >> 11) / 9007199254740992.0 < p;
}

/* Apply loss, corruption and duplication of direction d to buf[0..n),
 * appending the result to out (at most 2n bytes). */
static size_t mangle(struct simrig *r, int d, const uint8_t *buf, size_t n,
                     uint8_t *out)
{
	size_t k = 0;
	for (size_t i = 0; i < n; i++) {
		uint8_t b = buf[i];
		if (chance(r, d, r->p_loss[d]))
			continue;
		if (chance(r, d, r->p_corrupt[d]))
			b ^= (uint8_t)(1u << (rnd(r, d) % 8));
		out[k++] = b;
		if (chance(r, d, r->p_dup[d]))
			out[k++] = b;
	}
	return k;
}

static void drain_tx(struct simrig *r);

/* Count host commands as the controller receives them ("on cmd"). */
static void count_commands(struct simrig *r, const uint8_t *buf, size_t n)
{
	while (n) {
		struct ogm_frame fr;
		int got = 0;
		size_t used = ogm_frame_decode(&r->cmd_dec, buf, n, &fr, &got);
		buf += used;
		n -= used;
		if (got && fr.type == OGM_FRAME_DATA && fr.len &&
		    fr.seq != r->last_cmd_seq) {
			r->last_cmd_seq = fr.seq; /* a resend is not new */
			faultscript_command(r->fs, fr.payload[0], sim_now_us());
		}
		if (!used)
			break;
	}
}

void simrig_link_write(struct simrig *r, const uint8_t *buf, size_t n)
{
	if (r->host_silent || r->link_down || !n)
		return;
	uint8_t tmp[2 * 512];
	while (n) {
		size_t c = n > 512 ? 512 : n;
		size_t k = mangle(r, 0, buf, c, tmp);
		r->rx_bytes += k;
		sim_link_rx(tmp, k);
		count_commands(r, tmp, k);
		buf += c;
		n -= c;
	}
	drain_tx(r); /* answers made at this instant */
}

/* Move the controller's output into link_out, through the tx faults. */
static void drain_tx(struct simrig *r)
{
	uint8_t buf[512], out[1024];
	size_t n;
	while ((n = sim_link_tx(buf, sizeof(buf))) > 0) {
		if (r->link_down)
			continue; /* unplugged: the bytes are lost */
		size_t k = mangle(r, 1, buf, n, out);
		if (k) {
			simrig_buf_put(&r->link_out, out, k);
			r->tx_bytes += k;
			r->flags |= SIM_ENDPOINT_NOW_LINK;
		}
	}
}

struct simrig_buf *simrig_link_out(struct simrig *r)
{
	return &r->link_out;
}

unsigned simrig_link_epoch(const struct simrig *r)
{
	return r->link_epoch;
}

int simrig_link_down(const struct simrig *r)
{
	return r->link_down;
}

/* --- faults --------------------------------------------------------------- */

static void set_prob(struct simrig *r, double *p,
                     const struct faultscript_fault *f, int on)
{
	if (f->dir & FAULTSCRIPT_RX)
		p[0] = on ? f->prob : 0;
	if (f->dir & FAULTSCRIPT_TX)
		p[1] = on ? f->prob : 0;
	(void)r;
}

static void apply_fault(void *ctx, const struct faultscript_fault *f, int on,
                        uint64_t t)
{
	struct simrig *r = ctx;
	const struct plant_axis_params *ax =
	        f->axis >= 0 ? &r->o.plant.axis[f->axis] : NULL;
	switch (f->action) {
	case FAULTSCRIPT_LINK_CORRUPT:
		set_prob(r, r->p_corrupt, f, on);
		break;
	case FAULTSCRIPT_LINK_LOSS:
		set_prob(r, r->p_loss, f, on);
		break;
	case FAULTSCRIPT_LINK_DUP:
		set_prob(r, r->p_dup, f, on);
		break;
	case FAULTSCRIPT_LINK_DROP:
		r->link_down = on;
		if (on) {
			r->link_epoch++;
			r->flags |= SIM_ENDPOINT_NOW_LINK_DOWN;
			r->link_out.len = 0; /* in the cable: lost */
		}
		break;
	case FAULTSCRIPT_HOST_SILENT:
		r->host_silent = on;
		break;
	case FAULTSCRIPT_RESET:
		sim_reset();
		ogm_frame_decoder_init(&r->cmd_dec);
		r->last_cmd_seq = -1;
		r->flags |= SIM_ENDPOINT_NOW_RESET;
		break;
	case FAULTSCRIPT_HANG:
		sim_hang(on);
		break;
	case FAULTSCRIPT_TIMER_LATE:
		sim_delay_next_timer((uint32_t)f->arg_us);
		break;
	case FAULTSCRIPT_STALL:
		plant_set_stall(r->plant, f->axis, on);
		break;
	case FAULTSCRIPT_SWITCH_STUCK:
		plant_set_switch_stuck(r->plant, f->axis, on ? f->level : -1,
		                       t);
		break;
	case FAULTSCRIPT_SWITCH_BOUNCE:
		if (on)
			plant_set_bounce(r->plant, f->axis, (uint32_t)f->arg_us,
			                 f->n);
		else
			plant_set_bounce(r->plant, f->axis, ax->bounce_us,
			                 ax->bounce_count);
		break;
	case FAULTSCRIPT_SHUTTER_JAM:
		plant_set_shutter_jam(r->plant, on, t);
		break;
	case FAULTSCRIPT_ESTOP:
		plant_set_estop(r->plant, on, t);
		break;
	case FAULTSCRIPT_CAMERA_DROP:
		camctl_fault_drop(r->cam, f->n);
		break;
	case FAULTSCRIPT_CAMERA_LATE:
		camctl_fault_late(r->cam, f->n, f->arg_us);
		break;
	case FAULTSCRIPT_CAMERA_STALE:
		camctl_fault_stale(r->cam, f->n);
		break;
	case FAULTSCRIPT_CAMERA_REPEAT:
		camctl_fault_other(r->cam, CAMCTL_REPEAT, f->n);
		break;
	case FAULTSCRIPT_CAMERA_PIXFMT:
		camctl_fault_other(r->cam, CAMCTL_PIXFMT, f->n);
		break;
	}
}

int simrig_fault(struct simrig *r, const char *text, char *err, size_t errlen)
{
	int e = faultscript_load(r->fs, text, sim_now_us(), err, errlen);
	if (!e)
		faultscript_advance(r->fs, sim_now_us()); /* "at +0" now */
	drain_tx(r);
	return e;
}

int simrig_fault_file(struct simrig *r, const char *path, char *err,
                      size_t errlen)
{
	int e = faultscript_load_file(r->fs, path, sim_now_us(), err, errlen);
	if (!e)
		faultscript_advance(r->fs, sim_now_us());
	drain_tx(r);
	return e;
}

/* --- life cycle ------------------------------------------------------------- */

static int set_sample(struct simrig *r, const char *name)
{
	if (sample_lookup(name) != OGM_OK)
		return OGM_ERR_NOT_FOUND;
	struct sample *s = sample_new(name, r->o.seed);
	if (!s)
		return OGM_ERR_NOMEM;
	sample_free(r->sample);
	r->sample = s;
	snprintf(r->sample_name, sizeof(r->sample_name), "%s", name);
	camctl_set_sample(r->cam, s);
	return OGM_OK;
}

int simrig_new(const struct simrig_opts *o, struct simrig **out, char *err,
               size_t errlen)
{
	struct simrig *r = calloc(1, sizeof(*r));
	int e;
	*out = NULL;
	if (!r)
		return OGM_ERR_NOMEM;
	r->o = *o;
	r->rng[0] = o->seed * 0x9e3779b97f4a7c15ull + 1;
	r->rng[1] = r->rng[0] ^ 0xd1b54a32d192ed03ull;
	r->last_cmd_seq = -1;
	ogm_frame_decoder_init(&r->cmd_dec);
	static const struct camctl_ops ops = {
	        cam_scene, cam_shutter, cam_strobe, cam_frame, cam_ctrl_time};
	r->plant = plant_new(&o->plant, on_input, r);
	r->cam = camctl_new(&o->cam, &ops, r);
	r->fs = faultscript_new(apply_fault, r);
	if (!r->plant || !r->fs) {
		snprintf(err, errlen, "out of memory");
		simrig_free(r);
		return OGM_ERR_NOMEM;
	}
	if (!r->cam) {
		snprintf(err, errlen,
		         "bad camera parameters (size 1..%d, "
		         "sensor model)",
		         SIM_ENDPOINT_FRAME_DIM_MAX);
		simrig_free(r);
		return OGM_ERR_INVAL;
	}
	if ((e = set_sample(r, o->sample ? o->sample : "white"))) {
		sample_unknown(err, errlen, o->sample);
		simrig_free(r);
		return e;
	}
	if (o->vcd) {
		r->vcd = vcd_open(o->vcd);
		if (!r->vcd) {
			snprintf(err, errlen, "%s: cannot create the trace",
			         o->vcd);
			simrig_free(r);
			return OGM_ERR_IO;
		}
		for (int pin = 0; pin < BOARD_PIN_COUNT; pin++) {
			char name[32];
			int lvl = BOARD_PIN_IS_OUTPUT(pin)
			                  ? 0
			                  : plant_input(r->plant, pin);
			r->vcd_id[pin] = vcd_add_signal(
			        r->vcd, pin_name(pin, name, sizeof(name)), lvl);
		}
	}
	if (o->trigger_log &&
	    (e = trigger_log_open(r, o->trigger_log, err, errlen))) {
		simrig_free(r);
		return e;
	}
	sim_init();
	sim_set_pin_hook(on_output, r);
	plant_sync_inputs(r->plant, 0);
	drain_tx(r);
	*out = r;
	return OGM_OK;
}

void simrig_free(struct simrig *r)
{
	if (!r)
		return;
	sim_set_pin_hook(NULL, NULL);
	vcd_close(r->vcd);
	simrig_close_trigger_log(r);
	camctl_free(r->cam);
	plant_free(r->plant);
	faultscript_free(r->fs);
	sample_free(r->sample);
	simrig_buf_free(&r->link_out);
	simrig_buf_free(&r->frames_out);
	free(r);
}

int simrig_close_trace(struct simrig *r)
{
	int e = vcd_close(r->vcd);
	r->vcd = NULL;
	return e;
}

/* --- running ------------------------------------------------------------------ */

uint64_t simrig_now_us(const struct simrig *r)
{
	(void)r;
	return sim_now_us();
}

uint64_t simrig_ctrl_us(const struct simrig *r)
{
	(void)r;
	return sim_ctrl_time_us(sim_now_us());
}

/* Everything outside the core that has a time of its own. */
static uint64_t outside_next(const struct simrig *r)
{
	uint64_t t = plant_next_event_us(r->plant);
	uint64_t c = camctl_next_event_us(r->cam);
	uint64_t f = faultscript_next_us(r->fs);
	if (c < t)
		t = c;
	if (f < t)
		t = f;
	return t;
}

uint64_t simrig_next_event_us(const struct simrig *r)
{
	uint64_t t = outside_next(r), s = sim_next_event_us();
	return s < t ? s : t;
}

/* Run what is due at the current instant outside the core. */
static void settle_now(struct simrig *r)
{
	uint64_t now = sim_now_us();
	plant_advance_to(r->plant, now);
	camctl_advance_to(r->cam, now);
	faultscript_advance(r->fs, now);
	drain_tx(r);
}

uint32_t simrig_run(struct simrig *r, uint64_t until_us, int stop_early)
{
	size_t frames0 = r->frames_out.len;
	/* virtual time's domain ends there (sim_endpoint.h): never run into
	 * the UINT64_MAX "never" of the events not pending */
	if (until_us > SIM_ENDPOINT_TIME_MAX)
		until_us = SIM_ENDPOINT_TIME_MAX;
	r->flags = 0;
	settle_now(r);
	for (;;) {
		if (sim_resets() != r->resets_seen) {
			r->resets_seen =
			        sim_resets(); /* power loss, watchdog */
			r->flags |= SIM_ENDPOINT_NOW_RESET;
		}
		if (stop_early &&
		    (r->link_out.len || r->frames_out.len > frames0 ||
		     (r->flags &
		      (SIM_ENDPOINT_NOW_RESET | SIM_ENDPOINT_NOW_LINK_DOWN))))
			break;
		uint64_t now = sim_now_us();
		if (now >= until_us) {
			r->flags |= SIM_ENDPOINT_NOW_TIME;
			break;
		}
		uint64_t lim = outside_next(r);
		if (lim > until_us)
			lim = until_us;
		if (lim < now)
			lim = now;
		sim_step(lim);
		settle_now(r);
	}
	uint32_t f = r->flags;
	if (r->link_out.len)
		f |= SIM_ENDPOINT_NOW_LINK;
	if (r->frames_out.len)
		f |= SIM_ENDPOINT_NOW_FRAME;
	r->flags = 0;
	return f;
}

/* --- endpoint requests ----------------------------------------------------------- */

struct simrig_buf *simrig_frames_out(struct simrig *r)
{
	return &r->frames_out;
}

void simrig_now(struct simrig *r, uint32_t flags, struct simrig_buf *out)
{
	struct sim_endpoint_now m = {sim_now_us(), simrig_ctrl_us(r), flags};
	uint8_t b[SIM_ENDPOINT_HEADER + 20];
	simrig_buf_put(out, b, sim_endpoint_enc_now(b, &m));
}

static void answer_ok(struct simrig_buf *out, uint32_t type)
{
	uint8_t b[SIM_ENDPOINT_HEADER + 4];
	simrig_buf_put(out, b, sim_endpoint_enc_ok(b, type));
}

static void answer_err(struct simrig_buf *out, uint32_t type, int err,
                       const char *text)
{
	uint8_t b[SIM_ENDPOINT_HEADER + 8 + SIM_ENDPOINT_TEXT_MAX];
	simrig_buf_put(out, b, sim_endpoint_enc_error(b, type, err, text));
}

void simrig_plant(struct simrig *r, struct sim_endpoint_plant *p)
{
	struct camctl_stats cs;
	memset(p, 0, sizeof(*p));
	for (int a = 0; a < PLANT_NAXES; a++) {
		struct plant_axis_stats st;
		plant_axis_stats(r->plant, a, &st);
		p->pos[a] = plant_pos(r->plant, a);
		p->lost[a] = (int32_t)st.lost;
		p->step_edges[a] = (uint32_t)st.step_edges;
		if (plant_input(r->plant, BOARD_PIN_HOME(a)))
			p->switches |= 1u << a;
	}
	p->shutter_open_ppm =
	        (uint32_t)lround(plant_shutter_open(r->plant) * 1e6);
	p->polarizer_mdeg = plant_polarizer_mdeg(r->plant);
	p->analyzer_in = (uint32_t)r->analyzer_in;
	p->analyzer_mdeg = r->analyzer_mdeg;
	p->estop = (uint32_t)plant_input(r->plant, BOARD_PIN_ESTOP);
	p->resets = sim_resets();
	camctl_stats(r->cam, &cs);
	p->frames = cs.frames;
	p->frames_dropped = cs.dropped;
	p->now_us = sim_now_us();
	p->link_rx_bytes = r->rx_bytes;
	p->link_tx_bytes = r->tx_bytes;
	p->faults_active = faultscript_pending(r->fs);
}

void simrig_request(struct simrig *r, uint32_t type, const uint8_t *payload,
                    size_t len, struct simrig_buf *out)
{
	uint8_t b[SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PAYLOAD_MAX];
	char text[SIM_ENDPOINT_TEXT_MAX + 1];
	int e;
	switch (type) {
	case SIM_ENDPOINT_HELLO: {
		struct sim_endpoint_hello h;
		if (sim_endpoint_dec_hello(&h, payload, len))
			break;
		if (h.version != SIM_ENDPOINT_VERSION) {
			snprintf(text, sizeof(text),
			         "endpoint version %u, this ogm-sim speaks %d",
			         h.version, SIM_ENDPOINT_VERSION);
			answer_err(out, type, OGM_ERR_VERSION, text);
			return;
		}
		struct sim_endpoint_hello m = {
		        SIM_ENDPOINT_VERSION,
		        r->o.realtime ? SIM_ENDPOINT_HELLO_REALTIME : 0, ""};
		snprintf(m.name, sizeof(m.name), "ogm-sim %s", OGM_VERSION);
		simrig_buf_put(out, b, sim_endpoint_enc_hello(b, &m));
		return;
	}
	case SIM_ENDPOINT_ARM: {
		struct sim_endpoint_arm a;
		if (sim_endpoint_dec_arm(&a, payload, len))
			break;
		e = camctl_arm(r->cam, &a);
		if (e == OGM_ERR_BUSY)
			answer_err(out, type, e, "camera: ARM queue full");
		else if (e)
			answer_err(out, type, e,
			           "camera: bad mode, size or exposure");
		else
			answer_ok(out, type);
		return;
	}
	case SIM_ENDPOINT_DISARM:
		if (len)
			break;
		camctl_disarm(r->cam);
		answer_ok(out, type);
		return;
	case SIM_ENDPOINT_CAMERA_INFO_GET: {
		struct sim_endpoint_camera_info ci;
		if (len)
			break;
		camctl_info(r->cam, &ci);
		simrig_buf_put(out, b, sim_endpoint_enc_camera_info(b, &ci));
		return;
	}
	case SIM_ENDPOINT_SET_SAMPLE: {
		char name[SIM_ENDPOINT_NAME_MAX + 1];
		if (!len || sim_endpoint_get_str(name, SIM_ENDPOINT_NAME_MAX,
		                                 payload, len))
			break;
		e = set_sample(r, name);
		if (e) {
			sample_unknown(text, sizeof(text), name);
			answer_err(out, type, e, text);
		} else {
			answer_ok(out, type);
		}
		return;
	}
	case SIM_ENDPOINT_SET_ANALYZER: {
		struct sim_endpoint_analyzer a;
		if (sim_endpoint_dec_analyzer(&a, payload, len))
			break;
		if (a.in > 1) {
			answer_err(out, type, OGM_ERR_INVAL,
			           "analyzer: in must be 0 or 1");
			return;
		}
		r->analyzer_in = (int)a.in;
		r->analyzer_mdeg = a.angle_mdeg;
		answer_ok(out, type);
		return;
	}
	case SIM_ENDPOINT_FAULT: {
		char line[SIM_ENDPOINT_TEXT_MAX + 1];
		if (!len || sim_endpoint_get_str(line, SIM_ENDPOINT_TEXT_MAX,
		                                 payload, len))
			break;
		if (strchr(line, '\n')) {
			answer_err(out, type, OGM_ERR_PARSE,
			           "FAULT carries one line");
			return;
		}
		e = simrig_fault(r, line, text, sizeof(text));
		if (e)
			answer_err(out, type, e, text);
		else
			answer_ok(out, type);
		return;
	}
	case SIM_ENDPOINT_WAIT: {
		uint64_t until;
		int we = sim_endpoint_dec_wait(&until, payload, len);
		if (we == OGM_ERR_FRAME)
			break;
		if (we == OGM_ERR_RANGE) {
			char t[SIM_ENDPOINT_TEXT_MAX + 1];
			snprintf(t, sizeof t,
			         "WAIT until %" PRIu64 " us is beyond the "
			         "simulator's time limit (%" PRIu64 " us)",
			         until, SIM_ENDPOINT_TIME_MAX);
			answer_err(out, type, we, t);
		} else
			answer_err(out, type, OGM_ERR_STATE,
			           "WAIT is answered by the server loop");
		return;
	}
	case SIM_ENDPOINT_PLANT_GET: {
		struct sim_endpoint_plant p;
		if (len)
			break;
		simrig_plant(r, &p);
		simrig_buf_put(out, b, sim_endpoint_enc_plant(b, &p));
		return;
	}
	default:
		snprintf(text, sizeof(text), "unknown message type 0x%x", type);
		answer_err(out, type, OGM_ERR_UNKNOWN_MSG, text);
		return;
	}
	snprintf(text, sizeof(text), "%s: bad payload length %zu",
	         sim_endpoint_type_name(type), len);
	answer_err(out, type, OGM_ERR_FRAME, text);
}

struct plant *simrig_get_plant(struct simrig *r)
{
	return r->plant;
}

struct camctl *simrig_get_camera(struct simrig *r)
{
	return r->cam;
}

int simrig_render_now(struct simrig *r, const struct sensor_model *m,
                      double exposure_s, uint64_t frame_seq, int width,
                      int height, uint16_t *rgb)
{
	struct simcam_scene sc;

	if (!r->sample)
		return OGM_ERR_INVAL;
	simcam_scene_default(&sc);
	cam_scene(r, &sc, sim_now_us());
	sc.exposure_s = exposure_s;
	/* the rig stands still while a network camera exposes (the host
	 * waits in real time, virtual time does not move): the shutter is
	 * where it is now for the whole exposure */
	sc.shutter_open = plant_shutter_open(r->plant);
	return simcam_capture(r->sample, &r->o.cam.optics, m, &sc, width,
	                      height, r->o.cam.seed, frame_seq, rgb);
}

void simrig_camera_params(const struct simrig *r, struct sensor_model *m,
                          uint32_t *width, uint32_t *height)
{
	*m = r->o.cam.sensor;
	*width = (uint32_t)r->o.cam.max_width;
	*height = (uint32_t)r->o.cam.max_height;
}
