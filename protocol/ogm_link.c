/* ogm_link.c - go-back-N delivery of host commands, sequenced events */
#include "ogm_link.h"

#include <string.h> /* memcpy, memset */

#include "ogm_err.h"

_Static_assert(256 % OGM_LINK_WINDOW == 0,
               "slot index seq % WINDOW must survive the SEQ wrap");
_Static_assert(OGM_LINK_WINDOW < 128, "window must be < half the SEQ space");
_Static_assert(OGM_LINK_RTO_MIN_US <= OGM_LINK_RTO_INIT_US &&
                       OGM_LINK_RTO_INIT_US <= OGM_LINK_RTO_MAX_US,
               "RTO limits");

/* Feed buf[0..n) to dec and call fn(ctx, frame) for each good frame. */
#define FOR_EACH_FRAME(dec, buf, n, f, body)                                   \
	do {                                                                   \
		const uint8_t *p_ = (buf);                                     \
		size_t n_ = (n);                                               \
		int got_;                                                      \
		do {                                                           \
			size_t k_ =                                            \
			        ogm_frame_decode((dec), p_, n_, &(f), &got_);  \
			if (k_) {                                              \
				p_ += k_;                                      \
				n_ -= k_;                                      \
			}                                                      \
			if (got_) {                                            \
				body                                           \
			}                                                      \
		} while (got_ || n_);                                          \
	} while (0)

/* ---- controller end ---- */

void ogm_link_ctrl_init(struct ogm_link_ctrl *l, ogm_link_write_fn write,
                        void *write_ctx)
{
	memset(l, 0, sizeof(*l));
	ogm_frame_decoder_init(&l->dec);
	l->boot = 1;
	l->write = write;
	l->write_ctx = write_ctx;
}

/* The flag bits of every controller frame (see the header). */
static uint8_t ctrl_flags(const struct ogm_link_ctrl *l)
{
	return (uint8_t)((l->boot ? OGM_FRAME_F_BOOT : 0) |
	                 (l->rx_synced ? 0 : OGM_FRAME_F_NOACK));
}

static void ctrl_answer(struct ogm_link_ctrl *l, uint8_t type)
{
	uint8_t buf[OGM_FRAME_MIN];
	int n = ogm_frame_encode(buf, sizeof(buf), l->tx_seq, l->rx_expect,
	                         type | ctrl_flags(l), NULL, 0);

	if (n > 0)
		l->write(l->write_ctx, buf, (size_t)n);
}

static void ctrl_frame(struct ogm_link_ctrl *l, const struct ogm_frame *f,
                       ogm_link_deliver_fn deliver, void *deliver_ctx)
{
	l->stats.rx_frames++;
	if (f->type != OGM_FRAME_DATA)
		return; /* the host acknowledges nothing: events are not resent */
	if (f->flags & OGM_FRAME_F_BOOT)
		l->boot = 0; /* the host has seen our BOOT frames */
	if (!l->rx_synced) {
		/* first frame since boot: adopt the host's numbering */
		l->rx_expect = f->seq;
		l->rx_synced = 1;
	}
	uint8_t d = (uint8_t)(f->seq - l->rx_expect);
	if (d == 0) {
		uint8_t ev = l->tx_seq;

		/* advance first, so an event sent by deliver() acks it */
		l->rx_expect++;
		deliver(deliver_ctx, f->payload, f->len);
		if (l->tx_seq == ev)
			ctrl_answer(l, OGM_FRAME_ACK);
	} else if (d < 128) {
		/* from the future: an earlier frame was lost */
		l->stats.naks_sent++;
		ctrl_answer(l, OGM_FRAME_NAK);
	} else {
		/* already executed: our ACK was lost, say it again */
		l->stats.duplicates++;
		ctrl_answer(l, OGM_FRAME_ACK);
	}
}

