/* transport.h - byte streams to the rig controller
 *
 * One opaque handle for the three ways the controller's frames reach the
 * host: USB bulk endpoints (libusb, protocol/ogm_usb.h), a serial tty
 * (CDC-ACM) and ogm-sim's controller link socket. The link layer above
 * (protocol/ogm_link.h) does framing and retransmission, so a transport is
 * just bytes in and out, never blocking: the caller waits through
 * clock_wait() on the file descriptors transport_pollfds() gives.
 *
 * Specs (transport_open):
 *   usb                    first device with the default VID:PID
 *   usb:VVVV:PPPP[:SERIAL] hex VID:PID, optionally one serial number
 *   serial:/dev/ttyACM0    a tty; a bare path starting with /dev/ works too
 *   sim:/tmp/link.sock     ogm-sim's controller link socket (Unix stream)
 *
 * Failures return a negative enum ogm_err; the reason is text in the
 * handle (transport_errmsg), or in the caller's msg for transport_open.
 */
#ifndef OGM_TRANSPORT_H
#define OGM_TRANSPORT_H

#include <poll.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

struct transport;

/* Parse spec and open the device. Returns OGM_OK and *out, or
 * OGM_ERR_INVAL (bad spec), OGM_ERR_NODEV (nothing there), OGM_ERR_IO,
 * with the reason in msg (len bytes; may be NULL/0). The handle is the
 * caller's: transport_free(). */
int transport_open(const char *spec, struct transport **out, char *msg,
                   size_t len);
void transport_free(struct transport *t);
/* Close and open the same device again (after a disconnect). OGM_OK, or
 * the error of the open (reason: transport_errmsg); the handle stays
 * valid and can be retried. */
int transport_reopen(struct transport *t);
/* Bytes available now (0 = none, never blocks), or OGM_ERR_DISCONNECTED,
 * OGM_ERR_IO. */
ssize_t transport_read(struct transport *t, uint8_t *buf, size_t cap);
/* Write all of buf or fail: OGM_ERR_DISCONNECTED, OGM_ERR_IO,
 * OGM_ERR_TIMEOUT (device not draining). */
ssize_t transport_write(struct transport *t, const uint8_t *buf, size_t len);
/* Fill fds (events = POLLIN) to wait for readable data; returns how many
 * (<= max), 0 when closed. */
int transport_pollfds(struct transport *t, struct pollfd *fds, int max);
/* 1 when bytes (or a disconnect) are already buffered inside the
 * transport, so the caller must read before waiting on the fds again. */
int transport_pending(struct transport *t);
/* "usb 1209:4f47 bus 1 dev 5", "serial /dev/ttyACM0"...; static in t. */
const char *transport_describe(const struct transport *t);
/* Why the last transport_reopen failed ("no controller at usb: ..."):
 * text in the handle, valid until its next call; never NULL. */
const char *transport_errmsg(const struct transport *t);

/* One controller found by transport_list(). */
struct transport_found {
	char spec[256];   /* what transport_open() takes */
	char detail[128]; /* product / serial text */
};
typedef void (*transport_found_fn)(void *ctx, const struct transport_found *f);
/* Enumerate USB devices with vid:pid, then serial ttys (/dev/ttyACM*).
 * Returns the number found, or a negative ogm_err if USB could not be
 * enumerated and nothing was found (ttys are still listed). */
int transport_list(uint16_t vid, uint16_t pid, transport_found_fn fn,
                   void *ctx);

#endif /* OGM_TRANSPORT_H */
