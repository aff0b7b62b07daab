/* ctrl.c - controller handle: link, identify, configuration, commands */
#include "link/ctrl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "link/clock.h"
#include "util/log.h"
#include "ogm_err.h"
#include "ogm_link.h"
#include "rig/rig.h"
#include "link/transport.h"

static void log_link_stats(struct ctrl *c);
static int clear_fault(struct ctrl *c);
static void flush_events(struct ctrl *c);

#define EVQ_MAX 64     /* queued events; the host reads them promptly */
#define PENDING_MAX 16 /* commands awaiting their result */
#define STATS_PERIOD_US 60000000u /* retransmit check every rig minute */
#define RETRANSMIT_WARN 5 /* retransmits per period that earn a warning */
#define MIN_WAIT_US 100   /* shortest wait, so time always advances */

struct pending {
	uint8_t cmd; /* message id */
	uint8_t done;
	uint8_t wanted; /* 0: a heartbeat nobody waits for */
	uint32_t id;    /* send_command's handle on it */
	uint64_t sent_us;
	struct ogm_msg_result res;
};

struct ctrl {
	struct transport *t;
	struct ogm_link_host link;
	const struct rig *rig;
	struct clock *clk;
	struct ctrl_info info;
	int down;     /* transport lost */
	int rebooted; /* the controller restarted under an open link */
	/* Commands in order; results arrive in the same order. */
	struct pending pend[PENDING_MAX];
	unsigned npend;
	uint32_t next_id;
	/* Events other than results. */
	struct ogm_msg evq[EVQ_MAX];
	unsigned nev;
	unsigned ev_dropped;
	struct ogm_msg fault;     /* last fault event, id 0 none */
	int fault_new;            /* a fault arrived since the last wait */
	uint64_t last_tx_us;      /* for the heartbeat */
	uint64_t move_timeout_us; /* of the last move */
	uint64_t stats_at_us;
	uint32_t stats_retransmits, stats_crc;
	char errmsg[256]; /* reason of the last failure: ctrl_errmsg() */
};

/* The reason of a failure into c->errmsg, where it is detected; returns
 * err. */
#define fail(c, err, ...)                                                      \
	ogm_errmsg_set((c)->errmsg, sizeof((c)->errmsg), (err), __VA_ARGS__)

/* The same, with the text already in c->errmsg as the last %s. */
#define fail_wrap(c, err, fmt, ...)                                            \
	do {                                                                   \
		char inner_[sizeof((c)->errmsg)];                              \
		snprintf(inner_, sizeof inner_, "%s", (c)->errmsg);            \
		fail(c, err, fmt, __VA_ARGS__, inner_);                        \
	} while (0)

/* OGM_ERR_FAULT, saying which fault the controller reported. */
static int fault_fail(struct ctrl *c)
{
	const struct ogm_msg_fault *f = &c->fault.u.fault;

	return fail(c, OGM_ERR_FAULT, "controller fault: %s%s%s (axis %d)",
	            ogm_fault_name(f->reason), f->text[0] ? ": " : "", f->text,
	            f->axis == 0xff ? -1 : f->axis);
}

const char *ctrl_errmsg(const struct ctrl *c)
{
	return c->errmsg;
}

static void link_write(void *ctx, const uint8_t *buf, size_t len)
{
	struct ctrl *c = ctx;
	ssize_t n;

	if (c->down)
		return;
	n = transport_write(c->t, buf, len);
	if (n == OGM_ERR_DISCONNECTED) {
		log_warn("controller link lost (%s)", transport_describe(c->t));
		c->down = 1;
	} else if (n < 0) {
		/* A lost frame: the link layer retransmits it. */
		log_debug("controller link write: %s", ogm_strerror((int)n));
	}
}

/* The link saw the controller boot again (power loss, watchdog) while the
 * transport stayed open (serial, sim socket): its configuration and homing
 * are gone and the commands in flight may or may not have run, so nothing
 * pending can be trusted. Callers see OGM_ERR_DISCONNECTED and recover
 * through ctrl_reconnect(). */
static void check_peer_reset(struct ctrl *c)
{
	if (!ogm_link_host_peer_reset(&c->link))
		return;
	log_warn("controller rebooted (%s): configuration and homing lost",
	         transport_describe(c->t));
	c->rebooted = 1;
	c->npend = 0;
	flush_events(c);
}

