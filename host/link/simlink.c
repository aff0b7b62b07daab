/* simlink.c - connection to ogm-sim's endpoint socket (see simlink.h) */
#include "link/simlink.h"

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "util/log.h"
#include "ogm_err.h"

#define FRAME_QUEUE_MAX 16 /* > SIM_ENDPOINT_ARM_QUEUE: never reached */

struct simlink {
	int fd;
	int realtime;
	uint64_t now_us;
	uint32_t flags; /* NOW flags not yet taken */
	struct simlink_msg frames[FRAME_QUEUE_MAX];
	unsigned nframes;
	char errmsg[256]; /* reason of the last failure: simlink_errmsg() */
};

/* The reason of a failure into sl->errmsg; returns err. */
#define fail(sl, err, ...)                                                     \
	ogm_errmsg_set((sl)->errmsg, sizeof((sl)->errmsg), (err), __VA_ARGS__)

const char *simlink_errmsg(const struct simlink *sl)
{
	return sl->errmsg;
}

/* Read exactly n bytes (blocking; signals do not cut a message). */
static int read_exact(int fd, void *buf, size_t n)
{
	uint8_t *p = buf;

	while (n) {
		ssize_t r = read(fd, p, n);
		if (r > 0) {
			p += r;
			n -= (size_t)r;
		} else if (r == 0) {
			return OGM_ERR_DISCONNECTED;
		} else if (errno != EINTR) {
			return errno == ECONNRESET ? OGM_ERR_DISCONNECTED
			                           : OGM_ERR_IO;
		}
	}
	return OGM_OK;
}

static int write_all(int fd, const uint8_t *p, size_t n)
{
	while (n) {
		ssize_t r = send(fd, p, n, MSG_NOSIGNAL);
		if (r > 0) {
			p += r;
			n -= (size_t)r;
		} else if (r < 0 && errno != EINTR) {
			return errno == EPIPE || errno == ECONNRESET
			               ? OGM_ERR_DISCONNECTED
			               : OGM_ERR_IO;
		}
	}
	return OGM_OK;
}

/* One whole message. */
static int recv_msg(struct simlink *sl, struct simlink_msg *m)
{
	uint8_t h[SIM_ENDPOINT_HEADER];
	int err = read_exact(sl->fd, h, sizeof h);

	m->payload = NULL;
	if (err)
		return fail(sl, err, "sim endpoint: reading: %s",
		            ogm_strerror(err));
	m->type = sim_endpoint_get_u32(h);
	m->len = sim_endpoint_get_u32(h + 4);
	if (m->len > sim_endpoint_payload_max(m->type))
		return fail(sl, OGM_ERR_FRAME,
		            "sim endpoint: %s message of %u bytes: protocol "
		            "out of step",
		            sim_endpoint_type_name(m->type), m->len);
	m->payload = malloc(m->len ? m->len : 1);
	if (!m->payload)
		return fail(sl, OGM_ERR_NOMEM,
		            "sim endpoint: out of memory for %u bytes", m->len);
	err = read_exact(sl->fd, m->payload, m->len);
	if (err) {
		free(m->payload);
		m->payload = NULL;
		return fail(sl, err, "sim endpoint: reading: %s",
		            ogm_strerror(err));
	}
	return OGM_OK;
}

void simlink_msg_clear(struct simlink_msg *m)
{
	free(m->payload);
	m->payload = NULL;
	m->len = 0;
}

/* Receive until a message that is not a FRAME; FRAMEs are queued. */
static int recv_answer(struct simlink *sl, struct simlink_msg *m)
{
	for (;;) {
		int err = recv_msg(sl, m);
		if (err)
			return err;
		if (m->type != SIM_ENDPOINT_FRAME)
			return OGM_OK;
		if (sl->nframes == FRAME_QUEUE_MAX) {
			log_warn("sim endpoint: frame queue full, frame "
			         "dropped");
			simlink_msg_clear(m);
			continue;
		}
		sl->frames[sl->nframes++] = *m;
	}
}

int simlink_request(struct simlink *sl, const uint8_t *req, size_t len,
                    struct simlink_msg *answer, char *errtext, size_t errcap)
{
	uint32_t type = sim_endpoint_get_u32(req);
	int err = write_all(sl->fd, req, len);

