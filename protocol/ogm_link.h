/* ogm_link.h - reliable delivery of host commands, sequenced events
 *
 * Host -> controller: every DATA frame is acknowledged. The controller
 * executes a frame only when its SEQ is the one it expects, answers a
 * frame from the future with NAK (go-back-N), and re-ACKs but does not
 * execute a duplicate. The host keeps up to OGM_LINK_WINDOW frames in
 * flight and retransmits from the oldest unacknowledged one after a
 * timeout derived from the measured round-trip time (Jacobson/Karels with
 * Karn's rule), or at once on NAK.
 *
 * Controller -> host: events are not retransmitted; they carry their own
 * SEQ so the host counts gaps (and re-queries status where it matters).
 * Every controller frame's ACK field acknowledges host frames, so events
 * carry acks for free.
 *
 * No heap, no clock: the caller passes the time and a write callback. All
 * structs are caller-allocated so the firmware can place them statically.
 */
#ifndef OGM_LINK_H
#define OGM_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "ogm_frame.h"

#define OGM_LINK_WINDOW 8 /* host frames in flight; < 128 for 8-bit SEQ */
#define OGM_LINK_RTO_MIN_US 2000u
#define OGM_LINK_RTO_MAX_US 1000000u
#define OGM_LINK_RTO_INIT_US 100000u

/* Writes bytes to the transport; a short write loses the rest (the link
 * layer recovers). */
typedef void (*ogm_link_write_fn)(void *ctx, const uint8_t *buf, size_t len);
/* Receives one payload (an encoded message) that is new and in order. */
typedef void (*ogm_link_deliver_fn)(void *ctx, const uint8_t *payload,
                                    size_t len);

struct ogm_link_stats {
	uint32_t tx_frames;   /* DATA frames sent, first transmissions */
	uint32_t retransmits; /* DATA frames sent again */
	uint32_t rx_frames;   /* good frames received */
	uint32_t duplicates;  /* frames received twice, not delivered again */
	uint32_t naks_sent;
	uint32_t naks_received;
	uint32_t timeouts;            /* retransmission timeouts */
	uint32_t event_gaps;          /* events missed (host side) */
	struct ogm_frame_stats frame; /* decoder counters */
};

/* Controller end. */
struct ogm_link_ctrl {
	struct ogm_frame_decoder dec;
	uint8_t rx_expect; /* next host SEQ to execute */
	uint8_t tx_seq;    /* SEQ of the next event */
	ogm_link_write_fn write;
	void *write_ctx;
	struct ogm_link_stats stats;
};

void ogm_link_ctrl_init(struct ogm_link_ctrl *l, ogm_link_write_fn write,
                        void *write_ctx);
/* Feed received bytes: acks/naks are written at once, and deliver() is called
 * once per new in-order command. Returns 1 if any good frame arrived
 * (the dead-man timer's "host is alive"), else 0. */
int ogm_link_ctrl_rx(struct ogm_link_ctrl *l, const uint8_t *buf, size_t n,
                     ogm_link_deliver_fn deliver, void *deliver_ctx);
/* Send one event. Returns OGM_OK or OGM_ERR_RANGE (payload too long). */
int ogm_link_ctrl_send(struct ogm_link_ctrl *l, const uint8_t *payload,
                       size_t len);

/* Host end. */
struct ogm_link_host_slot {
	uint8_t frame[OGM_FRAME_MAX];
	uint8_t len;
	uint8_t retransmitted; /* Karn: no RTT sample from a resent frame */
	uint64_t sent_us;
};

struct ogm_link_host {
	struct ogm_frame_decoder dec;
	struct ogm_link_host_slot slot[OGM_LINK_WINDOW];
	uint8_t base;      /* oldest unacknowledged SEQ */
	uint8_t next;      /* SEQ of the next new frame */
	uint8_t ev_expect; /* next event SEQ */
	uint8_t ev_synced; /* 0 until the first event sets ev_expect */
	uint32_t srtt_us, rttvar_us, rto_us;
	uint64_t timer_us; /* when the oldest frame times out; 0 none */
	ogm_link_write_fn write;
	void *write_ctx;
	struct ogm_link_stats stats;
};

void ogm_link_host_init(struct ogm_link_host *l, ogm_link_write_fn write,
                        void *write_ctx);
/* Queue and send one command. OGM_ERR_BUSY when the window is full (call
 * ogm_link_host_rx/poll until there is room), OGM_ERR_RANGE if too long. */
int ogm_link_host_send(struct ogm_link_host *l, const uint8_t *payload,
                       size_t len, uint64_t now_us);
/* Feed received bytes; deliver() gets each event payload. */
void ogm_link_host_rx(struct ogm_link_host *l, const uint8_t *buf, size_t n,
                      uint64_t now_us, ogm_link_deliver_fn deliver,
                      void *deliver_ctx);
/* Retransmit if the oldest frame timed out. Call at least at the time
 * ogm_link_host_deadline() returns. */
void ogm_link_host_poll(struct ogm_link_host *l, uint64_t now_us);
/* Time of the next retransmission, or 0 if nothing is in flight. */
uint64_t ogm_link_host_deadline(const struct ogm_link_host *l);
/* Commands sent but not yet acknowledged. */
unsigned ogm_link_host_in_flight(const struct ogm_link_host *l);
/* Forget everything in flight (after a reconnect or controller reset): the
 * next frame starts a new sequence that the controller accepts. */
void ogm_link_host_reset(struct ogm_link_host *l);

#endif /* OGM_LINK_H */