static void deliver(void *ctx, const uint8_t *payload, size_t len)
{
	struct ctrl *c = ctx;
	struct ogm_msg m;
	int err;

	/* Before the event: the new boot's first one (e.g. the watchdog
	 * fault) must survive the flush. */
	check_peer_reset(c);
	err = ogm_msg_decode(&m, payload, len);

	if (err) {
		log_warn("controller sent an undecodable message (id 0x%02x, "
		         "%zu bytes): %s",
		         len ? payload[0] : 0, len, ogm_strerror(err));
		return;
	}
	log_trace("<- %s", ogm_msg_name(m.id));
	if (m.id == OGM_MSG_ID_result) {
		/* Results come in command order, but as events they are not
		 * retransmitted: one lost on a noisy link leaves its command
		 * pending. The result's cmd field says which command it
		 * answers; everything pending before that one lost its
		 * result. send_command is synchronous, so at most one wanted
		 * command is pending and the match is unambiguous. */
		unsigned k;
		for (k = 0; k < c->npend; k++)
			if (!c->pend[k].done &&
			    c->pend[k].cmd == m.u.result.cmd)
				break;
		if (k == c->npend) {
			log_debug("result for %s that nothing waits for",
			          ogm_msg_name(m.u.result.cmd));
			return;
		}
		for (unsigned i = 0; i < k; i++) {
			struct pending *p = &c->pend[i];
			if (p->done)
				continue;
			p->done = 1;
			p->res = (struct ogm_msg_result){.cmd = p->cmd,
			                                 .err = OGM_ERR_DROPPED,
			                                 .axis = 0xff};
			if (p->wanted)
				log_warn(
				        "the result of %s was lost on the link",
				        ogm_msg_name(p->cmd));
		}
		c->pend[k].res = m.u.result;
		c->pend[k].done = 1;
		if (!c->pend[k].wanted && m.u.result.err)
			log_warn("controller refused %s: %s",
			         ogm_msg_name(c->pend[k].cmd),
			         ogm_strerror(m.u.result.err));
		/* Finished heartbeats leave the list. */
		for (unsigned i = 0; i < c->npend;) {
			if (c->pend[i].done && !c->pend[i].wanted)
				memmove(c->pend + i, c->pend + i + 1,
				        (--c->npend - i) * sizeof c->pend[0]);
			else
				i++;
		}
		return;
	}
	if (m.id == OGM_MSG_ID_fault) {
		/* The waits return it as OGM_ERR_FAULT (fault_fail); the log
		 * keeps when it came. */
		c->fault = m;
		c->fault_new = 1;
		log_info("controller reports a fault: %s%s%s (axis %d)",
		         ogm_fault_name(m.u.fault.reason),
		         m.u.fault.text[0] ? ": " : "", m.u.fault.text,
		         m.u.fault.axis == 0xff ? -1 : m.u.fault.axis);
	}
	if (c->nev == EVQ_MAX) {
		/* Oldest first out: a stale event matters least. */
		memmove(c->evq, c->evq + 1, --c->nev * sizeof c->evq[0]);
		c->ev_dropped++;
	}
	c->evq[c->nev++] = m;
}

static void check_stats(struct ctrl *c, uint64_t now)
{
	const struct ogm_link_stats *s = &c->link.stats;

	if (now < c->stats_at_us + STATS_PERIOD_US)
		return;
	uint32_t re = s->retransmits - c->stats_retransmits;
	uint32_t crc = s->frame.crc_errors - c->stats_crc;
	if (re >= RETRANSMIT_WARN)
		log_warn("controller link: %u retransmits and %u CRC errors "
		         "in the last minute (check the cable)",
		         re, crc);
	else if (re || crc)
		log_debug("controller link: %u retransmits, %u CRC errors in "
		          "the last minute",
		          re, crc);
	c->stats_retransmits = s->retransmits;
	c->stats_crc = s->frame.crc_errors;
	c->stats_at_us = now;
}

static int send_msg(struct ctrl *c, const struct ogm_msg *m, int wanted);

int ctrl_service(struct ctrl *c)
{
	uint8_t buf[4096];
	uint64_t now = clock_now_us(c->clk);

	if (c->down)
		return fail(c, OGM_ERR_DISCONNECTED,
		            "controller link lost (%s)",
		            transport_describe(c->t));
	for (;;) {
		ssize_t n = transport_read(c->t, buf, sizeof buf);
		if (n == OGM_ERR_DISCONNECTED) {
			/* Warned here too: a capture survives it. */
			log_warn("controller link lost (%s)",
			         transport_describe(c->t));
			c->down = 1;
			return fail(c, OGM_ERR_DISCONNECTED,
			            "controller link lost (%s)",
			            transport_describe(c->t));
		}
		if (n <= 0)
			break;
		ogm_link_host_rx(&c->link, buf, (size_t)n, now, deliver, c);
	}
	/* A reset seen from an ACK delivers no event. */
	check_peer_reset(c);
	if (c->rebooted)
		return fail(
		        c, OGM_ERR_DISCONNECTED,
		        "controller rebooted (%s): configuration and homing "
		        "lost",
		        transport_describe(c->t));
	ogm_link_host_poll(&c->link, now);
	if (c->down)
		return fail(c, OGM_ERR_DISCONNECTED,
		            "controller link lost (%s)",
		            transport_describe(c->t));
	/* Heartbeats whose result was lost (events are not resent) must not
	 * pile up and stop the heartbeat. */
	for (unsigned i = 0; i < c->npend;) {
		if (!c->pend[i].wanted &&
		    now > c->pend[i].sent_us +
		                    4 * c->rig->heartbeat_ms * 1000ull)
			memmove(c->pend + i, c->pend + i + 1,
			        (--c->npend - i) * sizeof c->pend[0]);
		else
			i++;
	}
	/* The heartbeat keeps the dead-man timer quiet while we wait. */
	/* Only when the window has room: a heartbeat never waits (and
	 * never recurses into this function through send_msg). */
	if (c->rig->deadman_ms && c->npend < PENDING_MAX / 2 &&
	    ogm_link_host_in_flight(&c->link) + 1 < OGM_LINK_WINDOW &&
	    now >= c->last_tx_us + c->rig->heartbeat_ms * 1000ull) {
		struct ogm_msg hb = {.id = OGM_MSG_ID_heartbeat};
		hb.u.heartbeat.host_ms = (uint32_t)(now / 1000);
		send_msg(c, &hb, 0);
	}
	check_stats(c, now);
	return OGM_OK;
}

