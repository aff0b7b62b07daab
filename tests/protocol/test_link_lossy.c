/* test_link_lossy.c - a host end and a controller end through a simulated
 * channel that corrupts, loses, duplicates and reorders frames; virtual
 * time, deterministic seed. Every command must run exactly once and in
 * order, every event must be delivered or counted as a gap.
 *
 *   test_protocol_link_lossy PERCENT [COMMANDS [SEED]]
 *
 * PERCENT is the probability of each impairment per frame written, in each
 * direction: corrupt one random byte, drop, duplicate, delay so that later
 * frames overtake it. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../check.h"
#include "ogm_err.h"
#include "ogm_link.h"
#include "ogm_msg.h"

#define LATENCY_US 400 /* one way, plus up to JITTER_US */
#define JITTER_US 200
#define REORDER_US 1500 /* extra delay of a reordered frame */
#define QMAX 512        /* frames in flight per direction */

static unsigned long long rng;
static double loss; /* probability of each impairment */

static int chance(void)
{
	return (double)(check_rand(&rng) >> 11) / 9007199254740992.0 < loss;
}

struct chunk {
	uint64_t at;    /* delivery time */
	uint64_t order; /* insertion order: FIFO among equal times */
	uint8_t len;
	uint8_t data[OGM_FRAME_MAX];
};

/* One direction of the channel: frames in flight, delivered in time order
 * (FIFO unless reordered on purpose). */
struct pipe {
	struct chunk q[QMAX];
	int n;
	uint64_t last_at; /* FIFO: a normal frame never overtakes */
	uint64_t *now;
	uint64_t pushed;
	long written, dropped, corrupted, duplicated, reordered;
};

static void pipe_push(struct pipe *p, const uint8_t *buf, size_t len,
                      int reorder)
{
	uint64_t at = *p->now + LATENCY_US + check_rand(&rng) % JITTER_US;

	if (reorder) {
		at += REORDER_US;
		p->reordered++;
	} else {
		if (at < p->last_at)
			at = p->last_at;
		p->last_at = at;
	}
	if (p->n == QMAX) {
		fprintf(stderr, "pipe full\n");
		check_failures++;
		return;
	}
	struct chunk *c = &p->q[p->n++];
	c->at = at;
	c->order = p->pushed++;
	c->len = (uint8_t)len;
	memcpy(c->data, buf, len);
	if (chance()) {
		c->data[check_rand(&rng) % len] ^=
		        (uint8_t)(1 + check_rand(&rng) % 255);
		p->corrupted++;
	}
}

static void pipe_write(void *ctx, const uint8_t *buf, size_t len)
{
	struct pipe *p = ctx;

	p->written++;
	if (len > OGM_FRAME_MAX || len == 0) {
		fprintf(stderr, "bad write of %zu bytes\n", len);
		check_failures++;
		return;
	}
	if (chance()) {
		p->dropped++;
		return;
	}
	pipe_push(p, buf, len, chance());
	if (chance()) {
		p->duplicated++;
		pipe_push(p, buf, len, chance());
	}
}

/* Index of the earliest chunk, -1 if empty. */
static int pipe_first(const struct pipe *p)
{
	int best = -1;

	for (int i = 0; i < p->n; i++)
		if (best < 0 || p->q[i].at < p->q[best].at ||
		    (p->q[i].at == p->q[best].at &&
		     p->q[i].order < p->q[best].order))
			best = i;
	return best;
}

struct world {
	uint64_t now;
	struct pipe h2c, c2h;
	struct ogm_link_host host;
	struct ogm_link_ctrl ctrl;
	uint32_t executed; /* commands run by the controller */
	uint32_t out_of_order;
	uint32_t events_sent, events_got;
	uint32_t last_event;  /* counter carried by the last event received */
	uint32_t first_event; /* counter carried by the first one */
};

/* Controller application: a command is a heartbeat whose host_ms counts
 * up; it answers every command with a result event, every 10th also with a
 * clock event, so events outnumber commands. */
