/* test_frame.c - CRCs, frame encoder, and the resynchronising decoder on
 * garbage, truncated, oversized and corrupted streams. */
#include <stdint.h>
#include <string.h>

#include "../check.h"
#include "ogm_err.h"
#include "ogm_frame.h"

static unsigned long long rng = 0x6f676d2d6672ull;

/* Decoded frames, copied out of the decoder. */
struct got {
	int n;
	struct {
		uint8_t seq, ack, type, flags, len;
		uint8_t payload[OGM_FRAME_PAYLOAD_MAX];
	} f[64];
};

/* Feed in[0..n) in pieces of `chunk` bytes (0: all at once). */
static void feed(struct ogm_frame_decoder *d, const uint8_t *in, size_t n,
                 size_t chunk, struct got *g)
{
	size_t off = 0;

	do {
		size_t part = chunk && n - off > chunk ? chunk : n - off;
		const uint8_t *p = in + off;
		struct ogm_frame f;
		int got;

		off += part;
		do {
			size_t k = ogm_frame_decode(d, p, part, &f, &got);
			p += k;
			part -= k;
			if (got && g->n < 64) {
				g->f[g->n].seq = f.seq;
				g->f[g->n].ack = f.ack;
				g->f[g->n].type = f.type;
				g->f[g->n].flags = f.flags;
				g->f[g->n].len = f.len;
				memcpy(g->f[g->n].payload, f.payload, f.len);
				g->n++;
			}
		} while (got || part);
	} while (off < n);
}

static void test_crc(void)
{
	const uint8_t *check = (const uint8_t *)"123456789";

	/* the catalogued check values of both CRCs */
	CHECK_EQ(ogm_crc16(check, 9), 0x29b1);
	CHECK_EQ(ogm_crc32(check, 9), 0xcbf43926u);
	CHECK_EQ(ogm_crc16(check, 0), 0xffff);
	CHECK_EQ(ogm_crc32(check, 0), 0);
	CHECK_EQ(ogm_crc32((const uint8_t *)"The quick brown fox jumps over "
	                                    "the lazy dog",
	                   43),
	         0x414fa339u);
}

static void test_encode(void)
{
	uint8_t out[OGM_FRAME_MAX + 4], pl[OGM_FRAME_PAYLOAD_MAX + 1] = {0};

	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 1, 2, OGM_FRAME_DATA, pl,
	                          OGM_FRAME_PAYLOAD_MAX + 1),
	         OGM_ERR_RANGE);
	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 1, 2, OGM_FRAME_ACK, pl, 1),
	         OGM_ERR_RANGE);
	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 1, 2, 3, pl, 0),
	         OGM_ERR_INVAL);
	CHECK_EQ(ogm_frame_encode(out, 10, 1, 2, OGM_FRAME_DATA, pl, 4),
	         OGM_ERR_OVERFLOW);
	CHECK_EQ(ogm_frame_encode(out, 11, 1, 2, OGM_FRAME_DATA, pl, 4), 11);
	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 1, 2, OGM_FRAME_DATA, pl,
	                          OGM_FRAME_PAYLOAD_MAX),
	         OGM_FRAME_MAX);

	/* exact layout of an ACK: LEN SEQ ACK TYPE CRC(be) SYNC */
	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 0x12, 0x34, OGM_FRAME_ACK,
	                          NULL, 0),
	         7);
	static const uint8_t hdr[] = {7, 0x12, 0x34, 1};
	uint16_t crc = ogm_crc16(hdr, 4);
	CHECK(!memcmp(out, hdr, 4));
	CHECK_EQ(out[4], crc >> 8);
	CHECK_EQ(out[5], crc & 0xff);
	CHECK_EQ(out[6], OGM_FRAME_SYNC);

	/* flags travel in the TYPE byte; the type bits must still be a type */
	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 1, 2,
	                          OGM_FRAME_NAK | OGM_FRAME_F_BOOT, NULL, 0),
	         7);
	CHECK_EQ(out[3], 0x82);
	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 1, 2,
	                          OGM_FRAME_F_BOOT | OGM_FRAME_F_NOACK |
	                                  OGM_FRAME_DATA,
	                          pl, 3),
	         10);
	CHECK_EQ(out[3], 0xc0);
	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 1, 2, OGM_FRAME_F_BOOT | 3,
	                          NULL, 0),
	         OGM_ERR_INVAL);
	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 1, 2, 0x20, NULL, 0),
	         OGM_ERR_INVAL);
	CHECK_EQ(ogm_frame_encode(out, sizeof(out), 1, 2,
	                          OGM_FRAME_F_NOACK | OGM_FRAME_ACK, pl, 1),
	         OGM_ERR_RANGE);
}

