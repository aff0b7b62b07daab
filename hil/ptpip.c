/* ptpip.c - PTP/IP, the network transport of the PTP camera (ptpip.h)
 *
 * PTP/IP (CIPA DC-005): two TCP connections to one port, the command
 * connection (InitCommandRequest -> InitCommandAck, then operation
 * requests, data phases and responses) and the event connection
 * (InitEventRequest -> InitEventAck, then events). Little-endian packets
 * of u32 length (including itself), u32 type. One client at a time, as a
 * camera has one host; a new one may connect after the old one left.
 */
#include <errno.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "common/text.h"   // ogm_text_fprintf
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
#include "ptpcam.h"
#include "ptpip.h"
#include "rxbuf.h" // the connections' input
#include "simrig.h"

/* PTP/IP packet types */
enum {
	PIP_INIT_CMD_REQ = 1,
	PIP_INIT_CMD_ACK = 2,
	PIP_INIT_EVT_REQ = 3,
	PIP_INIT_EVT_ACK = 4,
	PIP_INIT_FAIL = 5,
	PIP_CMD_REQ = 6,
	PIP_CMD_RESP = 7,
	PIP_EVENT = 8,
	PIP_START_DATA = 9,
	PIP_DATA = 10,
	PIP_END_DATA = 12,
	PIP_PROBE_REQ = 13,
	PIP_PROBE_RESP = 14,
};

#define CONNS 6            /* command, event, four not yet identified */
#define PKT_MAX (1u << 20) /* largest request packet we accept */
#define UNPLUG_S 3         /* wall seconds the drop fault refuses clients */

struct conn {
	int fd;          /* -1 unused */
	int role;        /* 0 unknown, 1 command, 2 event */
	struct rxbuf in; /* partial packet */
	struct simrig_buf out;
};

/* A data-out phase in progress (SetDevicePropValue). */
struct data_out {
	int active;
	uint16_t code;
	uint32_t tid, p1;
	uint8_t buf[16];
	size_t len;
};

struct ptpip {
	struct ptpcam *cam;
	int port;
	int lfd;
	struct conn c[CONNS];
	struct data_out dout;
	struct timespec unplugged; /* drop fault: not listening until then */
};

static void packet(struct conn *c, uint32_t type, const void *payload, size_t n)
{
	struct simrig_buf *b = &c->out;
	ptpcam_put32(b, (uint32_t)(8 + n));
	ptpcam_put32(b, type);
	simrig_buf_put(b, payload, n);
}

static void on_response(void *ctx, uint16_t code, uint32_t tid,
                        const uint32_t *params, int np)
{
	struct ptpip *p = ctx;
	struct simrig_buf b = {0};

	ptpcam_put16(&b, code);
	ptpcam_put32(&b, tid);
	for (int i = 0; i < np; i++)
		ptpcam_put32(&b, params[i]);
	if (p->c[0].fd >= 0)
		packet(&p->c[0], PIP_CMD_RESP, b.data, b.len);
	simrig_buf_free(&b);
}

/* Data-in phase: StartData (tid, u64 total) and one EndData. */
static void on_data(void *ctx, uint16_t code, uint32_t tid, const uint8_t *d,
                    size_t n)
{
	struct ptpip *p = ctx;
	struct simrig_buf b = {0};
	struct conn *c = &p->c[0];

	(void)code;
	if (c->fd < 0)
		return;
	ptpcam_put32(&b, tid);
	ptpcam_put32(&b, (uint32_t)n);
	ptpcam_put32(&b, (uint32_t)((uint64_t)n >> 32));
	packet(c, PIP_START_DATA, b.data, b.len);
	b.len = 0;
	ptpcam_put32(&b, tid);
	simrig_buf_put(&b, d, n);
	packet(c, PIP_END_DATA, b.data, b.len);
	simrig_buf_free(&b);
}

