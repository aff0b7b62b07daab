/* test_link.c - the link's rules one at a time, frames carried by hand:
 * in-order execution, NAK, duplicates, window, RTT/RTO arithmetic, Karn,
 * backoff, event gaps, piggy-backed ACKs, SEQ wrap, resynchronisation, and
 * the BOOT handshake by which the host sees a controller reboot. */
#include <stdint.h>
#include <string.h>

#include "../check.h"
#include "ogm_err.h"
#include "ogm_frame.h"
#include "ogm_link.h"

/* Frames written by one end, one per write() call. */
struct wire {
	int n;
	uint8_t len[256];
	uint8_t f[256][OGM_FRAME_MAX];
};

static void wire_write(void *ctx, const uint8_t *buf, size_t len)
{
	struct wire *w = ctx;

	if (w->n < 256 && len <= OGM_FRAME_MAX) {
		memcpy(w->f[w->n], buf, len);
		w->len[w->n++] = (uint8_t)len;
	}
}

/* What a frame says (decoded by an independent decoder). */
static struct ogm_frame peek(const struct wire *w, int i)
{
	static struct ogm_frame_decoder d;
	struct ogm_frame f = {0};
	int got = 0;

	ogm_frame_decoder_init(&d);
	ogm_frame_decode(&d, w->f[i], w->len[i], &f, &got);
	CHECK(got);
	return f;
}

/* Payloads delivered to the application, as 32-bit counters. */
struct app {
	int n;
	uint32_t v[2048];
	struct ogm_link_ctrl *reply; /* if set, answer each command */
};

static void app_deliver(void *ctx, const uint8_t *p, size_t len)
{
	struct app *a = ctx;
	uint32_t v = 0;

	CHECK_EQ(len, sizeof(v));
	memcpy(&v, p, sizeof(v));
	if (a->n < 2048)
		a->v[a->n++] = v;
	if (a->reply)
		CHECK_EQ(ogm_link_ctrl_send(a->reply, p, len), OGM_OK);
}

struct pair {
	struct ogm_link_host h;
	struct ogm_link_ctrl c;
	struct wire hw, cw;    /* frames written by host, by controller */
	struct app exec, evts; /* commands run, events received */
};

static void pair_init(struct pair *p)
{
	memset(p, 0, sizeof(*p));
	ogm_link_host_init(&p->h, wire_write, &p->hw);
	ogm_link_ctrl_init(&p->c, wire_write, &p->cw);
}

static int send_u32(struct pair *p, uint32_t v, uint64_t now)
{
	return ogm_link_host_send(&p->h, (const uint8_t *)&v, sizeof(v), now);
}

static void to_ctrl(struct pair *p, int i)
{
	ogm_link_ctrl_rx(&p->c, p->hw.f[i], p->hw.len[i], app_deliver,
	                 &p->exec);
}

static void to_host(struct pair *p, int i, uint64_t now)
{
	ogm_link_host_rx(&p->h, p->cw.f[i], p->cw.len[i], now, app_deliver,
	                 &p->evts);
}

/* Send one command and carry it and its ACK: synchronises a fresh pair. */
static void handshake(struct pair *p, uint32_t v, uint64_t t0, uint64_t t1)
{
	int h = p->hw.n, c = p->cw.n;

	CHECK_EQ(send_u32(p, v, t0), OGM_OK);
	to_ctrl(p, h);
	to_host(p, c, t1);
}

