/* plant.c - motors, switches, shutter and e-stop of the simulated rig
 *
 * See plant.h for the model. Everything is event-driven: work happens only
 * on a pin edge or at a scheduled input change, never per time slice.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "plant.h"

/* Step times kept per axis for the acceleration estimate: enough for two
 * windows at 32000 steps/s with the default 4 ms window. */
#define RING 256

struct sw {
	int phys;           /* physical contact closed */
	int level;          /* electrical level last driven */
	int stuck;          /* -1 free, else the level it is held at */
	uint32_t bounce_us; /* bounce model */
	uint32_t bounce_count;
	uint64_t next_t;      /* next bounce toggle, UINT64_MAX none */
	uint32_t toggles;     /* toggles still to come */
	uint64_t bounce_t0;   /* time of the physical change */
	uint32_t toggles_all; /* toggles scheduled at that change */
};

struct axis {
	struct plant_axis_params par;
	int dir;             /* DIR level now */
	int dir_prev;        /* DIR level before the last change */
	uint64_t dir_t;      /* time of the last DIR change */
	int dir_changed;     /* 0 until DIR first changes */
	int step_level;      /* STEP level now */
	int32_t motor;       /* rotor position */
	int32_t pos;         /* axis position after backlash */
	int32_t slack;       /* motor - pos offset within [0, backlash] */
	int have_last;       /* a step was seen */
	int last_sdir;       /* direction of the last step */
	uint64_t last_t;     /* time of the last step */
	uint64_t ring[RING]; /* step times of the current run */
	uint64_t n;          /* steps in the current run */
	uint64_t wj, wi;     /* window boundaries (indices into the run) */
	int stalled;         /* rotor out of sync */
	int forced;          /* forced stall (fault) */
	struct plant_axis_stats st;
	struct sw sw;
};

struct shutter {
	int cmd;         /* commanded open */
	int jam;         /* blade cannot open */
	double f;        /* open fraction at t */
	uint64_t t;      /* time f and integral refer to */
	double integral; /* integral of f, microseconds */
	int sense;       /* sense input level */
};

struct plant {
	struct plant_params par;
	plant_input_fn input;
	void *ctx;
	struct axis ax[PLANT_NAXES];
	struct shutter sh;
	int enable; /* ENABLE pin */
	int estop;  /* e-stop pressed */
};

/* Degrees to steps as the host's rig config does (host/rig/rig.c). */
static int32_t deg(double d, int32_t spr)
{
	return (int32_t)lround(d * spr / 360.0);
}

void plant_params_default(struct plant_params *p)
{
	/* The host's default rig (host/rig/rig.c rig_defaults): 16000 steps/rev
	 * (polarizer 3200), every switch approached going negative, arms'
	 * and light azimuth's switch at -2 degrees, index flags at 0. */
	static const double init_deg[PLANT_NAXES] = {30, 90, 40, 100, 45};
	memset(p, 0, sizeof(*p));
	for (int a = 0; a < PLANT_NAXES; a++) {
		struct plant_axis_params *x = &p->axis[a];
		int32_t spr = a == OGM_AXIS_POLARIZER ? 3200 : 16000;
		x->fitted = 1;
		x->steps_per_rev = spr;
		x->start_rate = a == OGM_AXIS_POLARIZER ? 200 : 400;
		x->max_rate = a == OGM_AXIS_POLARIZER ? 4800 : 6000;
		x->max_accel = a == OGM_AXIS_POLARIZER ? 16000 : 20000;
		x->accel_window_us = 4000;
		x->dir_setup_us = 1;
		x->switch_dir = -1;
		x->initial_pos = deg(init_deg[a], spr);
		if (a == OGM_AXIS_STAGE || a == OGM_AXIS_POLARIZER) {
			x->continuous = 1;
			x->switch_edge = 0;
			x->switch_width = deg(10, spr);
		} else {
			x->switch_edge = deg(-2, spr);
			x->hard_min = deg(-5, spr);
			x->hard_max =
			        deg(a == OGM_AXIS_LIGHT_AZ ? 355 : 95, spr);
		}
	}
	p->shutter_open_us = 20000;
	p->shutter_close_us = 15000;
}

static int switch_closed(const struct axis *x)
{
	const struct plant_axis_params *q = &x->par;
	if (q->continuous) {
		int64_t r = q->steps_per_rev > 0 ? q->steps_per_rev : 1;
		/* the flag extends from the edge away from the approach */
		int64_t d = q->switch_dir < 0
		                    ? ((int64_t)q->switch_edge - x->pos) % r
		                    : ((int64_t)x->pos - q->switch_edge) % r;
		if (d < 0)
			d += r;
		return d < q->switch_width;
	}
	if (q->switch_dir < 0)
		return x->pos <= q->switch_edge;
	if (q->switch_dir > 0)
		return x->pos >= q->switch_edge;
	return 0;
}