static void on_event(void *ctx, uint16_t code, uint32_t param)
{
	struct ptpip *p = ctx;
	struct simrig_buf b = {0};

	ptpcam_put16(&b, code);
	ptpcam_put32(&b, 0xffffffffu);
	ptpcam_put32(&b, param);
	if (p->c[1].fd >= 0)
		packet(&p->c[1], PIP_EVENT, b.data, b.len);
	simrig_buf_free(&b);
}

static void close_conn(struct conn *c)
{
	if (c->fd >= 0)
		close(c->fd);
	c->fd = -1;
	c->role = 0;
	c->in.len = 0;
	c->out.len = 0;
}

/* The cable is pulled: both connections go, the session with them. */
static void disconnect(struct ptpip *p)
{
	for (int i = 0; i < CONNS; i++)
		close_conn(&p->c[i]);
	p->dout.active = 0;
	ptpcam_host_left(p->cam);
}

/* A listening socket on 127.0.0.1:port, or -1 (errno). */
static int listen_port(int port)
{
	struct sockaddr_in a = {.sin_family = AF_INET};
	int one = 1, e;
	int fd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);

	if (fd < 0)
		return -1;
	a.sin_port = htons((uint16_t)port);
	a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
	if (bind(fd, (struct sockaddr *)&a, sizeof(a)) || listen(fd, 4)) {
		e = errno;
		close(fd);
		errno = e;
		return -1;
	}
	return fd;
}

/* The drop fault: the cable is pulled; connections are refused (not
 * accepted and closed) until it is plugged in again. */
static void on_unplug(void *ctx)
{
	struct ptpip *p = ctx;

	ogm_text_fprintf(stderr,
	                 "ogm-sim: ptp camera: unplugged for %d s (fault)\n",
	                 UNPLUG_S);
	/* the listener first: a host that sees its connection end must not
	 * find the port still open */
	if (p->lfd >= 0)
		close(p->lfd);
	p->lfd = -1;
	disconnect(p);
	clock_gettime(CLOCK_MONOTONIC, &p->unplugged);
	p->unplugged.tv_sec += UNPLUG_S;
}

/* An identified connection moves from its handshake slot to dst (whose
 * old connection and buffers go). */
static void take_over(struct conn *dst, struct conn *src, int role)
{
	close_conn(dst);
	free(dst->in.data);
	simrig_buf_free(&dst->out);
	*dst = *src;
	dst->role = role;
	src->fd = -1;
	src->in = (struct rxbuf){0};
	src->out = (struct simrig_buf){0};
}

static void init_command(struct ptpip *p, struct conn *c)
{
	static const uint8_t guid[16] = {'o', 'g', 'm', '-', 's', 'i', 'm', '-',
	                                 'p', 't', 'p', 'c', 'a', 'm', 0,   1};
	struct simrig_buf b = {0};
	const char *name = "ogm-sim";

	if (p->c[0].fd >= 0) {                 /* one host at a time */
		ptpcam_put32(&b, 0x00000002u); /* busy */
		packet(c, PIP_INIT_FAIL, b.data, b.len);
		simrig_buf_free(&b);
		return;
	}
	ptpcam_put32(&b, 1); /* connection number */
	simrig_buf_put(&b, guid, sizeof(guid));
	for (const char *s = name;; s++) {
		ptpcam_put16(&b, (uint8_t)*s);
		if (!*s)
			break;
	}
	ptpcam_put32(&b, 0x00010000u); /* PTP/IP 1.0 */
	packet(c, PIP_INIT_CMD_ACK, b.data, b.len);
	simrig_buf_free(&b);
	take_over(&p->c[0], c, 1); /* it becomes the command connection */
}

static void init_event(struct ptpip *p, struct conn *c)
{
	packet(c, PIP_INIT_EVT_ACK, NULL, 0);
	take_over(&p->c[1], c, 2);
}