static void test_basic_and_rtt(void)
{
	static struct pair p;

	pair_init(&p);
	CHECK_EQ(ogm_link_host_deadline(&p.h), 0);
	CHECK_EQ(p.h.rto_us, OGM_LINK_RTO_INIT_US);
	/* unsynced: one frame in flight */
	CHECK_EQ(send_u32(&p, 100, 1000), OGM_OK);
	CHECK_EQ(send_u32(&p, 101, 1000), OGM_ERR_BUSY);
	CHECK_EQ(ogm_link_host_deadline(&p.h), 1000 + OGM_LINK_RTO_INIT_US);
	CHECK_EQ(ogm_link_ctrl_rx(&p.c, p.hw.f[0], p.hw.len[0], app_deliver,
	                          &p.exec),
	         1);
	CHECK_EQ(p.exec.n, 1);
	CHECK_EQ(p.exec.v[0], 100);
	CHECK_EQ(p.cw.n, 1);
	struct ogm_frame f = peek(&p.cw, 0);
	CHECK_EQ(f.type, OGM_FRAME_ACK);
	CHECK_EQ(f.ack, 1);
	/* RTT 1000 us: SRTT 1000, RTTVAR 500, RTO 1000 + 4 * 500 */
	to_host(&p, 0, 2000);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(ogm_link_host_deadline(&p.h), 0);
	CHECK_EQ(p.h.srtt_us, 1000);
	CHECK_EQ(p.h.rttvar_us, 500);
	CHECK_EQ(p.h.rto_us, 3000);
	/* second sample 3000: RTTVAR (3*500 + 2000)/4 = 875,
	 * SRTT (7*1000 + 3000)/8 = 1250, RTO 1250 + 3500 = 4750 */
	CHECK_EQ(send_u32(&p, 101, 10000), OGM_OK);
	to_ctrl(&p, 1);
	to_host(&p, 1, 13000);
	CHECK_EQ(p.h.rttvar_us, 875);
	CHECK_EQ(p.h.srtt_us, 1250);
	CHECK_EQ(p.h.rto_us, 4750);
	/* tiny RTTs clamp the RTO at the minimum */
	for (int i = 0; i < 40; i++) {
		int h = p.hw.n, c = p.cw.n;
		CHECK_EQ(send_u32(&p, 102 + (uint32_t)i, 20000 + 100 * i),
		         OGM_OK);
		to_ctrl(&p, h);
		to_host(&p, c, 20000 + 100 * i + 10);
	}
	CHECK_EQ(p.h.rto_us, OGM_LINK_RTO_MIN_US);
	CHECK(p.h.srtt_us < 100);
	CHECK_EQ(p.exec.n, 42);
	for (int i = 0; i < p.exec.n; i++)
		CHECK_EQ(p.exec.v[i], 100 + (uint32_t)i);
	CHECK_EQ(p.h.stats.retransmits, 0);
	CHECK_EQ(p.h.stats.tx_frames, 42);
	CHECK_EQ(p.c.stats.rx_frames, 42);
}

static void test_window_nak_duplicate(void)
{
	static struct pair p;

	pair_init(&p);
	handshake(&p, 0, 0, 1000);
	CHECK(p.h.synced);
	/* the full window, then BUSY */
	for (uint32_t i = 1; i <= OGM_LINK_WINDOW; i++)
		CHECK_EQ(send_u32(&p, i, 5000), OGM_OK);
	CHECK_EQ(send_u32(&p, 99, 5000), OGM_ERR_BUSY);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), OGM_LINK_WINDOW);
	uint8_t big[OGM_FRAME_PAYLOAD_MAX + 1] = {0};
	CHECK_EQ(ogm_link_host_send(&p.h, big, sizeof(big), 5000),
	         OGM_ERR_RANGE);
	CHECK_EQ(ogm_link_ctrl_send(&p.c, big, sizeof(big)), OGM_ERR_RANGE);

	/* frame 1 of the window is lost: 2 and 3 arrive and are NAKed */
	to_ctrl(&p, 2);
	to_ctrl(&p, 3);
	CHECK_EQ(p.exec.n, 1);
	CHECK_EQ(p.c.stats.naks_sent, 2);
	CHECK_EQ(p.cw.n, 3);
	struct ogm_frame f = peek(&p.cw, 1);
	CHECK_EQ(f.type, OGM_FRAME_NAK);
	CHECK_EQ(f.ack, 1);
	/* first NAK: go back to 1 and resend the whole window */
	int before = p.hw.n;
	to_host(&p, 1, 7000);
	CHECK_EQ(p.h.stats.naks_received, 1);
	CHECK_EQ(p.h.stats.retransmits, OGM_LINK_WINDOW);
	CHECK_EQ(p.hw.n, before + OGM_LINK_WINDOW);
	CHECK_EQ(peek(&p.hw, before).seq, 1);
	/* the second NAK answers an older copy: no second go-back */
	to_host(&p, 2, 7100);
	CHECK_EQ(p.h.stats.naks_received, 2);
	CHECK_EQ(p.h.stats.retransmits, OGM_LINK_WINDOW);
	/* the resent window runs in order */
	for (int i = before; i < before + OGM_LINK_WINDOW; i++)
		to_ctrl(&p, i);
	CHECK_EQ(p.exec.n, 1 + OGM_LINK_WINDOW);
	for (int i = 0; i < p.exec.n; i++)
		CHECK_EQ(p.exec.v[i], (uint32_t)i);
	/* a duplicate (an original copy arriving late) is re-ACKed, not run */
	int acks = p.cw.n;
	to_ctrl(&p, 4);
	CHECK_EQ(p.exec.n, 1 + OGM_LINK_WINDOW);
	CHECK_EQ(p.c.stats.duplicates, 1);
	CHECK_EQ(p.cw.n, acks + 1);
	f = peek(&p.cw, acks);
	CHECK_EQ(f.type, OGM_FRAME_ACK);
	CHECK_EQ(f.ack, 1 + OGM_LINK_WINDOW);
	/* one cumulative ACK frees the window; no RTT sample (Karn) */
	uint32_t srtt = p.h.srtt_us;
	to_host(&p, acks, 9000);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(p.h.srtt_us, srtt);
	/* a later NAK (after srtt/2) for an unsent SEQ does nothing */
	to_host(&p, 1, 20000);
	CHECK_EQ(p.h.stats.retransmits, OGM_LINK_WINDOW);
}

