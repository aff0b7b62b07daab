/* fwtest.c - the bench: plant, host link, virtual-time loop */
#include "fwtest.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ogm_link.h"

struct fwt fwt;
static struct ogm_link_host host;

static void host_write(void *ctx, const uint8_t *buf, size_t len)
{
	(void)ctx;
	fwt.writes++;
	if (fwt.drop_every && fwt.writes % fwt.drop_every == 0)
		return; /* lost on the wire: the link must resend it */
	sim_link_rx(buf, len);
	if (fwt.dup_every && fwt.writes % fwt.dup_every == 0)
		sim_link_rx(buf, len);
}

static void host_deliver(void *ctx, const uint8_t *payload, size_t len)
{
	(void)ctx;
	if (fwt.nev >= FWT_MAX_EVENTS) {
		fprintf(stderr, "fwtest: event log full\n");
		abort();
	}
	struct ogm_msg *m = &fwt.ev[fwt.nev];
	if (ogm_msg_decode(m, payload, len) != OGM_OK) {
		fprintf(stderr, "fwtest: undecodable event\n");
		abort();
	}
	fwt.ev_t[fwt.nev++] = sim_now_us();
}

static void pump(void)
{
	uint8_t buf[512];
	size_t n;
	while ((n = sim_link_tx(buf, sizeof(buf))) > 0)
		ogm_link_host_rx(&host, buf, n, sim_now_us(), host_deliver, 0);
	ogm_link_host_poll(&host, sim_now_us());
}

static int switch_closed(const struct fwt_axis *a)
{
	if (a->stuck >= 0)
		return a->stuck;
	if (a->period > 0) {
		int64_t r = (a->pos - a->sw_edge) % a->period;
		if (r < 0)
			r += a->period;
		return r == 0 || r > a->period - a->index_width;
	}
	return a->pos <= a->sw_edge;
}

static void plant_hook(void *ctx, enum board_pin pin, int level, uint64_t t)
{
	(void)ctx;
	if (pin < BOARD_PIN_STEP0 + OGM_NAXES) {
		if (!level)
			return;
		int i = pin - BOARD_PIN_STEP0;
		struct fwt_axis *a = &fwt.ax[i];
		a->pos += sim_pin_get(BOARD_PIN_DIR(i)) ? 1 : -1;
		a->steps++;
		if (t - a->dir_change < 5)
			a->setup_violations++;
		if (a->record) {
			if (a->n == a->cap) {
				a->cap = a->cap ? 2 * a->cap : 4096;
				a->t = realloc(a->t, a->cap * sizeof(*a->t));
				if (!a->t)
					abort();
			}
			a->t[a->n++] = t;
		}
		sim_pin_set(BOARD_PIN_HOME(i), switch_closed(a));
		return;
	}
	if (pin < BOARD_PIN_DIR0 + OGM_NAXES) {
		fwt.ax[pin - BOARD_PIN_DIR0].dir_change = t;
		return;
	}
	if (pin == BOARD_PIN_TRIGGER) {
		fwt.trigger_t[level ? 0 : 1] = t;
		fwt.triggers += level ? 1 : 0;
		return;
	}
	if (pin == BOARD_PIN_SHUTTER)
		fwt.shutter_out_t = t;
	if (pin == BOARD_PIN_SHUTTER && !fwt.shutter_broken) {
		fwt.shutter_target = level;
		fwt.shutter_due = t + fwt.shutter_delay_us;
		if (!fwt.shutter_due)
			fwt.shutter_due = 1;
	}
}

int32_t fwt_home_offset(int axis)
{
	if (axis == OGM_AXIS_STAGE || axis == OGM_AXIS_LIGHT_AZ)
		return -FWT_SPR / 2 + FWT_HOME_OFFSET;
	return FWT_HOME_OFFSET;
}

void fwt_init(void)
{
	for (int i = 0; i < OGM_NAXES; i++)
		free(fwt.ax[i].t);
	memset(&fwt, 0, sizeof(fwt));
	for (int i = 0; i < OGM_NAXES; i++) {
		/* somewhere near the switch, unknown to the controller */
		fwt.ax[i].sw_edge = fwt_home_offset(i);
		fwt.ax[i].pos = fwt.ax[i].sw_edge + 1050 + 100 * i;
		fwt.ax[i].stuck = -1;
		fwt.ax[i].dir_change = 0;
	}
	/* the polarizer has an index switch, once per turn */
	fwt.ax[OGM_AXIS_POLARIZER].period = FWT_SPR;
	fwt.ax[OGM_AXIS_POLARIZER].index_width = 20;
	fwt.shutter_delay_us = 20000;
	sim_init();
	sim_set_pin_hook(plant_hook, 0);
	for (int i = 0; i < OGM_NAXES; i++)
		sim_pin_set(BOARD_PIN_HOME(i), switch_closed(&fwt.ax[i]));
	ogm_link_host_init(&host, host_write, 0);
	pump();
}

int fwt_peer_reset(void)
{
	return ogm_link_host_peer_reset(&host);
}

size_t fwt_mark(void)
{
	return fwt.nev;
}

static void heartbeat(void)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_heartbeat;
	m.u.heartbeat.host_ms = (uint32_t)(sim_now_us() / 1000);
	fwt_send(&m);
}

