/* test_camera_pixfmt.c - the pixel formats the camera backends convert
 * (camera/pixfmt.c): the table, grey, Y12, Bayer superpixels, YUYV and
 * RGB24, strides, crops and malformed buffers. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <linux/videodev2.h>

#include "camera/camera.h"
#include "camera/pixfmt.h"
#include "ogm_err.h"
#include "../check.h"

static void put16(uint8_t *p, unsigned v)
{
	p[0] = (uint8_t)v;
	p[1] = (uint8_t)(v >> 8);
}

static void test_formats(void)
{
	CHECK(pixfmt_find(V4L2_PIX_FMT_SRGGB12)->bits == 12, "12");
	CHECK(pixfmt_find(V4L2_PIX_FMT_SBGGR16)->bayer == 3, "bggr");
	CHECK(pixfmt_find(V4L2_PIX_FMT_YUYV)->encoding == CAMERA_ENC_NONLINEAR,
	      "yuyv nonlinear");
	CHECK(pixfmt_find(V4L2_PIX_FMT_Y16)->encoding == CAMERA_ENC_LINEAR,
	      "y16 linear");
	CHECK(pixfmt_find(V4L2_PIX_FMT_SRGGB10P) == NULL,
	      "packed raw not supported");
	CHECK(pixfmt_find(V4L2_PIX_FMT_MJPEG) == NULL, "mjpeg");
	/* AUTO prefers deeper raw over processed */
	CHECK(pixfmt_find(V4L2_PIX_FMT_SRGGB12)->rank >
	              pixfmt_find(V4L2_PIX_FMT_SRGGB8)->rank,
	      "rank");
	CHECK(pixfmt_find(V4L2_PIX_FMT_GREY)->rank >
	              pixfmt_find(V4L2_PIX_FMT_RGB24)->rank,
	      "rank raw > rgb");
}

static void test_grey(void)
{
	/* 3x2 GREY with 2 bytes of stride padding */
	uint8_t buf[2 * 5] = {1, 2, 3, 0xee, 0xee, 4, 5, 255, 0xee, 0xee};
	struct camera_frame f = {0};
	const struct pixfmt *g = pixfmt_find(V4L2_PIX_FMT_GREY);

	CHECK(pixfmt_convert(g, buf, sizeof(buf), 3, 2, 5, 0, 0, 0, 0, &f) ==
	              OGM_OK,
	      "grey");
	CHECK(f.width == 3 && f.height == 2 && f.channels == 1 &&
	              f.bit_depth == 8 && f.encoding == CAMERA_ENC_LINEAR,
	      "meta");
	CHECK(f.data[0] == 1 && f.data[2] == 3 && f.data[3] == 4 &&
	              f.data[5] == 255,
	      "values");
	camera_frame_clear(&f);
	CHECK(f.data == NULL && f.width == 0, "cleared");
	/* short by one byte (the last row needs no padding) */
	CHECK(pixfmt_convert(g, buf, 7, 3, 2, 5, 0, 0, 0, 0, &f) ==
	              OGM_ERR_FORMAT,
	      "short");
	CHECK(pixfmt_convert(g, buf, 8, 3, 2, 5, 0, 0, 0, 0, &f) == OGM_OK,
	      "exact");
	camera_frame_clear(&f);
	/* crop 2x1 at (1,1) */
	CHECK(pixfmt_convert(g, buf, sizeof(buf), 3, 2, 5, 1, 1, 2, 1, &f) ==
	              OGM_OK,
	      "crop");
	CHECK(f.width == 2 && f.height == 1 && f.data[0] == 5 &&
	              f.data[1] == 255,
	      "crop values");
	camera_frame_clear(&f);
	CHECK(pixfmt_convert(g, buf, sizeof(buf), 3, 2, 5, 2, 1, 2, 1, &f) ==
	              OGM_ERR_RANGE,
	      "crop outside");
	/* stride below the row size */
	CHECK(pixfmt_convert(g, buf, sizeof(buf), 3, 2, 2, 0, 0, 0, 0, &f) ==
	              OGM_ERR_FORMAT,
	      "stride");
}

static void test_y12(void)
{
	uint8_t buf[4 * 2];
	struct camera_frame f = {0};
	const struct pixfmt *y = pixfmt_find(V4L2_PIX_FMT_Y12);

	put16(buf, 0);
	put16(buf + 2, 4095);
	put16(buf + 4, 0x123);
	put16(buf + 6, 2048);
	CHECK(pixfmt_convert(y, buf, sizeof(buf), 2, 2, 0, 0, 0, 0, 0, &f) ==
	              OGM_OK,
	      "y12");
	CHECK(f.bit_depth == 12 && f.data[1] == 4095 && f.data[2] == 0x123 &&
	              f.data[3] == 2048,
	      "y12 values");
	camera_frame_clear(&f);
	/* a value above 12 bits means the format is not what we think */
	put16(buf + 6, 4096);
	CHECK(pixfmt_convert(y, buf, sizeof(buf), 2, 2, 0, 0, 0, 0, 0, &f) ==
	              OGM_ERR_FORMAT,
	      "y12 overflow");
	CHECK(f.data == NULL, "no data on error");
}