	answer->payload = NULL;
	if (errtext && errcap)
		errtext[0] = 0;
	if (err)
		return fail(sl, err, "sim endpoint: sending %s: %s",
		            sim_endpoint_type_name(type), ogm_strerror(err));
	err = recv_answer(sl, answer);
	if (err)
		return err;
	if (answer->type == SIM_ENDPOINT_ERROR) {
		struct sim_endpoint_error e;
		if (sim_endpoint_dec_error(&e, answer->payload, answer->len))
			return fail(sl, OGM_ERR_FRAME,
			            "sim endpoint: malformed ERROR for %s",
			            sim_endpoint_type_name(type));
		if (errtext && errcap)
			snprintf(errtext, errcap, "%s", e.text);
		log_debug("sim endpoint: %s refused: %s (%s)",
		          sim_endpoint_type_name(type), e.text,
		          ogm_strerror(e.err));
		return fail(sl, e.err < 0 ? e.err : OGM_ERR_IO,
		            "sim endpoint: %s refused: %s",
		            sim_endpoint_type_name(type), e.text);
	}
	if (answer->type == SIM_ENDPOINT_NOW)
		/* Cannot happen: we never leave a WAIT pending. */
		return fail(sl, OGM_ERR_FRAME, "sim endpoint: unexpected NOW");
	return OGM_OK;
}

/* A request whose answer is OK. */
static int request_ok(struct simlink *sl, const uint8_t *req, size_t len,
                      char *errtext, size_t errcap)
{
	struct simlink_msg a;
	int err = simlink_request(sl, req, len, &a, errtext, errcap);

	if (!err && a.type != SIM_ENDPOINT_OK)
		err = fail(sl, OGM_ERR_FRAME, "sim endpoint: %s instead of OK",
		           sim_endpoint_type_name(a.type));
	simlink_msg_clear(&a);
	return err;
}

/* Connect and exchange HELLO; the reason of a failure goes into
 * sl->errmsg. */
static int hello(struct simlink *sl, const char *path)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	struct sim_endpoint_hello hi = {.version = SIM_ENDPOINT_VERSION};
	uint8_t buf[SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PAYLOAD_MAX];
	struct simlink_msg a;
	struct sim_endpoint_hello h;
	int err;

	strcpy(sa.sun_path, path);
	sl->fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (sl->fd < 0)
		return fail(sl, OGM_ERR_IO, "socket: %s", strerror(errno));
	if (connect(sl->fd, (struct sockaddr *)&sa, sizeof sa) != 0) {
		int e = errno;
		return fail(sl,
		            e == ENOENT || e == ECONNREFUSED ? OGM_ERR_NODEV
		                                             : OGM_ERR_IO,
		            "%s", strerror(e));
	}
	snprintf(hi.name, sizeof hi.name, "ogm");
	err = simlink_request(sl, buf, sim_endpoint_enc_hello(buf, &hi), &a,
	                      NULL, 0);
	if (err == OGM_ERR_VERSION)
		return fail(sl, err,
		            "it speaks another version than ours (%d): "
		            "rebuild ogm and ogm-sim together",
		            SIM_ENDPOINT_VERSION);
	if (err)
		return err;
	err = a.type == SIM_ENDPOINT_HELLO &&
	                      !sim_endpoint_dec_hello(&h, a.payload, a.len)
	              ? OGM_OK
	              : fail(sl, OGM_ERR_FRAME, "no HELLO in answer to ours");
	simlink_msg_clear(&a);
	if (err)
		return err;
	if (h.version != SIM_ENDPOINT_VERSION)
		return fail(sl, OGM_ERR_VERSION, "version %u, ours %d",
		            h.version, SIM_ENDPOINT_VERSION);
	sl->realtime = !!(h.flags & SIM_ENDPOINT_HELLO_REALTIME);
	log_debug("sim endpoint %s: %s, version %u%s", path, h.name, h.version,
	          sl->realtime ? ", realtime" : "");
	return OGM_OK;
}

int simlink_open(const char *path, struct simlink **out, char *msg, size_t len)
{
	struct sockaddr_un sa;
	struct simlink *sl;
	int err;

	*out = NULL;
	if (strlen(path) >= sizeof sa.sun_path)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "sim endpoint %s: path too long", path);
	sl = calloc(1, sizeof *sl);
	if (!sl)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "sim endpoint %s: out of memory", path);
	sl->fd = -1;
	err = hello(sl, path);
	if (err) {
		ogm_errmsg_set(msg, len, err, "sim endpoint %s: %s", path,
		               sl->errmsg);
		simlink_free(sl);
		return err;
	}
	*out = sl;
	return OGM_OK;
}

void simlink_free(struct simlink *sl)
{
	if (!sl)
		return;
	simlink_drop_frames(sl);
	if (sl->fd >= 0)
		close(sl->fd);
	free(sl);
}

