/* transport_sock.c - controller link over ogm-sim's link socket
 *
 * The socket carries exactly the bytes a USB or serial link carries. The
 * simulator closing it is a link drop (fault injection uses that), which
 * the caller survives by transport_reopen().
 */
#include "link/internal.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "ogm_err.h"

static int sock_open(struct transport *t)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	int fd;

	if (strlen(t->path) >= sizeof sa.sun_path)
		return transport_fail(t, OGM_ERR_INVAL,
		                      "socket path too long (%zu bytes)",
		                      strlen(t->path));
	strcpy(sa.sun_path, t->path);
	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0)
		return transport_fail(t, OGM_ERR_IO, "socket: %s",
		                      strerror(errno));
	if (connect(fd, (struct sockaddr *)&sa, sizeof sa) != 0) {
		int e = errno;
		close(fd);
		return transport_fail(t,
		                      e == ENOENT || e == ECONNREFUSED
		                              ? OGM_ERR_NODEV
		                              : OGM_ERR_IO,
		                      "%s: %s", t->path, strerror(e));
	}
	fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
	t->fd = fd;
	snprintf(t->describe, sizeof t->describe, "sim %s", t->path);
	return OGM_OK;
}

static ssize_t sock_write(struct transport *t, const uint8_t *buf, size_t len)
{
	/* send() with MSG_NOSIGNAL: a closed peer is EPIPE, not SIGPIPE. */
	size_t done = 0;

	while (done < len) {
		ssize_t n = send(t->fd, buf + done, len - done, MSG_NOSIGNAL);
		if (n > 0) {
			done += (size_t)n;
			continue;
		}
		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0 && errno == EAGAIN) {
			struct pollfd p = {.fd = t->fd, .events = POLLOUT};
			if (poll(&p, 1, 20) == 0)
				return OGM_ERR_TIMEOUT; /* frame lost: resent */
			continue;
		}
		if (n < 0 && (errno == EPIPE || errno == ECONNRESET))
			return OGM_ERR_DISCONNECTED;
		return OGM_ERR_IO;
	}
	return (ssize_t)done;
}

const struct transport_ops transport_sock_ops = {
        .kind = "sim",
        .list = NULL, /* a path the user gives, not discoverable */
        .open = sock_open,
        .close = transport_fd_close,
        .read = transport_fd_read,
        .write = sock_write,
        .pollfds = transport_fd_pollfds,
};