static void test_timeout_backoff_karn(void)
{
	static struct pair p;

	pair_init(&p);
	CHECK_EQ(send_u32(&p, 7, 0), OGM_OK);
	ogm_link_host_poll(&p.h, OGM_LINK_RTO_INIT_US - 1);
	CHECK_EQ(p.h.stats.timeouts, 0);
	CHECK_EQ(p.hw.n, 1);
	/* each timeout resends and doubles the RTO, up to the maximum */
	uint64_t t = OGM_LINK_RTO_INIT_US;
	static const uint32_t rto[] = {200000, 400000, 800000, 1000000,
	                               1000000};
	for (int i = 0; i < 5; i++) {
		CHECK_EQ(ogm_link_host_deadline(&p.h), t);
		ogm_link_host_poll(&p.h, t);
		CHECK_EQ(p.h.stats.timeouts, i + 1);
		CHECK_EQ(p.h.rto_us, rto[i]);
		CHECK_EQ(p.hw.n, i + 2);
		t += rto[i];
	}
	CHECK_EQ(p.h.stats.retransmits, 5);
	/* the ACK of a resent frame gives no RTT sample: the backed-off RTO
	 * stays (Karn) */
	to_ctrl(&p, 3);
	to_ctrl(&p, 5); /* duplicate: re-ACKed */
	CHECK_EQ(p.exec.n, 1);
	to_host(&p, 0, t);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(p.h.srtt_us, 0);
	CHECK_EQ(p.h.rto_us, OGM_LINK_RTO_MAX_US);
	CHECK_EQ(ogm_link_host_deadline(&p.h), 0);
	/* a frame sent once gives a sample and recomputes the RTO */
	handshake(&p, 8, t + 10, t + 510);
	CHECK_EQ(p.h.srtt_us, 500);
	CHECK_EQ(p.h.rto_us, OGM_LINK_RTO_MIN_US);
	/* a timeout with several in flight resends all of them, oldest first */
	for (uint32_t i = 0; i < 3; i++)
		send_u32(&p, 9 + i, t + 1000);
	int h = p.hw.n;
	ogm_link_host_poll(&p.h, t + 1000 + OGM_LINK_RTO_MIN_US);
	CHECK_EQ(p.hw.n, h + 3);
	CHECK_EQ(peek(&p.hw, h).seq, 2);
	CHECK_EQ(peek(&p.hw, h + 2).seq, 4);
	CHECK_EQ(p.h.rto_us, 2 * OGM_LINK_RTO_MIN_US);
	/* an ACK of new data ends the backoff (no RTT sample: resent) */
	int c = p.cw.n;
	for (int i = h; i < h + 3; i++)
		to_ctrl(&p, i);
	to_host(&p, c + 2, t + 9000);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(p.h.srtt_us, 500);
	CHECK_EQ(p.h.rto_us, OGM_LINK_RTO_MIN_US);
	CHECK_EQ(p.exec.n, 5);
}

static void test_events(void)
{
	static struct pair p;

	pair_init(&p);
	/* the controller sends events 0..5; 1, 3 and 4 are lost */
	for (uint32_t i = 0; i < 6; i++)
		CHECK_EQ(ogm_link_ctrl_send(&p.c, (const uint8_t *)&i, 4),
		         OGM_OK);
	CHECK_EQ(p.c.stats.tx_frames, 6);
	to_host(&p, 0, 10);
	to_host(&p, 2, 10);
	to_host(&p, 5, 10);
	CHECK_EQ(p.evts.n, 3);
	CHECK_EQ(p.h.stats.event_gaps, 3);
	/* late and repeated events are dropped, not delivered out of order */
	to_host(&p, 3, 10);
	to_host(&p, 5, 10);
	CHECK_EQ(p.evts.n, 3);
	CHECK_EQ(p.h.stats.duplicates, 2);
	CHECK_EQ(p.evts.v[2], 5);
	/* event SEQs wrap */
	for (uint32_t i = 6; i < 600; i++)
		ogm_link_ctrl_send(&p.c, (const uint8_t *)&i, 4);
	for (int i = 6; i < 256; i++)
		to_host(&p, i, 20);
	CHECK_EQ(p.h.stats.event_gaps, 3);
	CHECK_EQ(p.evts.n, 3 + 250);
}

