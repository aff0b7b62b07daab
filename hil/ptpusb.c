/* ptpusb.c - PTP over USB, the USB transport of the PTP camera (ptpusb.h)
 *
 * Bulk OUT bytes are a stream of containers (libgphoto2 writes a data
 * container's header with its first bytes, the rest in further transfers,
 * and a zero-length packet after a multiple of the packet size), so they
 * are gathered until a container is whole. Bulk IN answers one container
 * per transfer, as a device ends each with a short packet.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/text.h"   // ogm_text_fprintf
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
#include "ptpcam.h"
#include "ptpusb.h"
#include "simrig.h" // struct simrig_buf
#include "usbip.h"

#define EP_IN 0x81
#define EP_OUT 0x02
#define EP_INT 0x83
#define PACKET 512           /* high-speed bulk packets */
#define HDR 12               /* container header */
#define CONT_MAX (1u << 20)  /* largest container the host may send */
#define QUEUE 8              /* bulk IN containers waiting */
#define EVENTS_MAX (64 * 16) /* queued event bytes (64 events) */

/* container types */
enum { CT_COMMAND = 1, CT_DATA = 2, CT_RESPONSE = 3, CT_EVENT = 4 };

/* still-image class requests */
enum {
	REQ_CANCEL = 0x64,
	REQ_EXT_EVENT = 0x65,
	REQ_RESET = 0x66,
	REQ_STATUS = 0x67,
};

struct container {
	uint8_t *d;
	size_t len, off;
};

struct ptpusb {
	struct ptpcam *cam;
	struct usbip *ip;
	int verbose;
	struct simrig_buf rx;      /* bulk OUT bytes, no whole container */
	struct container q[QUEUE]; /* bulk IN, oldest first */
	int nq;
	struct simrig_buf events; /* 16-byte event containers */
	int dout;                 /* a data-out phase is expected */
	uint16_t dout_code;
	uint32_t dout_tid, dout_p1;
};

static const uint8_t dev_desc[18] = {18,   1,    0x00, 0x02, 0,    0,
                                     0,    64,   0x09, 0x12, 0x49, 0x4f,
                                     0x00, 0x01, 1,    2,    3,    1};
/* USB 2.00, class per interface, 1209:4f49 (the controller is 4f47, the
 * UVC camera 4f48), 1.00; one configuration of one interface: still
 * image, PTP; bulk IN and OUT of 512 bytes, interrupt IN of 64 every
 * 1 ms (bInterval 4: 2^3 microframes) */
static const uint8_t cfg_desc[39] = {
        9, 2, 39,   0, 1,  1,    0, 0xc0, 1, /* self-powered */
        9, 4, 0,    0, 3,  6,    1, 1,    0, /* interface */
        7, 5, 0x81, 2, 0,  0x02, 0,          /* bulk IN */
        7, 5, 0x02, 2, 0,  0x02, 0,          /* bulk OUT */
        7, 5, 0x83, 3, 64, 0,    4};         /* interrupt IN */
static const uint8_t qualifier[10] = {10, 6, 0x00, 0x02, 0, 0, 0, 64, 1, 0};
static const char *const strings[] = {NULL, "OGM project", "ogm-sim PTP camera",
                                      "SIMPTP0001"};

static void clear_queues(struct ptpusb *u)
{
	for (int i = 0; i < u->nq; i++)
		free(u->q[i].d);
	u->nq = 0;
	u->rx.len = 0;
	u->events.len = 0;
	u->dout = 0;
}

/* A container for bulk IN: header (type, code, tid) and payload. */
static void push(struct ptpusb *u, uint16_t type, uint16_t code, uint32_t tid,
                 const uint8_t *d, size_t n)
{
	struct simrig_buf b = {0};

	if (u->nq == QUEUE) { /* the host reads no responses: drop them */
		ogm_text_fprintf(stderr,
		                 "ogm-sim: ptp usb: host reads nothing, "
		                 "response dropped\n");
		return;
	}
	ptpcam_put32(&b, (uint32_t)(HDR + n));
	ptpcam_put16(&b, type);
	ptpcam_put16(&b, code);
	ptpcam_put32(&b, tid);
	if (simrig_buf_put(&b, d, n)) {
		simrig_buf_free(&b);
		return;
	}
	u->q[u->nq++] = (struct container){b.data, b.len, 0};
}

