/* usbip.h - a USB/IP device server (the wire of a simulated USB device)
 *
 * Speaks the USB/IP protocol of the Linux kernel's usbip-host/vhci_hcd
 * (Documentation/usb/usbip_protocol.rst) on a TCP port: OP_REQ_DEVLIST and
 * OP_REQ_IMPORT for one exported device, then CMD_SUBMIT / CMD_UNLINK for
 * its URBs. Attached through vhci_hcd (`usbip attach`, or the sysfs
 * `attach` file with the imported socket), the device is a real USB device
 * to the kernel's class drivers. One client at a time; single-threaded,
 * driven from the caller's poll loop.
 *
 * The device behind it is a table of callbacks (struct usbip_device):
 * control transfers on endpoint 0 and OUT transfers are answered at once;
 * IN requests (bulk or interrupt: the wire does not tell them apart) wait
 * in a queue until the device has data for their endpoint (its next_ms
 * says when to look again), in order per endpoint, so an interrupt
 * endpoint waiting for an event does not hold up a bulk one. A request
 * the kernel unlinked is never answered.
 */
#ifndef HIL_USBIP_H
#define HIL_USBIP_H

#include <poll.h>
#include <stddef.h>
#include <stdint.h>

#define USBIP_STALL (-1)     /* control/bulk: answer with a stall (EPIPE) */
#define USBIP_NOT_READY (-2) /* bulk IN: no data yet, keep the request */

struct usbip_device {
	void *ctx;
	/* Endpoint 0: setup packet, OUT data; the IN reply goes to in (at
	 * most in_max bytes). Returns the reply length or USBIP_STALL. */
	int (*control)(void *ctx, const uint8_t setup[8], const uint8_t *out,
	               size_t out_len, uint8_t *in, size_t in_max);
	/* IN on endpoint address ep (0x81...): up to max bytes into buf.
	 * Returns the length (0: a zero-length packet), USBIP_NOT_READY or
	 * USBIP_STALL. */
	int (*bulk_in)(void *ctx, unsigned ep, uint8_t *buf, size_t max);
	/* OUT on endpoint ep (1...): the transfer's bytes. Returns 0 or
	 * USBIP_STALL. NULL: the device has no OUT endpoint but 0. */
	int (*bulk_out)(void *ctx, unsigned ep, const uint8_t *data,
	                size_t len);
	/* Milliseconds until bulk_in may have data (-1: only after a
	 * control request changes something). */
	int (*next_ms)(void *ctx);
	/* The client left (detach, unplug): reset to the unconfigured
	 * state. */
	void (*detached)(void *ctx);
};

/* What OP_REP_DEVLIST / OP_REP_IMPORT say about the device. */
struct usbip_export {
	const char *busid; /* "1-1" */
	uint32_t busnum, devnum;
	uint32_t speed;             /* enum usb_device_speed: 3 = high */
	const uint8_t *device_desc; /* the 18-byte device descriptor */
	uint8_t config_value, num_interfaces;
	uint8_t iface_class[4][3]; /* class, subclass, protocol */
};

/* The standard requests every device answers alike (GET_DESCRIPTOR of
 * the device, configuration, device qualifier and strings, GET_STATUS,
 * GET_CONFIGURATION/INTERFACE; SET_CONFIGURATION/INTERFACE/FEATURE and
 * CLEAR_FEATURE acknowledged). strings[0] is unused (index 0 is the
 * language list, English (US)). */
struct usbip_descriptors {
	const uint8_t *device; /* 18 bytes */
	const uint8_t *config; /* the whole configuration */
	size_t config_len;
	const uint8_t *qualifier; /* 10 bytes */
	const char *const *strings;
	unsigned nstrings;
};

/* A standard request (setup[0] type bits 0) from those descriptors:
 * the reply length or USBIP_STALL. */
int usbip_standard_request(const struct usbip_descriptors *d,
                           const uint8_t setup[8], uint8_t *in, size_t max);

struct usbip;

/* Listen on 127.0.0.1:port. OGM_OK, or an error with the reason in err. */
int usbip_new(uint16_t port, const struct usbip_export *ex,
              const struct usbip_device *dev, struct usbip **out, char *err,
              size_t errlen);
void usbip_free(struct usbip *u);
/* The descriptors to poll (at most max); returns how many. */
int usbip_pollfds(struct usbip *u, struct pollfd *fds, int max);
/* Handle what poll() reported on those, and serve queued bulk requests
 * the device now has data for (call it after every poll). */
void usbip_handle(struct usbip *u, const struct pollfd *fds, int n);
/* Poll timeout this server needs (-1: none). */
int usbip_timeout_ms(const struct usbip *u);
/* Close the client's connection (a pulled cable: vhci_hcd sees the
 * device disconnect); the next client may attach again. */
void usbip_disconnect(struct usbip *u);
/* 1 while a client has imported the device. */
int usbip_attached(const struct usbip *u);

#endif /* HIL_USBIP_H */
