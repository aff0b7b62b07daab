/* transport_fd.c - plain descriptor I/O for the serial and socket
 * transports (internal.h)
 *
 * Non-blocking throughout: an empty read is 0 bytes, a peer that does not
 * drain is waited for briefly and then the frame is given up (the link
 * layer resends it). EOF and the errno values of an unplugged tty or a
 * closed socket are a disconnect, so the caller reopens.
 */
#include "link/internal.h"

#include <errno.h>
#include <poll.h>
#include <unistd.h>

#include "ogm_err.h"

void transport_fd_close(struct transport *t)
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
