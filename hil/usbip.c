/* usbip.c - a USB/IP device server (see usbip.h)
 *
 * Every field on the wire is big-endian. Before the import the connection
 * carries OP_* messages (8-byte header: version 0x0111, code, status);
 * after a successful OP_REP_IMPORT the same socket carries URBs (48-byte
 * headers) until it closes. Writes are queued and flushed on POLLOUT, and
 * no new bulk payload is produced while much is still queued, so a slow
 * reader (the guest kernel under emulation) throttles the device instead
 * of growing the queue.
 */
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "common/text.h" // ogm_text_fprintf
#include "ogm_err.h"
#include "simrig.h" // struct simrig_buf: the output queue
#include "usbip.h"

#define USBIP_VERSION 0x0111
#define OP_REQ_DEVLIST 0x8005
#define OP_REP_DEVLIST 0x0005
#define OP_REQ_IMPORT 0x8003
#define OP_REP_IMPORT 0x0003
#define CMD_SUBMIT 1
#define CMD_UNLINK 2
#define RET_SUBMIT 3
#define RET_UNLINK 4
#define URB_HDR 48
#define MAX_PENDING 64
#define MAX_TRANSFER (1u << 20) /* larger requests are refused */
#define OUT_HIGH 65536          /* no new bulk data above this queue */
#define EPIPE_STATUS (-32)
#define ECONNRESET_STATUS (-104)

struct pending {
	uint32_t seqnum, ep, len;
};

struct usbip {
	int lfd, cfd;
	int imported;
	struct usbip_export ex;
	uint8_t devdesc[18];
	struct usbip_device dev;
	uint8_t *in; /* received bytes not yet parsed */
	size_t in_len, in_cap;
	struct simrig_buf out;
	struct pending q[MAX_PENDING]; /* bulk IN requests, oldest first */
	int nq;
	uint8_t *scratch; /* reply data */
};

static uint32_t get32(const uint8_t *p)
{
	return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 |
	       (uint32_t)p[2] << 8 | p[3];
}

static void put32(uint8_t *p, uint32_t v)
{
	p[0] = (uint8_t)(v >> 24);
	p[1] = (uint8_t)(v >> 16);
	p[2] = (uint8_t)(v >> 8);
	p[3] = (uint8_t)v;
}

static void put16(uint8_t *p, uint16_t v)
{
	p[0] = (uint8_t)(v >> 8);
	p[1] = (uint8_t)v;
}

static void drop_client(struct usbip *u)
{
	if (u->cfd < 0)
		return;
	close(u->cfd);
	u->cfd = -1;
	u->imported = 0;
	u->in_len = 0;
	u->out.len = 0;
	u->nq = 0;
	if (u->dev.detached)
		u->dev.detached(u->dev.ctx);
}