static void drive(struct plant *p, enum board_pin pin, int level, uint64_t t)
{
	if (p->input)
		p->input(p->ctx, pin, level, t);
}

static void sw_drive(struct plant *p, int a, int level, uint64_t t)
{
	struct axis *x = &p->ax[a];
	if (x->sw.level == level)
		return;
	x->sw.level = level;
	x->st.switch_edges++;
	drive(p, BOARD_PIN_HOME(a), level, t);
}

/* The physical contact may have changed: drive the input, with bounce. */
static void sw_update(struct plant *p, int a, uint64_t t)
{
	struct sw *s = &p->ax[a].sw;
	int phys = switch_closed(&p->ax[a]);
	if (phys == s->phys)
		return;
	s->phys = phys;
	s->next_t = UINT64_MAX;
	s->toggles = 0;
	if (s->stuck >= 0)
		return;
	sw_drive(p, a, phys, t);
	if (s->bounce_us && s->bounce_count) {
		s->toggles_all = s->toggles = 2 * s->bounce_count;
		s->bounce_t0 = t;
		s->next_t = t + s->bounce_us / s->toggles_all;
		if (s->next_t == t)
			s->next_t = t + 1;
	}
}

static void sw_advance(struct plant *p, int a, uint64_t t)
{
	struct sw *s = &p->ax[a].sw;
	/* toggles, not next_t == UINT64_MAX, says whether one is pending: t
	 * itself may be any time */
	while (s->toggles && s->next_t <= t) {
		uint64_t now = s->next_t;
		sw_drive(p, a, !s->level, now);
		s->toggles--;
		if (!s->toggles) {
			s->next_t = UINT64_MAX;
			if (s->level != s->phys) /* cannot happen: even count */
				sw_drive(p, a, s->phys, now);
			break;
		}
		uint32_t k = s->toggles_all - s->toggles + 1;
		s->next_t = s->bounce_t0 +
		            (uint64_t)s->bounce_us * k / s->toggles_all;
		if (s->next_t <= now)
			s->next_t = now + 1;
	}
}

struct plant *plant_new(const struct plant_params *par, plant_input_fn input,
                        void *ctx)
{
	struct plant *p = calloc(1, sizeof(*p));
	if (!p)
		return NULL;
	p->par = *par;
	p->input = input;
	p->ctx = ctx;
	for (int a = 0; a < PLANT_NAXES; a++) {
		struct axis *x = &p->ax[a];
		x->par = par->axis[a];
		if (x->par.backlash < 0)
			x->par.backlash = 0;
		x->motor = x->pos = x->par.initial_pos;
		x->sw.stuck = -1;
		x->sw.next_t = UINT64_MAX;
		x->sw.bounce_us = x->par.bounce_us;
		x->sw.bounce_count = x->par.bounce_count;
		x->sw.phys = switch_closed(x);
		x->sw.level = x->sw.phys;
	}
	return p;
}

void plant_free(struct plant *p)
{
	free(p);
}

/* The acceleration the rotor would need for the step just appended at run
 * index n-1, from the mean rates of two consecutive windows. */
static double run_accel(struct axis *x)
{
	uint64_t n = x->n - 1, w = x->par.accel_window_us;
	uint64_t lo = x->n > RING ? x->n - RING : 0;
#define T(i) x->ring[(i) % RING]
	if (x->wj < lo)
		x->wj = lo;
	while (x->wj + 1 < n && T(n) - T(x->wj + 1) >= w)
		x->wj++;
	uint64_t j = x->wj;
	double v_now = (double)(n - j) * 1e6 / (double)(T(n) - T(j));
	if (j == 0 || j == lo) {
		/* The run started at or below start_rate at its first step. */
		double mid = ((double)T(n) + (double)T(j)) / 2 - (double)T(0);
		if (j == lo && lo > 0)
			return 0; /* history too short to judge; rare */
		return (v_now - x->par.start_rate) * 1e6 / mid;
	}
	if (x->wi < lo)
		x->wi = lo;
	while (x->wi + 1 < j && T(j) - T(x->wi + 1) >= w)
		x->wi++;
	uint64_t i = x->wi;
	double v_prev = (double)(j - i) * 1e6 / (double)(T(j) - T(i));
	return (v_now - v_prev) * 2e6 / (double)(T(n) - T(i));
#undef T
}