int simlink_set_sample(struct simlink *sl, const char *name, char *errtext,
                       size_t errcap)
{
	uint8_t buf[SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PAYLOAD_MAX];

	if (!name[0] || strlen(name) > SIM_ENDPOINT_NAME_MAX)
		return OGM_ERR_INVAL;
	return request_ok(
	        sl, buf,
	        sim_endpoint_enc_text(buf, SIM_ENDPOINT_SET_SAMPLE, name),
	        errtext, errcap);
}

int simlink_set_analyzer(struct simlink *sl, int in, int32_t angle_mdeg)
{
	uint8_t buf[SIM_ENDPOINT_HEADER + 8];
	struct sim_endpoint_analyzer a = {.in = in ? 1 : 0,
	                                  .angle_mdeg = angle_mdeg};

	return request_ok(sl, buf, sim_endpoint_enc_analyzer(buf, &a), NULL, 0);
}

int simlink_fault(struct simlink *sl, const char *line, char *errtext,
                  size_t errcap)
{
	uint8_t buf[SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PAYLOAD_MAX];

	if (!line[0] || strlen(line) > SIM_ENDPOINT_TEXT_MAX)
		return OGM_ERR_INVAL;
	return request_ok(sl, buf,
	                  sim_endpoint_enc_text(buf, SIM_ENDPOINT_FAULT, line),
	                  errtext, errcap);
}

int simlink_plant(struct simlink *sl, struct sim_endpoint_plant *plant)
{
	uint8_t buf[SIM_ENDPOINT_HEADER];
	struct simlink_msg a;
	int err = simlink_request(
	        sl, buf, sim_endpoint_enc_empty(buf, SIM_ENDPOINT_PLANT_GET),
	        &a, NULL, 0);

	if (!err)
		err = a.type == SIM_ENDPOINT_PLANT
		              ? sim_endpoint_dec_plant(plant, a.payload, a.len)
		              : OGM_ERR_FRAME;
	simlink_msg_clear(&a);
	return err;
}

/* Read the NOW that ends the pending WAIT. */
static int read_now(struct simlink *sl, struct sim_endpoint_now *now)
{
	struct simlink_msg m;
	int err = recv_answer(sl, &m);

	if (err)
		return err;
	if (m.type != SIM_ENDPOINT_NOW ||
	    sim_endpoint_dec_now(now, m.payload, m.len)) {
		fail(sl, OGM_ERR_FRAME,
		     "sim endpoint: %s while waiting for NOW",
		     sim_endpoint_type_name(m.type));
		simlink_msg_clear(&m);
		return OGM_ERR_FRAME;
	}
	simlink_msg_clear(&m);
	if (now->now_us > sl->now_us)
		sl->now_us = now->now_us;
	sl->flags |= now->flags;
	return OGM_OK;
}

int simlink_wait(struct simlink *sl, uint64_t until_us,
                 struct sim_endpoint_now *now)
{
	uint8_t buf[SIM_ENDPOINT_HEADER + 8];
	struct pollfd p = {.fd = sl->fd, .events = POLLIN};
	int err = write_all(sl->fd, buf, sim_endpoint_enc_wait(buf, until_us));

	if (err)
		return fail(sl, err, "sim endpoint: sending WAIT: %s",
		            ogm_strerror(err));
	/* Block for the answer; a signal (Ctrl-C) must not leave us stuck in
	 * a long realtime WAIT, so it ends the WAIT with a harmless request
	 * whose answer follows the NOW. */
	while (poll(&p, 1, -1) < 0) {
		if (errno != EINTR)
			return fail(sl, OGM_ERR_IO, "sim endpoint: poll: %s",
			            strerror(errno));
		struct simlink_msg a;
		uint8_t req[SIM_ENDPOINT_HEADER];
		err = write_all(
		        sl->fd, req,
		        sim_endpoint_enc_empty(req, SIM_ENDPOINT_PLANT_GET));
		if (!err)
			err = read_now(sl, now);
		if (!err)
			err = recv_answer(sl, &a);
		if (!err)
			simlink_msg_clear(&a);
		return err ? err : OGM_ERR_INTERRUPTED;
	}
	return read_now(sl, now);
}

uint64_t simlink_now_us(const struct simlink *sl)
{
	return sl->now_us;
}

int simlink_take_frame(struct simlink *sl, struct simlink_msg *m)
{
	if (!sl->nframes)
		return 0;
	*m = sl->frames[0];
	memmove(sl->frames, sl->frames + 1,
	        --sl->nframes * sizeof sl->frames[0]);
	return 1;
}

unsigned simlink_drop_frames(struct simlink *sl)
{
	unsigned n = sl->nframes;

	while (sl->nframes)
		simlink_msg_clear(&sl->frames[--sl->nframes]);
	return n;
}