int ogm_link_ctrl_rx(struct ogm_link_ctrl *l, const uint8_t *buf, size_t n,
                     ogm_link_deliver_fn deliver, void *deliver_ctx)
{
	uint32_t before = l->stats.rx_frames;
	struct ogm_frame f;

	FOR_EACH_FRAME(&l->dec, buf, n, f,
	               ctrl_frame(l, &f, deliver, deliver_ctx););
	l->stats.frame = l->dec.stats;
	return l->stats.rx_frames != before;
}

int ogm_link_ctrl_send(struct ogm_link_ctrl *l, const uint8_t *payload,
                       size_t len)
{
	uint8_t buf[OGM_FRAME_MAX];
	int n = ogm_frame_encode(buf, sizeof(buf), l->tx_seq, l->rx_expect,
	                         OGM_FRAME_DATA | ctrl_flags(l), payload, len);

	if (n < 0)
		return n;
	l->tx_seq++;
	l->stats.tx_frames++;
	l->write(l->write_ctx, buf, (size_t)n);
	return OGM_OK;
}

/* ---- host end ---- */

static struct ogm_link_host_slot *slot_of(struct ogm_link_host *l, uint8_t seq)
{
	return &l->slot[seq % OGM_LINK_WINDOW];
}

unsigned ogm_link_host_in_flight(const struct ogm_link_host *l)
{
	return (uint8_t)(l->next - l->base);
}

static void host_start(struct ogm_link_host *l)
{
	l->base = 0;
	l->next = 0;
	l->ev_expect = 0;
	l->ev_synced = 0;
	l->synced = 0;
	l->contact = 0;
	l->peer_boot = 0;
	l->peer_reset = 0;
	l->srtt_us = 0;
	l->rttvar_us = 0;
	l->rto_us = OGM_LINK_RTO_INIT_US;
	l->timer_us = 0;
	memset(l->slot, 0, sizeof(l->slot));
}

void ogm_link_host_init(struct ogm_link_host *l, ogm_link_write_fn write,
                        void *write_ctx)
{
	memset(l, 0, sizeof(*l));
	ogm_frame_decoder_init(&l->dec);
	l->write = write;
	l->write_ctx = write_ctx;
	host_start(l);
}

void ogm_link_host_reset(struct ogm_link_host *l)
{
	struct ogm_frame_stats fs = l->dec.stats;

	/* a partial frame from the old connection must not prefix the new */
	ogm_frame_decoder_init(&l->dec);
	l->dec.stats = fs;
	host_start(l);
}

int ogm_link_host_peer_reset(struct ogm_link_host *l)
{
	int r = l->peer_reset;

	l->peer_reset = 0;
	return r;
}

/* The flag bits of a host DATA frame encoded now. */
static uint8_t host_flags(const struct ogm_link_host *l)
{
	return l->peer_boot ? OGM_FRAME_F_BOOT : 0;
}

uint64_t ogm_link_host_deadline(const struct ogm_link_host *l)
{
	return l->timer_us;
}

static void host_arm_timer(struct ogm_link_host *l, uint64_t now_us)
{
	l->timer_us = ogm_link_host_in_flight(l) ? now_us + l->rto_us : 0;
}

/* Go-back-N: resend every frame in flight, oldest first. */
static void host_resend(struct ogm_link_host *l, uint64_t now_us)
{
	unsigned n = ogm_link_host_in_flight(l);

	for (unsigned i = 0; i < n; i++) {
		struct ogm_link_host_slot *s =
		        slot_of(l, (uint8_t)(l->base + i));

		s->retransmitted = 1;
		s->sent_us = now_us;
		l->stats.retransmits++;
		l->write(l->write_ctx, s->frame, s->len);
	}
	host_arm_timer(l, now_us);
}

/* RTO from the estimates, without backoff. */
static void host_rto_update(struct ogm_link_host *l)
{
	uint64_t rto = (uint64_t)l->srtt_us + 4ull * l->rttvar_us;

	if (rto < OGM_LINK_RTO_MIN_US)
		rto = OGM_LINK_RTO_MIN_US;
	if (rto > OGM_LINK_RTO_MAX_US)
		rto = OGM_LINK_RTO_MAX_US;
	l->rto_us = (uint32_t)rto;
}

