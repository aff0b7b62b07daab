/* serve.h - `ogm-sim serve`: the simulated rig behind two Unix sockets
 *
 * The link socket carries the controller's raw wire bytes; the endpoint
 * socket carries sim_endpoint.h messages (docs/hil.md). One client per
 * socket at a time; a new client is accepted after the old one left.
 * Single-threaded: one poll() loop.
 */
#ifndef HIL_SERVE_H
#define HIL_SERVE_H

#include "ptpcam.h" // struct ptpcam_opts
#include "simrig.h" // struct simrig_opts
#include "uvcdev.h" // struct uvcdev_opts

struct serve_opts {
	const char *link_path;   /* --link */
	const char *socket_path; /* --socket */
	int pty;                 /* --pty: also offer the link on a pty */
	const char *usb_udc;     /* --usb-gadget UDC: also as a USB device */
	const char *faults;      /* --faults FILE, or NULL */
	const char *gige;        /* --gige ADDR: also a GigE Vision camera */
	int verbose;             /* -v count */
	struct simrig_opts rig;  /* realtime, seed, sample, vcd, sizes */
	int ptpip;               /* --ptpip: also a PTP/IP camera */
	struct ptpcam_opts ptp;  /* its port, size and faults */
	int usbip;               /* --usbip: also a UVC camera over USB/IP */
	struct uvcdev_opts uvc;  /* its port, latency, fault, truth file */
};

/* Run until SIGINT/SIGTERM. Returns the process exit status (0, or 1 with
 * a message on stderr). */
int serve_run(const struct serve_opts *o);

#endif /* HIL_SERVE_H */
