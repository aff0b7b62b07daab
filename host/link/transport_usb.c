/* transport_usb.c - controller link over the vendor bulk interface (libusb)
 *
 * One IN transfer is always submitted so the controller's events are read
 * as they come; its completions fill a receive buffer that transport_read
 * drains. libusb's own file descriptors go to clock_wait() through
 * transport_pollfds(), so waiting on USB needs no thread. OUT is a plain
 * synchronous bulk transfer: commands are short and the device drains them
 * at once. An unplug shows as LIBUSB_TRANSFER_NO_DEVICE or
 * LIBUSB_ERROR_NO_DEVICE and is reported as OGM_ERR_DISCONNECTED; reopening
 * finds the device again by VID:PID (and serial if one was asked for).
 */
#include "link/internal.h"

#include <libusb.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/log.h"
#include "ogm_err.h"
#include "ogm_usb.h" // endpoints, interface

#define USB_IN_LEN (8 * OGM_USB_PACKET) /* a multiple of the packet size */
#define USB_RX_CAP 65536

struct usb_state {
	libusb_context *ctx;
	libusb_device_handle *h;
	uint8_t ep_in, ep_out; /* bulk pair, from the interface descriptor */
	struct libusb_transfer *in;
	int in_active; /* the IN transfer is submitted */
	int gone;      /* device disappeared */
	uint8_t inbuf[USB_IN_LEN];
	uint8_t rx[USB_RX_CAP]; /* received, not yet read */
	size_t rx_len;
	unsigned long rx_dropped; /* bytes lost to a full rx (never expected) */
};

static void LIBUSB_CALL in_done(struct libusb_transfer *tr)
{
	struct usb_state *s = tr->user_data;

	s->in_active = 0;
	switch (tr->status) {
	case LIBUSB_TRANSFER_COMPLETED:
	case LIBUSB_TRANSFER_TIMED_OUT: {
		size_t n = (size_t)tr->actual_length;
		if (n > USB_RX_CAP - s->rx_len) {
			s->rx_dropped += n - (USB_RX_CAP - s->rx_len);
			n = USB_RX_CAP - s->rx_len;
		}
		memcpy(s->rx + s->rx_len, tr->buffer, n);
		s->rx_len += n;
		if (libusb_submit_transfer(tr) == 0)
			s->in_active = 1;
		else
			s->gone = 1;
		break;
	}
	case LIBUSB_TRANSFER_CANCELLED:
		break;
	case LIBUSB_TRANSFER_STALL:
		/* Clear the halt and carry on; the link layer resends. */
		libusb_clear_halt(tr->dev_handle, tr->endpoint);
		if (libusb_submit_transfer(tr) == 0)
			s->in_active = 1;
		else
			s->gone = 1;
		break;
	default: /* NO_DEVICE, ERROR, OVERFLOW */
		s->gone = 1;
		break;
	}
}

/* Serial number string of an open device into buf ("" if none). */
static void get_serial(libusb_device_handle *h,
                       const struct libusb_device_descriptor *d, char *buf,
                       int cap)
{
	buf[0] = 0;
	if (d->iSerialNumber &&
	    libusb_get_string_descriptor_ascii(h, d->iSerialNumber,
	                                       (unsigned char *)buf, cap) < 0)
		buf[0] = 0;
}

static void usb_close(struct transport *t)
{
	struct usb_state *s = t->priv;

	if (!s)
		return;
	if (s->in && s->in_active) {
		struct timeval tv = {0, 100000};
		libusb_cancel_transfer(s->in);
		for (int i = 0; i < 20 && s->in_active; i++)
			libusb_handle_events_timeout_completed(s->ctx, &tv,
			                                       NULL);
	}
	if (s->in && !s->in_active)
		libusb_free_transfer(s->in);
	/* else: libusb still owns it; leaking one transfer beats a crash */
	if (s->h) {
		libusb_release_interface(s->h, OGM_USB_INTERFACE);
		libusb_close(s->h);
	}
	if (s->ctx)
		libusb_exit(s->ctx);
	free(s);
	t->priv = NULL;
}

/* The bulk IN/OUT pair of the vendor interface. The addresses come from
 * the descriptor, not from ogm_usb.h: a UDC may assign others (Linux's
 * FunctionFS gadget on dummy_hcd gives OUT 0x02). */