/* A command whose execution sends an event is acknowledged by it. */
static void test_piggyback(void)
{
	static struct pair p;

	pair_init(&p);
	p.exec.reply = &p.c;
	CHECK_EQ(send_u32(&p, 42, 0), OGM_OK);
	to_ctrl(&p, 0);
	CHECK_EQ(p.cw.n, 1);
	struct ogm_frame f = peek(&p.cw, 0);
	CHECK_EQ(f.type, OGM_FRAME_DATA);
	CHECK_EQ(f.seq, 0);
	CHECK_EQ(f.ack, 1);
	to_host(&p, 0, 300);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(p.evts.n, 1);
	CHECK_EQ(p.evts.v[0], 42);
	CHECK_EQ(p.h.srtt_us, 300);
}

/* 600 pairs of commands through a perfect channel, SEQ 255 always lost:
 * the NAK and the retransmission cross the wrap. */
static void test_seq_wrap(void)
{
	static struct pair p;
	uint64_t t = 0;

	pair_init(&p);
	handshake(&p, 0, t, t + 100);
	for (uint32_t v = 1; v < 600; v++) {
		t += 10000;
		CHECK_EQ(send_u32(&p, v, t), OGM_OK);
		CHECK_EQ(send_u32(&p, 1000 + v, t), OGM_OK);
		int h = p.hw.n - 2, c = p.cw.n;
		if (peek(&p.hw, h).seq != 255)
			to_ctrl(&p, h);
		to_ctrl(&p, h + 1);
		for (int i = c; i < p.cw.n; i++)
			to_host(&p, i, t + 200);
		c = p.cw.n;
		for (int i = h + 2; i < p.hw.n; i++)
			to_ctrl(&p, i); /* the go-back after the NAK */
		for (int i = c; i < p.cw.n; i++)
			to_host(&p, i, t + 400);
		CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
		if (p.hw.n > 200)
			p.hw.n = p.cw.n = 0; /* reuse the capture buffers */
	}
	CHECK_EQ(p.h.next, (uint8_t)(1 + 2 * 599));
	CHECK_EQ(p.c.rx_expect, p.h.next);
	/* SEQ 255 comes round 4 times in 1199 frames */
	CHECK_EQ(p.c.stats.naks_sent, 4);
	CHECK_EQ(p.h.stats.retransmits, 4 * 2);
	CHECK_EQ(p.h.stats.timeouts, 0);
	CHECK_EQ(p.c.stats.rx_frames, 1 + 2 * 599 - 4 + 4 * 2);
	CHECK_EQ(p.exec.n, 1 + 2 * 599);
	int in_order = p.exec.v[0] == 0;
	for (uint32_t v = 1; v < 600; v++)
		in_order &=
		        p.exec.v[2 * v - 1] == v && p.exec.v[2 * v] == 1000 + v;
	CHECK(in_order);
}

/* The controller reboots while the host keeps its numbering: the first
 * frame it sees sets its SEQ. The host restarts while the controller keeps
 * its numbering: the host's first frame is refused and renumbered. */