/* Block until something may have happened, at most until until_us. */
static int wait_io(struct ctrl *c, uint64_t until_us)
{
	struct pollfd fds[16];
	int n = transport_pollfds(c->t, fds, 16);
	uint64_t t = until_us, d = ogm_link_host_deadline(&c->link);
	uint64_t hb = c->last_tx_us + c->rig->heartbeat_ms * 1000ull;
	int r;

	if (n < 0)
		n = 0;
	if (transport_pending(c->t))
		return OGM_OK;
	if (d && d < t)
		t = d;
	/* Only when the window has room: a heartbeat never waits (and
	 * never recurses into this function through send_msg). */
	if (c->rig->deadman_ms && c->npend < PENDING_MAX / 2 &&
	    ogm_link_host_in_flight(&c->link) + 1 < OGM_LINK_WINDOW && hb < t)
		t = hb;
	/* Never a zero wait: a deadline that passed and is not moved on
	 * (nothing to send yet) must not spin without time advancing. */
	if (t < clock_now_us(c->clk) + MIN_WAIT_US)
		t = clock_now_us(c->clk) + MIN_WAIT_US;
	r = clock_wait(c->clk, fds, (unsigned)n, t);
	return r < 0 ? fail(c, r, "waiting for the controller: %s",
	                    ogm_strerror(r))
	             : OGM_OK;
}

static int send_msg(struct ctrl *c, const struct ogm_msg *m, int wanted)
{
	uint8_t buf[OGM_MSG_MAX];
	int len = ogm_msg_encode(m, buf, sizeof buf);
	int err;

	if (len < 0)
		return fail(c, len, "%s: cannot encode: %s",
		            ogm_msg_name(m->id), ogm_strerror(len));
	if (c->npend == PENDING_MAX)
		return fail(c, OGM_ERR_BUSY, "%d commands await their result",
		            PENDING_MAX);
	while ((err = ogm_link_host_send(&c->link, buf, (size_t)len,
	                                 clock_now_us(c->clk))) ==
	       OGM_ERR_BUSY) {
		/* Window full: let acks come in. A heartbeat does not wait
		 * (it is sent from ctrl_service, which this calls). */
		if (!wanted)
			return fail(c, OGM_ERR_BUSY, "link window full");
		int e = wait_io(c, clock_now_us(c->clk) + 100000);
		if (!e)
			e = ctrl_service(c);
		if (e)
			return e;
	}
	if (err)
		return fail(c, err, "sending %s: %s", ogm_msg_name(m->id),
		            ogm_strerror(err));
	if (c->down)
		return fail(c, OGM_ERR_DISCONNECTED,
		            "controller link lost (%s)",
		            transport_describe(c->t));
	log_trace("-> %s", ogm_msg_name(m->id));
	c->pend[c->npend++] = (struct pending){.cmd = m->id,
	                                       .wanted = wanted,
	                                       .id = c->next_id++,
	                                       .sent_us = clock_now_us(c->clk)};
	c->last_tx_us = clock_now_us(c->clk);
	return OGM_OK;
}

static int command_once(struct ctrl *c, const struct ogm_msg *cmd,
                        struct ogm_msg_result *res);

/* Commands that may run twice with the same effect. */
static int idempotent(int id)
{
	switch (id) {
	case OGM_MSG_ID_identify:
	case OGM_MSG_ID_get_axis:
	case OGM_MSG_ID_config_axis:
	case OGM_MSG_ID_config_safety:
	case OGM_MSG_ID_get_status:
	case OGM_MSG_ID_set_shutter:
	case OGM_MSG_ID_stop:
	case OGM_MSG_ID_clear_fault:
	case OGM_MSG_ID_clock_sync:
		return 1;
	default:
		return 0;
	}
}

/* Send one command and wait for its result. Returns the result's err
 * (OGM_OK or the controller's refusal; *res gets the whole result if not
 * NULL) or a link error. */
static int send_command(struct ctrl *c, const struct ogm_msg *cmd,
                        struct ogm_msg_result *res)
{
	int err = OGM_ERR_DROPPED;

	/* The link delivers every command exactly once, but results are
	 * events and may be lost on a noisy link; where running a command
	 * again is harmless, ask again. */
	for (int i = 0; i < (idempotent(cmd->id) ? 3 : 1); i++) {
		err = command_once(c, cmd, res);
		if ((err != OGM_ERR_DROPPED && err != OGM_ERR_TIMEOUT) ||
		    c->down)
			break;
	}
	return err;
}

static int command_once(struct ctrl *c, const struct ogm_msg *cmd,
                        struct ogm_msg_result *res)
{
	uint64_t until =
	        clock_now_us(c->clk) + c->rig->command_timeout_ms * 1000ull;
	int err = send_msg(c, cmd, 1);
	uint32_t id = c->next_id - 1;