static void stall(struct axis *x)
{
	if (!x->stalled)
		x->st.stalls++;
	x->stalled = 1;
}

/* One step that the rotor turns (or cannot, at a hard stop). */
static void turn(struct plant *p, int a, int s, uint64_t t)
{
	struct axis *x = &p->ax[a];
	int32_t b = x->par.backlash;
	int32_t slack = x->slack + s;
	int pushes = slack > b || slack < 0;
	if (pushes && !x->par.continuous &&
	    (x->pos + s > x->par.hard_max || x->pos + s < x->par.hard_min)) {
		x->st.lost += s; /* against the hard stop */
		return;
	}
	x->motor += s;
	if (slack > b) {
		x->pos += slack - b;
		slack = b;
	} else if (slack < 0) {
		x->pos += slack;
		slack = 0;
	}
	x->slack = slack;
	sw_update(p, a, t);
}

static void step_edge(struct plant *p, int a, uint64_t t)
{
	struct axis *x = &p->ax[a];
	int dir = x->dir;
	x->st.step_edges++;
	if (x->dir_changed && t - x->dir_t < x->par.dir_setup_us) {
		dir = x->dir_prev;
		x->st.setup_violations++;
	}
	int s = dir ? 1 : -1;
	if (!x->par.fitted)
		return;
	if (!p->enable) {
		x->st.disabled_steps++;
		x->st.lost += s;
		return;
	}
	uint64_t dt = x->have_last ? t - x->last_t : UINT64_MAX;
	double slow_us = x->par.start_rate > 0 ? 1e6 / x->par.start_rate : 0;
	int new_run =
	        !x->have_last || (double)dt >= slow_us || s != x->last_sdir;
	if (new_run) {
		if (x->have_last && s != x->last_sdir && (double)dt < slow_us)
			stall(x); /* reversal faster than the pull-in rate */
		else
			x->stalled = 0; /* slow enough to pull in */
		x->n = 0;
		x->wj = x->wi = 0;
	}
	x->ring[x->n % RING] = t;
	x->n++;
	if (!new_run && !x->stalled) {
		double rate = dt ? 1e6 / (double)dt : INFINITY;
		if (rate > x->par.max_rate ||
		    fabs(run_accel(x)) > x->par.max_accel)
			stall(x);
	}
	x->have_last = 1;
	x->last_t = t;
	x->last_sdir = s;
	if (x->stalled || x->forced)
		x->st.lost += s;
	else
		turn(p, a, s, t);
}

/* Blade travel and open-fraction integral up to t. */
static void shutter_advance(struct plant *p, uint64_t t)
{
	struct shutter *h = &p->sh;
	if (t <= h->t)
		return;
	double dt = (double)(t - h->t);
	double target = h->cmd && !h->jam ? 1.0 : h->cmd ? h->f : 0.0;
	double span = target > h->f ? p->par.shutter_open_us
	                            : p->par.shutter_close_us;
	if (target == h->f) {
		h->integral += h->f * dt;
	} else if (span <= 0) {
		h->f = target;
		h->integral += target * dt;
	} else {
		double te = fabs(target - h->f) * span;
		if (dt >= te) {
			h->integral +=
			        (h->f + target) / 2 * te + target * (dt - te);
			h->f = target;
		} else {
			double f1 = h->f + (target > h->f ? dt : -dt) / span;
			h->integral += (h->f + f1) / 2 * dt;
			h->f = f1;
		}
	}
	h->t = t;
}

static void shutter_sense(struct plant *p, uint64_t t)
{
	int s = p->sh.cmd && p->sh.f >= 1.0;
	if (s != p->sh.sense) {
		p->sh.sense = s;
		drive(p, BOARD_PIN_SHUTTER_SENSE, s, t);
	}
}