static void ctrl_deliver(void *ctx, const uint8_t *p, size_t len)
{
	struct world *w = ctx;
	struct ogm_msg m;

	if (ogm_msg_decode(&m, p, len) != OGM_OK ||
	    m.id != OGM_MSG_ID_heartbeat ||
	    m.u.heartbeat.host_ms != w->executed) {
		w->out_of_order++;
		return;
	}
	w->executed++;

	uint8_t buf[OGM_MSG_MAX];
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_result;
	m.u.result.cmd = OGM_MSG_ID_heartbeat;
	m.u.result.detail = (int32_t)w->events_sent;
	int n = ogm_msg_encode(&m, buf, sizeof(buf));
	CHECK_EQ(ogm_link_ctrl_send(&w->ctrl, buf, (size_t)n), OGM_OK);
	w->events_sent++;
	if (w->executed % 10 == 0) {
		memset(&m, 0, sizeof(m));
		m.id = OGM_MSG_ID_clock;
		m.u.clock.ctrl_us = w->now;
		m.u.clock.host_us = w->events_sent;
		n = ogm_msg_encode(&m, buf, sizeof(buf));
		CHECK_EQ(ogm_link_ctrl_send(&w->ctrl, buf, (size_t)n), OGM_OK);
		w->events_sent++;
	}
}

/* Host application: events must arrive in increasing order. */
static void host_deliver(void *ctx, const uint8_t *p, size_t len)
{
	struct world *w = ctx;
	struct ogm_msg m;
	uint32_t v;

	CHECK_EQ(ogm_msg_decode(&m, p, len), OGM_OK);
	v = m.id == OGM_MSG_ID_result ? (uint32_t)m.u.result.detail
	                              : (uint32_t)m.u.clock.host_us;
	if (w->events_got && v <= w->last_event) {
		fprintf(stderr, "event %u after %u\n", v, w->last_event);
		check_failures++;
	}
	if (!w->events_got)
		w->first_event =
		        v; /* those before it cannot be known missing */
	w->last_event = v;
	w->events_got++;
}

/* Deliver every chunk due by now, earliest first; 1 if any was. */
static int deliver_due(struct world *w)
{
	int any = 0;

	for (;;) {
		int a = pipe_first(&w->h2c), b = pipe_first(&w->c2h);
		uint64_t ta = a < 0 ? UINT64_MAX : w->h2c.q[a].at;
		uint64_t tb = b < 0 ? UINT64_MAX : w->c2h.q[b].at;
		if ((ta < tb ? ta : tb) > w->now)
			return any;
		struct pipe *p = ta <= tb ? &w->h2c : &w->c2h;
		int i = ta <= tb ? a : b;
		struct chunk c = p->q[i];
		p->q[i] = p->q[--p->n];
		if (p == &w->h2c)
			ogm_link_ctrl_rx(&w->ctrl, c.data, c.len, ctrl_deliver,
			                 w);
		else
			ogm_link_host_rx(&w->host, c.data, c.len, w->now,
			                 host_deliver, w);
		any = 1;
	}
}

/* Earliest future event: a delivery or the host's retransmission timer. */
static uint64_t next_time(const struct world *w)
{
	uint64_t t = UINT64_MAX, d = ogm_link_host_deadline(&w->host);
	int a = pipe_first(&w->h2c), b = pipe_first(&w->c2h);

	if (a >= 0 && w->h2c.q[a].at < t)
		t = w->h2c.q[a].at;
	if (b >= 0 && w->c2h.q[b].at < t)
		t = w->c2h.q[b].at;
	if (d && d < t)
		t = d;
	return t;
}