static void test_bayer(void)
{
	/* 4x2 RGGB16: two superpixels. Row 0: R G R G, row 1: G B G B. */
	static const unsigned raw[2][4] = {{1000, 21, 3000, 40},
	                                   {22, 500, 41, 65535}};
	uint8_t buf[2 * 8];
	struct camera_frame f = {0};

	for (int y = 0; y < 2; y++)
		for (int x = 0; x < 4; x++)
			put16(buf + y * 8 + x * 2, raw[y][x]);
	CHECK(pixfmt_convert(pixfmt_find(V4L2_PIX_FMT_SRGGB16), buf,
	                     sizeof(buf), 4, 2, 8, 0, 0, 0, 0, &f) == OGM_OK,
	      "rggb");
	CHECK(f.width == 2 && f.height == 1 && f.channels == 3, "size");
	/* G = (21+22)/2 = 21.5 -> 22 (half to even); (40+41)/2 = 40.5 -> 40 */
	CHECK(f.data[0] == 1000 && f.data[1] == 22 && f.data[2] == 500,
	      "px0 %u %u %u", f.data[0], f.data[1], f.data[2]);
	CHECK(f.data[3] == 3000 && f.data[4] == 40 && f.data[5] == 65535,
	      "px1 %u %u %u", f.data[3], f.data[4], f.data[5]);
	camera_frame_clear(&f);
	/* the same bytes read as BGGR swap R and B */
	CHECK(pixfmt_convert(pixfmt_find(V4L2_PIX_FMT_SBGGR16), buf,
	                     sizeof(buf), 4, 2, 8, 0, 0, 0, 0, &f) == OGM_OK,
	      "bggr");
	CHECK(f.data[0] == 500 && f.data[2] == 1000, "bggr swap");
	camera_frame_clear(&f);
	/* GRBG: G R / B G */
	CHECK(pixfmt_convert(pixfmt_find(V4L2_PIX_FMT_SGRBG16), buf,
	                     sizeof(buf), 4, 2, 8, 0, 0, 0, 0, &f) == OGM_OK,
	      "grbg");
	CHECK(f.data[0] == 21 && f.data[1] == 750 && f.data[2] == 22,
	      "grbg %u %u %u", f.data[0], f.data[1], f.data[2]);
	camera_frame_clear(&f);
	/* odd width is not a Bayer frame */
	CHECK(pixfmt_convert(pixfmt_find(V4L2_PIX_FMT_SRGGB16), buf,
	                     sizeof(buf), 3, 2, 8, 0, 0, 0, 0,
	                     &f) == OGM_ERR_FORMAT,
	      "odd");
	{
		uint32_t w, h, c;
		pixfmt_out_size(pixfmt_find(V4L2_PIX_FMT_SRGGB8), 1024, 768, &w,
		                &h, &c);
		CHECK(w == 512 && h == 384 && c == 3, "out size");
	}
}

static void test_yuyv_rgb(void)
{
	/* white, black; red-ish (Y 81, U 90, V 240 = BT.601 red) */
	uint8_t yuyv[8] = {235, 128, 16, 128, 81, 90, 81, 240};
	uint8_t rgb[6] = {1, 2, 3, 250, 251, 252};
	struct camera_frame f = {0};

	CHECK(pixfmt_convert(pixfmt_find(V4L2_PIX_FMT_YUYV), yuyv, sizeof(yuyv),
	                     2, 3, 4, 0, 0, 0, 0, &f) == OGM_ERR_FORMAT,
	      "yuyv short");
	CHECK(pixfmt_convert(pixfmt_find(V4L2_PIX_FMT_YUYV), yuyv, sizeof(yuyv),
	                     3, 1, 0, 0, 0, 0, 0, &f) == OGM_ERR_FORMAT,
	      "yuyv odd width");
	CHECK(pixfmt_convert(pixfmt_find(V4L2_PIX_FMT_YUYV), yuyv, sizeof(yuyv),
	                     4, 1, 0, 0, 0, 0, 0, &f) == OGM_OK,
	      "yuyv");
	CHECK(f.channels == 3 && f.encoding == CAMERA_ENC_NONLINEAR &&
	              f.bit_depth == 8,
	      "meta");
	CHECK(f.data[0] == 255 && f.data[1] == 255 && f.data[2] == 255,
	      "white %u %u %u", f.data[0], f.data[1], f.data[2]);
	CHECK(f.data[3] == 0 && f.data[4] == 0 && f.data[5] == 0, "black");
	CHECK(f.data[6] >= 253 && f.data[7] <= 2 && f.data[8] <= 2,
	      "red %u %u %u", f.data[6], f.data[7], f.data[8]);
	camera_frame_clear(&f);
	CHECK(pixfmt_convert(pixfmt_find(V4L2_PIX_FMT_RGB24), rgb, sizeof(rgb),
	                     2, 1, 0, 0, 0, 0, 0, &f) == OGM_OK,
	      "rgb24");
	CHECK(f.data[0] == 1 && f.data[5] == 252, "rgb values");
	camera_frame_clear(&f);
}

int main(void)
{
	test_formats();
	test_grey();
	test_y12();
	test_bayer();
	test_yuyv_rgb();
	return check_report();
}