static void test_resync(void)
{
	static struct pair p;

	pair_init(&p);
	for (uint32_t v = 0; v < 37; v++)
		handshake(&p, v, 1000 * v, 1000 * v + 100);
	CHECK_EQ(p.c.rx_expect, 37);
	CHECK_EQ(p.exec.n, 37);

	/* controller power cycle */
	ogm_link_ctrl_init(&p.c, wire_write, &p.cw);
	CHECK(!p.c.rx_synced);
	handshake(&p, 37, 50000, 50100);
	CHECK_EQ(p.exec.n, 38);
	CHECK_EQ(p.exec.v[37], 37);
	CHECK_EQ(p.c.rx_expect, 38);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	/* its ACK had BOOT and acknowledged the frame in flight */
	CHECK_EQ(p.h.stats.peer_resets, 1);
	CHECK_EQ(ogm_link_host_peer_reset(&p.h), 1);

	/* host restart, controller expects 38: SEQ 0 is 218 behind, so the
	 * controller calls it a duplicate and re-ACKs 38 */
	ogm_link_host_reset(&p.h);
	CHECK(!p.h.synced);
	int h = p.hw.n, c = p.cw.n;
	CHECK_EQ(send_u32(&p, 500, 60000), OGM_OK);
	CHECK_EQ(peek(&p.hw, h).seq, 0);
	to_ctrl(&p, h);
	CHECK_EQ(p.exec.n, 38);
	CHECK_EQ(peek(&p.cw, c).type, OGM_FRAME_ACK);
	to_host(&p, c, 60100);
	CHECK_EQ(p.hw.n, h + 2); /* renumbered and sent again at once */
	CHECK_EQ(peek(&p.hw, h + 1).seq, 38);
	to_ctrl(&p, h + 1);
	CHECK_EQ(p.exec.n, 39);
	CHECK_EQ(p.exec.v[38], 500);
	to_host(&p, c + 1, 60200);
	CHECK(p.h.synced);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);

	/* host restart, controller expects 39 + 160 = 199: SEQ 0 is from the
	 * future, so the controller NAKs it */
	for (uint32_t v = 0; v < 160; v++)
		handshake(&p, 600 + v, 70000 + 1000 * v, 70000 + 1000 * v + 50);
	CHECK_EQ(p.c.rx_expect, 199);
	ogm_link_host_reset(&p.h);
	h = p.hw.n;
	c = p.cw.n;
	CHECK_EQ(send_u32(&p, 900, 300000), OGM_OK);
	to_ctrl(&p, h);
	CHECK_EQ(peek(&p.cw, c).type, OGM_FRAME_NAK);
	to_host(&p, c, 300100);
	CHECK_EQ(peek(&p.hw, h + 1).seq, 199);
	to_ctrl(&p, h + 1);
	CHECK_EQ(p.exec.v[p.exec.n - 1], 900);
	CHECK_EQ(p.exec.n, 39 + 160 + 1);
	/* and then the full window again */
	to_host(&p, c + 1, 300200);
	for (uint32_t i = 0; i < OGM_LINK_WINDOW; i++)
		CHECK_EQ(send_u32(&p, 901 + i, 300300), OGM_OK);
	/* stats survive a reset */
	CHECK(p.h.stats.tx_frames > 200);
	CHECK_EQ(p.h.stats.peer_resets, 1);
	CHECK_EQ(ogm_link_host_peer_reset(&p.h), 0);
}

/* Carry every frame not carried yet, both ways, until none is left; *h and
 * *c are the indices of the first uncarried frame of each end. */
static void carry(struct pair *p, int *h, int *c, uint64_t now)
{
	while (*h < p->hw.n || *c < p->cw.n) {
		while (*h < p->hw.n)
			to_ctrl(p, (*h)++);
		while (*c < p->cw.n)
			to_host(p, (*c)++, now);
	}
}

/* The BOOT handshake of a fresh pair: flags on each frame, and neither the
 * first contact nor a stale copy of a BOOT frame is a peer reset. */
static void test_boot_handshake(void)
{
	static struct pair p;
	uint32_t v = 7;

	pair_init(&p);
	CHECK_EQ(p.c.boot, 1);
	/* an event before any command (e.g. the watchdog fault at boot):
	 * BOOT, and NOACK since no host SEQ is adopted yet */
	CHECK_EQ(ogm_link_ctrl_send(&p.c, (const uint8_t *)&v, 4), OGM_OK);
	struct ogm_frame f = peek(&p.cw, 0);
	CHECK_EQ(f.type, OGM_FRAME_DATA);
	CHECK_EQ(f.flags, OGM_FRAME_F_BOOT | OGM_FRAME_F_NOACK);
	to_host(&p, 0, 10);
	CHECK_EQ(p.evts.n, 1);
	CHECK_EQ(p.evts.v[0], 7);
	CHECK_EQ(p.h.stats.peer_resets, 0);
	CHECK_EQ(ogm_link_host_peer_reset(&p.h), 0);
	CHECK_EQ(p.h.peer_boot, 1);
	CHECK_EQ(p.h.contact, 0);
	/* the host's command says it has seen BOOT, which ends the
	 * controller's BOOT at once: the ACK has no flags */
	CHECK_EQ(send_u32(&p, 100, 20), OGM_OK);
	CHECK_EQ(peek(&p.hw, 0).flags, OGM_FRAME_F_BOOT);
	to_ctrl(&p, 0);
	CHECK_EQ(p.exec.n, 1);
	CHECK_EQ(p.c.boot, 0);
	CHECK_EQ(peek(&p.cw, 1).type, OGM_FRAME_ACK);
	CHECK_EQ(peek(&p.cw, 1).flags, 0);
	to_host(&p, 1, 30);
	CHECK_EQ(p.h.contact, 1);
	CHECK_EQ(p.h.peer_boot, 0);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(send_u32(&p, 101, 40), OGM_OK);
	CHECK_EQ(peek(&p.hw, 1).flags, 0);

	/* a silent boot: the command that is adopted is answered with BOOT
	 * (not NOACK), the next command carries BOOT back */
	pair_init(&p);
	CHECK_EQ(send_u32(&p, 200, 0), OGM_OK);
	CHECK_EQ(peek(&p.hw, 0).flags, 0);
	to_ctrl(&p, 0);
	f = peek(&p.cw, 0);
	CHECK_EQ(f.flags, OGM_FRAME_F_BOOT);
	CHECK_EQ(f.ack, 1);
	to_host(&p, 0, 100);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK(p.h.synced);
	CHECK_EQ(p.c.boot, 1);
	for (uint32_t i = 0; i < 3; i++)
		CHECK_EQ(send_u32(&p, 201 + i, 200), OGM_OK);
	for (int i = 1; i <= 3; i++)
		CHECK_EQ(peek(&p.hw, i).flags, OGM_FRAME_F_BOOT);
	to_ctrl(&p, 1);
	CHECK_EQ(p.c.boot, 0);
	CHECK_EQ(peek(&p.cw, 1).flags, 0);
	to_host(&p, 1, 300);
	CHECK_EQ(p.h.contact, 1);
	/* the BOOT ACK again (a duplicate on the wire) after contact: a
	 * stale copy, dropped; the window is untouched */
	int h = p.hw.n;
	uint32_t dups = p.h.stats.duplicates;
	to_host(&p, 0, 310);
	CHECK_EQ(p.h.stats.peer_resets, 0);
	CHECK_EQ(p.h.stats.duplicates, dups + 1);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 2);
	CHECK_EQ(p.hw.n, h);
	CHECK_EQ(p.h.peer_boot, 0);
	to_ctrl(&p, 2);
	to_ctrl(&p, 3);
	to_host(&p, 2, 320);
	to_host(&p, 3, 320);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(p.exec.n, 4);
	for (int i = 0; i < 4; i++)
		CHECK_EQ(p.exec.v[i], 200 + (uint32_t)i);
	CHECK_EQ(p.h.stats.peer_resets, 0);
}