static void flush_out(struct usbip *u)
{
	while (u->cfd >= 0 && u->out.len) {
		ssize_t k = send(u->cfd, u->out.data, u->out.len,
		                 MSG_DONTWAIT | MSG_NOSIGNAL);
		if (k < 0 && errno == EINTR)
			continue;
		if (k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
			return;
		if (k <= 0) {
			drop_client(u);
			return;
		}
		simrig_buf_consume(&u->out, (size_t)k);
	}
}

static void queue(struct usbip *u, const void *p, size_t n)
{
	if (simrig_buf_put(&u->out, p, n))
		drop_client(u); /* out of memory: as an unplug */
}

/* The 312-byte usbip_usb_device record. */
static void device_record(const struct usbip *u, uint8_t *r)
{
	const uint8_t *d = u->devdesc;

	memset(r, 0, 312);
	snprintf((char *)r, 256, "/sys/devices/ogm-sim/usb%u/%s", u->ex.busnum,
	         u->ex.busid);
	snprintf((char *)r + 256, 32, "%s", u->ex.busid);
	put32(r + 288, u->ex.busnum);
	put32(r + 292, u->ex.devnum);
	put32(r + 296, u->ex.speed);
	put16(r + 300, (uint16_t)(d[8] | d[9] << 8));   /* idVendor */
	put16(r + 302, (uint16_t)(d[10] | d[11] << 8)); /* idProduct */
	put16(r + 304, (uint16_t)(d[12] | d[13] << 8)); /* bcdDevice */
	r[306] = d[4];
	r[307] = d[5];
	r[308] = d[6];
	r[309] = u->ex.config_value;
	r[310] = d[17];
	r[311] = u->ex.num_interfaces;
}

static void op_reply(struct usbip *u, uint16_t code, uint32_t status)
{
	uint8_t h[8];

	put16(h, USBIP_VERSION);
	put16(h + 2, code);
	put32(h + 4, status);
	queue(u, h, sizeof h);
}

/* One OP_* request; returns bytes consumed, 0 = incomplete, -1 = bad. */
static long handle_op(struct usbip *u, const uint8_t *p, size_t n)
{
	uint8_t rec[312 + 4 * 4];
	uint16_t code;

	if (n < 8)
		return 0;
	code = (uint16_t)(p[2] << 8 | p[3]);
	if (code == OP_REQ_DEVLIST) {
		uint8_t nd[4];
		op_reply(u, OP_REP_DEVLIST, 0);
		put32(nd, 1);
		queue(u, nd, 4);
		device_record(u, rec);
		for (unsigned i = 0; i < u->ex.num_interfaces && i < 4; i++) {
			memcpy(rec + 312 + 4 * i, u->ex.iface_class[i], 3);
			rec[312 + 4 * i + 3] = 0;
		}
		queue(u, rec, 312 + 4 * (size_t)u->ex.num_interfaces);
		return 8;
	}
	if (code == OP_REQ_IMPORT) {
		char busid[33];
		if (n < 40)
			return 0;
		memcpy(busid, p + 8, 32);
		busid[32] = 0;
		if (strcmp(busid, u->ex.busid) || u->imported) {
			op_reply(u, OP_REP_IMPORT, 1);
			return 40;
		}
		op_reply(u, OP_REP_IMPORT, 0);
		device_record(u, rec);
		queue(u, rec, 312);
		u->imported = 1;
		return 40;
	}
	return -1;
}

static void ret_submit(struct usbip *u, uint32_t seqnum, int32_t status,
                       const uint8_t *data, uint32_t len, int in)
{
	uint8_t h[URB_HDR];

	memset(h, 0, sizeof h);
	put32(h, RET_SUBMIT);
	put32(h + 4, seqnum);
	put32(h + 20, (uint32_t)status);
	put32(h + 24, len);
	queue(u, h, sizeof h);
	if (in && len && status == 0)
		queue(u, data, len);
}

static void submit(struct usbip *u, const uint8_t *h, const uint8_t *data)
{
	uint32_t seq = get32(h + 4), dir = get32(h + 12), ep = get32(h + 16);
	uint32_t len = get32(h + 24);

	if (ep == 0) {
		int r = u->dev.control(u->dev.ctx, h + 40, dir ? NULL : data,
		                       dir ? 0 : len, u->scratch,
		                       dir ? len : 0);
		if (r < 0)
			ret_submit(u, seq, EPIPE_STATUS, NULL, 0, 0);
		else
			ret_submit(u, seq, 0, u->scratch,
			           dir ? (uint32_t)r : len, dir);
		return;
	}
	if (!dir) {
		int r = u->dev.bulk_out
		                ? u->dev.bulk_out(u->dev.ctx, ep, data, len)
		                : USBIP_STALL;
		ret_submit(u, seq, r < 0 ? EPIPE_STATUS : 0, NULL,
		           r < 0 ? 0 : len, 0);
		return;
	}
	if (u->nq == MAX_PENDING) {
		ret_submit(u, seq, EPIPE_STATUS, NULL, 0, 0);
		return;
	}
	u->q[u->nq++] = (struct pending){seq, ep | 0x80, len};
}

static void unlink_urb(struct usbip *u, const uint8_t *h)
{
	uint32_t seq = get32(h + 4), victim = get32(h + 20);
	uint8_t r[URB_HDR];
	int32_t status = 0; /* already answered: nothing to cancel */

	for (int i = 0; i < u->nq; i++)
		if (u->q[i].seqnum == victim) {
			memmove(u->q + i, u->q + i + 1,
			        (size_t)(u->nq - i - 1) * sizeof u->q[0]);
			u->nq--;
			status = ECONNRESET_STATUS;
			break;
		}
	memset(r, 0, sizeof r);
	put32(r, RET_UNLINK);
	put32(r + 4, seq);
	put32(r + 20, (uint32_t)status);
	queue(u, r, sizeof r);
}

/* One URB command; returns bytes consumed, 0 = incomplete, -1 = bad. */
static long handle_urb(struct usbip *u, const uint8_t *p, size_t n)
{
	uint32_t cmd, len, np;
	size_t need = URB_HDR;

	if (n < URB_HDR)
		return 0;
	cmd = get32(p);
	if (cmd == CMD_UNLINK) {
		unlink_urb(u, p);
		return URB_HDR;
	}
	if (cmd != CMD_SUBMIT)
		return -1;
	len = get32(p + 24);
	np = get32(p + 32);
	if (len > MAX_TRANSFER)
		return -1;
	if (!get32(p + 12))
		need += len; /* OUT data follows */
	if (np > 0 && np <= 1024)
		need += (size_t)np * 16; /* iso descriptors: none expected */
	if (n < need)
		return 0;
	submit(u, p, p + URB_HDR);
	return (long)need;
}

static void read_client(struct usbip *u)
{
	for (;;) {
		if (u->in_cap - u->in_len < 65536) {
			size_t cap = u->in_cap * 2 + 65536;
			uint8_t *b = realloc(u->in, cap);
			if (!b) {
				drop_client(u);
				return;
			}
			u->in = b;
			u->in_cap = cap;
		}
		ssize_t k = recv(u->cfd, u->in + u->in_len,
		                 u->in_cap - u->in_len, MSG_DONTWAIT);
		if (k < 0 && errno == EINTR)
			continue;
		if (k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
			break;
		if (k <= 0) {
			drop_client(u);
			return;
		}
		u->in_len += (size_t)k;
	}
	size_t off = 0;
	while (u->cfd >= 0) {
		long used =
		        u->imported
		                ? handle_urb(u, u->in + off, u->in_len - off)
		                : handle_op(u, u->in + off, u->in_len - off);
		if (used < 0) {
			ogm_text_fprintf(stderr,
			                 "ogm-sim: usbip: malformed request, "
			                 "closing the connection\n");
			drop_client(u);
			return;
		}
		if (!used)
			break;
		off += (size_t)used;
	}
	if (u->cfd < 0)
		return;
	memmove(u->in, u->in + off, u->in_len - off);
	u->in_len -= off;
}

/* Answer the queued IN requests the device has data for, oldest first
 * per endpoint: an endpoint without data holds up only its own. */
static void serve_bulk(struct usbip *u)
{
	unsigned waiting[MAX_PENDING];
	int nw = 0, i = 0;

	while (u->cfd >= 0 && u->imported && i < u->nq &&
	       u->out.len < OUT_HIGH) {
		struct pending p = u->q[i];
		int blocked = 0, r;
		for (int k = 0; k < nw && !blocked; k++)
			blocked = waiting[k] == p.ep;
		if (blocked) {
			i++;
			continue;
		}
		r = u->dev.bulk_in(u->dev.ctx, p.ep, u->scratch,
		                   p.len < MAX_TRANSFER ? p.len : MAX_TRANSFER);
		if (r == USBIP_NOT_READY) {
			waiting[nw++] = p.ep;
			i++;
			continue;
		}
		memmove(u->q + i, u->q + i + 1,
		        (size_t)(u->nq - i - 1) * sizeof u->q[0]);
		u->nq--;
		if (r < 0)
			ret_submit(u, p.seqnum, EPIPE_STATUS, NULL, 0, 1);
		else
			ret_submit(u, p.seqnum, 0, u->scratch, (uint32_t)r, 1);
	}
}

static int string_desc(const struct usbip_descriptors *d, unsigned idx,
                       uint8_t *in, size_t max)
{
	uint8_t b[128];
	size_t n = 2;

	if (idx == 0) {
		b[2] = 0x09, b[3] = 0x04; /* English (US) */
		n = 4;
	} else if (idx < d->nstrings && d->strings[idx]) {
		for (const char *c = d->strings[idx]; *c && n + 2 <= sizeof b;
		     c++) {
			b[n++] = (uint8_t)*c;
			b[n++] = 0;
		}
	} else {
		return USBIP_STALL;
	}
	b[0] = (uint8_t)n, b[1] = 3;
	n = n < max ? n : max;
	memcpy(in, b, n);
	return (int)n;
}

int usbip_standard_request(const struct usbip_descriptors *d,
                           const uint8_t setup[8], uint8_t *in, size_t max)
{
	unsigned type = setup[3];
	const uint8_t *src = NULL;
	size_t n = 0;

	switch (setup[1]) {
	case 0x06: /* GET_DESCRIPTOR */
		if (type == 1)
			src = d->device, n = 18;
		else if (type == 2)
			src = d->config, n = d->config_len;
		else if (type == 6)
			src = d->qualifier, n = 10;
		else if (type == 3)
			return string_desc(d, setup[2], in, max);
		if (!src)
			return USBIP_STALL;
		n = n < max ? n : max;
		memcpy(in, src, n);
		return (int)n;
	case 0x00: /* GET_STATUS */
		memset(in, 0, max < 2 ? max : 2);
		return (int)(max < 2 ? max : 2);
	case 0x08: /* GET_CONFIGURATION */
	case 0x0a: /* GET_INTERFACE: one alternate setting each */
		if (max)
			in[0] = setup[1] == 0x08;
		return max ? 1 : 0;
	case 0x01: /* CLEAR_FEATURE */
	case 0x03: /* SET_FEATURE */
	case 0x09: /* SET_CONFIGURATION */
	case 0x0b: /* SET_INTERFACE */
		return 0;
	default:
		return USBIP_STALL;
	}
}

static void accept_client(struct usbip *u)
{
	int one = 1;
	int fd = accept4(u->lfd, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);

	if (fd < 0)
		return;
	setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
	u->cfd = fd;
}

int usbip_pollfds(struct usbip *u, struct pollfd *fds, int max)
{
	int n = 0;

	/* One client at a time: the next waits in the backlog (a devlist
	 * connection is about to close; an attached device stays). */
	if (u->cfd < 0 && n < max)
		fds[n++] = (struct pollfd){u->lfd, POLLIN, 0};
	if (u->cfd >= 0 && n < max)
		fds[n++] = (struct pollfd){
		        u->cfd, (short)(POLLIN | (u->out.len ? POLLOUT : 0)),
		        0};
	return n;
}

void usbip_handle(struct usbip *u, const struct pollfd *fds, int n)
{
	for (int i = 0; i < n; i++) {
		if (fds[i].fd == u->lfd && fds[i].revents & POLLIN)
			accept_client(u);
		else if (fds[i].fd == u->cfd &&
		         fds[i].revents & (POLLIN | POLLHUP | POLLERR))
			read_client(u);
	}
	serve_bulk(u);
	flush_out(u);
}

int usbip_timeout_ms(const struct usbip *u)
{
	if (u->cfd < 0 || !u->imported || !u->nq || u->out.len >= OUT_HIGH)
		return -1; /* nothing to do before POLLIN or POLLOUT */
	return u->dev.next_ms ? u->dev.next_ms(u->dev.ctx) : -1;
}

void usbip_disconnect(struct usbip *u)
{
	drop_client(u);
}

int usbip_attached(const struct usbip *u)
{
	return u->cfd >= 0 && u->imported;
}

int usbip_new(uint16_t port, const struct usbip_export *ex,
              const struct usbip_device *dev, struct usbip **out, char *err,
              size_t errlen)
{
	struct sockaddr_in a = {.sin_family = AF_INET,
	                        .sin_port = htons(port),
	                        .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
	struct usbip *u = calloc(1, sizeof *u);
	int one = 1;

	if (!u || !(u->scratch = malloc(MAX_TRANSFER))) {
		free(u);
		snprintf(err, errlen, "out of memory");
		return OGM_ERR_NOMEM;
	}
	u->cfd = -1;
	u->ex = *ex;
	memcpy(u->devdesc, ex->device_desc, sizeof u->devdesc);
	u->ex.device_desc = u->devdesc;
	u->dev = *dev;
	u->lfd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
	if (u->lfd < 0 ||
	    setsockopt(u->lfd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) ||
	    bind(u->lfd, (struct sockaddr *)&a, sizeof a) ||
	    listen(u->lfd, 2)) {
		snprintf(err, errlen, "USB/IP on 127.0.0.1:%u: %s", port,
		         strerror(errno));
		usbip_free(u);
		return OGM_ERR_IO;
	}
	*out = u;
	return OGM_OK;
}

void usbip_free(struct usbip *u)
{
	if (!u)
		return;
	if (u->cfd >= 0)
		close(u->cfd);
	if (u->lfd >= 0)
		close(u->lfd);
	simrig_buf_free(&u->out);
	free(u->in);
	free(u->scratch);
	free(u);
}