	if (err)
		return err;
	for (;;) {
		for (unsigned i = 0; i < c->npend; i++) {
			struct pending *p = &c->pend[i];
			if (p->id != id || !p->done)
				continue;
			struct ogm_msg_result r = p->res;
			memmove(p, p + 1, (--c->npend - i) * sizeof *p);
			if (res)
				*res = r;
			if (r.err == OGM_ERR_DROPPED)
				return fail(c, r.err,
				            "the result of %s was lost on the "
				            "link",
				            ogm_msg_name(cmd->id));
			if (r.err)
				return fail(c, r.err,
				            "controller refused %s: %s",
				            ogm_msg_name(cmd->id),
				            ogm_strerror(r.err));
			return OGM_OK;
		}
		if (clock_now_us(c->clk) >= until) {
			/* Warned here too: send_command may ask again. */
			log_warn("controller did not answer %s within %u ms",
			         ogm_msg_name(cmd->id),
			         c->rig->command_timeout_ms);
			c->npend = 0; /* the link is out of step: reconnect */
			return fail(c, OGM_ERR_TIMEOUT,
			            "controller did not answer %s within %u ms",
			            ogm_msg_name(cmd->id),
			            c->rig->command_timeout_ms);
		}
		err = wait_io(c, until);
		if (!err)
			err = ctrl_service(c);
		if (err) {
			c->npend = 0;
			return err;
		}
	}
}

int ctrl_wait_event(struct ctrl *c, int id, struct ogm_msg *out,
                    uint64_t until_us)
{
	for (;;) {
		for (unsigned i = 0; i < c->nev; i++) {
			if (c->evq[i].id != id)
				continue;
			*out = c->evq[i];
			memmove(c->evq + i, c->evq + i + 1,
			        (--c->nev - i) * sizeof c->evq[0]);
			return OGM_OK;
		}
		if (c->fault_new && id != OGM_MSG_ID_fault) {
			c->fault_new = 0;
			return fault_fail(c);
		}
		if (clock_now_us(c->clk) >= until_us)
			return fail(c, OGM_ERR_TIMEOUT,
			            "no %s from the controller in time",
			            ogm_msg_name(id));
		int err = wait_io(c, until_us);
		if (!err)
			err = ctrl_service(c);
		if (err)
			return err;
	}
}

/* Forget queued events with this id (stale completions). */
static void drop_events(struct ctrl *c, int id)
{
	for (unsigned i = 0; i < c->nev;) {
		if (c->evq[i].id == id)
			memmove(c->evq + i, c->evq + i + 1,
			        (--c->nev - i) * sizeof c->evq[0]);
		else
			i++;
	}
}

const struct ogm_msg *ctrl_last_fault(const struct ctrl *c)
{
	return &c->fault;
}

static void flush_events(struct ctrl *c)
{
	c->nev = 0;
	c->fault_new = 0;
}

/* Command + its data event (sent before the result). */
static int query(struct ctrl *c, struct ogm_msg *cmd, int answer_id,
                 struct ogm_msg *answer)
{
	int err = OGM_ERR_DROPPED;

	/* Queries change nothing, so a reply or result lost on the link
	 * (events are not retransmitted) is simply asked for again: 12
	 * sends at most, the 4 x 3 of this loop and send_command's before.
	 * The answer taken must be this send's. When a result is lost its
	 * answer stays queued while the command is sent again; taking the
	 * oldest queued answer then returns that one, and from then on every
	 * query returns the answer of the query before it (wait_done took a
	 * status from before the move for where the move ended). So each
	 * send first forgets the queued answers: the controller sends a
	 * command's answer just before its result, so the answer queued
	 * when the result is in is this send's. */
	for (int i = 0; i < 12; i++) {
		drop_events(c, answer_id);
		err = command_once(c, cmd, NULL);
		if (!err)
			err = ctrl_wait_event(c, answer_id, answer,
			                      clock_now_us(c->clk));
		if (err != OGM_ERR_DROPPED && err != OGM_ERR_TIMEOUT)
			break;
		if (c->down)
			return fail(c, OGM_ERR_DISCONNECTED,
			            "controller link lost (%s)",
			            transport_describe(c->t));
	}
	return err;
}

static int identify(struct ctrl *c)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_identify}, r;
	uint32_t hash = ogm_msg_dict_hash();
	int err;

	m.u.identify.proto_version = OGM_PROTO_VERSION;
	err = query(c, &m, OGM_MSG_ID_identify_reply, &r);
	if (err == OGM_ERR_VERSION ||
	    (err == OGM_OK &&
	     (r.u.identify_reply.proto_version != OGM_PROTO_VERSION ||
	      r.u.identify_reply.dict_hash != hash))) {
		if (err == OGM_OK)
			return fail(c, OGM_ERR_VERSION,
			            "controller %s speaks protocol %u with "
			            "dictionary %08x (firmware %s); this ogm "
			            "speaks protocol %d with dictionary %08x: "
			            "flash a matching firmware or use a "
			            "matching ogm",
			            transport_describe(c->t),
			            r.u.identify_reply.proto_version,
			            (unsigned)r.u.identify_reply.dict_hash,
			            r.u.identify_reply.fw_version,
			            OGM_PROTO_VERSION, (unsigned)hash);
		if (ctrl_wait_event(c, OGM_MSG_ID_identify_reply, &r,
		                    clock_now_us(c->clk)) == OGM_OK)
			return fail(
			        c, OGM_ERR_VERSION,
			        "controller %s speaks protocol %u "
			        "(dictionary %08x, firmware %s) and refused "
			        "this ogm's protocol %d (dictionary %08x): "
			        "flash a matching firmware or use a "
			        "matching ogm",
			        transport_describe(c->t),
			        r.u.identify_reply.proto_version,
			        (unsigned)r.u.identify_reply.dict_hash,
			        r.u.identify_reply.fw_version,
			        OGM_PROTO_VERSION, (unsigned)hash);
		return fail(c, OGM_ERR_VERSION,
		            "controller %s refused protocol %d (dictionary "
		            "%08x): its version differs; flash a matching "
		            "firmware",
		            transport_describe(c->t), OGM_PROTO_VERSION,
		            (unsigned)hash);
	}
	if (err) {
		fail_wrap(c, err, "controller %s does not identify: %s",
		          transport_describe(c->t));
		return err;
	}
	c->info.proto_version = r.u.identify_reply.proto_version;
	c->info.dict_hash = r.u.identify_reply.dict_hash;
	c->info.build_id = r.u.identify_reply.build_id;
	c->info.naxes = r.u.identify_reply.naxes;
	c->info.reset_cause = r.u.identify_reply.reset_cause;
	snprintf(c->info.fw_version, sizeof c->info.fw_version, "%s",
	         r.u.identify_reply.fw_version);
	log_info("controller %s: firmware %s (build %08x), protocol %u",
	         transport_describe(c->t), c->info.fw_version,
	         (unsigned)c->info.build_id, c->info.proto_version);
	if (c->info.reset_cause)
		log_warn("controller reports a reset: %s",
		         ogm_fault_name(c->info.reset_cause));
	return OGM_OK;
}