/* The controller resets mid-stream, with host frames in flight and events
 * on the wire, and its new boot sends an event before any command: that
 * event is delivered, one peer reset is reported, and then commands run
 * exactly once and in order. */
static void test_peer_reset_event(void)
{
	static struct pair p;
	uint64_t t = 0;

	pair_init(&p);
	p.exec.reply = &p.c; /* each command is echoed by an event */
	for (uint32_t v = 0; v < 30; v++, t += 1000)
		handshake(&p, v, t, t + 100);
	CHECK_EQ(p.evts.n, 30);
	CHECK_EQ(p.h.contact, 1);
	/* three in flight; the controller runs two, their events are still
	 * on the wire when it resets */
	int h = p.hw.n, c = p.cw.n;
	for (uint32_t v = 100; v < 103; v++)
		CHECK_EQ(send_u32(&p, v, t), OGM_OK);
	to_ctrl(&p, h);
	to_ctrl(&p, h + 1);
	CHECK_EQ(p.exec.n, 32);
	ogm_link_ctrl_init(&p.c, wire_write, &p.cw);
	uint32_t boot_ev = 999;
	CHECK_EQ(ogm_link_ctrl_send(&p.c, (const uint8_t *)&boot_ev, 4),
	         OGM_OK);
	/* the old boot's events arrive first (the wire keeps order) */
	to_host(&p, c, t + 200);
	to_host(&p, c + 1, t + 200);
	CHECK_EQ(p.evts.n, 32);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 1);
	CHECK_EQ(p.h.stats.peer_resets, 0);
	/* the new boot's event restarts at SEQ 0: delivered, not dropped */
	CHECK_EQ(peek(&p.cw, c + 2).seq, 0);
	uint8_t old_base = p.h.base;
	to_host(&p, c + 2, t + 300);
	CHECK_EQ(p.evts.n, 33);
	CHECK_EQ(p.evts.v[32], 999);
	CHECK_EQ(p.h.stats.peer_resets, 1);
	CHECK_EQ(ogm_link_host_peer_reset(&p.h), 1);
	CHECK_EQ(ogm_link_host_peer_reset(&p.h), 0);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(ogm_link_host_deadline(&p.h), 0);
	CHECK(!p.h.synced);
	/* 40 commands after it, carried as they come */
	h = p.hw.n;
	c = p.cw.n;
	for (uint32_t v = 200; v < 240; v++) {
		t += 1000;
		CHECK_EQ(send_u32(&p, v, t), OGM_OK);
		if (v == 200) {
			CHECK_EQ(peek(&p.hw, h).seq, (uint8_t)(old_base + 128));
			CHECK_EQ(peek(&p.hw, h).flags, OGM_FRAME_F_BOOT);
		}
		carry(&p, &h, &c, t + 100);
		CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	}
	CHECK_EQ(p.exec.n, 32 + 40);
	for (int i = 0; i < 40; i++)
		CHECK_EQ(p.exec.v[32 + i], 200 + (uint32_t)i);
	CHECK_EQ(p.evts.n, 33 + 40);
	for (int i = 0; i < 40; i++)
		CHECK_EQ(p.evts.v[33 + i], 200 + (uint32_t)i);
	CHECK_EQ(p.h.stats.event_gaps, 0);
	CHECK_EQ(p.h.stats.peer_resets, 1);
	CHECK_EQ(ogm_link_host_peer_reset(&p.h), 0);
	CHECK_EQ(p.c.boot, 0);
	CHECK_EQ(p.h.contact, 1);
	CHECK_EQ(p.h.stats.retransmits, 0);
}