/* Jacobson/Karels (RFC 6298) with integer arithmetic. */
static void host_rtt_sample(struct ogm_link_host *l, uint64_t rtt)
{
	if (rtt > 10ull * OGM_LINK_RTO_MAX_US)
		rtt = 10ull *
		      OGM_LINK_RTO_MAX_US; /* keeps the sums in 32 bits */
	uint32_t r = (uint32_t)rtt;

	if (!l->srtt_us && !l->rttvar_us) {
		l->srtt_us = r ? r : 1;
		l->rttvar_us = r / 2;
	} else {
		uint32_t delta =
		        l->srtt_us > r ? l->srtt_us - r : r - l->srtt_us;
		l->rttvar_us = (3 * l->rttvar_us + delta) / 4;
		l->srtt_us = (7 * l->srtt_us + r) / 8;
	}
	host_rto_update(l);
}

/* Process the cumulative ACK field of any controller frame; 1 if it
 * acknowledged something new. */
static int host_ack(struct ogm_link_host *l, uint8_t ack, uint64_t now_us)
{
	uint8_t acked = (uint8_t)(ack - l->base);

	if (acked == 0 || acked > ogm_link_host_in_flight(l))
		return 0;
	struct ogm_link_host_slot *newest = slot_of(l, (uint8_t)(ack - 1));
	if (!newest->retransmitted)
		host_rtt_sample(l, now_us - newest->sent_us);
	else if (l->srtt_us || l->rttvar_us)
		host_rto_update(l); /* progress: drop the timeout backoff */
	l->base = ack;
	l->synced = 1;
	host_arm_timer(l, now_us);
	return 1;
}

/* Unsynced and the controller refused our one frame: give it the SEQ the
 * controller expects and send it again (see the header). */
static void host_renumber(struct ogm_link_host *l, uint8_t seq, uint64_t now_us)
{
	struct ogm_link_host_slot *old = slot_of(l, l->base);
	uint8_t payload[OGM_FRAME_PAYLOAD_MAX];
	size_t len = (size_t)old->len - OGM_FRAME_MIN;

	memcpy(payload, old->frame + OGM_FRAME_HEADER, len);
	struct ogm_link_host_slot *s = slot_of(l, seq);
	int n = ogm_frame_encode(s->frame, sizeof(s->frame), seq, l->ev_expect,
	                         OGM_FRAME_DATA | host_flags(l), payload, len);
	if (n < 0)
		return; /* cannot happen: it was encoded before */
	s->len = (uint8_t)n;
	l->base = seq;
	l->next = (uint8_t)(seq + 1);
	host_resend(l, now_us);
}

/* The controller rebooted (see the header): forget the window, restart
 * unsynced half the SEQ space away from it, resynchronise the events. */
static void host_peer_reset(struct ogm_link_host *l, const struct ogm_frame *f)
{
	uint8_t start = (uint8_t)(l->base + 128);

	l->base = start;
	l->next = start;
	l->synced = 0;
	l->timer_us = 0;
	memset(l->slot, 0, sizeof(l->slot));
	if (l->srtt_us || l->rttvar_us)
		host_rto_update(l); /* same wire: keep the RTT, drop backoff */
	else
		l->rto_us = OGM_LINK_RTO_INIT_US;
	/* an event is delivered as the first one; an ACK/NAK's SEQ is the
	 * next event's */
	l->ev_synced = f->type != OGM_FRAME_DATA;
	l->ev_expect = f->seq;
	l->contact = 0;
	l->peer_reset = 1;
	l->stats.peer_resets++;
}

