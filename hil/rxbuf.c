/* rxbuf.c - bytes of a stream socket gathered up to one message's length
 * (rxbuf.h): the framing is the caller's (a length in each wire's header),
 * the growing and the non-blocking read are this */
#include "rxbuf.h"

#include <errno.h>
#include <stdlib.h>
#include <unistd.h>

int rxbuf_fill(struct rxbuf *b, int fd, size_t need)
{
	if (need > b->cap) {
		uint8_t *d = realloc(b->data, need);
		if (!d)
			return -1;
		b->data = d;
		b->cap = need;
	}
	if (need <= b->len)
		return 1;
	for (;;) {
		ssize_t k = read(fd, b->data + b->len, need - b->len);
		if (k > 0) {
			b->len += (size_t)k;
			return 1;
		}
		if (k < 0 && errno == EINTR)
			continue;
		return k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) ? 0
		                                                          : -1;
	}
}
