/* transport_serial.c - controller link over a serial tty (CDC-ACM)
 *
 * Raw termios, non-blocking. The baud rate is irrelevant for CDC-ACM but
 * set anyway for a USB-serial bridge. An unplugged CDC-ACM device reads
 * as EOF or EIO, which we report as a disconnect so the caller reopens.
 */
#include "link/transport_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include "ogm_err.h"

static int serial_open(struct transport *t)
{
	struct termios tio;
	int fd = open(t->path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);

	if (fd < 0)
		return errno == ENOENT || errno == ENODEV || errno == ENXIO
		               ? OGM_ERR_NODEV
		               : OGM_ERR_IO;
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
			close(fd);
			return OGM_ERR_IO;
		}
		tcflush(fd, TCIOFLUSH);
	}
	/* Not a tty (a FIFO or a pty pair in tests) is accepted as is. */
	t->fd = fd;
	snprintf(t->describe, sizeof t->describe, "serial %s", t->path);
	return OGM_OK;
}

static void serial_close(struct transport *t)
{
	if (t->fd >= 0)
		close(t->fd);
	t->fd = -1;
}

ssize_t transport_fd_read(struct transport *t, uint8_t *buf, size_t cap)
{
	ssize_t n = read(t->fd, buf, cap);

	if (n > 0)
		return n;
	if (n == 0)
		return OGM_ERR_DISCONNECTED;
	if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
		return 0;
	if (errno == EIO || errno == ENODEV || errno == ECONNRESET ||
	    errno == ENXIO)
		return OGM_ERR_DISCONNECTED;
	return OGM_ERR_IO;
}

ssize_t transport_fd_write(struct transport *t, const uint8_t *buf, size_t len)
{
	size_t done = 0;

	while (done < len) {
		ssize_t n = write(t->fd, buf + done, len - done);
		if (n > 0) {
			done += (size_t)n;
			continue;
		}
		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
			/* The peer is not draining: wait a little (wall
			 * time; this is kernel buffering, not rig time),
			 * then give the frame up: the link layer resends. */
			struct pollfd p = {.fd = t->fd, .events = POLLOUT};
			if (poll(&p, 1, 20) == 0)
				return OGM_ERR_TIMEOUT;
			continue;
		}
		if (n < 0 &&
		    (errno == EPIPE || errno == EIO || errno == ENODEV ||
		     errno == ECONNRESET || errno == ENXIO))
			return OGM_ERR_DISCONNECTED;
		return OGM_ERR_IO;
	}
	return (ssize_t)done;
}

int transport_fd_pollfds(struct transport *t, struct pollfd *fds, int max)
{
	if (max < 1 || t->fd < 0)
		return 0;
	fds[0].fd = t->fd;
	fds[0].events = POLLIN;
	fds[0].revents = 0;
	return 1;
}

const struct transport_ops transport_serial_ops = {
        .kind = "serial",
        .open = serial_open,
        .close = serial_close,
        .read = transport_fd_read,
        .write = transport_fd_write,
        .pollfds = transport_fd_pollfds,
};