static void command(struct ptpip *p, const uint8_t *d, size_t n)
{
	uint32_t par[5] = {0};
	uint32_t phase, tid;
	uint16_t code;

	if (n < 10)
		return;
	phase = ptpcam_get32(d);
	code = (uint16_t)ptpcam_get16(d + 4);
	tid = ptpcam_get32(d + 6);
	for (size_t i = 0; i < 5 && 10 + 4 * i + 4 <= n; i++)
		par[i] = ptpcam_get32(d + 10 + 4 * i);
	if (phase == 2) { /* the host sends data next */
		p->dout = (struct data_out){
		        .active = 1, .code = code, .tid = tid, .p1 = par[0]};
		return;
	}
	ptpcam_command(p->cam, code, tid, par);
}

/* DATA / END_DATA of a data-out phase: u32 tid, then payload. */
static void data_out(struct ptpip *p, uint32_t type, const uint8_t *d, size_t n)
{
	struct data_out *o = &p->dout;

	if (!o->active || n < 4)
		return;
	for (size_t i = 4; i < n && o->len < sizeof(o->buf); i++)
		o->buf[o->len++] = d[i];
	if (type != PIP_END_DATA)
		return;
	o->active = 0;
	ptpcam_data_out(p->cam, o->code, o->tid, o->p1, o->buf, o->len);
	o->len = 0;
}

/* One complete packet from connection c. */
static void on_packet(struct ptpip *p, struct conn *c, uint32_t type,
                      const uint8_t *d, size_t n)
{
	switch (type) {
	case PIP_INIT_CMD_REQ:
		if (c->role == 0)
			init_command(p, c);
		break;
	case PIP_INIT_EVT_REQ:
		if (c->role == 0)
			init_event(p, c);
		break;
	case PIP_CMD_REQ:
		if (c->role == 1)
			command(p, d, n);
		break;
	case PIP_START_DATA:
		break; /* the length comes with the data */
	case PIP_DATA:
	case PIP_END_DATA:
		if (c->role == 1)
			data_out(p, type, d, n);
		break;
	case PIP_PROBE_REQ:
		packet(c, PIP_PROBE_RESP, NULL, 0);
		break;
	default:
		break; /* cancel and unknown packets: nothing to undo */
	}
}

/* Read what c has; -1 when it is gone or sent nonsense. */
static int read_conn(struct ptpip *p, struct conn *c)
{
	for (;;) {
		if (c->in.len >= 8) {
			uint32_t len = ptpcam_get32(c->in.data);
			if (len < 8 || len > PKT_MAX)
				return -1;
			if (c->in.len >= len) {
				uint8_t *pkt = c->in.data;
				size_t rest = c->in.len - len;
				c->in = (struct rxbuf){0};
				on_packet(p, c, ptpcam_get32(pkt + 4), pkt + 8,
				          len - 8);
				if (c->fd < 0) { /* moved to another slot */
					free(pkt);
					return 0;
				}
				if (rest) {
					c->in.data = malloc(rest);
					if (!c->in.data) {
						free(pkt);
						return -1;
					}
					memcpy(c->in.data, pkt + len, rest);
					c->in.len = c->in.cap = rest;
				}
				free(pkt);
				continue;
			}
		}
		size_t need = c->in.len < 8 ? 8 : ptpcam_get32(c->in.data);
		int r = rxbuf_fill(&c->in, c->fd, need);
		if (r <= 0)
			return r;
		/* ACK at once: libgphoto2 writes a request in pieces without
		 * TCP_NODELAY, and Nagle would hold the next piece for our
		 * delayed ACK (40 ms a transaction) */
		int one = 1;
		setsockopt(c->fd, IPPROTO_TCP, TCP_QUICKACK, &one, sizeof(one));
	}
}