void plant_output(struct plant *p, enum board_pin pin, int level, uint64_t t_us)
{
	level = !!level;
	if (pin >= BOARD_PIN_STEP0 && pin < BOARD_PIN_STEP0 + PLANT_NAXES) {
		struct axis *x = &p->ax[pin - BOARD_PIN_STEP0];
		if (level && !x->step_level)
			step_edge(p, (int)(pin - BOARD_PIN_STEP0), t_us);
		x->step_level = level;
	} else if (pin >= BOARD_PIN_DIR0 &&
	           pin < BOARD_PIN_DIR0 + PLANT_NAXES) {
		struct axis *x = &p->ax[pin - BOARD_PIN_DIR0];
		if (level != x->dir) {
			/* A change inside the setup window of the previous one
			 * keeps the older latched level as "previous". */
			if (!(x->dir_changed &&
			      t_us - x->dir_t < x->par.dir_setup_us))
				x->dir_prev = x->dir;
			x->dir = level;
			x->dir_t = t_us;
			x->dir_changed = 1;
		}
	} else if (pin == BOARD_PIN_ENABLE) {
		p->enable = level;
	} else if (pin == BOARD_PIN_SHUTTER) {
		shutter_advance(p, t_us);
		p->sh.cmd = level;
		shutter_sense(p, t_us);
	}
}

uint64_t plant_next_event_us(const struct plant *p)
{
	uint64_t next = UINT64_MAX;
	for (int a = 0; a < PLANT_NAXES; a++)
		if (p->ax[a].sw.next_t < next)
			next = p->ax[a].sw.next_t;
	const struct shutter *h = &p->sh;
	if (h->cmd && !h->jam && h->f < 1.0) {
		double left = (1.0 - h->f) * p->par.shutter_open_us;
		uint64_t t = h->t + (uint64_t)ceil(left);
		if (t < next)
			next = t;
	}
	return next;
}

void plant_advance_to(struct plant *p, uint64_t t_us)
{
	for (int a = 0; a < PLANT_NAXES; a++)
		sw_advance(p, a, t_us);
	shutter_advance(p, t_us);
	shutter_sense(p, t_us);
}

void plant_sync_inputs(struct plant *p, uint64_t t_us)
{
	for (int a = 0; a < PLANT_NAXES; a++)
		drive(p, BOARD_PIN_HOME(a), p->ax[a].sw.level, t_us);
	drive(p, BOARD_PIN_SHUTTER_SENSE, p->sh.sense, t_us);
	drive(p, BOARD_PIN_ESTOP, p->estop, t_us);
}

int plant_input(const struct plant *p, enum board_pin pin)
{
	if (pin >= BOARD_PIN_HOME0 && pin < BOARD_PIN_HOME0 + PLANT_NAXES)
		return p->ax[pin - BOARD_PIN_HOME0].sw.level;
	if (pin == BOARD_PIN_SHUTTER_SENSE)
		return p->sh.sense;
	if (pin == BOARD_PIN_ESTOP)
		return p->estop;
	return 0;
}

int32_t plant_pos(const struct plant *p, int axis)
{
	return p->ax[axis].pos;
}

int32_t plant_motor_pos(const struct plant *p, int axis)
{
	return p->ax[axis].motor;
}

void plant_axis_stats(const struct plant *p, int axis,
                      struct plant_axis_stats *s)
{
	*s = p->ax[axis].st;
}

int32_t plant_polarizer_mdeg(const struct plant *p)
{
	const struct axis *x = &p->ax[OGM_AXIS_POLARIZER];
	int64_t r = x->par.steps_per_rev > 0 ? x->par.steps_per_rev : 1;
	int64_t m = (int64_t)x->pos * 360000 / r % 360000;
	return (int32_t)(m < 0 ? m + 360000 : m);
}

double plant_shutter_open(const struct plant *p)
{
	return p->sh.f;
}

double plant_shutter_integral(struct plant *p, uint64_t t_us)
{
	shutter_advance(p, t_us);
	return p->sh.integral;
}

void plant_set_stall(struct plant *p, int axis, int on)
{
	p->ax[axis].forced = !!on;
}

void plant_set_switch_stuck(struct plant *p, int axis, int stuck, uint64_t t_us)
{
	struct sw *s = &p->ax[axis].sw;
	s->stuck = stuck;
	s->next_t = UINT64_MAX;
	s->toggles = 0;
	sw_drive(p, axis, stuck >= 0 ? stuck : s->phys, t_us);
}

void plant_set_bounce(struct plant *p, int axis, uint32_t bounce_us,
                      uint32_t count)
{
	p->ax[axis].sw.bounce_us = bounce_us;
	p->ax[axis].sw.bounce_count = count;
}

void plant_set_shutter_jam(struct plant *p, int jammed, uint64_t t_us)
{
	shutter_advance(p, t_us);
	p->sh.jam = !!jammed;
	shutter_sense(p, t_us);
}

void plant_set_estop(struct plant *p, int pressed, uint64_t t_us)
{
	pressed = !!pressed;
	if (pressed != p->estop) {
		p->estop = pressed;
		drive(p, BOARD_PIN_ESTOP, pressed, t_us);
	}
}