/* Every combination of flags with every type decodes to the same type and
 * flags; a TYPE byte whose type bits are not a type is a TYPE error
 * whatever the flags. */
static void test_flags(void)
{
	static const uint8_t flags[] = {0, OGM_FRAME_F_BOOT, OGM_FRAME_F_NOACK,
	                                OGM_FRAME_F_BOOT | OGM_FRAME_F_NOACK};
	uint8_t s[12 * OGM_FRAME_MAX];
	size_t off = 0;

	for (int t = OGM_FRAME_DATA; t <= OGM_FRAME_NAK; t++)
		for (int k = 0; k < 4; k++)
			off += (size_t)ogm_frame_encode(
			        s + off, sizeof(s) - off, (uint8_t)(4 * t + k),
			        (uint8_t)k, (uint8_t)(t | flags[k]),
			        (const uint8_t *)"flag", t ? 0 : 4);
	for (size_t chunk = 0; chunk <= 1; chunk++) {
		struct ogm_frame_decoder d;
		struct got g = {0};
		ogm_frame_decoder_init(&d);
		feed(&d, s, off, chunk, &g);
		CHECK_EQ(g.n, 12);
		for (int i = 0; i < g.n; i++) {
			CHECK_EQ(g.f[i].seq, i);
			CHECK_EQ(g.f[i].type, i / 4);
			CHECK_EQ(g.f[i].flags, flags[i % 4]);
			CHECK_EQ(g.f[i].len, i < 4 ? 4 : 0);
		}
		CHECK_EQ(d.stats.frames, 12);
		CHECK_EQ(d.stats.crc_errors + d.stats.len_errors +
		                 d.stats.sync_errors + d.stats.discarded,
		         0);
	}
	/* type bits 3 and 0x3f with the BOOT flag: TYPE errors, with a valid
	 * CRC (so it is the TYPE check that refuses them) */
	for (int v = 0; v < 2; v++) {
		uint8_t b[OGM_FRAME_MIN];
		struct ogm_frame_decoder d;
		struct got g = {0};
		ogm_frame_encode(b, sizeof(b), 5, 6, OGM_FRAME_ACK, NULL, 0);
		b[3] = (uint8_t)(OGM_FRAME_F_BOOT | (v ? 0x3f : 3));
		uint16_t crc = ogm_crc16(b, 4);
		b[4] = (uint8_t)(crc >> 8);
		b[5] = (uint8_t)crc;
		ogm_frame_decoder_init(&d);
		feed(&d, b, sizeof(b), 0, &g);
		CHECK_EQ(g.n, 0);
		CHECK_EQ(d.stats.len_errors, 1);
		CHECK_EQ(d.stats.crc_errors, 0);
	}
}

