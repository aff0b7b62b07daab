/* transport_serial.c - controller link over a serial tty (CDC-ACM)
 *
 * Raw termios, non-blocking. The baud rate is irrelevant for CDC-ACM but
 * set anyway for a USB-serial bridge. An unplugged CDC-ACM device reads
 * as EOF or EIO, which we report as a disconnect so the caller reopens.
 * Reading and writing are transport_fd.c's; listing offers every
 * /dev/ttyACM* as a candidate.
 */
#include "link/internal.h"

#include <errno.h>
#include <fcntl.h>
#include <glob.h>
#include <stdio.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include "ogm_err.h"

static int serial_open(struct transport *t)
{
	struct termios tio;
	int fd = open(t->path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);

	if (fd < 0) {
		int e = errno;
		return transport_fail(t,
		                      e == ENOENT || e == ENODEV || e == ENXIO
		                              ? OGM_ERR_NODEV
		                              : OGM_ERR_IO,
		                      "%s: %s", t->path, strerror(e));
	}
	if (tcgetattr(fd, &tio) == 0) {
		cfmakeraw(&tio);
		cfsetispeed(&tio, B115200);
		cfsetospeed(&tio, B115200);
		tio.c_cflag |= CLOCAL | CREAD;
		/* VMIN 1: with O_NONBLOCK an empty read is EAGAIN, so a
		 * read of 0 bytes really is a hangup (VMIN 0 would return
		 * 0 whenever there is no data). */
		tio.c_cc[VMIN] = 1;
		tio.c_cc[VTIME] = 0;
		if (tcsetattr(fd, TCSANOW, &tio) != 0) {
			int e = errno;
			close(fd);
			return transport_fail(t, OGM_ERR_IO,
			                      "%s: setting raw mode: %s",
			                      t->path, strerror(e));
		}
		tcflush(fd, TCIOFLUSH);
	}
	/* Not a tty (a FIFO or a pty pair in tests) is accepted as is. */
	t->fd = fd;
	snprintf(t->describe, sizeof t->describe, "serial %s", t->path);
	return OGM_OK;
}

/* CDC-ACM ttys: a controller flashed with a serial firmware, or a
 * USB-serial bridge. We cannot tell which are ours without opening them,
 * so they are listed as candidates, whatever vid:pid. */
static int serial_list(uint16_t vid, uint16_t pid, transport_found_fn fn,
                       void *ctx)
{
	glob_t g;
	int n = 0;

	(void)vid;
	(void)pid;
	if (glob("/dev/ttyACM*", 0, NULL, &g) != 0)
		return 0;
	for (size_t i = 0; i < g.gl_pathc; i++) {
		struct transport_found f;
		snprintf(f.spec, sizeof f.spec, "serial:%s", g.gl_pathv[i]);
		snprintf(f.detail, sizeof f.detail, "CDC-ACM tty");
		fn(ctx, &f);
		n++;
	}
	globfree(&g);
	return n;
}

const struct transport_ops transport_serial_ops = {
        .kind = "serial",
        .list = serial_list,
        .open = serial_open,
        .close = transport_fd_close,
        .read = transport_fd_read,
        .write = transport_fd_write,
        .pollfds = transport_fd_pollfds,
};
