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
 * control transfers on endpoint 0 are answered at once; bulk IN requests
 * wait in a queue until the device has data (its next_ms says when to
 * look again). A request the kernel unlinked is never answered.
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
	/* Bulk IN on endpoint address ep (0x81...): up to max bytes into
	 * buf. Returns the length, USBIP_NOT_READY or USBIP_STALL. */
	int (*bulk_in)(void *ctx, unsigned ep, uint8_t *buf, size_t max);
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
/* 1 while a client has imported the device. */
int usbip_attached(const struct usbip *u);

#endif /* HIL_USBIP_H */