/* Every payload length and type round-trips, fed whole and byte by byte. */
static void test_round_trip(void)
{
	for (size_t chunk = 0; chunk <= 1; chunk++) {
		struct ogm_frame_decoder d;
		uint8_t stream[OGM_FRAME_MAX * 4];
		ogm_frame_decoder_init(&d);
		for (size_t len = 0; len <= OGM_FRAME_PAYLOAD_MAX; len++) {
			uint8_t pl[OGM_FRAME_PAYLOAD_MAX];
			for (size_t i = 0; i < len; i++)
				pl[i] = (uint8_t)(i % 3 ? check_rand(&rng)
				                        : OGM_FRAME_SYNC);
			int n = ogm_frame_encode(stream, sizeof(stream),
			                         (uint8_t)len, (uint8_t)~len,
			                         OGM_FRAME_DATA, pl, len);
			CHECK_EQ(n, len + OGM_FRAME_MIN);
			int m = ogm_frame_encode(stream + n, sizeof(stream) - n,
			                         9, 8, OGM_FRAME_NAK, NULL, 0);
			struct got g = {0};
			feed(&d, stream, (size_t)(n + m), chunk, &g);
			CHECK_EQ(g.n, 2);
			CHECK_EQ(g.f[0].seq, len);
			CHECK_EQ(g.f[0].ack, (uint8_t)~len);
			CHECK_EQ(g.f[0].type, OGM_FRAME_DATA);
			CHECK_EQ(g.f[0].flags, 0);
			CHECK_EQ(g.f[0].len, len);
			CHECK(!memcmp(g.f[0].payload, pl, len));
			CHECK_EQ(g.f[1].type, OGM_FRAME_NAK);
			CHECK_EQ(g.f[1].len, 0);
		}
		CHECK_EQ(d.stats.frames, 2 * (OGM_FRAME_PAYLOAD_MAX + 1));
		CHECK_EQ(d.stats.crc_errors + d.stats.len_errors +
		                 d.stats.sync_errors + d.stats.discarded,
		         0);
	}
}

/* A stream of `nf` frames with payload lengths 5..37 and seq = index;
 * returns its length. Dirty frames have SYNC bytes in their payloads (there
 * is no byte stuffing), clean ones have no 0x7e but their last byte, so a
 * resync goes straight to the frame's end and error counts are exact. */
static size_t make_stream_(uint8_t *s, size_t cap, int nf, size_t *starts,
                           int clean)
{
	size_t off = 0;

	for (int i = 0; i < nf; i++) {
		uint8_t pl[40];
		size_t len = 5 + (size_t)(i * 11) % 33;
		int n;
		for (size_t k = 0; k < len; k++) {
			pl[k] = (uint8_t)(k % 4 == 1 ? OGM_FRAME_SYNC
			                             : check_rand(&rng));
			if (clean && pl[k] == OGM_FRAME_SYNC)
				pl[k] = 0x7d;
		}
		starts[i] = off;
		for (;;) {
			n = ogm_frame_encode(s + off, cap - off, (uint8_t)i, 0,
			                     OGM_FRAME_DATA, pl, len);
			if (!clean ||
			    !memchr(s + off, OGM_FRAME_SYNC, (size_t)n - 1))
				break;
			pl[len - 1]++; /* move the CRC off 0x7e */
			if (pl[len - 1] == OGM_FRAME_SYNC)
				pl[len - 1]++;
		}
		off += (size_t)n;
	}
	starts[nf] = off;
	return off;
}

static size_t make_stream(uint8_t *s, size_t cap, int nf, size_t *starts)
{
	return make_stream_(s, cap, nf, starts, 0);
}

/* Decode `bad` (the stream of make_stream with frame `victim` corrupted)
 * and check that exactly the victim is missing. */
static int lost_only_victim(const uint8_t *bad, size_t n, int nf, int victim,
                            size_t chunk)
{
	struct ogm_frame_decoder d;
	struct got g = {0};

	ogm_frame_decoder_init(&d);
	feed(&d, bad, n, chunk, &g);
	/* a LEN corrupted upwards waits for bytes that would come on a live
	 * link: give it a frame's worth of idle zeros (each a bad LEN) */
	static const uint8_t idle[OGM_FRAME_MAX];
	feed(&d, idle, sizeof(idle), chunk, &g);
	int ok =
	        g.n == nf - 1 && d.stats.frames == (uint32_t)g.n &&
	        d.stats.crc_errors + d.stats.len_errors + d.stats.sync_errors >=
	                1;
	for (int i = 0, want = 0; ok && i < g.n; i++, want++) {
		if (want == victim)
			want++;
		ok = g.f[i].seq == want;
	}
	return ok;
}