static void on_data(void *ctx, uint16_t code, uint32_t tid, const uint8_t *d,
                    size_t n)
{
	push(ctx, CT_DATA, code, tid, d, n);
}

static void on_response(void *ctx, uint16_t code, uint32_t tid,
                        const uint32_t *params, int np)
{
	struct simrig_buf b = {0};

	for (int i = 0; i < np; i++)
		ptpcam_put32(&b, params[i]);
	push(ctx, CT_RESPONSE, code, tid, b.data, b.len);
	simrig_buf_free(&b);
}

static void on_event(void *ctx, uint16_t code, uint32_t param)
{
	struct ptpusb *u = ctx;

	if (!usbip_attached(u->ip) || u->events.len >= EVENTS_MAX)
		return; /* nobody to tell, or the host reads no events */
	ptpcam_put32(&u->events, 16);
	ptpcam_put16(&u->events, CT_EVENT);
	ptpcam_put16(&u->events, code);
	ptpcam_put32(&u->events, 0xffffffffu);
	ptpcam_put32(&u->events, param);
}

/* One whole container from the host. */
static void container(struct ptpusb *u, const uint8_t *c, size_t len)
{
	uint16_t type = (uint16_t)ptpcam_get16(c + 4);
	uint16_t code = (uint16_t)ptpcam_get16(c + 6);
	uint32_t tid = ptpcam_get32(c + 8), par[5] = {0};

	if (type == CT_COMMAND) {
		for (size_t i = 0; i < 5 && HDR + 4 * i + 4 <= len; i++)
			par[i] = ptpcam_get32(c + HDR + 4 * i);
		u->dout = ptpcam_has_data_out(code);
		if (!u->dout) {
			ptpcam_command(u->cam, code, tid, par);
			return;
		}
		u->dout_code = code;
		u->dout_tid = tid;
		u->dout_p1 = par[0];
	} else if (type == CT_DATA && u->dout && code == u->dout_code) {
		u->dout = 0;
		ptpcam_data_out(u->cam, code, u->dout_tid, u->dout_p1, c + HDR,
		                len - HDR);
	}
	/* data nobody announced, or a host's event: nothing to do */
}

static int on_bulk_out(void *ctx, unsigned ep, const uint8_t *data, size_t len)
{
	struct ptpusb *u = ctx;
	size_t off = 0;

	if (ep != (EP_OUT & 0x0f) || simrig_buf_put(&u->rx, data, len))
		return USBIP_STALL;
	while (u->rx.len - off >= HDR) {
		uint32_t n = ptpcam_get32(u->rx.data + off);
		if (n < HDR || n > CONT_MAX) {
			u->rx.len = 0; /* not a container: resynchronise */
			return USBIP_STALL;
		}
		if (u->rx.len - off < n)
			break;
		container(u, u->rx.data + off, n);
		off += n;
	}
	simrig_buf_consume(&u->rx, off);
	return 0;
}

static int bulk_data(struct ptpusb *u, uint8_t *buf, size_t max)
{
	struct container *c = &u->q[0];
	size_t n;

	if (!u->nq)
		return USBIP_NOT_READY;
	n = c->len - c->off < max ? c->len - c->off : max;
	memcpy(buf, c->d + c->off, n);
	c->off += n;
	/* a transfer that ends short ends the container; one that fills
	 * the request exactly at a packet boundary is ended by a
	 * zero-length packet (n == 0 here, on the next request) */
	if (c->off == c->len && (n == 0 || n < max || c->len % PACKET)) {
		free(c->d);
		memmove(u->q, u->q + 1, (size_t)(u->nq - 1) * sizeof u->q[0]);
		u->nq--;
	}
	return (int)n;
}

static int on_bulk_in(void *ctx, unsigned ep, uint8_t *buf, size_t max)
{
	struct ptpusb *u = ctx;
	size_t n;

	if (ep == EP_IN)
		return bulk_data(u, buf, max);
	if (ep != EP_INT)
		return USBIP_STALL;
	if (!u->events.len)
		return USBIP_NOT_READY;
	n = max < 16 ? max : 16;
	memcpy(buf, u->events.data, n);
	simrig_buf_consume(&u->events, 16);
	return (int)n;
}