static int find_bulk_pair(libusb_device_handle *h, uint8_t *in, uint8_t *out)
{
	struct libusb_config_descriptor *cfg;
	const struct libusb_interface_descriptor *alt;

	*in = *out = 0;
	if (libusb_get_active_config_descriptor(libusb_get_device(h), &cfg))
		return OGM_ERR_IO;
	if (cfg->bNumInterfaces > OGM_USB_INTERFACE) {
		alt = &cfg->interface[OGM_USB_INTERFACE].altsetting[0];
		for (int i = 0; i < alt->bNumEndpoints; i++) {
			const struct libusb_endpoint_descriptor *e =
			        &alt->endpoint[i];
			if ((e->bmAttributes & 3) != LIBUSB_TRANSFER_TYPE_BULK)
				continue;
			if (e->bEndpointAddress & LIBUSB_ENDPOINT_IN)
				*in = e->bEndpointAddress;
			else
				*out = e->bEndpointAddress;
		}
	}
	libusb_free_config_descriptor(cfg);
	return *in && *out ? OGM_OK : OGM_ERR_NOT_FOUND;
}

static int usb_open(struct transport *t)
{
	struct usb_state *s = calloc(1, sizeof *s);
	libusb_device **list = NULL;
	ssize_t n;
	int err = OGM_ERR_NODEV, r;

	if (!s)
		return OGM_ERR_NOMEM;
	t->priv = s;
	r = libusb_init(&s->ctx);
	if (r != 0) {
		usb_close(t);
		return transport_fail(t, OGM_ERR_IO, "libusb_init: %s",
		                      libusb_strerror(r));
	}
	n = libusb_get_device_list(s->ctx, &list);
	for (ssize_t i = 0; i < n && !s->h; i++) {
		struct libusb_device_descriptor d;
		libusb_device_handle *h;
		char serial[64];
		if (libusb_get_device_descriptor(list[i], &d) != 0 ||
		    d.idVendor != t->vid || d.idProduct != t->pid)
			continue;
		r = libusb_open(list[i], &h);
		if (r != 0) {
			/* The reason, should no other device open. */
			if (r == LIBUSB_ERROR_ACCESS)
				err = transport_fail(
				        t, OGM_ERR_IO,
				        "usb %04x:%04x bus %d dev %d: no "
				        "permission (udev rule missing?)",
				        t->vid, t->pid,
				        libusb_get_bus_number(list[i]),
				        libusb_get_device_address(list[i]));
			continue;
		}
		get_serial(h, &d, serial, sizeof serial);
		if (t->serial[0] && strcmp(serial, t->serial)) {
			libusb_close(h);
			continue;
		}
		s->h = h;
		snprintf(t->describe, sizeof t->describe,
		         "usb %04x:%04x bus %d dev %d%s%s", t->vid, t->pid,
		         libusb_get_bus_number(list[i]),
		         libusb_get_device_address(list[i]),
		         serial[0] ? " serial " : "", serial);
	}
	if (list)
		libusb_free_device_list(list, 1);
	if (!s->h) {
		usb_close(t);
		return err;
	}
	if (find_bulk_pair(s->h, &s->ep_in, &s->ep_out)) {
		usb_close(t);
		return transport_fail(t, OGM_ERR_NOT_SUPPORTED,
		                      "%s: no bulk IN/OUT pair on interface %d",
		                      t->describe, OGM_USB_INTERFACE);
	}
	libusb_set_auto_detach_kernel_driver(s->h, 1);
	r = libusb_claim_interface(s->h, OGM_USB_INTERFACE);
	if (r != 0) {
		usb_close(t);
		return transport_fail(
		        t, r == LIBUSB_ERROR_BUSY ? OGM_ERR_BUSY : OGM_ERR_IO,
		        "%s: cannot claim interface %d: %s", t->describe,
		        OGM_USB_INTERFACE, libusb_strerror(r));
	}
	s->in = libusb_alloc_transfer(0);
	if (!s->in) {
		usb_close(t);
		return OGM_ERR_NOMEM;
	}
	libusb_fill_bulk_transfer(s->in, s->h, s->ep_in, s->inbuf,
	                          sizeof s->inbuf, in_done, s, 0);
	r = libusb_submit_transfer(s->in);
	if (r != 0) {
		usb_close(t);
		return transport_fail(t, OGM_ERR_IO,
		                      "%s: cannot start reading: %s",
		                      t->describe, libusb_strerror(r));
	}
	s->in_active = 1;
	return OGM_OK;
}

