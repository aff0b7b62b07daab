/* simlink.h - the host's one connection to ogm-sim's endpoint socket
 *
 * Shared by the virtual clock (clock.c: WAIT/NOW), the simulated camera
 * (camera_sim.c: ARM, FRAME, CAMERA_INFO) and the capture's manual steps
 * done by software (SET_SAMPLE, SET_ANALYZER) and tests (FAULT, PLANT).
 * The message format is common/sim_endpoint.h.
 *
 * Single-threaded and synchronous: a request is sent and its answer read
 * before anything else is sent, so no WAIT is ever pending while another
 * request goes out. FRAMEs, the one unsolicited message, arrive only during
 * a WAIT; simlink queues them for simlink_take_frame().
 *
 * Failures return a negative enum ogm_err with the reason in the handle
 * (simlink_errmsg), or in the caller's msg for simlink_open.
 */
#ifndef OGM_SIMLINK_H
#define OGM_SIMLINK_H

#include <stddef.h>
#include <stdint.h>

#include "common/sim_endpoint.h" // message types and codecs

struct simlink;

/* One received message; payload is heap memory owned by the struct. */
struct simlink_msg {
	uint32_t type;
	uint32_t len;
	uint8_t *payload;
};

/* Connect to the endpoint socket and exchange HELLO (a version mismatch is
 * OGM_ERR_VERSION, msg naming both versions). OGM_ERR_NODEV when nothing
 * listens at path. The reason of a failure goes into msg (len bytes; may
 * be NULL/0). The caller owns *out: simlink_free(). */
int simlink_open(const char *path, struct simlink **out, char *msg, size_t len);
void simlink_free(struct simlink *sl);
/* Why the last call on sl failed ("sim endpoint: ARM refused: ..."):
 * text in the handle, valid until its next call; never NULL. */
const char *simlink_errmsg(const struct simlink *sl);

/* Send an encoded request (header included, from sim_endpoint_enc_*) and
 * read its answer into *answer (FRAMEs in between are queued). An ERROR
 * answer returns its err (text in errtext if not NULL) and still fills
 * *answer. OGM_ERR_DISCONNECTED if the sim went away. */
int simlink_request(struct simlink *sl, const uint8_t *req, size_t len,
                    struct simlink_msg *answer, char *errtext, size_t errcap);
/* Requests answered by OK; errtext as above (may be NULL). */
int simlink_set_sample(struct simlink *sl, const char *name, char *errtext,
                       size_t errcap);
int simlink_set_analyzer(struct simlink *sl, int in, int32_t angle_mdeg);
int simlink_fault(struct simlink *sl, const char *line, char *errtext,
                  size_t errcap);
int simlink_plant(struct simlink *sl, struct sim_endpoint_plant *plant);

/* CLOCK: send WAIT{until_us} and read up to its NOW (queueing FRAMEs).
 * If a signal interrupts the wait, the WAIT is ended early by a request
 * (the endpoint's rule), NOW is still read, and OGM_ERR_INTERRUPTED is
 * returned with *now filled. */
int simlink_wait(struct simlink *sl, uint64_t until_us,
                 struct sim_endpoint_now *now);
/* Time of the last NOW (0 before the first). */
uint64_t simlink_now_us(const struct simlink *sl);

/* Oldest queued FRAME: 1 and *m filled (the caller owns it), 0 none. */
int simlink_take_frame(struct simlink *sl, struct simlink_msg *m);
/* Drop queued FRAMEs (after a DISARM). Returns how many. */
unsigned simlink_drop_frames(struct simlink *sl);
void simlink_msg_clear(struct simlink_msg *m);

#endif /* OGM_SIMLINK_H */