/* Every single corrupted byte (every frame, every position; for one frame
 * every one of the 255 wrong values; fed whole and in 7-byte pieces; in
 * streams with and without SYNC bytes inside payloads) costs the frame it
 * hit and nothing else. */
static void test_one_byte_costs_one_frame(void)
{
	enum { NF = 10 };
	uint8_t good[NF * OGM_FRAME_MAX], bad[sizeof(good)];
	size_t starts[NF + 1];
	static const uint8_t xors[] = {0x01, 0x02, 0x10, 0x80, 0xff, 0x55};
	long trials = 0, failed = 0;

	for (int vc = 0; vc < 2 * NF; vc++) {
		int victim = vc % NF;
		size_t n =
		        make_stream_(good, sizeof(good), NF, starts, vc >= NF);
		for (size_t pos = starts[victim]; pos < starts[victim + 1];
		     pos++) {
			for (int v = 0; v < 256 + 9; v++) {
				memcpy(bad, good, n);
				if (v < 256 && victim != 4)
					continue; /* the full sweep: frame 4 */
				if (v < 256)
					bad[pos] = (uint8_t)v;
				else if (v < 256 + 6)
					bad[pos] ^= xors[v - 256];
				else if (v == 256 + 6)
					bad[pos] =
					        OGM_FRAME_SYNC; /* false end */
				else if (v == 256 + 7)
					bad[pos] =
					        OGM_FRAME_MAX; /* largest LEN */
				else
					bad[pos] =
					        OGM_FRAME_MIN; /* least LEN */
				if (bad[pos] == good[pos])
					continue;
				for (size_t chunk = 0; chunk <= 7; chunk += 7) {
					if (v < 256 && chunk)
						continue;
					trials++;
					if (lost_only_victim(bad, n, NF, victim,
					                     chunk))
						continue;
					failed++;
					fprintf(stderr,
					        "frame %d byte %zu set to "
					        "0x%02x "
					        "(chunk %zu): other frames "
					        "lost\n",
					        victim, pos - starts[victim],
					        bad[pos], chunk);
				}
			}
		}
	}
	CHECK_EQ(failed, 0);
	CHECK(trials > 5000);
	printf("one corrupted byte: %ld streams, each lost exactly one frame\n",
	       trials);
}