static int class_request(struct ptpusb *u, const uint8_t s[8], uint8_t *in,
                         size_t max)
{
	static const uint8_t status_ok[4] = {4, 0, 0x01, 0x20};

	switch (s[1]) {
	case REQ_CANCEL: /* the transaction's queued data goes */
		for (int i = 0; i < u->nq; i++)
			free(u->q[i].d);
		u->nq = 0;
		u->dout = 0;
		u->rx.len = 0;
		return 0;
	case REQ_RESET:
		clear_queues(u);
		ptpcam_host_left(u->cam);
		return 0;
	case REQ_STATUS:
		memcpy(in, status_ok, max < 4 ? max : 4);
		return (int)(max < 4 ? max : 4);
	case REQ_EXT_EVENT:
	default:
		return USBIP_STALL;
	}
}

static int on_control(void *ctx, const uint8_t s[8], const uint8_t *out,
                      size_t out_len, uint8_t *in, size_t max)
{
	struct ptpusb *u = ctx;
	const struct usbip_descriptors desc = {.device = dev_desc,
	                                       .config = cfg_desc,
	                                       .config_len = sizeof cfg_desc,
	                                       .qualifier = qualifier,
	                                       .strings = strings,
	                                       .nstrings = sizeof strings /
	                                                   sizeof strings[0]};

	(void)out;
	(void)out_len;
	if (u->verbose > 1)
		fprintf(stderr,
		        "ogm-sim: ptp usb: control %02x %02x value %04x index "
		        "%04x length %u\n",
		        s[0], s[1], s[2] | s[3] << 8, s[4] | s[5] << 8,
		        s[6] | s[7] << 8);
	if ((s[0] & 0x60) == 0)
		return usbip_standard_request(&desc, s, in, max);
	if ((s[0] & 0x60) == 0x20)
		return class_request(u, s, in, max);
	return USBIP_STALL;
}

static void on_detached(void *ctx)
{
	struct ptpusb *u = ctx;

	clear_queues(u);
	ptpcam_host_left(u->cam);
	ogm_text_fprintf(stderr,
	                 "ogm-sim: ptp usb: USB/IP client left (detached)\n");
}

static void on_unplug(void *ctx)
{
	struct ptpusb *u = ctx;

	usbip_disconnect(u->ip); /* on_detached ends the session */
}

static int on_pollfds(void *ctx, struct pollfd *fds, int max)
{
	struct ptpusb *u = ctx;
	return usbip_pollfds(u->ip, fds, max);
}

static void on_handle(void *ctx, const struct pollfd *fds, int n)
{
	struct ptpusb *u = ctx;
	usbip_handle(u->ip, fds, n);
}

/* Answer the waiting IN requests with what was queued since. */
static void on_flush(void *ctx)
{
	struct ptpusb *u = ctx;
	usbip_handle(u->ip, NULL, 0);
}

static void on_free(void *ctx)
{
	struct ptpusb *u = ctx;

	usbip_free(u->ip);
	clear_queues(u);
	simrig_buf_free(&u->rx);
	simrig_buf_free(&u->events);
	free(u);
}

int ptpusb_new(struct ptpcam *cam, int port, int verbose, struct ptpcam_wire *w,
               char *err, size_t len)
{
	struct usbip_export ex = {.busid = "1-1",
	                          .busnum = 1,
	                          .devnum = 3,
	                          .speed = 3,
	                          .device_desc = dev_desc,
	                          .config_value = 1,
	                          .num_interfaces = 1,
	                          .iface_class = {{6, 1, 1}}};
	struct usbip_device dev = {.control = on_control,
	                           .bulk_in = on_bulk_in,
	                           .bulk_out = on_bulk_out,
	                           .detached = on_detached};
	struct ptpusb *u;
	int e;

	u = calloc(1, sizeof(*u));
	if (!u)
		return ogm_errmsg_set(err, len, OGM_ERR_NOMEM,
		                      "ptp camera: out of memory");
	u->cam = cam;
	u->verbose = verbose;
	dev.ctx = u;
	e = usbip_new((uint16_t)port, &ex, &dev, &u->ip, err, len);
	if (e) {
		free(u);
		return e;
	}
	*w = (struct ptpcam_wire){.ctx = u,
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