int main(int argc, char **argv)
{
	if (argc < 2) {
		fprintf(stderr, "usage: %s PERCENT [COMMANDS [SEED]]\n",
		        argv[0]);
		return 2;
	}
	static struct world w;
	double pct = atof(argv[1]);
	uint32_t total =
	        argc > 2 ? (uint32_t)strtoul(argv[2], NULL, 0) : 100000;
	rng = argc > 3 ? strtoull(argv[3], NULL, 0) : 0x4f474d31ull;
	loss = pct / 100.0;

	w.h2c.now = w.c2h.now = &w.now;
	ogm_link_host_init(&w.host, pipe_write, &w.h2c);
	ogm_link_ctrl_init(&w.ctrl, pipe_write, &w.c2h);

	uint32_t sent = 0;
	long steps = 0;
	while (w.executed < total || ogm_link_host_in_flight(&w.host)) {
		while (sent < total) {
			struct ogm_msg m;
			uint8_t buf[OGM_MSG_MAX];
			memset(&m, 0, sizeof(m));
			m.id = OGM_MSG_ID_heartbeat;
			m.u.heartbeat.host_ms = sent;
			int n = ogm_msg_encode(&m, buf, sizeof(buf));
			if (ogm_link_host_send(&w.host, buf, (size_t)n, w.now))
				break;
			sent++;
		}
		uint64_t t = next_time(&w);
		if (t == UINT64_MAX) {
			fprintf(stderr,
			        "deadlock: nothing in flight, %u of %u run\n",
			        w.executed, total);
			check_failures++;
			break;
		}
		if (t > w.now)
			w.now = t;
		deliver_due(&w);
		ogm_link_host_poll(&w.host, w.now);
		if (++steps > 100l * total + 1000000) {
			fprintf(stderr, "no progress\n");
			check_failures++;
			break;
		}
	}
	/* drain what is still on the wire, then one clean event so that a
	 * lost tail of events shows up as a gap */
	while (next_time(&w) != UINT64_MAX &&
	       !ogm_link_host_in_flight(&w.host)) {
		w.now = next_time(&w);
		deliver_due(&w);
	}
	loss = 0;
	{
		uint8_t buf[OGM_MSG_MAX];
		struct ogm_msg m;
		memset(&m, 0, sizeof(m));
		m.id = OGM_MSG_ID_result;
		m.u.result.detail = (int32_t)w.events_sent;
		int n = ogm_msg_encode(&m, buf, sizeof(buf));
		ogm_link_ctrl_send(&w.ctrl, buf, (size_t)n);
		w.events_sent++;
		while (next_time(&w) != UINT64_MAX) {
			w.now = next_time(&w);
			deliver_due(&w);
		}
	}

	const struct ogm_link_stats *hs = &w.host.stats, *cs = &w.ctrl.stats;
	printf("loss %.1f%% per impairment, %u commands, seed 0x%llx, "
	       "%.1f s virtual\n",
	       pct, total,
	       argc > 3 ? strtoull(argv[3], NULL, 0) : 0x4f474d31ull,
	       (double)w.now / 1e6);
	printf("channel h2c: %ld frames, dropped %ld, corrupted %ld, "
	       "duplicated %ld, reordered %ld\n",
	       w.h2c.written, w.h2c.dropped, w.h2c.corrupted, w.h2c.duplicated,
	       w.h2c.reordered);
	printf("channel c2h: %ld frames, dropped %ld, corrupted %ld, "
	       "duplicated %ld, reordered %ld\n",
	       w.c2h.written, w.c2h.dropped, w.c2h.corrupted, w.c2h.duplicated,
	       w.c2h.reordered);
	printf("host: sent %u, retransmits %u (%.3f per command), timeouts %u, "
	       "NAKs received %u, event gaps %u, final RTO %u us, SRTT %u us\n",
	       hs->tx_frames, hs->retransmits,
	       (double)hs->retransmits / (total ? total : 1), hs->timeouts,
	       hs->naks_received, hs->event_gaps, w.host.rto_us,
	       w.host.srtt_us);
	printf("controller: executed %u, duplicates %u, NAKs sent %u; "
	       "decoder crc %u len %u sync %u errors\n",
	       w.executed, cs->duplicates, cs->naks_sent, cs->frame.crc_errors,
	       cs->frame.len_errors, cs->frame.sync_errors);
	printf("events: sent %u, received %u, gaps %u, lost before the "
	       "first %u; peer resets %u\n",
	       w.events_sent, w.events_got, hs->event_gaps, w.first_event,
	       hs->peer_resets);

	/* exactly once, in order */
	CHECK_EQ(w.executed, total);
	CHECK_EQ(w.out_of_order, 0);
	CHECK_EQ(hs->tx_frames, total);
	CHECK_EQ(ogm_link_host_in_flight(&w.host), 0);
	/* the controller never rebooted: stale, duplicated and reordered
	 * copies of its BOOT handshake must not look like a reboot, and the
	 * handshake ended with the second command (the first one's ACK is
	 * a BOOT frame, so the second carries BOOT back) */
	CHECK_EQ(hs->peer_resets, 0);
	CHECK_EQ(ogm_link_host_peer_reset(&w.host), 0);
	if (total >= 2) {
		CHECK_EQ(w.ctrl.boot, 0);
		CHECK_EQ(w.host.peer_boot, 0);
		CHECK_EQ(w.host.contact, 1);
	}
	/* every event delivered or counted missing */
	CHECK_EQ(w.first_event + w.events_got + hs->event_gaps, w.events_sent);
	/* go-back-N resends up to a window per loss; these bounds are about
	 * twice what the default seed measures, so a retransmission storm
	 * (e.g. one go-back per NAK instead of per round trip) fails */
	double per_cmd = (double)hs->retransmits / (total ? total : 1);
	CHECK(per_cmd < (pct <= 1 ? 0.8 : pct <= 10 ? 5.5 : 1e9));
	if (loss == 0 && pct > 0) {
		/* the impairments really happened */
		CHECK(w.h2c.dropped > 0 && w.h2c.corrupted > 0 &&
		      w.h2c.duplicated > 0 && w.h2c.reordered > 0);
		CHECK(hs->retransmits > 0 && cs->naks_sent > 0);
	}
	return check_report();
}