/* The controller resets silently with frames in flight; the host's resend
 * reaches the new boot, which adopts and runs them: the ACK of the first
 * says BOOT and acknowledges a frame in flight, so it is the peer reset.
 * The host's next command, numbered half the SEQ space away, is refused
 * with a NAK and renumbered, and runs once, after them. */
static void test_peer_reset_ack(void)
{
	static struct pair p;
	uint64_t t = 0;

	pair_init(&p);
	for (uint32_t v = 0; v < 20; v++, t += 1000)
		handshake(&p, v, t, t + 100);
	int h = p.hw.n, c = p.cw.n;
	for (uint32_t v = 300; v < 303; v++)
		CHECK_EQ(send_u32(&p, v, t), OGM_OK); /* all lost */
	ogm_link_ctrl_init(&p.c, wire_write, &p.cw);
	ogm_link_host_poll(&p.h, ogm_link_host_deadline(&p.h));
	CHECK_EQ(p.hw.n, h + 6);
	for (int i = h + 3; i < h + 6; i++)
		to_ctrl(&p, i);
	CHECK_EQ(p.exec.n, 23); /* the in-flight ones ran on the new boot */
	CHECK_EQ(p.c.rx_expect, 23);
	for (int i = c; i < c + 3; i++)
		CHECK_EQ(peek(&p.cw, i).flags, OGM_FRAME_F_BOOT);
	/* the first ACK: the peer reset */
	to_host(&p, c, t + 50000);
	CHECK_EQ(p.h.stats.peer_resets, 1);
	CHECK_EQ(ogm_link_host_peer_reset(&p.h), 1);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(p.h.peer_boot, 1);
	/* the caller's next command goes out before the other two ACKs
	 * arrive; they answer the forgotten frames, not it: no renumbering
	 * to their stale ACKs (which would make the controller take it for a
	 * duplicate and its re-ACK look like it ran) */
	h = p.hw.n;
	CHECK_EQ(send_u32(&p, 400, t + 50010), OGM_OK);
	CHECK_EQ(peek(&p.hw, h).seq, (uint8_t)(20 + 128));
	CHECK_EQ(peek(&p.hw, h).flags, OGM_FRAME_F_BOOT);
	to_host(&p, c + 1, t + 50020);
	to_host(&p, c + 2, t + 50020);
	CHECK_EQ(p.hw.n, h + 1);
	CHECK_EQ(p.h.stats.peer_resets, 1);
	c += 3;
	to_ctrl(&p, h);
	CHECK_EQ(p.exec.n, 23); /* from the future: not run */
	CHECK_EQ(peek(&p.cw, c).type, OGM_FRAME_NAK);
	CHECK_EQ(peek(&p.cw, c).flags, 0); /* the host saw BOOT: it ended */
	to_host(&p, c, t + 60100);
	CHECK_EQ(p.hw.n, h + 2);
	CHECK_EQ(peek(&p.hw, h + 1).seq, 23);
	CHECK_EQ(peek(&p.hw, h + 1).flags, 0);
	h++;
	c++;
	carry(&p, &h, &c, t + 60200);
	CHECK(p.h.synced);
	for (uint32_t v = 401; v < 420; v++) {
		CHECK_EQ(send_u32(&p, v, t + 70000 + 100 * v), OGM_OK);
		carry(&p, &h, &c, t + 70000 + 100 * v + 50);
	}
	CHECK_EQ(p.exec.n, 20 + 3 + 20);
	for (int i = 0; i < 20; i++)
		CHECK_EQ(p.exec.v[i], (uint32_t)i);
	for (int i = 0; i < 3; i++)
		CHECK_EQ(p.exec.v[20 + i], 300 + (uint32_t)i);
	for (int i = 0; i < 20; i++)
		CHECK_EQ(p.exec.v[23 + i], 400 + (uint32_t)i);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	CHECK_EQ(p.h.stats.peer_resets, 1);
}

