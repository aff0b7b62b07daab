/* fuzz_frame.c - the frame decoder over arbitrary byte streams
 *
 * Invariants checked on every input:
 *  - decoding is independent of how the stream is split (whole vs pieces
 *    whose sizes come from the first input byte);
 *  - every decoded frame is well-formed, re-encodes to LEN bytes, and that
 *    encoding decodes to the same frame with no error;
 *  - every input byte is accounted for: in a frame, discarded, or still
 *    buffered. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ogm_frame.h"

#define MAXF 4096

struct frames {
	size_t n, bytes;
	uint8_t hdr[MAXF][5];
	uint32_t sum[MAXF]; /* FNV-1a of the payload, to compare cheaply */
};

static void check(int ok)
{
	if (!ok)
		abort();
}

static void one_frame(const struct ogm_frame *f, struct frames *fs)
{
	uint8_t enc[OGM_FRAME_MAX];

	check(f->len <= OGM_FRAME_PAYLOAD_MAX);
	check(f->type <= OGM_FRAME_NAK);
	check((f->flags & ~OGM_FRAME_FLAGS) == 0);
	check(f->type == OGM_FRAME_DATA || f->len == 0);
	int n = ogm_frame_encode(enc, sizeof(enc), f->seq, f->ack,
	                         (uint8_t)(f->type | f->flags), f->payload,
	                         f->len);
	check(n == f->len + OGM_FRAME_MIN);

	struct ogm_frame_decoder d;
	struct ogm_frame g;
	int got;
	ogm_frame_decoder_init(&d);
	check(ogm_frame_decode(&d, enc, (size_t)n, &g, &got) == (size_t)n);
	check(got && g.seq == f->seq && g.ack == f->ack && g.type == f->type &&
	      g.flags == f->flags && g.len == f->len &&
	      !memcmp(g.payload, f->payload, f->len));
	check(d.stats.frames == 1 && d.stats.discarded == 0);

	if (fs->n < MAXF) {
		memcpy(fs->hdr[fs->n],
		       (uint8_t[5]){f->seq, f->ack, f->type, f->flags, f->len},
		       5);
		uint32_t h = 2166136261u;
		for (size_t i = 0; i < f->len; i++)
			h = (h ^ f->payload[i]) * 16777619u;
		fs->sum[fs->n] = h;
	}
	fs->n++;
	fs->bytes += (size_t)f->len + OGM_FRAME_MIN;
}

static void decode(const uint8_t *data, size_t size, size_t piece,
                   struct frames *fs, struct ogm_frame_decoder *d)
{
	size_t off = 0;

	ogm_frame_decoder_init(d);
	do {
		size_t part = piece && size - off > piece ? piece : size - off;
		const uint8_t *p = data + off;
		struct ogm_frame f;
		int got;

		off += part;
		do {
			size_t k = ogm_frame_decode(d, p, part, &f, &got);
			check(k <= part);
			p += k;
			part -= k;
			if (got)
				one_frame(&f, fs);
		} while (got || part);
	} while (off < size);
	check(d->stats.frames == fs->n);
	check(d->have <= OGM_FRAME_MAX && d->drop <= d->have);
	check(fs->bytes + d->stats.discarded + d->have - d->drop == size);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct frames whole, split;
	struct ogm_frame_decoder d1, d2;

	if (!size)
		return 0;
	whole.n = whole.bytes = split.n = split.bytes = 0;
	decode(data + 1, size - 1, 0, &whole, &d1);
	decode(data + 1, size - 1, (size_t)data[0] % 17 + 1, &split, &d2);
	check(whole.n == split.n);
	size_t n = whole.n < MAXF ? whole.n : MAXF;
	check(!memcmp(whole.hdr, split.hdr, n * 5));
	check(!memcmp(whole.sum, split.sum, n * sizeof(whole.sum[0])));
	check(!memcmp(&d1.stats, &d2.stats, sizeof(d1.stats)));
	return 0;
}