/* The rig's safety limits, with the dead-man time given. */
static int send_safety(struct ctrl *c, uint32_t deadman_ms)
{
	const struct rig *r = c->rig;
	struct ogm_msg m = {.id = OGM_MSG_ID_config_safety};

	m.u.config_safety.collision_mdeg =
	        (uint32_t)lround(r->collision_deg * 1000);
	m.u.config_safety.deadman_ms = deadman_ms;
	m.u.config_safety.settle_us = r->settle_ms * 1000;
	m.u.config_safety.shutter_timeout_ms = r->shutter_timeout_ms;
	return send_command(c, &m, NULL);
}

static int configure(struct ctrl *c)
{
	const struct rig *r = c->rig;
	struct ogm_msg m;
	int err;

	for (int i = 0; i < OGM_NAXES; i++) {
		const struct rig_axis *a = &r->axis[i];
		struct ogm_msg_config_axis *ca = &m.u.config_axis;
		memset(&m, 0, sizeof m);
		m.id = OGM_MSG_ID_config_axis;
		ca->axis = (uint8_t)i;
		ca->flags = (a->enabled ? OGM_AXIS_F_ENABLED : 0) |
		            (a->continuous ? OGM_AXIS_F_CONTINUOUS : 0);
		ca->steps_per_rev = a->steps_per_rev;
		ca->min_pos = rig_deg_to_steps(r, i, a->min_deg);
		ca->max_pos = rig_deg_to_steps(r, i, a->max_deg);
		ca->max_speed = a->max_speed;
		ca->max_accel = a->max_accel;
		ca->home_dir = (int8_t)a->home_dir;
		ca->home_offset = rig_deg_to_steps(r, i, a->home_offset_deg);
		ca->home_travel =
		        (uint32_t)rig_deg_to_steps(r, i, a->home_travel_deg);
		ca->home_fast = a->home_fast;
		ca->home_slow = a->home_slow;
		ca->home_backoff =
		        (uint32_t)rig_deg_to_steps(r, i, a->home_backoff_deg);
		err = send_command(c, &m, NULL);
		if (err)
			return fail(c, err,
			            "controller refused the configuration of "
			            "axis %s: %s",
			            a->name, ogm_strerror(err));
	}
	err = send_safety(c, r->deadman_ms);
	if (err)
		fail(c, err, "controller refused the safety configuration: %s",
		     ogm_strerror(err));
	return err;
}

int ctrl_open(const char *spec, const struct rig *rig, struct clock *clk,
              struct ctrl **out, char *msg, size_t len)
{
	struct ctrl *c;
	int err;

	*out = NULL;
	if (!spec || !*spec)
		spec = rig->controller[0] ? rig->controller : "usb";
	c = calloc(1, sizeof *c);
	if (!c)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "controller: out of memory");
	c->rig = rig;
	c->clk = clk;
	err = transport_open(spec, &c->t, msg, len);
	if (err) {
		free(c);
		return err;
	}
	ogm_link_host_init(&c->link, link_write, c);
	c->stats_at_us = clock_now_us(clk);
	err = identify(c);
	if (!err) {
		struct ogm_msg_status st;
		err = ctrl_status(c, &st);
		/* A running or faulted controller is left as it is (so
		 * `ogm status` shows it); ctrl_prepare() takes it over. */
		if (!err && st.state != OGM_STATE_MOVING &&
		    st.state != OGM_STATE_HOMING && !st.moving)
			err = configure(c);
		else if (!err)
			log_info("controller is busy (%s): configuration "
			         "deferred",
			         ogm_state_name(st.state));
	}
	if (err) {
		ogm_errmsg_set(msg, len, err, "%s", c->errmsg);
		ctrl_free(c);
		return err;
	}
	*out = c;
	return OGM_OK;
}

void ctrl_free(struct ctrl *c)
{
	if (!c)
		return;
	/* A host that leaves on purpose hands the rig over: without this,
	 * the dead-man would latch a fault a few seconds after every `ogm`
	 * command, and the next one (`ogm status`, then `ogm home`) would
	 * find the rig faulted. A host that dies never gets here, so the
	 * dead-man still stops a rig whose host crashed mid-run. */
	if (!c->down && c->rig->deadman_ms && c->info.naxes &&
	    send_safety(c, 0))
		log_debug("controller kept its dead-man timer at exit");
	if (!c->down)
		ctrl_service(c);
	log_link_stats(c);
	transport_free(c->t);
	free(c);
}

