/* internal.h - what transport.c shares with the transports of link/
 *
 * Library-internal to link/ (never included from outside it): the
 * operations table each transport file defines (transport_usb.c,
 * transport_serial.c, transport_sock.c), the handle's common part, and
 * the plain descriptor I/O the serial and socket transports share
 * (transport_fd.c). Other modules use the opaque handle of transport.h.
 */
#ifndef OGM_LINK_INTERNAL_H
#define OGM_LINK_INTERNAL_H

#include "common/errmsg.h" // ogm_errmsg_set (transport_fail)
#include "link/transport.h"

/* What a transport implementation provides (transport_*.c). */
struct transport_ops {
	const char *kind; /* "usb", "serial", "sim" */
	/* Report the devices of this kind that may be a controller with
	 * vid:pid (see transport_list); returns how many, or a negative
	 * ogm_err when they could not be enumerated. NULL: not
	 * discoverable (the sim socket). */
	int (*list)(uint16_t vid, uint16_t pid, transport_found_fn fn,
	            void *ctx);
	int (*open)(struct transport *t);
	void (*close)(struct transport *t);
	ssize_t (*read)(struct transport *t, uint8_t *buf, size_t cap);
	ssize_t (*write)(struct transport *t, const uint8_t *buf, size_t len);
	int (*pollfds)(struct transport *t, struct pollfd *fds, int max);
	int (*pending)(struct transport *t); /* optional, see transport.h */
};

/* The handle: per-kind state lives behind priv. */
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
	char errmsg[256];   /* reason of the last failure:
	                       transport_errmsg() */
};

/* The reason of a failure into t->errmsg, where it is detected; returns
 * err. */
#define transport_fail(t, err, ...)                                            \
	ogm_errmsg_set((t)->errmsg, sizeof((t)->errmsg), (err), __VA_ARGS__)

extern const struct transport_ops transport_usb_ops;    /* transport_usb.c */
extern const struct transport_ops transport_serial_ops; /* ..._serial.c */
extern const struct transport_ops transport_sock_ops;   /* ..._sock.c */

/* Plain file descriptor I/O on t->fd, shared by the serial and socket
 * transports (transport_fd.c); the semantics of the ops above. */
void transport_fd_close(struct transport *t);
ssize_t transport_fd_read(struct transport *t, uint8_t *buf, size_t cap);
ssize_t transport_fd_write(struct transport *t, const uint8_t *buf, size_t len);
int transport_fd_pollfds(struct transport *t, struct pollfd *fds, int max);

#endif /* OGM_LINK_INTERNAL_H */