/* Write what the fd takes now; -1 when the peer is gone. */
static int write_conn(struct conn *c)
{
	while (c->out.len) {
		ssize_t k = send(c->fd, c->out.data, c->out.len,
		                 MSG_NOSIGNAL | MSG_DONTWAIT);
		if (k < 0 && errno == EINTR)
			continue;
		if (k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
			return 0;
		if (k <= 0)
			return -1;
		simrig_buf_consume(&c->out, (size_t)k);
	}
	return 0;
}

static void on_flush(void *ctx)
{
	struct ptpip *p = ctx;

	for (int i = 0; i < CONNS; i++) {
		if (p->c[i].fd < 0 || write_conn(&p->c[i]) == 0)
			continue;
		if (i >= 2)
			close_conn(&p->c[i]);
		else
			disconnect(p); /* the host left */
	}
}

/* After the drop fault's time, the camera is plugged in again. */
static void replug(struct ptpip *p)
{
	struct timespec now;

	if (p->lfd >= 0)
		return;
	clock_gettime(CLOCK_MONOTONIC, &now);
	if (now.tv_sec < p->unplugged.tv_sec ||
	    (now.tv_sec == p->unplugged.tv_sec &&
	     now.tv_nsec < p->unplugged.tv_nsec))
		return;
	p->lfd = listen_port(p->port);
	if (p->lfd >= 0)
		ogm_text_fprintf(stderr,
		                 "ogm-sim: ptp camera: plugged in again\n");
}

static void accept_conn(struct ptpip *p)
{
	int fd = accept4(p->lfd, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);
	int one = 1;

	if (fd < 0)
		return;
	for (int i = 2; i < CONNS; i++)
		if (p->c[i].fd < 0) {
			setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one,
			           sizeof(one));
			p->c[i].fd = fd;
			p->c[i].role = 0;
			return;
		}
	close(fd); /* more handshakes at once than a host makes */
}

static int on_pollfds(void *ctx, struct pollfd *fds, int max)
{
	struct ptpip *p = ctx;
	int n = 0;

	replug(p);
	if (max > 0 && p->lfd >= 0)
		fds[n++] = (struct pollfd){p->lfd, POLLIN, 0};
	for (int i = 0; i < CONNS && n < max; i++)
		if (p->c[i].fd >= 0)
			fds[n++] = (struct pollfd){
			        p->c[i].fd,
			        (short)(POLLIN |
			                (p->c[i].out.len ? POLLOUT : 0)),
			        0};
	return n;
}

static void on_handle(void *ctx, const struct pollfd *fds, int n)
{
	struct ptpip *p = ctx;

	for (int k = 0; k < n; k++) {
		if (!fds[k].revents)
			continue;
		if (p->lfd >= 0 && fds[k].fd == p->lfd) {
			accept_conn(p);
			continue;
		}
		for (int i = 0; i < CONNS; i++) {
			if (p->c[i].fd != fds[k].fd ||
			    !(fds[k].revents & (POLLIN | POLLHUP | POLLERR)))
				continue;
			if (read_conn(p, &p->c[i]) < 0) {
				if (i >= 2)
					close_conn(&p->c[i]);
				else
					disconnect(p);
			}
			break;
		}
	}
	on_flush(p);
}

static void on_free(void *ctx)
{
	struct ptpip *p = ctx;

	for (int i = 0; i < CONNS; i++) {
		close_conn(&p->c[i]);
		free(p->c[i].in.data);
		simrig_buf_free(&p->c[i].out);
	}
	if (p->lfd >= 0)
		close(p->lfd);
	free(p);
}

int ptpip_new(struct ptpcam *cam, int port, struct ptpcam_wire *w, char *err,
              size_t len)
{
	struct ptpip *p;

	p = calloc(1, sizeof(*p));
	if (!p)
		return ogm_errmsg_set(err, len, OGM_ERR_NOMEM,
		                      "ptp camera: out of memory");
	p->cam = cam;
	p->port = port;
	for (int i = 0; i < CONNS; i++)
		p->c[i].fd = -1;
	p->lfd = listen_port(port);
	if (p->lfd < 0) {
		int e = errno;
		free(p);
		return ogm_errmsg_set(err, len, OGM_ERR_IO,
		                      "ptp camera: 127.0.0.1:%d: %s", port,
		                      strerror(e));
	}
	*w = (struct ptpcam_wire){.ctx = p,
	                          .response = on_response,
	                          .data = on_data,
	                          .event = on_event,
	                          .unplug = on_unplug,
	                          .pollfds = on_pollfds,
	                          .handle = on_handle,
	                          .flush = on_flush,
	                          .free = on_free};
	return OGM_OK;
}