const struct ctrl_info *ctrl_get_info(const struct ctrl *c)
{
	return &c->info;
}

const char *ctrl_describe(const struct ctrl *c)
{
	return transport_describe(c->t);
}

int ctrl_prepare(struct ctrl *c, int *was_reset)
{
	struct ogm_msg_status st;
	uint64_t until = clock_now_us(c->clk) + 60000000ull;
	int err = ctrl_status(c, &st);

	if (was_reset)
		*was_reset = 0;
	/* A move or homing left running (the host was killed mid-move):
	 * stop it; configuration is refused while axes run. */
	while (!err && (st.state == OGM_STATE_MOVING ||
	                st.state == OGM_STATE_HOMING || st.moving)) {
		if (clock_now_us(c->clk) >= until)
			return fail(c, OGM_ERR_TIMEOUT,
			            "the axes left running did not stop within "
			            "60 s");
		err = ctrl_stop(c, 0x1f);
		if (!err)
			err = ctrl_idle(c, clock_now_us(c->clk) + 100000);
		if (!err)
			err = ctrl_status(c, &st);
	}
	/* The e-stop state latches both the e-stop input and the estop
	 * command (`ogm stop`); only a pressed input refuses the clear. */
	if (!err &&
	    (st.state == OGM_STATE_FAULT ||
	     (st.state == OGM_STATE_ESTOP && !(st.inputs & OGM_IN_ESTOP)))) {
		log_warn("controller fault latched: %s; clearing it",
		         ogm_fault_name(st.fault));
		err = clear_fault(c);
		if (!err)
			err = ctrl_status(c, &st);
	}
	if (!err && st.state == OGM_STATE_ESTOP)
		return fail(c, OGM_ERR_ESTOP,
		            "the emergency stop is pressed: release it first");
	if (err)
		return err;
	if (st.homed != 0x1f && was_reset)
		*was_reset = 1;
	/* A move accepted although its result was lost may still run. */
	for (int i = 0;; i++) {
		err = configure(c);
		if (err != OGM_ERR_BUSY || i == 3)
			return err;
		ctrl_stop(c, 0x1f);
		ctrl_idle(c, clock_now_us(c->clk) + 500000);
	}
}

int ctrl_reconnect(struct ctrl *c, uint64_t timeout_us, int *was_reset)
{
	uint64_t until = clock_now_us(c->clk) + timeout_us;
	int err;

	if (c->rebooted && !c->down) {
		/* The link has already resynchronised with the new boot; a
		 * link reset (SEQ 0) would bring back the ambiguity the
		 * protocol's peer-reset rule avoids. Identify, reconfigure;
		 * the axes need homing. */
		c->rebooted = 0;
		err = identify(c);
		if (err)
			return err;
		if (was_reset)
			*was_reset = 1;
		log_info("controller back after a reboot (%s)",
		         transport_describe(c->t));
		return ctrl_prepare(c, was_reset);
	}
	for (;;) {
		err = transport_reopen(c->t);
		if (err)
			fail(c, err, "%s", transport_errmsg(c->t));
		if (!err) {
			c->down = 0;
			c->rebooted = 0;
			c->npend = 0;
			flush_events(c);
			ogm_link_host_reset(&c->link);
			err = identify(c);
		}
		/* The peer may accept and drop us again while it is still
		 * unplugged: keep trying until the deadline. */
		if (!err ||
		    (err != OGM_ERR_NODEV && err != OGM_ERR_IO &&
		     err != OGM_ERR_DISCONNECTED && err != OGM_ERR_TIMEOUT))
			break;
		if (clock_now_us(c->clk) >= until) {
			fail_wrap(c, err, "controller %s did not come back: %s",
			          transport_describe(c->t));
			return err;
		}
		err = clock_sleep_us(c->clk, 200000);
		if (err)
			return fail(c, err, "waiting for the controller: %s",
			            ogm_strerror(err));
	}
	if (err)
		return err;
	log_info("controller link back (%s)", transport_describe(c->t));
	return ctrl_prepare(c, was_reset);
}

int ctrl_idle(struct ctrl *c, uint64_t until_us)
{
	return ctrl_wait_fd(c, -1, until_us);
}

int ctrl_wait_fd(struct ctrl *c, int fd, uint64_t until_us)
{
	for (;;) {
		struct pollfd fds[17];
		int n = transport_pollfds(c->t, fds, 16), r;
		uint64_t t = until_us, d = ogm_link_host_deadline(&c->link);
		uint64_t hb = c->last_tx_us + c->rig->heartbeat_ms * 1000ull;
		if (n < 0)
			n = 0;
		if (fd >= 0) {
			fds[n].fd = fd;
			fds[n].events = POLLIN;
			n++;
		}
		if (d && d < t)
			t = d;
		/* Only when the window has room: a heartbeat never waits (and
	 * never recurses into this function through send_msg). */
		if (c->rig->deadman_ms && c->npend < PENDING_MAX / 2 &&
		    ogm_link_host_in_flight(&c->link) + 1 < OGM_LINK_WINDOW &&
		    hb < t)
			t = hb;
		if (t < clock_now_us(c->clk) + MIN_WAIT_US)
			t = clock_now_us(c->clk) + MIN_WAIT_US;
		r = transport_pending(c->t)
		            ? 0
		            : clock_wait(c->clk, fds, (unsigned)n, t);
		if (r < 0)
			return fail(c, r, "waiting for the controller: %s",
			            ogm_strerror(r));
		if (fd >= 0 && (fds[n - 1].revents & (POLLIN | POLLHUP)))
			return 1;
		r = ctrl_service(c);
		if (r)
			return r;
		if (clock_now_us(c->clk) >= until_us)
			return 0;
	}
}

