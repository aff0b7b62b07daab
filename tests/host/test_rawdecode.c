/* test_rawdecode.c - RAW to linear superpixels (camera/rawdecode.c)
 *
 * Peer-implementation test: the decoder is LibRaw (not ours), reading DNGs
 * written by hil/dng.c through libtiff (not ours either) with known CFA
 * values, black and white levels. Checks exact linearity (every output
 * value is raw - black + pedestal, no curve, no white balance, no
 * scaling), per-position black levels, the saturation mask at the white
 * level, the CFA orders, the ROI, a truncated and a garbled file and a
 * JPEG given instead of a RAW file. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"
#include "camera/rawdecode.h"
#include "dng.h"
#include "ogm_err.h"

static char msg[512];
#define CHECK_DETAIL msg
#include "../check.h"

#define W 64
#define H 48

/* A CFA with a ramp per position: site value black + (x + 7y) * k. */
static void fill(uint16_t *cfa, const double black[4], unsigned k)
{
	for (unsigned y = 0; y < H; y++)
		for (unsigned x = 0; x < W; x++)
			cfa[y * W + x] = (uint16_t)(black[(y % 2) * 2 + x % 2] +
			                            (x / 2 + 7 * (y / 2)) * k +
			                            (x % 2) + 2 * (y % 2));
}

static int encode(const uint16_t *cfa, unsigned order, const double bl[4],
                  uint32_t white, uint8_t **buf, size_t *n)
{
	struct dng_image im = {.width = W,
	                       .height = H,
	                       .cfa = cfa,
	                       .order = order,
	                       .bits = 14,
	                       .white_level = white};
	memcpy(im.black, bl, sizeof(im.black));
	return dng_encode(&im, buf, n, msg, sizeof(msg));
}

/* Expected channel c of superpixel (sx, sy) for fill() with order. */
static unsigned expect(unsigned order, int c, unsigned sx, unsigned sy,
                       unsigned k, unsigned ped)
{
	/* the position of each colour in the 2x2 cell, per order */
	static const int pos[4][3][2] = {{{0}, {1, 2}, {3}},
	                                 {{1}, {0, 3}, {2}},
	                                 {{2}, {0, 3}, {1}},
	                                 {{3}, {1, 2}, {0}}};
	unsigned base = (sx + 7 * sy) * k + ped;
	int p = pos[order][c][0];
	unsigned v = base + (unsigned)(p % 2) + 2 * (unsigned)(p / 2);

	if (c == 1) {
		int q = pos[order][1][1];
		unsigned v2 = base + (unsigned)(q % 2) + 2 * (unsigned)(q / 2);
		unsigned s = v + v2; /* pixfmt's mean2: half to even */
		v = (s >> 1) + ((s & 1) & ((s >> 1) & 1));
	}
	return v;
}

static void test_linear(unsigned order)
{
	static const double bl[4] = {256, 250, 262, 240};
	uint16_t cfa[W * H];
	uint8_t *buf;
	size_t n;
	struct camera_frame f = {0};
	struct rawdecode_info in;
	struct rawdecode_opts o = {.pedestal = 256};
	int bad = 0;

	fill(cfa, bl, 20);
	CHECK(encode(cfa, order, bl, 16383, &buf, &n) == OGM_OK);
	CHECK(rawdecode_frame(buf, n, &o, &f, &in, msg, sizeof(msg)) == OGM_OK,
	      "order %u", order);
	CHECK(f.width == W / 2 && f.height == H / 2 && f.channels == 3 &&
	      f.encoding == CAMERA_ENC_LINEAR &&
	      f.bit_depth == 15 /* 16383 - 240 + 256 needs 15 */);
	CHECK(in.order == order && in.white == 16383, "order %u white %u",
	      in.order, in.white);
	for (int i = 0; i < 4; i++)
		CHECK(in.black[i] == bl[i], "black[%d] %g", i, in.black[i]);
	CHECK_EQ(in.saturation, 16383 - 262 + 256);
	for (unsigned y = 0; f.data && y < H / 2; y++)
		for (unsigned x = 0; x < W / 2; x++)
			for (int c = 0; c < 3; c++)
				bad += f.data[(y * (W / 2) + x) * 3 + c] !=
				       expect(order, c, x, y, 20, 256);
	CHECK(bad == 0, "order %u: %d values not raw - black + pedestal", order,
	      bad);
	camera_frame_clear(&f);
	free(buf);
}

