/* simhost.h - an in-process host for a simrig: the real protocol stack
 * (ogm_link host end, ogm_msg codec) without sockets
 *
 * For `ogm-sim scenario` and the tests: commands are encoded, framed,
 * sequenced and retransmitted exactly as the host program does it, pass
 * the rig's link faults, and events come back the same way. Heartbeats are
 * sent automatically (period configurable, 0 off) and their results are
 * swallowed. Events wait in a queue until taken by simhost_wait().
 */
#ifndef HIL_SIMHOST_H
#define HIL_SIMHOST_H

#include <stdint.h>

#include "ogm_link.h"            // struct ogm_link_stats
#include "ogm_msg.h"             // struct ogm_msg
#include "common/sim_endpoint.h" // struct sim_endpoint_frame
#include "simrig.h"

#define SIMHOST_QUEUE 512 /* events kept; older ones are dropped */

struct simhost;

/* Returns 1 if m is the event waited for. */
typedef int (*simhost_match_fn)(void *ctx, const struct ogm_msg *m);

/* NULL on out of memory. Heartbeat every 1000 ms by default. */
struct simhost *simhost_new(struct simrig *r);
void simhost_free(struct simhost *h);
void simhost_set_heartbeat(struct simhost *h, uint32_t period_ms);

/* Queue one command (waits in rig time while the window is full, at most
 * 10 s). OGM_OK, OGM_ERR_TIMEOUT, or an encoding error. */
int simhost_send(struct simhost *h, const struct ogm_msg *m);
/* Run rig time until t_us, pumping the link. */
void simhost_run_until(struct simhost *h, uint64_t t_us);
/* Wait up to timeout_us of rig time for an event that match() accepts
 * (NULL: any event); events before it are discarded. OGM_OK with *out,
 * or OGM_ERR_TIMEOUT. */
int simhost_wait(struct simhost *h, simhost_match_fn match, void *ctx,
                 uint64_t timeout_us, struct ogm_msg *out);
/* Wait for the next event of message id. */
int simhost_wait_id(struct simhost *h, int id, uint64_t timeout_us,
                    struct ogm_msg *out);
/* Send m and wait for its result; returns result.err, or
 * OGM_ERR_TIMEOUT when no result came. *res may be NULL. */
int simhost_command(struct simhost *h, const struct ogm_msg *m,
                    uint64_t timeout_us, struct ogm_msg_result *res);
/* identify (after forgetting the link state, as after a reconnect) and
 * get_status; each asks up to 5 times, 0.5 s apart, since the answering
 * event is not retransmitted when lost. */
int simhost_identify(struct simhost *h, struct ogm_msg_identify_reply *r);
int simhost_status(struct simhost *h, struct ogm_msg_status *st);
/* Send the default rig configuration (simrig_axis_config, safety). */
int simhost_configure(struct simhost *h);
/* Forget everything in flight (reconnect / controller reset). */
void simhost_link_reset(struct simhost *h);
const struct ogm_link_stats *simhost_link_stats(const struct simhost *h);

/* An endpoint request through the rig's handler: req is an encoded
 * message (sim_endpoint_enc_*); the answer is copied to ans (cap bytes,
 * header included). Returns the answer's type. */
uint32_t simhost_endpoint(struct simhost *h, const uint8_t *req, size_t len,
                          uint8_t *ans, size_t cap);
/* Wait up to timeout_us for a FRAME; OGM_OK and *meta (pixels valid until
 * the next call), or OGM_ERR_TIMEOUT. */
int simhost_wait_frame(struct simhost *h, uint64_t timeout_us,
                       struct sim_endpoint_frame *meta);
/* Events seen in total and dropped because the queue was full. */
uint32_t simhost_events(const struct simhost *h);

#endif /* HIL_SIMHOST_H */