/* Exact counters for each kind of error. */
static void test_counters(void)
{
	uint8_t s[3 * OGM_FRAME_MAX];
	size_t starts[4];
	size_t n = make_stream_(s, sizeof(s), 3, starts, 1);
	struct ogm_frame_decoder d;
	struct got g;

	/* bad CRC in frame 0 */
	s[starts[0] + 2] ^= 1;
	ogm_frame_decoder_init(&d);
	g.n = 0;
	feed(&d, s, n, 0, &g);
	s[starts[0] + 2] ^= 1;
	CHECK_EQ(g.n, 2);
	CHECK_EQ(d.stats.crc_errors, 1);
	CHECK_EQ(d.stats.len_errors + d.stats.sync_errors, 0);

	/* bad SYNC in frame 1: the frame's bytes are dropped, nothing more */
	s[starts[2] - 1] = 0;
	ogm_frame_decoder_init(&d);
	g.n = 0;
	feed(&d, s, n, 0, &g);
	s[starts[2] - 1] = OGM_FRAME_SYNC;
	CHECK_EQ(g.n, 2);
	CHECK_EQ(g.f[0].seq, 0);
	CHECK_EQ(g.f[1].seq, 2);
	CHECK_EQ(d.stats.sync_errors, 1);
	CHECK_EQ(d.stats.discarded, starts[2] - starts[1]);
	CHECK_EQ(d.stats.crc_errors + d.stats.len_errors, 0);

	/* bad TYPE in frame 2 */
	s[starts[2] + 3] = 7;
	ogm_frame_decoder_init(&d);
	g.n = 0;
	feed(&d, s, n, 1, &g);
	s[starts[2] + 3] = OGM_FRAME_DATA;
	CHECK_EQ(g.n, 2);
	CHECK_EQ(d.stats.len_errors, 1);
	CHECK_EQ(d.stats.crc_errors + d.stats.sync_errors, 0);

	/* an ACK frame claiming a payload is a bad TYPE/LEN combination */
	uint8_t ack[OGM_FRAME_MAX];
	int m = ogm_frame_encode(ack, sizeof(ack), 0, 0, OGM_FRAME_DATA,
	                         (const uint8_t *)"x", 1);
	ack[3] = OGM_FRAME_ACK;
	ogm_frame_decoder_init(&d);
	g.n = 0;
	feed(&d, ack, (size_t)m, 0, &g);
	CHECK_EQ(g.n, 0);
	CHECK_EQ(d.stats.len_errors, 1);

	/* idle SYNC fill between frames is skipped silently */
	uint8_t fill[2 * OGM_FRAME_MAX + 8];
	size_t off = 0;
	fill[off++] = OGM_FRAME_SYNC;
	fill[off++] = OGM_FRAME_SYNC;
	off += (size_t)ogm_frame_encode(fill + off, sizeof(fill) - off, 1, 0,
	                                OGM_FRAME_ACK, NULL, 0);
	fill[off++] = OGM_FRAME_SYNC;
	off += (size_t)ogm_frame_encode(fill + off, sizeof(fill) - off, 2, 0,
	                                OGM_FRAME_ACK, NULL, 0);
	ogm_frame_decoder_init(&d);
	g.n = 0;
	feed(&d, fill, off, 0, &g);
	CHECK_EQ(g.n, 2);
	CHECK_EQ(d.stats.discarded, 3);
	CHECK_EQ(d.stats.crc_errors + d.stats.len_errors + d.stats.sync_errors,
	         0);
}

/* Random garbage, then a SYNC and good frames: the frames all come out. */
static void test_garbage(void)
{
	static uint8_t s[100000 + 4 * OGM_FRAME_MAX];
	size_t n = 100000, starts[5];

	for (size_t i = 0; i < n; i++)
		s[i] = (uint8_t)check_rand(&rng);
	size_t garbage_frames;
	{
		struct ogm_frame_decoder d;
		struct got g = {0};
		ogm_frame_decoder_init(&d);
		feed(&d, s, n, 0, &g);
		garbage_frames = d.stats.frames;
		/* a random 7..96-byte window passes LEN, TYPE, CRC-16 and SYNC
		 * with probability < 2^-26: none in 100 kB */
		CHECK_EQ(garbage_frames, 0);
		CHECK(d.stats.crc_errors + d.stats.len_errors > 100);
	}
	s[n++] = OGM_FRAME_SYNC;
	n += make_stream(s + n, sizeof(s) - n, 4, starts);
	for (size_t chunk = 0; chunk <= 13; chunk += 13) {
		struct ogm_frame_decoder d;
		struct got g = {0};
		ogm_frame_decoder_init(&d);
		feed(&d, s, n, chunk, &g);
		CHECK_EQ(g.n, 4);
		for (int i = 0; i < g.n; i++)
			CHECK_EQ(g.f[i].seq, i);
	}
}

/* A truncated frame (the tail never came) costs itself and the frame its
 * LEN swallows up to that frame's SYNC, no more. */
