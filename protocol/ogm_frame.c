/* ogm_frame.c - CRCs, frame encoder and the resynchronising decoder */
#include "ogm_frame.h"

#include <string.h> /* memchr, memcpy, memmove */

#include "ogm_err.h"

/* A SYNC byte must never be mistaken for a LEN (see the header). */
_Static_assert(OGM_FRAME_MAX < OGM_FRAME_SYNC, "LEN must not reach SYNC");
_Static_assert(OGM_FRAME_MAX <= 255, "LEN is one byte");

/* CRC-16/CCITT-FALSE: poly 0x1021, init 0xffff, no reflection, no xorout.
 * A 16-entry table (32 bytes of flash) processes a nibble per step: small
 * enough for the MCU, fast enough for the lossy-link test. */
static const uint16_t crc16_nibble[16] = {
        0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50a5, 0x60c6, 0x70e7,
        0x8108, 0x9129, 0xa14a, 0xb16b, 0xc18c, 0xd1ad, 0xe1ce, 0xf1ef,
};

uint16_t ogm_crc16(const uint8_t *buf, size_t len)
{
	uint16_t crc = 0xffff;

	for (size_t i = 0; i < len; i++) {
		crc = (uint16_t)((crc << 4) ^
		                 crc16_nibble[(crc >> 12) ^ (buf[i] >> 4)]);
		crc = (uint16_t)((crc << 4) ^
		                 crc16_nibble[(crc >> 12) ^ (buf[i] & 0x0f)]);
	}
	return crc;
}

/* CRC-32 as zlib: reflected poly 0xedb88320, init and xorout 0xffffffff.
 * Only used for the dictionary hash (once per connect), so bitwise. */
uint32_t ogm_crc32(const uint8_t *buf, size_t len)
{
	uint32_t crc = 0xffffffffu;

	for (size_t i = 0; i < len; i++) {
		crc ^= buf[i];
		for (int b = 0; b < 8; b++)
			crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
	}
	return crc ^ 0xffffffffu;
}

int ogm_frame_encode(uint8_t *out, size_t cap, uint8_t seq, uint8_t ack,
                     uint8_t type, const uint8_t *payload, size_t len)
{
	uint8_t base = type & OGM_FRAME_TYPE_MASK;

	if (base > OGM_FRAME_NAK)
		return OGM_ERR_INVAL;
	if (len > OGM_FRAME_PAYLOAD_MAX || (base != OGM_FRAME_DATA && len))
		return OGM_ERR_RANGE;
	if (cap < len + OGM_FRAME_MIN)
		return OGM_ERR_OVERFLOW;

	size_t flen = len + OGM_FRAME_MIN;
	out[0] = (uint8_t)flen;
	out[1] = seq;
	out[2] = ack;
	out[3] = type;
	if (len)
		memcpy(out + OGM_FRAME_HEADER, payload, len);
	uint16_t crc = ogm_crc16(out, flen - OGM_FRAME_TRAILER);
	out[flen - 3] = (uint8_t)(crc >> 8);
	out[flen - 2] = (uint8_t)crc;
	out[flen - 1] = OGM_FRAME_SYNC;
	return (int)flen;
}

void ogm_frame_decoder_init(struct ogm_frame_decoder *d)
{
	memset(d, 0, sizeof(*d));
}

/* Remove the first n buffered bytes. */
static void shift(struct ogm_frame_decoder *d, size_t n)
{
	memmove(d->buf, d->buf + n, d->have - n);
	d->have = (uint8_t)(d->have - n);
}

/* The frame starting at buf[0] is bad: restart after the first SYNC among
 * the buffered bytes after buf[0], or hunt for one in the input. */
static void resync(struct ogm_frame_decoder *d)
{
	const uint8_t *s = d->have > 1 ? memchr(d->buf + 1, OGM_FRAME_SYNC,
	                                        (size_t)d->have - 1)
	                               : NULL;

	if (s) {
		size_t n = (size_t)(s - d->buf) + 1;
		d->stats.discarded += (uint32_t)n;
		shift(d, n);
	} else {
		d->stats.discarded += d->have;
		d->have = 0;
		d->hunting = 1;
	}
}

/* Examine the buffered bytes: 1 when buf starts with a complete good frame
 * (stored in *out), 0 when more input is needed. Errors are resolved here. */
static int scan(struct ogm_frame_decoder *d, struct ogm_frame *out)
{
	while (d->have) {
		uint8_t len = d->buf[0];

		if (len == OGM_FRAME_SYNC) {
			/* idle fill, or the end of a frame we resynced into */
			d->stats.discarded++;
			shift(d, 1);
			continue;
		}
		if (len < OGM_FRAME_MIN || len > OGM_FRAME_MAX) {
			d->stats.len_errors++;
			resync(d);
			continue;
		}
		/* the flag bits are free; the type bits must be a type */
		uint8_t type = d->have > 3 ? d->buf[3] & OGM_FRAME_TYPE_MASK
		                           : OGM_FRAME_DATA;
		if (d->have > 3 &&
		    (type > OGM_FRAME_NAK ||
		     (type != OGM_FRAME_DATA && len != OGM_FRAME_MIN))) {
			d->stats.len_errors++;
			resync(d);
			continue;
		}
		if (d->have < len)
			return 0;
		uint16_t crc =
		        (uint16_t)((d->buf[len - 3] << 8) | d->buf[len - 2]);
		if (ogm_crc16(d->buf, (size_t)len - OGM_FRAME_TRAILER) != crc) {
			d->stats.crc_errors++;
			resync(d);
			continue;
		}
		if (d->buf[len - 1] != OGM_FRAME_SYNC) {
			d->stats.sync_errors++;
			d->stats.discarded += len;
			shift(d, len);
			continue;
		}
		d->stats.frames++;
		out->seq = d->buf[1];
		out->ack = d->buf[2];
		out->type = d->buf[3] & OGM_FRAME_TYPE_MASK;
		out->flags = d->buf[3] & OGM_FRAME_FLAGS;
		out->len = (uint8_t)(len - OGM_FRAME_MIN);
		out->payload = d->buf + OGM_FRAME_HEADER;
		d->drop = len;
		return 1;
	}
	return 0;
}

size_t ogm_frame_decode(struct ogm_frame_decoder *d, const uint8_t *in,
                        size_t n, struct ogm_frame *out, int *got)
{
	size_t i = 0;

	*got = 0;
	if (d->drop) {
		shift(d, d->drop);
		d->drop = 0;
	}
	/* a resync may have left a whole frame in the buffer */
	if (scan(d, out)) {
		*got = 1;
		return 0;
	}
	while (i < n) {
		uint8_t c = in[i++];

		if (d->hunting) {
			d->stats.discarded++;
			if (c == OGM_FRAME_SYNC)
				d->hunting = 0;
			continue;
		}
		/* scan() returned 0, so have < LEN <= OGM_FRAME_MAX */
		d->buf[d->have++] = c;
		if (scan(d, out)) {
			*got = 1;
			break;
		}
	}
	return i;
}