static void host_frame(struct ogm_link_host *l, const struct ogm_frame *f,
                       uint64_t now_us, ogm_link_deliver_fn deliver,
                       void *deliver_ctx)
{
	int ack_valid = !(f->flags & OGM_FRAME_F_NOACK);

	l->stats.rx_frames++;
	if (f->flags & OGM_FRAME_F_BOOT) {
		if (l->contact) {
			uint8_t a = (uint8_t)(f->ack - l->base);
			if (ack_valid &&
			    (a == 0 || a > ogm_link_host_in_flight(l))) {
				l->stats.duplicates++; /* stale handshake copy */
				return;
			}
			host_peer_reset(l, f);
			/* it acknowledges the forgotten window */
			ack_valid = 0;
		}
		l->peer_boot = 1;
	} else {
		l->contact = 1;
		l->peer_boot = 0;
	}
	int acked = ack_valid && host_ack(l, f->ack, now_us);

	if (f->type != OGM_FRAME_DATA) {
		if (f->type == OGM_FRAME_NAK)
			l->stats.naks_received++;
		if (!ack_valid || acked || !ogm_link_host_in_flight(l))
			return;
		if (!l->synced && f->ack != l->base) {
			/* Our frame with BOOT ends the controller's BOOT, so a
			 * BOOT answer is to an older frame (after a peer reset:
			 * one of the forgotten window) and says nothing about
			 * where ours stands. */
			if ((f->flags & OGM_FRAME_F_BOOT) &&
			    (slot_of(l, l->base)->frame[3] & OGM_FRAME_F_BOOT))
				return;
			host_renumber(l, f->ack, now_us);
			return;
		}
		if (f->type == OGM_FRAME_NAK && f->ack == l->base) {
			struct ogm_link_host_slot *s = slot_of(l, l->base);
			if (now_us - s->sent_us >= l->srtt_us / 2)
				host_resend(l, now_us);
		}
		return;
	}

	/* an event */
	if (l->ev_synced) {
		uint8_t gap = (uint8_t)(f->seq - l->ev_expect);
		if (gap >= 128) {
			l->stats.duplicates++; /* old copy or overtaken */
			return;
		}
		l->stats.event_gaps += gap;
	}
	l->ev_synced = 1;
	l->ev_expect = (uint8_t)(f->seq + 1);
	deliver(deliver_ctx, f->payload, f->len);
}

void ogm_link_host_rx(struct ogm_link_host *l, const uint8_t *buf, size_t n,
                      uint64_t now_us, ogm_link_deliver_fn deliver,
                      void *deliver_ctx)
{
	struct ogm_frame f;

	FOR_EACH_FRAME(&l->dec, buf, n, f,
	               host_frame(l, &f, now_us, deliver, deliver_ctx););
	l->stats.frame = l->dec.stats;
}

int ogm_link_host_send(struct ogm_link_host *l, const uint8_t *payload,
                       size_t len, uint64_t now_us)
{
	if (len > OGM_FRAME_PAYLOAD_MAX)
		return OGM_ERR_RANGE;
	unsigned limit = l->synced ? OGM_LINK_WINDOW : 1;
	if (ogm_link_host_in_flight(l) >= limit)
		return OGM_ERR_BUSY;

	struct ogm_link_host_slot *s = slot_of(l, l->next);
	int n = ogm_frame_encode(s->frame, sizeof(s->frame), l->next,
	                         l->ev_expect, OGM_FRAME_DATA | host_flags(l),
	                         payload, len);
	if (n < 0)
		return n;
	s->len = (uint8_t)n;
	s->retransmitted = 0;
	s->sent_us = now_us;
	l->next++;
	l->stats.tx_frames++;
	if (!l->timer_us)
		l->timer_us = now_us + l->rto_us;
	l->write(l->write_ctx, s->frame, s->len);
	return OGM_OK;
}

void ogm_link_host_poll(struct ogm_link_host *l, uint64_t now_us)
{
	if (!l->timer_us || now_us < l->timer_us)
		return;
	l->stats.timeouts++;
	uint64_t rto = 2ull * l->rto_us;
	l->rto_us = (uint32_t)(rto > OGM_LINK_RTO_MAX_US ? OGM_LINK_RTO_MAX_US
	                                                 : rto);
	host_resend(l, now_us);
}