static void test_truncated(void)
{
	uint8_t pl[23];
	uint8_t s[4 * OGM_FRAME_MAX];
	size_t off = 0;
	struct ogm_frame_decoder d;
	struct got g = {0};

	memset(pl, 0x11, sizeof(pl));
	/* A: 30 bytes, only the first 10 arrive */
	ogm_frame_encode(s, sizeof(s), 0xa, 0, OGM_FRAME_DATA, pl, 23);
	off = 10;
	/* B (12 bytes), C, D complete */
	off += (size_t)ogm_frame_encode(s + off, sizeof(s) - off, 0xb, 0,
	                                OGM_FRAME_DATA, pl, 5);
	off += (size_t)ogm_frame_encode(s + off, sizeof(s) - off, 0xc, 0,
	                                OGM_FRAME_DATA, pl, 20);
	off += (size_t)ogm_frame_encode(s + off, sizeof(s) - off, 0xd, 0,
	                                OGM_FRAME_DATA, pl, 1);
	ogm_frame_decoder_init(&d);
	feed(&d, s, off, 0, &g);
	CHECK_EQ(g.n, 2);
	CHECK_EQ(g.f[0].seq, 0xc);
	CHECK_EQ(g.f[1].seq, 0xd);
	CHECK_EQ(d.stats.crc_errors, 1);

	/* a stream that stops mid-frame: nothing, and the decoder waits */
	ogm_frame_decoder_init(&d);
	g.n = 0;
	feed(&d, s + 10, 12 + 15, 0, &g);
	CHECK_EQ(g.n, 1);
	CHECK_EQ(d.have, 15);
	/* the rest completes it */
	feed(&d, s + 10 + 12 + 15, off - 10 - 12 - 15, 0, &g);
	CHECK_EQ(g.n, 3);
	CHECK_EQ(d.stats.crc_errors + d.stats.len_errors + d.stats.sync_errors,
	         0);
}

/* Oversized: LEN beyond OGM_FRAME_MAX, and a long run without any SYNC. */
static void test_oversized(void)
{
	static uint8_t s[20000];
	size_t n = 0, starts[4];
	struct ogm_frame_decoder d;
	struct got g = {0};

	s[n++] = 200; /* LEN > OGM_FRAME_MAX */
	for (int i = 0; i < 199; i++)
		s[n++] = (uint8_t)(i == 198 ? OGM_FRAME_SYNC : 0x42);
	/* 10000 bytes, no SYNC at all: all discarded, no frame */
	for (int i = 0; i < 10000; i++)
		s[n++] = (uint8_t)(0x30 + i % 64);
	s[n++] = OGM_FRAME_SYNC;
	size_t junk = n;
	n += make_stream(s + n, sizeof(s) - n, 3, starts);
	ogm_frame_decoder_init(&d);
	feed(&d, s, n, 0, &g);
	CHECK_EQ(g.n, 3);
	CHECK_EQ(d.stats.discarded, junk);
	CHECK(d.stats.len_errors >= 1);
	CHECK(d.have == 0);
}

/* Sequence numbers wrap at 256; fields carry all 8 bits. */
static void test_seq_wrap(void)
{
	struct ogm_frame_decoder d;
	uint8_t s[OGM_FRAME_MAX];
	int ok = 0;

	ogm_frame_decoder_init(&d);
	for (int i = 0; i < 700; i++) {
		int n = ogm_frame_encode(s, sizeof(s), (uint8_t)(i + 250),
		                         (uint8_t)(i * 7), OGM_FRAME_DATA,
		                         (const uint8_t *)&i, sizeof(i));
		struct got g = {0};
		feed(&d, s, (size_t)n, 0, &g);
		ok += g.n == 1 && g.f[0].seq == (uint8_t)(i + 250) &&
		      g.f[0].ack == (uint8_t)(i * 7) &&
		      !memcmp(g.f[0].payload, &i, sizeof(i));
	}
	CHECK_EQ(ok, 700);
}

int main(void)
{
	test_crc();
	test_encode();
	test_flags();
	test_round_trip();
	test_one_byte_costs_one_frame();
	test_counters();
	test_garbage();
	test_truncated();
	test_oversized();
	test_seq_wrap();
	return check_report();
}
