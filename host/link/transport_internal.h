/* transport_internal.h - what transport.c shares with transport_*.c
 *
 * Not for other modules: they use the opaque handle of transport.h.
 */
#ifndef OGM_TRANSPORT_INTERNAL_H
#define OGM_TRANSPORT_INTERNAL_H

#include "link/transport.h"

/* What a transport implementation provides (transport_*.c). */
struct transport_ops {
	const char *kind; /* "usb", "serial", "sim" */
	int (*open)(struct transport *t);
	void (*close)(struct transport *t);
	ssize_t (*read)(struct transport *t, uint8_t *buf, size_t cap);
	ssize_t (*write)(struct transport *t, const uint8_t *buf, size_t len);
	int (*pollfds)(struct transport *t, struct pollfd *fds, int max);
	int (*pending)(struct transport *t); /* optional, see transport.h */
};

/* Internals shared by transport.c and transport_*.c (not for other
 * modules): per-kind state lives behind priv. */
struct transport {
	const struct transport_ops *ops;
	char spec[256];     /* as given, for messages */
	char path[256];     /* serial/sim: the path */
	uint16_t vid, pid;  /* usb */
	char serial[64];    /* usb: wanted serial, "" any */
	int fd;             /* serial/sim: the open descriptor, -1 closed */
	int open;           /* 1 while open */
	char describe[300]; /* transport_describe() */
	void *priv;         /* usb: libusb state */
};

extern const struct transport_ops transport_serial_ops;
extern const struct transport_ops transport_sock_ops;
extern const struct transport_ops transport_usb_ops;

/* Plain file descriptor I/O, shared by the serial and socket transports
 * (transport_serial.c). */
ssize_t transport_fd_read(struct transport *t, uint8_t *buf, size_t cap);
ssize_t transport_fd_write(struct transport *t, const uint8_t *buf, size_t len);
int transport_fd_pollfds(struct transport *t, struct pollfd *fds, int max);

#endif /* OGM_TRANSPORT_INTERNAL_H */