/* BOOT is repeated until the host has seen it: the new boot's event and
 * its first ACK are lost, the re-ACK of the resend still says BOOT. */
static void test_peer_reset_lossy(void)
{
	static struct pair p;

	pair_init(&p);
	for (uint32_t v = 0; v < 10; v++)
		handshake(&p, v, 1000 * v, 1000 * v + 100);
	int h = p.hw.n, c = p.cw.n;
	CHECK_EQ(send_u32(&p, 10, 20000), OGM_OK);
	ogm_link_ctrl_init(&p.c, wire_write, &p.cw);
	uint32_t boot_ev = 999;
	ogm_link_ctrl_send(&p.c, (const uint8_t *)&boot_ev, 4); /* lost */
	to_ctrl(&p, h); /* adopted and run; its BOOT ACK is lost */
	CHECK_EQ(p.exec.n, 11);
	ogm_link_host_poll(&p.h, ogm_link_host_deadline(&p.h));
	to_ctrl(&p, h + 1); /* the resend: a duplicate, re-ACKed */
	CHECK_EQ(p.exec.n, 11);
	CHECK_EQ(p.cw.n, c + 3);
	CHECK_EQ(peek(&p.cw, c + 2).flags, OGM_FRAME_F_BOOT);
	CHECK_EQ(p.h.stats.peer_resets, 0);
	to_host(&p, c + 2, 300000);
	CHECK_EQ(p.h.stats.peer_resets, 1);
	CHECK_EQ(ogm_link_host_peer_reset(&p.h), 1);
	CHECK_EQ(p.evts.n, 0); /* no event was delivered, none is missing */
	/* then the handshake and 20 commands, each once, in order */
	h = p.hw.n;
	c = p.cw.n;
	for (uint32_t v = 11; v < 31; v++) {
		CHECK_EQ(send_u32(&p, v, 400000 + 1000 * v), OGM_OK);
		carry(&p, &h, &c, 400000 + 1000 * v + 100);
	}
	CHECK_EQ(p.exec.n, 31);
	for (int i = 0; i < 31; i++)
		CHECK_EQ(p.exec.v[i], (uint32_t)i);
	CHECK_EQ(p.c.boot, 0);
	CHECK_EQ(p.h.contact, 1);
	CHECK_EQ(p.h.stats.peer_resets, 1);
}

/* The documented late case: the new boot runs a resent frame that the old
 * boot had run and acknowledged, so its BOOT ACK acknowledges nothing in
 * flight and looks like a stale copy; the answer to the next command
 * acknowledges it and reports the peer reset. */
static void test_peer_reset_late(void)
{
	static struct pair p;

	pair_init(&p);
	for (uint32_t v = 0; v < 5; v++)
		handshake(&p, v, 1000 * v, 1000 * v + 100);
	int h = p.hw.n, c = p.cw.n;
	CHECK_EQ(send_u32(&p, 5, 10000), OGM_OK);
	to_ctrl(&p, h); /* old boot runs it; its ACK is on the wire */
	ogm_link_host_poll(&p.h, ogm_link_host_deadline(&p.h));
	ogm_link_ctrl_init(&p.c, wire_write, &p.cw);
	to_ctrl(&p, h + 1); /* the resend: the new boot runs it again */
	CHECK_EQ(p.exec.n, 7);
	to_host(&p, c, 200000);     /* old ACK */
	to_host(&p, c + 1, 200000); /* BOOT ACK of the same frame */
	CHECK_EQ(p.h.stats.peer_resets, 0);
	CHECK_EQ(ogm_link_host_in_flight(&p.h), 0);
	h = p.hw.n;
	c = p.cw.n;
	CHECK_EQ(send_u32(&p, 6, 210000), OGM_OK);
	to_ctrl(&p, h);
	CHECK_EQ(peek(&p.cw, c).flags, OGM_FRAME_F_BOOT);
	to_host(&p, c, 210100);
	CHECK_EQ(p.h.stats.peer_resets, 1);
	CHECK_EQ(ogm_link_host_peer_reset(&p.h), 1);
	CHECK_EQ(p.exec.n, 8);
	CHECK_EQ(p.exec.v[7], 6);
}

int main(void)
{
	test_basic_and_rtt();
	test_window_nak_duplicate();
	test_timeout_backoff_karn();
	test_events();
	test_piggyback();
	test_seq_wrap();
	test_resync();
	test_boot_handshake();
	test_peer_reset_event();
	test_peer_reset_ack();
	test_peer_reset_lossy();
	test_peer_reset_late();
	return check_report();
}