int ctrl_status(struct ctrl *c, struct ogm_msg_status *st)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_get_status}, r;
	int err = query(c, &m, OGM_MSG_ID_status, &r);

	if (!err)
		*st = r.u.status;
	return err;
}

/* Upper bound for homing every axis in mask one after the other. */
static uint64_t home_timeout_us(const struct ctrl *c, uint8_t mask)
{
	double s = 5;

	for (int i = 0; i < OGM_NAXES; i++) {
		const struct rig_axis *a = &c->rig->axis[i];
		if (!(mask & (1u << i)))
			continue;
		double travel = rig_deg_to_steps(c->rig, i, a->home_travel_deg);
		double back = rig_deg_to_steps(c->rig, i, a->home_backoff_deg);
		s += travel / a->home_fast + 4 * back / a->home_slow + 1;
		/* ...and the way back to 0 after homing. */
		s += rig_move_time_s(c->rig, i, travel);
	}
	return (uint64_t)(s * 1e6);
}

/* Wait for a completion event (homed or move_done). Events are not
 * retransmitted, so one lost on a noisy link must not cost the whole
 * timeout: every rig second without it, the status says whether the
 * controller has finished anyway (then the event is rebuilt from it). */
static int wait_done(struct ctrl *c, int id, struct ogm_msg *out,
                     uint64_t until_us, uint8_t home_mask)
{
	for (;;) {
		uint64_t now = clock_now_us(c->clk), step = now + 1000000;
		struct ogm_msg_status st;
		int err = ctrl_wait_event(c, id, out,
		                          step < until_us ? step : until_us);
		if (err != OGM_ERR_TIMEOUT || clock_now_us(c->clk) >= until_us)
			return err;
		err = ctrl_status(c, &st);
		if (err == OGM_ERR_DISCONNECTED || err == OGM_ERR_INTERRUPTED)
			return err;
		if (err)
			continue; /* try again next second */
		if (st.state == OGM_STATE_FAULT || st.state == OGM_STATE_ESTOP)
			return fail(c, OGM_ERR_FAULT,
			            "controller in %s state (%s) before %s",
			            ogm_state_name(st.state),
			            ogm_fault_name(st.fault), ogm_msg_name(id));
		if (st.state == OGM_STATE_MOVING ||
		    st.state == OGM_STATE_HOMING || st.moving)
			continue;
		if (id == OGM_MSG_ID_homed &&
		    (st.homed & home_mask) != home_mask)
			return fail(c, OGM_ERR_STATE,
			            "homing ended without success (homed "
			            "0x%02x of 0x%02x)",
			            st.homed, home_mask);
		/* Finished; the event was lost. */
		if (ctrl_wait_event(c, id, out, clock_now_us(c->clk)) == OGM_OK)
			return OGM_OK;
		log_debug("%s lost on the link; status says done",
		          ogm_msg_name(id));
		memset(out, 0, sizeof *out);
		out->id = (uint8_t)id;
		if (id == OGM_MSG_ID_move_done) {
			memcpy(out->u.move_done.pos, st.pos, sizeof st.pos);
			out->u.move_done.time_us = st.time_us;
		} else {
			out->u.homed.mask = home_mask;
			memcpy(out->u.homed.pos, st.pos, sizeof st.pos);
		}
		return OGM_OK;
	}
}

int ctrl_home(struct ctrl *c, uint8_t mask)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_home}, r;
	int err;

	m.u.home.mask = mask;
	flush_events(c);
	err = send_command(c, &m, NULL);
	if (err)
		return err;
	err = wait_done(c, OGM_MSG_ID_homed, &r,
	                clock_now_us(c->clk) + home_timeout_us(c, mask), mask);
	if (err == OGM_ERR_TIMEOUT)
		fail(c, err, "homing did not finish in time");
	return err;
}

int ctrl_move(struct ctrl *c, uint8_t mask, const int32_t pos[OGM_NAXES],
              struct ogm_msg_result *res)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_move};
	struct ogm_msg_status st;
	double t = 0;
	int err;

	/* The timeout needs the distance: ask where we are. */
	err = ctrl_status(c, &st);
	if (err)
		return err;
	for (int i = 0; i < OGM_NAXES; i++) {
		if (!(mask & (1u << i)))
			continue;
		double d =
		        rig_move_time_s(c->rig, i, (double)pos[i] - st.pos[i]);
		t = d > t ? d : t;
	}
	c->move_timeout_us =
	        (uint64_t)((t * 1.5 + 2) * 1e6) + c->rig->settle_ms * 1000ull;
	m.u.move.mask = mask;
	memcpy(m.u.move.pos, pos, sizeof m.u.move.pos);
	/* Stale move_done events must not satisfy the next wait. */
	drop_events(c, OGM_MSG_ID_move_done);
	err = send_command(c, &m, res);
	if (err == OGM_ERR_TIMEOUT || err == OGM_ERR_DROPPED) {
		/* The link delivered the move but its result was lost: the
		 * controller's state says whether it was accepted. */
		struct ogm_msg_status now;
		int e2 = ctrl_status(c, &now);
		int there = 1;
		for (int i = 0; i < OGM_NAXES; i++)
			if ((mask & (1u << i)) && now.pos[i] != pos[i])
				there = 0;
		if (!e2 && (now.state == OGM_STATE_MOVING || there)) {
			log_debug("move result lost; the controller took it");
			err = OGM_OK;
		}
	}
	return err;
}

