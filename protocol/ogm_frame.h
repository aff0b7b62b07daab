/* ogm_frame.h - framing of the OGM wire protocol
 *
 * A frame on the byte stream:
 *
 *   offset  size  field
 *   0       1     LEN   total frame length, OGM_FRAME_MIN..OGM_FRAME_MAX
 *   1       1     SEQ   sender's sequence number of this frame
 *   2       1     ACK   next sequence number the sender expects from its peer
 *   3       1     TYPE  bits 0..5: OGM_FRAME_DATA, OGM_FRAME_ACK or
 *                         OGM_FRAME_NAK; bits 6, 7: OGM_FRAME_F_* flags
 *   4       n     payload (an encoded message, see ogm_msg.h); empty for ACK/NAK
 *   LEN-3   2     CRC   CRC-16/CCITT-FALSE over bytes 0..LEN-4, big-endian
 *   LEN-1   1     SYNC  0x7e
 *
 * No byte stuffing: the decoder checks LEN, TYPE, CRC and SYNC, and on any
 * error throws bytes away up to the next SYNC byte and starts again after it,
 * so one corrupted byte costs one frame, not the link (as Klipper does).
 * Resynchronisation rules, in the order they are checked:
 *  - a SYNC byte where a frame would start is skipped (idle fill; a sender
 *    may send one SYNC before its first frame to end a peer's partial
 *    frame). It can never be a LEN because OGM_FRAME_MAX < OGM_FRAME_SYNC.
 *  - bad LEN, bad TYPE (the type bits are not an enum ogm_frame_type, or
 *    an ACK/NAK has a payload; the flag bits are never wrong), or a CRC
 *    mismatch:
 *    the frame's start is wrong, so the decoder searches the bytes it has
 *    buffered after the LEN byte for a SYNC and restarts after the first one
 *    (re-examining the buffered bytes; a LEN corrupted to a larger value
 *    must not swallow the next frame), else discards input up to the next
 *    SYNC.
 *  - good CRC but the last byte is not SYNC: the CRC vouches for LEN, so the
 *    frame is dropped and decoding restarts right after it (a corrupted
 *    SYNC costs that frame only).
 * Every single-byte corruption is caught (CRC-16 detects all bursts of
 * 16 bits or fewer) and costs exactly the frame it hit.
 */
#ifndef OGM_FRAME_H
#define OGM_FRAME_H

#include <stddef.h>
#include <stdint.h>

#define OGM_FRAME_SYNC 0x7e
#define OGM_FRAME_HEADER 4
#define OGM_FRAME_TRAILER 3
#define OGM_FRAME_MIN (OGM_FRAME_HEADER + OGM_FRAME_TRAILER)
#define OGM_FRAME_MAX 96
#define OGM_FRAME_PAYLOAD_MAX (OGM_FRAME_MAX - OGM_FRAME_MIN)

enum ogm_frame_type {
	OGM_FRAME_DATA = 0, /* carries a message */
	OGM_FRAME_ACK = 1,  /* acknowledges everything before ACK */
	OGM_FRAME_NAK = 2,  /* out of order: resend from ACK */
};

/* Flag bits of the TYPE byte, meaning defined by the link (ogm_link.h):
 * from the controller, BOOT = "I booted and have not yet heard that you
 * know" and NOACK = "my ACK field means nothing: I have not adopted your
 * numbering yet"; from the host, BOOT = "I have seen your BOOT frames". */
#define OGM_FRAME_TYPE_MASK 0x3f
#define OGM_FRAME_F_NOACK 0x40
#define OGM_FRAME_F_BOOT 0x80
#define OGM_FRAME_FLAGS (OGM_FRAME_F_BOOT | OGM_FRAME_F_NOACK)

/* A decoded frame; payload points into the decoder's buffer and is valid
 * until the next call to ogm_frame_decode() on the same decoder. */
struct ogm_frame {
	uint8_t seq;
	uint8_t ack;
	uint8_t type; /* enum ogm_frame_type, without the flag bits */
	uint8_t len;  /* payload length */
	const uint8_t *payload;
	uint8_t flags; /* OGM_FRAME_F_* bits of the TYPE byte */
};

struct ogm_frame_stats {
	uint32_t frames;      /* good frames decoded */
	uint32_t crc_errors;  /* frames dropped for a bad CRC */
	uint32_t len_errors;  /* bad LEN or TYPE */
	uint32_t sync_errors; /* bad SYNC byte at the end of a frame */
	uint32_t discarded;   /* bytes thrown away while resynchronising */
};

/* Decoder state; caller-allocated (no heap), init before use. */
struct ogm_frame_decoder {
	uint8_t buf[OGM_FRAME_MAX];
	uint8_t have;    /* bytes in buf */
	uint8_t hunting; /* 1: discarding up to the next SYNC */
	uint8_t drop;    /* length of the frame returned last, removed from
	                    buf at the next call */
	struct ogm_frame_stats stats;
};

uint16_t ogm_crc16(const uint8_t *buf, size_t len); /* CRC-16/CCITT-FALSE */
uint32_t ogm_crc32(const uint8_t *buf, size_t len); /* CRC-32 (IEEE, as zlib) */

void ogm_frame_decoder_init(struct ogm_frame_decoder *d);
/* Consume bytes from in[0..n) until one frame is complete or the input is
 * used up. Returns the number of bytes consumed; *got is 1 when *out holds a
 * frame (then call again with the rest of the input). After a resync the
 * buffer may hold more than one frame, so keep calling while *got is 1,
 * even with n == 0:
 *     do { k = ogm_frame_decode(d, p, n, &f, &got); p += k; n -= k;
 *          if (got) handle(&f); } while (got || n); */
size_t ogm_frame_decode(struct ogm_frame_decoder *d, const uint8_t *in,
                        size_t n, struct ogm_frame *out, int *got);
/* Write one frame into out (cap >= len + OGM_FRAME_MIN). type is an enum
 * ogm_frame_type OR'ed with any OGM_FRAME_F_* flags, written as the TYPE
 * byte. Returns the frame length, or OGM_ERR_OVERFLOW / OGM_ERR_RANGE
 * (payload too long; an ACK or NAK with a payload) / OGM_ERR_INVAL (the
 * type bits are not an enum ogm_frame_type). */
int ogm_frame_encode(uint8_t *out, size_t cap, uint8_t seq, uint8_t ack,
                     uint8_t type, const uint8_t *payload, size_t len);

#endif /* OGM_FRAME_H */
