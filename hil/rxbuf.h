/* rxbuf.h - bytes of a stream socket gathered up to one message's length */
#ifndef OGM_HIL_RXBUF_H
#define OGM_HIL_RXBUF_H

#include <stddef.h>
#include <stdint.h>

/* Zero-initialise; free(data) when done. */
struct rxbuf {
	uint8_t *data;
	size_t len, cap;
};

/* Read from the non-blocking fd until b holds need bytes, b grown to fit
 * them: 1 when bytes came (call again: more may be there), 0 when none is
 * there now, -1 at the end of the stream, on an error or out of memory. */
int rxbuf_fill(struct rxbuf *b, int fd, size_t need);

#endif /* OGM_HIL_RXBUF_H */