void fwt_run_until(uint64_t t)
{
	for (;;) {
		uint64_t next = sim_next_event_us();
		if (fwt.shutter_due && fwt.shutter_due < next)
			next = fwt.shutter_due;
		if (fwt.heartbeat_us && fwt.next_heartbeat < next)
			next = fwt.next_heartbeat;
		if (next > t)
			break;
		if (next < sim_now_us())
			next = sim_now_us();
		sim_advance_to(next);
		if (fwt.shutter_due && fwt.shutter_due <= sim_now_us()) {
			fwt.shutter_due = 0;
			sim_pin_set(BOARD_PIN_SHUTTER_SENSE,
			            fwt.shutter_target);
		}
		if (fwt.heartbeat_us && fwt.next_heartbeat <= sim_now_us()) {
			fwt.next_heartbeat = sim_now_us() + fwt.heartbeat_us;
			heartbeat();
		}
		pump();
	}
	sim_advance_to(t);
	pump();
}

void fwt_send(const struct ogm_msg *m)
{
	uint8_t buf[OGM_MSG_MAX];
	int n = ogm_msg_encode(m, buf, sizeof(buf));
	if (n < 0) {
		fprintf(stderr, "fwtest: encode failed %d\n", n);
		abort();
	}
	for (int tries = 0;; tries++) {
		int err =
		        ogm_link_host_send(&host, buf, (size_t)n, sim_now_us());
		if (err == OGM_OK)
			break;
		if (err != OGM_ERR_BUSY || tries > 1000) {
			fprintf(stderr, "fwtest: send failed %d\n", err);
			abort();
		}
		pump();
		fwt_run_until(sim_now_us() + 1000);
	}
	pump();
}

const struct ogm_msg *fwt_wait(uint8_t id, size_t *from, uint64_t timeout_us)
{
	uint64_t end = sim_now_us() + timeout_us;
	for (;;) {
		for (size_t i = *from; i < fwt.nev; i++) {
			if (fwt.ev[i].id == id) {
				*from = i + 1;
				return &fwt.ev[i];
			}
		}
		*from = fwt.nev;
		if (sim_now_us() >= end)
			return NULL;
		uint64_t step = sim_next_event_us();
		if (step > end)
			step = end;
		if (step > sim_now_us() + 1000)
			step = sim_now_us() +
			       1000; /* poll the plant and pings */
		fwt_run_until(step <= sim_now_us() ? sim_now_us() + 1 : step);
		/* restart the search at what is new */
	}
}

int fwt_cmd(const struct ogm_msg *m, struct ogm_msg_result *res)
{
	size_t from = fwt_mark();
	fwt_send(m);
	for (;;) {
		const struct ogm_msg *r =
		        fwt_wait(OGM_MSG_ID_result, &from, 2000000);
		if (!r) {
			if (res)
				memset(res, 0, sizeof(*res));
			return 1;
		}
		if (r->u.result.cmd == m->id) {
			if (res)
				*res = r->u.result;
			return r->u.result.err;
		}
	}
}

int fwt_simple(uint8_t id, struct ogm_msg_result *res)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = id;
	return fwt_cmd(&m, res);
}

int fwt_move(uint8_t mask, const int32_t pos[OGM_NAXES],
             struct ogm_msg_result *res)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_move;
	m.u.move.mask = mask;
	memcpy(m.u.move.pos, pos, sizeof(m.u.move.pos));
	return fwt_cmd(&m, res);
}

struct ogm_msg_status fwt_status(void)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_get_status;
	size_t from = fwt_mark();
	fwt_send(&m);
	const struct ogm_msg *s = fwt_wait(OGM_MSG_ID_status, &from, 100000);
	struct ogm_msg_status st;
	memset(&st, 0, sizeof(st));
	if (s)
		st = s->u.status;
	else
		st.state = 0xff;
	return st;
}

void fwt_configure(uint32_t collision_mdeg, uint32_t deadman_ms,
                   uint32_t settle_us)
{
	for (uint8_t a = 0; a < OGM_NAXES; a++) {
		struct ogm_msg m;
		memset(&m, 0, sizeof(m));
		m.id = OGM_MSG_ID_config_axis;
		struct ogm_msg_config_axis *c = &m.u.config_axis;
		c->axis = a;
		c->flags = OGM_AXIS_F_ENABLED;
		if (a == OGM_AXIS_POLARIZER)
			c->flags |= OGM_AXIS_F_CONTINUOUS;
		c->steps_per_rev = FWT_SPR;
		c->min_pos = a == OGM_AXIS_LIGHT_AZ || a == OGM_AXIS_STAGE
		                     ? -FWT_SPR / 2
		                     : 0;
		c->max_pos = a == OGM_AXIS_LIGHT_AZ || a == OGM_AXIS_STAGE
		                     ? FWT_SPR / 2
		                     : FWT_SPR / 4; /* 90 degrees */
		c->max_speed = FWT_VMAX;
		c->max_accel = FWT_AMAX;
		c->home_dir = -1;
		c->home_offset = fwt_home_offset(a);
		c->home_travel = 40000;
		c->home_fast = 2000;
		c->home_slow = 200;
		c->home_backoff = FWT_BACKOFF;
		struct ogm_msg_result r;
		if (fwt_cmd(&m, &r) != OGM_OK) {
			fprintf(stderr, "fwtest: config_axis %u: %d\n", a,
			        r.err);
			abort();
		}
	}
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_config_safety;
	m.u.config_safety.collision_mdeg = collision_mdeg;
	m.u.config_safety.deadman_ms = deadman_ms;
	m.u.config_safety.settle_us = settle_us;
	m.u.config_safety.shutter_timeout_ms = 500;
	if (fwt_cmd(&m, NULL) != OGM_OK) {
		fprintf(stderr, "fwtest: config_safety failed\n");
		abort();
	}
}

int fwt_home_all(void)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_home;
	m.u.home.mask = (1u << OGM_NAXES) - 1;
	size_t from = fwt_mark();
	int err = fwt_cmd(&m, NULL);
	if (err)
		return err;
	if (!fwt_wait(OGM_MSG_ID_homed, &from, 60000000))
		return 1;
	return OGM_OK;
}