int ctrl_wait_move(struct ctrl *c, struct ogm_msg_move_done *done)
{
	struct ogm_msg r;
	int err = wait_done(c, OGM_MSG_ID_move_done, &r,
	                    clock_now_us(c->clk) + c->move_timeout_us, 0);

	if (!err && done)
		*done = r.u.move_done;
	if (err == OGM_ERR_TIMEOUT)
		fail(c, err, "move did not finish within %.1f s",
		     c->move_timeout_us / 1e6);
	return err;
}

int ctrl_stop(struct ctrl *c, uint8_t mask)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_stop};

	m.u.stop.mask = mask;
	return send_command(c, &m, NULL);
}

int ctrl_estop(struct ctrl *c)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_estop};

	return send_command(c, &m, NULL);
}

static int clear_fault(struct ctrl *c)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_clear_fault};

	c->fault_new = 0;
	return send_command(c, &m, NULL);
}

int ctrl_shutter(struct ctrl *c, int open)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_set_shutter};
	struct ogm_msg_status st;
	uint64_t until;
	int err;

	m.u.set_shutter.open = open ? 1 : 0;
	err = send_command(c, &m, NULL);
	if (err)
		return err;
	/* The command returns at once; the blade takes its time. Wait for
	 * the sense input, so a trigger right after finds it in place. */
	/* (plus room for status queries lost on a noisy link) */
	until = clock_now_us(c->clk) + c->rig->shutter_timeout_ms * 1000ull +
	        100000 + 2 * c->rig->command_timeout_ms * 1000ull;
	for (;;) {
		err = ctrl_status(c, &st);
		if (err)
			return err;
		if (!!(st.inputs & OGM_IN_SHUTTER_OPEN) == !!open)
			return OGM_OK;
		if (st.state == OGM_STATE_FAULT)
			return fail(c, OGM_ERR_FAULT,
			            "controller in fault state (%s) while the "
			            "shutter moved",
			            ogm_fault_name(st.fault));
		if (clock_now_us(c->clk) >= until)
			return fail(c, OGM_ERR_SHUTTER,
			            "shutter did not %s within %u ms",
			            open ? "open" : "close",
			            c->rig->shutter_timeout_ms);
		err = clock_sleep_us(c->clk, 5000);
		if (err)
			return fail(c, err, "waiting for the shutter: %s",
			            ogm_strerror(err));
	}
}

int ctrl_polarizer(struct ctrl *c, int32_t angle_mdeg)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_set_polarizer};
	struct ogm_msg_status st;
	const struct rig *r = c->rig;
	int err = ctrl_status(c, &st);
	double steps;

	if (err)
		return err;
	/* The firmware runs it as a move of axis 4: result, then move_done. */
	steps = angle_mdeg / 360000.0 *
	                r->axis[OGM_AXIS_POLARIZER].steps_per_rev -
	        st.pos[OGM_AXIS_POLARIZER];
	c->move_timeout_us =
	        (uint64_t)((rig_move_time_s(r, OGM_AXIS_POLARIZER, steps) *
	                            1.5 +
	                    2) *
	                   1e6);
	drop_events(c, OGM_MSG_ID_move_done);
	m.u.set_polarizer.angle_mdeg = angle_mdeg;
	err = send_command(c, &m, NULL);
	if (!err)
		err = ctrl_wait_move(c, NULL);
	return err;
}

int ctrl_trigger(struct ctrl *c, uint32_t token, uint8_t mode,
                 uint32_t exposure_us, int dark)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_trigger};

	m.u.trigger.token = token;
	m.u.trigger.mode = mode;
	m.u.trigger.exposure_us = exposure_us;
	m.u.trigger.dark = dark ? 1 : 0;
	return send_command(c, &m, NULL);
}

int ctrl_clock_sync(struct ctrl *c, int64_t *offset_us, uint64_t *rtt_us)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_clock_sync}, r;
	uint64_t t0 = clock_now_us(c->clk), t1;
	int err;

	m.u.clock_sync.host_us = t0;
	err = query(c, &m, OGM_MSG_ID_clock, &r);
	if (err)
		return err;
	t1 = clock_now_us(c->clk);
	/* The controller read its clock about half way through. */
	if (offset_us)
		*offset_us = (int64_t)r.u.clock.ctrl_us -
		             (int64_t)(r.u.clock.host_us + (t1 - t0) / 2);
	if (rtt_us)
		*rtt_us = t1 - t0;
	return OGM_OK;
}

void ctrl_get_stats(const struct ctrl *c, struct ogm_link_stats *st)
{
	*st = c->link.stats;
}

static void log_link_stats(struct ctrl *c)
{
	const struct ogm_link_stats *s = &c->link.stats;

	log_msg(s->retransmits || s->frame.crc_errors ? LOG_INFO : LOG_DEBUG,
	        "controller link: %u frames sent, %u retransmits, %u "
	        "timeouts, %u received, %u CRC errors, %u event gaps",
	        s->tx_frames, s->retransmits, s->timeouts, s->rx_frames,
	        s->frame.crc_errors, s->event_gaps);
	if (c->ev_dropped)
		log_warn("controller link: %u events dropped (queue full)",
		         c->ev_dropped);
}