static ssize_t usb_read(struct transport *t, uint8_t *buf, size_t cap)
{
	struct usb_state *s = t->priv;
	struct timeval tv0 = {0, 0};
	size_t n;

	libusb_handle_events_timeout_completed(s->ctx, &tv0, NULL);
	if (s->rx_dropped) {
		log_warn("%s: %lu received bytes dropped", t->describe,
		         s->rx_dropped);
		s->rx_dropped = 0;
	}
	n = s->rx_len < cap ? s->rx_len : cap;
	if (n) {
		memcpy(buf, s->rx, n);
		memmove(s->rx, s->rx + n, s->rx_len - n);
		s->rx_len -= n;
		return (ssize_t)n;
	}
	return s->gone ? OGM_ERR_DISCONNECTED : 0;
}

static ssize_t usb_write(struct transport *t, const uint8_t *buf, size_t len)
{
	struct usb_state *s = t->priv;
	int done = 0, r;

	if (s->gone)
		return OGM_ERR_DISCONNECTED;
	r = libusb_bulk_transfer(s->h, s->ep_out, (unsigned char *)buf,
	                         (int)len, &done, 1000);
	if (r == LIBUSB_ERROR_NO_DEVICE || r == LIBUSB_ERROR_IO) {
		s->gone = 1;
		return OGM_ERR_DISCONNECTED;
	}
	if (r == LIBUSB_ERROR_TIMEOUT)
		return OGM_ERR_TIMEOUT;
	if (r == LIBUSB_ERROR_PIPE) {
		libusb_clear_halt(s->h, s->ep_out);
		return OGM_ERR_IO;
	}
	return r == 0 ? done : OGM_ERR_IO;
}

static int usb_pollfds(struct transport *t, struct pollfd *fds, int max)
{
	struct usb_state *s = t->priv;
	const struct libusb_pollfd **p = libusb_get_pollfds(s->ctx);
	int n = 0;

	for (int i = 0; p && p[i] && n < max; i++, n++) {
		fds[n].fd = p[i]->fd;
		fds[n].events = p[i]->events;
		fds[n].revents = 0;
	}
	libusb_free_pollfds(p);
	return n;
}

static int usb_pending(struct transport *t)
{
	struct usb_state *s = t->priv;

	return s->rx_len > 0 || s->gone;
}

/* Devices with vid:pid, by serial number where they have one. */
static int usb_list(uint16_t vid, uint16_t pid, transport_found_fn fn,
                    void *ctx)
{
	libusb_context *c;
	libusb_device **list;
	ssize_t n;
	int found = 0;

	if (libusb_init(&c) != 0)
		return OGM_ERR_IO;
	n = libusb_get_device_list(c, &list);
	if (n < 0) {
		libusb_exit(c);
		return OGM_ERR_IO;
	}
	for (ssize_t i = 0; i < n; i++) {
		struct libusb_device_descriptor d;
		struct transport_found f;
		libusb_device_handle *h;
		char serial[64] = "", product[64] = "";
		if (libusb_get_device_descriptor(list[i], &d) != 0 ||
		    d.idVendor != vid || d.idProduct != pid)
			continue;
		if (libusb_open(list[i], &h) == 0) {
			get_serial(h, &d, serial, sizeof serial);
			if (d.iProduct)
				libusb_get_string_descriptor_ascii(
				        h, d.iProduct, (unsigned char *)product,
				        sizeof product);
			libusb_close(h);
		} else {
			snprintf(product, sizeof product, "(no access)");
		}
		if (serial[0])
			snprintf(f.spec, sizeof f.spec, "usb:%04x:%04x:%s", vid,
			         pid, serial);
		else
			snprintf(f.spec, sizeof f.spec, "usb:%04x:%04x", vid,
			         pid);
		snprintf(f.detail, sizeof f.detail, "%s, bus %d dev %d",
		         product, libusb_get_bus_number(list[i]),
		         libusb_get_device_address(list[i]));
		fn(ctx, &f);
		found++;
	}
	libusb_free_device_list(list, 1);
	libusb_exit(c);
	return found;
}

const struct transport_ops transport_usb_ops = {
        .kind = "usb",
        .list = usb_list,
        .open = usb_open,
        .close = usb_close,
        .read = usb_read,
        .write = usb_write,
        .pollfds = usb_pollfds,
        .pending = usb_pending,
};
