/* ctrl.h - the rig controller as the host sees it
 *
 * An opaque handle over a transport (transport.h) and the host end of the
 * reliable link (protocol/ogm_link.h). ctrl_open() identifies the
 * controller, refusing a protocol or dictionary mismatch with a message
 * that names both versions, then configures every axis and the safety
 * limits from the rig configuration (rig.h), so firmware and host check
 * the same limits. While the host waits in any ctrl_ call, the handle
 * keeps the link alive: retransmissions, a heartbeat for the dead-man
 * timer, and link statistics (a warning when retransmits rise: the usual
 * first sign of a failing cable).
 *
 * Commands are synchronous: each ctrl_ command waits for the controller's
 * `result` and returns its error code (OGM_ERR_SOFT_LIMIT, ...) or a link
 * error (OGM_ERR_TIMEOUT, OGM_ERR_DISCONNECTED). Events other than results
 * are queued and taken with ctrl_wait_event(). A `fault` event makes every
 * wait return OGM_ERR_FAULT; ctrl_last_fault() says why. All timeouts are
 * in the active clock (clock.h): rig time with ogm-sim.
 *
 * The reason of a failure ("controller refused move: outside the axis
 * soft limits", "move did not finish within 4.0 s") is text in the
 * handle, ctrl_errmsg(); ctrl_open, which fails before there is a
 * handle, writes it into the caller's msg. Conditions the handle
 * survives (a lost link it reports, a retried command) are logged as
 * warnings.
 */
#ifndef OGM_CTRL_H
#define OGM_CTRL_H

#include <stdint.h>

#include "ogm_link.h" // struct ogm_link_stats
#include "ogm_msg.h"

struct ctrl;
struct clock;
struct rig;

/* What identify told us. */
struct ctrl_info {
	uint16_t proto_version;
	uint32_t dict_hash;
	uint32_t build_id;
	uint8_t naxes;
	uint8_t reset_cause;
	char fw_version[OGM_FW_VERSION_MAX + 1];
};

/* Open the transport (spec, transport.h; NULL or "" = rig->controller or
 * "usb"), identify and configure. rig and clk must outlive the handle.
 * Errors: those of transport_open, OGM_ERR_VERSION, OGM_ERR_TIMEOUT (no
 * answer), or the controller's refusal of the configuration; the reason
 * goes into msg (len bytes; may be NULL/0), e.g. a version mismatch
 * naming both versions. */
int ctrl_open(const char *spec, const struct rig *rig, struct clock *clk,
              struct ctrl **out, char *msg, size_t len);
/* Logs the link statistics and closes. NULL is a no-op. */
void ctrl_free(struct ctrl *c);
/* Why the last call on c failed: text in the handle, valid until the
 * handle's next call; never NULL. Meaningful only right after a call
 * returned an error. */
const char *ctrl_errmsg(const struct ctrl *c);
const struct ctrl_info *ctrl_get_info(const struct ctrl *c);
const char *ctrl_describe(const struct ctrl *c);

/* After OGM_ERR_DISCONNECTED (or a suspected controller reset): reopen the
 * transport (retrying until timeout_us of clock time passed), reset the
 * link, identify and configure again. *was_reset (may be NULL) is set to 1
 * when the controller lost its homing (it rebooted or faulted; the caller
 * must re-home). */
int ctrl_reconnect(struct ctrl *c, uint64_t timeout_us, int *was_reset);

/* Take over a controller for work: stop axes left running, clear a
 * latched fault, refuse an e-stop (OGM_ERR_ESTOP), configure. *was_reset
 * (may be NULL) = 1 when not every axis is homed. */
int ctrl_prepare(struct ctrl *c, int *was_reset);

/* Keep the link alive (heartbeat, retransmits) until until_us. */
int ctrl_idle(struct ctrl *c, uint64_t until_us);
/* The same, returning 1 as soon as fd is readable (an operator's Enter);
 * 0 at until_us; negative errors. */
int ctrl_wait_fd(struct ctrl *c, int fd, uint64_t until_us);

/* Wait until until_us (clock time) for the oldest queued event with this
 * message id; OGM_ERR_TIMEOUT, OGM_ERR_FAULT (a fault event came first),
 * OGM_ERR_DISCONNECTED, OGM_ERR_INTERRUPTED (a signal: see clock_wait). */
int ctrl_wait_event(struct ctrl *c, int id, struct ogm_msg *out,
                    uint64_t until_us);
/* The last fault event received (id 0 if none). */
const struct ogm_msg *ctrl_last_fault(const struct ctrl *c);

/* The usual commands, each waiting for its result (and, where named, its
 * completion event). Positions in steps. */
int ctrl_status(struct ctrl *c, struct ogm_msg_status *st);
int ctrl_home(struct ctrl *c, uint8_t mask); /* waits for `homed` */
/* res (may be NULL) gets the result: on a refusal, axis and detail say
 * which axis and which limit. */
int ctrl_move(struct ctrl *c, uint8_t mask, const int32_t pos[OGM_NAXES],
              struct ogm_msg_result *res);
/* Wait for the move_done of the last move, with a timeout derived from
 * the travel and the rig's speeds. */
int ctrl_wait_move(struct ctrl *c, struct ogm_msg_move_done *done);
int ctrl_stop(struct ctrl *c, uint8_t mask);
int ctrl_estop(struct ctrl *c);
int ctrl_shutter(struct ctrl *c, int open);
/* Rotate the polarizer and wait until it arrived. */
int ctrl_polarizer(struct ctrl *c, int32_t angle_mdeg);
int ctrl_trigger(struct ctrl *c, uint32_t token, uint8_t mode,
                 uint32_t exposure_us, int dark);

/* Clock sync: controller time minus host clock time, microseconds, and the
 * round trip it was measured with. */
int ctrl_clock_sync(struct ctrl *c, int64_t *offset_us, uint64_t *rtt_us);

/* Service the link without blocking (read, retransmit, heartbeat). */
int ctrl_service(struct ctrl *c);
/* Link statistics (protocol/ogm_link.h). */
void ctrl_get_stats(const struct ctrl *c, struct ogm_link_stats *st);

#endif /* OGM_CTRL_H */
