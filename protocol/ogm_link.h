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
 * Resynchronisation (the sequence numbers of the two ends are not agreed
 * in advance):
 *  - Controller reset: after boot (ogm_link_ctrl_init) the controller is
 *    unsynced and adopts the SEQ of the first good DATA frame it sees as
 *    its expected SEQ (and executes it). From then on the rules above hold.
 *  - Host start or ogm_link_host_reset(): the host is unsynced and keeps at
 *    most ONE frame in flight until that frame is acknowledged. If the
 *    controller answers it with an ACK or NAK frame whose ACK is not
 *    SEQ + 1 (a synced controller refused it as a duplicate or as a frame
 *    from the future, so it did not run it), the host renumbers the frame
 *    to that ACK value and sends it again at once; the controller then
 *    executes it. Events' ACK fields are not used for this (they may be
 *    stale), nor a BOOT ACK/NAK's when the frame in flight has BOOT
 *    itself (that frame ends the controller's BOOT, so a BOOT answer is
 *    to an older frame, e.g. one of the window forgotten at a peer
 *    reset). After the first acknowledgement the full window is used.
 *  - Both unsynced (both just started): the controller adopts the host's
 *    first frame.
 *  - Controller reset seen by the host (the BOOT handshake, flag bits of
 *    the frame's TYPE byte, see ogm_frame.h): from ogm_link_ctrl_init the
 *    controller sets OGM_FRAME_F_BOOT on every frame it sends, and
 *    OGM_FRAME_F_NOACK as well until it has adopted a host SEQ (its ACK
 *    field means nothing then). A host that receives a BOOT frame sets
 *    OGM_FRAME_F_BOOT on the DATA frames it encodes from then on, until it
 *    receives a frame without BOOT; the controller stops sending BOOT when
 *    it receives a host DATA frame with BOOT. So the controller repeats
 *    BOOT until the host has certainly seen it, whatever is lost.
 *    The host has "contact" once it received a frame without BOOT since
 *    its init/reset. A BOOT frame before contact is the normal start. A
 *    BOOT frame after contact is a peer reset if it has NOACK or its ACK
 *    acknowledges a frame in flight (a new boot that adopted one of them);
 *    otherwise it is a stale copy from this boot's handshake (its ACK is
 *    old: the frames without BOOT that came after it acknowledged as much
 *    or more) and is dropped. On a peer reset the host counts
 *    stats.peer_resets, sets the flag that ogm_link_host_peer_reset()
 *    returns, forgets its window (those commands may or may not have run
 *    on either boot), delivers the frame's event with the event SEQ
 *    resynchronised to it (an ACK/NAK frame's SEQ, the next event's, is
 *    adopted), and restarts unsynced with the SEQ base + 128: whatever
 *    SEQ the new boot expects (one of the old window's + 1, or none yet),
 *    that frame is refused with an ACK that is not SEQ + 1, or adopted, so
 *    the renumbering rule above applies and no old copy still on the wire
 *    can be mistaken for it.
 *  Limits: exactly-once holds within one controller boot. If the
 *  controller resets while host frames are in flight, it adopts whichever
 *  arrives first and the earlier ones are acknowledged without being run;
 *  the host learns of the reset from the BOOT flag as above (or, if the
 *  new boot's first BOOT frame acknowledges nothing in flight, from the
 *  first one that does, i.e. the answer to its next command). The caller
 *  must then re-identify, reconfigure and re-home. A controller that
 *  resets again before the host has sent it a DATA frame after the first
 *  reset's BOOT frames is not seen as a second reset (the host is still
 *  in that handshake). On a channel that duplicates and reorders frames
 *  (real transports do not), a stale copy of a NOACK frame arriving after
 *  contact is taken for a reset (the safe mistake: the host re-homes), as
 *  is a stale copy delayed by 128 commands or more; and a stale host DATA
 *  frame with BOOT reaching a controller that rebooted within one round
 *  trip of an earlier handshake ends its BOOT early. A stale ACK/NAK from
 *  before a host restart can make the host's first frame run twice: the
 *  first frame after a (re)start is `identify`, which is idempotent.
 *
 * No heap, no clock: the caller passes the time and a write callback. All
 * structs are caller-allocated so the firmware can place them statically.
 * Callbacks must not call back into the same link's _rx function; a host
 * deliver() may call ogm_link_host_send(), a controller deliver() may call
 * ogm_link_ctrl_send() (the event then carries the ACK of the command).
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
	uint32_t peer_resets;         /* controller reboots seen (host side) */
	struct ogm_frame_stats frame; /* decoder counters */
};