/* Twice the light, twice the signal above black; zero light = pedestal. */
static void test_scale_and_dark(void)
{
	static const double bl[4] = {512, 500, 500, 520};
	uint16_t a[W * H], b[W * H];
	uint8_t *ba, *bb;
	size_t na, nb;
	struct camera_frame fa = {0}, fb = {0};
	int bad = 0;

	for (unsigned i = 0; i < W * H; i++) {
		unsigned p = (i / W % 2) * 2 + i % 2;
		unsigned sig = 3 * (i % 97);
		a[i] = (uint16_t)(bl[p] + sig);
		b[i] = (uint16_t)(bl[p] + 2 * sig);
	}
	CHECK(encode(a, 0, bl, 16383, &ba, &na) == OGM_OK);
	CHECK(encode(b, 0, bl, 16383, &bb, &nb) == OGM_OK);
	CHECK(rawdecode_frame(ba, na, NULL, &fa, NULL, msg, sizeof(msg)) ==
	      OGM_OK);
	CHECK(rawdecode_frame(bb, nb, NULL, &fb, NULL, msg, sizeof(msg)) ==
	      OGM_OK);
	for (size_t i = 0; fa.data && fb.data && i < W / 2 * H / 2 * 3; i++)
		bad += (i % 3 != 1) && fb.data[i] != 2 * fa.data[i];
	CHECK(bad == 0, "%d R/B values not exactly doubled", bad);
	/* site (0,0) has no signal: without a pedestal exactly 0 */
	CHECK(fa.data && fa.data[0] == 0);
	camera_frame_clear(&fa);
	camera_frame_clear(&fb);
	free(ba);
	free(bb);
}

static void test_saturation_and_roi(void)
{
	static const double bl[4] = {256, 256, 256, 256};
	uint16_t cfa[W * H];
	uint8_t *buf;
	size_t n;
	struct camera_frame f = {0};
	struct rawdecode_info in;
	struct rawdecode_opts o = {.roi_x = 3,
	                           .roi_y = 2,
	                           .roi_w = 5,
	                           .roi_h = 4,
	                           .pedestal = 100};

	fill(cfa, bl, 10);
	cfa[(2 * 3) * W + 2 * 5 + 1] = 9000; /* one green at the white level */
	CHECK(encode(cfa, 0, bl, 9000, &buf, &n) == OGM_OK);
	CHECK(rawdecode_frame(buf, n, &o, &f, &in, msg, sizeof(msg)) == OGM_OK);
	CHECK(f.width == 5 && f.height == 4);
	CHECK_EQ(in.saturation, 9000 - 256 + 100);
	/* ROI pixel (0,0) = superpixel (3,2) */
	CHECK(f.data && f.data[0] == expect(0, 0, 3, 2, 10, 100));
	/* superpixel (5,3) -> ROI (2,1): saturated in all channels */
	for (int c = 0; f.data && c < 3; c++)
		CHECK_EQ(f.data[(1 * 5 + 2) * 3 + c], in.saturation);
	CHECK(f.data && f.data[(1 * 5 + 1) * 3 + 1] < in.saturation);
	camera_frame_clear(&f);
	o.roi_x = 30; /* 30 + 5 > 32 */
	CHECK(rawdecode_frame(buf, n, &o, &f, NULL, msg, sizeof(msg)) ==
	      OGM_ERR_RANGE);
	CHECK(f.data == NULL);
	free(buf);
}

static void test_bad_files(void)
{
	static const double bl[4] = {256, 256, 256, 256};
	static const uint8_t jpeg[] = {
	        0xff, 0xd8, 0xff, 0xe0, 0, 16, 'J', 'F', 'I', 'F',  0,
	        1,    1,    0,    0,    1, 0,  1,   0,   0,   0xff, 0xd9};
	uint16_t cfa[W * H];
	uint8_t *buf;
	size_t n;
	struct camera_frame f = {0};

	fill(cfa, bl, 10);
	CHECK(encode(cfa, 0, bl, 16383, &buf, &n) == OGM_OK);
	/* the pixel data is at the start (libtiff writes it before the IFD):
	 * cut the file in the middle of it */
	CHECK(rawdecode_frame(buf, n / 3, NULL, &f, NULL, msg, sizeof(msg)) ==
	      OGM_ERR_FORMAT);
	CHECK(f.data == NULL);
	memset(buf, 0x5a, 64); /* garbled header */
	CHECK(rawdecode_frame(buf, n, NULL, &f, NULL, msg, sizeof(msg)) ==
	      OGM_ERR_FORMAT);
	CHECK(rawdecode_frame(jpeg, sizeof(jpeg), NULL, &f, NULL, msg,
	                      sizeof(msg)) == OGM_ERR_FORMAT);
	CHECK(strstr(msg, "JPEG") != NULL, "names the JPEG");
	CHECK(rawdecode_frame(buf, 0, NULL, &f, NULL, msg, sizeof(msg)) ==
	      OGM_ERR_FORMAT);
	free(buf);
}

int main(void)
{
	for (unsigned order = 0; order < 4; order++)
		test_linear(order);
	test_scale_and_dark();
	test_saturation_and_roi();
	test_bad_files();
	return check_report();
}