/* Controller end. */
struct ogm_link_ctrl {
	struct ogm_frame_decoder dec;
	uint8_t rx_expect; /* next host SEQ to execute */
	uint8_t rx_synced; /* 0 until the first frame accepted since boot */
	uint8_t tx_seq;    /* SEQ of the next event */
	uint8_t boot;      /* 1: send OGM_FRAME_F_BOOT (until the host's
	                      DATA frame with BOOT says it has seen one) */
	ogm_link_write_fn write;
	void *write_ctx;
	struct ogm_link_stats stats;
};

void ogm_link_ctrl_init(struct ogm_link_ctrl *l, ogm_link_write_fn write,
                        void *write_ctx);
/* Feed received bytes: acks/naks are written at once, and deliver() is called
 * once per new in-order command. Returns 1 if any good frame arrived
 * (the dead-man timer's "host is alive"), else 0. A command that makes
 * deliver() send an event is acknowledged by that event, else by an ACK
 * frame written after deliver() returns. */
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
	uint8_t base;       /* oldest unacknowledged SEQ */
	uint8_t next;       /* SEQ of the next new frame */
	uint8_t ev_expect;  /* next event SEQ */
	uint8_t ev_synced;  /* 0 until the first event sets ev_expect */
	uint8_t synced;     /* 0 until a frame is acknowledged since init/reset:
	                      one frame in flight, renumbered on a refusal */
	uint8_t contact;    /* 1 once a frame without BOOT arrived since
	                      init/reset/peer reset */
	uint8_t peer_boot;  /* 1: a BOOT frame arrived and none without since:
	                      our DATA frames carry BOOT */
	uint8_t peer_reset; /* pending, for ogm_link_host_peer_reset() */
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
/* Feed received bytes; deliver() gets each event payload, once, in SEQ
 * order: an event older than the newest one seen (reordered or duplicated)
 * is dropped, and missing SEQs are counted in stats.event_gaps. A NAK makes
 * the host resend the window at once, except when the NAKed frame was sent
 * less than srtt/2 ago (then the NAK answers an older copy and the resend
 * is already on its way: one go-back per round trip, not one per NAK). */
void ogm_link_host_rx(struct ogm_link_host *l, const uint8_t *buf, size_t n,
                      uint64_t now_us, ogm_link_deliver_fn deliver,
                      void *deliver_ctx);
/* Retransmit if the oldest frame timed out: every frame in flight is sent
 * again (go-back-N) and the RTO doubles, up to OGM_LINK_RTO_MAX_US, until an
 * ACK of new data shows the link works again (then the RTO is recomputed
 * from SRTT/RTTVAR; before the first RTT sample the backed-off value is
 * kept). RTT samples come only from frames sent once (Karn). Call at
 * least at the time ogm_link_host_deadline() returns.
 * RTO = SRTT + 4 RTTVAR (RFC 6298 gains 1/8 and 1/4), clamped to
 * OGM_LINK_RTO_MIN_US..OGM_LINK_RTO_MAX_US; OGM_LINK_RTO_INIT_US before
 * the first sample. */
void ogm_link_host_poll(struct ogm_link_host *l, uint64_t now_us);
/* Time of the next retransmission, or 0 if nothing is in flight. */
uint64_t ogm_link_host_deadline(const struct ogm_link_host *l);
/* Commands sent but not yet acknowledged. */
unsigned ogm_link_host_in_flight(const struct ogm_link_host *l);
/* Forget everything in flight (after a reconnect or controller reset): the
 * next frame starts a new sequence that the controller accepts. A pending
 * peer reset is cleared (the caller knows it is starting afresh). */
void ogm_link_host_reset(struct ogm_link_host *l);
/* 1 if the controller rebooted (a peer reset, see the header comment)
 * since the last call, then clears it; else 0. Set before the new boot's
 * first frame is handled, so a deliver() may call it to tell the new
 * boot's events from the old one's. Commands that were in flight may or
 * may not have run; the controller lost its configuration and homing, so
 * the caller re-identifies, reconfigures and re-homes. */
int ogm_link_host_peer_reset(struct ogm_link_host *l);

#endif /* OGM_LINK_H */
