/* test_camera_v4l2.c - the V4L2 backend's device-free paths (format
 * conversion, exposure units, the refusal rule, drop/stale rules) and the
 * camera dispatch's argument handling. Against a real kernel driver:
 * tests/vm (vivid). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <linux/videodev2.h>

#include "camera/camera.h"
#include "camera/camera_libcamera.h" // camera_lc_version
#include "camera/camera_v4l2.h"
#include "ogm_err.h"
#include "../check.h"

static void put16(uint8_t *p, unsigned v)
{
	p[0] = (uint8_t)v;
	p[1] = (uint8_t)(v >> 8);
}

static void test_formats(void)
{
	CHECK(camera_v4l2_fmt_find(V4L2_PIX_FMT_SRGGB12)->bits == 12, "12");
	CHECK(camera_v4l2_fmt_find(V4L2_PIX_FMT_SBGGR16)->bayer == 3, "bggr");
	CHECK(camera_v4l2_fmt_find(V4L2_PIX_FMT_YUYV)->encoding ==
	              CAMERA_ENC_NONLINEAR,
	      "yuyv nonlinear");
	CHECK(camera_v4l2_fmt_find(V4L2_PIX_FMT_Y16)->encoding ==
	              CAMERA_ENC_LINEAR,
	      "y16 linear");
	CHECK(camera_v4l2_fmt_find(V4L2_PIX_FMT_SRGGB10P) == NULL,
	      "packed raw not supported");
	CHECK(camera_v4l2_fmt_find(V4L2_PIX_FMT_MJPEG) == NULL, "mjpeg");
	/* AUTO prefers deeper raw over processed */
	CHECK(camera_v4l2_fmt_find(V4L2_PIX_FMT_SRGGB12)->rank >
	              camera_v4l2_fmt_find(V4L2_PIX_FMT_SRGGB8)->rank,
	      "rank");
	CHECK(camera_v4l2_fmt_find(V4L2_PIX_FMT_GREY)->rank >
	              camera_v4l2_fmt_find(V4L2_PIX_FMT_RGB24)->rank,
	      "rank raw > rgb");
}

static void test_grey(void)
{
	/* 3x2 GREY with 2 bytes of stride padding */
	uint8_t buf[2 * 5] = {1, 2, 3, 0xee, 0xee, 4, 5, 255, 0xee, 0xee};
	struct camera_frame f = {0};
	const struct camera_v4l2_fmt *g =
	        camera_v4l2_fmt_find(V4L2_PIX_FMT_GREY);

	CHECK(camera_v4l2_convert(g, buf, sizeof(buf), 3, 2, 5, 0, 0, 0, 0,
	                          &f) == OGM_OK,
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
	CHECK(camera_v4l2_convert(g, buf, 7, 3, 2, 5, 0, 0, 0, 0, &f) ==
	              OGM_ERR_FORMAT,
	      "short");
	CHECK(camera_v4l2_convert(g, buf, 8, 3, 2, 5, 0, 0, 0, 0, &f) == OGM_OK,
	      "exact");
	camera_frame_clear(&f);
	/* crop 2x1 at (1,1) */
	CHECK(camera_v4l2_convert(g, buf, sizeof(buf), 3, 2, 5, 1, 1, 2, 1,
	                          &f) == OGM_OK,
	      "crop");
	CHECK(f.width == 2 && f.height == 1 && f.data[0] == 5 &&
	              f.data[1] == 255,
	      "crop values");
	camera_frame_clear(&f);
	CHECK(camera_v4l2_convert(g, buf, sizeof(buf), 3, 2, 5, 2, 1, 2, 1,
	                          &f) == OGM_ERR_RANGE,
	      "crop outside");
	/* stride below the row size */
	CHECK(camera_v4l2_convert(g, buf, sizeof(buf), 3, 2, 2, 0, 0, 0, 0,
	                          &f) == OGM_ERR_FORMAT,
	      "stride");
}

static void test_y12(void)
{
	uint8_t buf[4 * 2];
	struct camera_frame f = {0};
	const struct camera_v4l2_fmt *y =
	        camera_v4l2_fmt_find(V4L2_PIX_FMT_Y12);

	put16(buf, 0);
	put16(buf + 2, 4095);
	put16(buf + 4, 0x123);
	put16(buf + 6, 2048);
	CHECK(camera_v4l2_convert(y, buf, sizeof(buf), 2, 2, 0, 0, 0, 0, 0,
	                          &f) == OGM_OK,
	      "y12");
	CHECK(f.bit_depth == 12 && f.data[1] == 4095 && f.data[2] == 0x123 &&
	              f.data[3] == 2048,
	      "y12 values");
	camera_frame_clear(&f);
	/* a value above 12 bits means the format is not what we think */
	put16(buf + 6, 4096);
	CHECK(camera_v4l2_convert(y, buf, sizeof(buf), 2, 2, 0, 0, 0, 0, 0,
	                          &f) == OGM_ERR_FORMAT,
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
	CHECK(camera_v4l2_convert(camera_v4l2_fmt_find(V4L2_PIX_FMT_SRGGB16),
	                          buf, sizeof(buf), 4, 2, 8, 0, 0, 0, 0,
	                          &f) == OGM_OK,
	      "rggb");
	CHECK(f.width == 2 && f.height == 1 && f.channels == 3, "size");
	/* G = (21+22)/2 = 21.5 -> 22 (half to even); (40+41)/2 = 40.5 -> 40 */
	CHECK(f.data[0] == 1000 && f.data[1] == 22 && f.data[2] == 500,
	      "px0 %u %u %u", f.data[0], f.data[1], f.data[2]);
	CHECK(f.data[3] == 3000 && f.data[4] == 40 && f.data[5] == 65535,
	      "px1 %u %u %u", f.data[3], f.data[4], f.data[5]);
	camera_frame_clear(&f);
	/* the same bytes read as BGGR swap R and B */
	CHECK(camera_v4l2_convert(camera_v4l2_fmt_find(V4L2_PIX_FMT_SBGGR16),
	                          buf, sizeof(buf), 4, 2, 8, 0, 0, 0, 0,
	                          &f) == OGM_OK,
	      "bggr");
	CHECK(f.data[0] == 500 && f.data[2] == 1000, "bggr swap");
	camera_frame_clear(&f);
	/* GRBG: G R / B G */
	CHECK(camera_v4l2_convert(camera_v4l2_fmt_find(V4L2_PIX_FMT_SGRBG16),
	                          buf, sizeof(buf), 4, 2, 8, 0, 0, 0, 0,
	                          &f) == OGM_OK,
	      "grbg");
	CHECK(f.data[0] == 21 && f.data[1] == 750 && f.data[2] == 22,
	      "grbg %u %u %u", f.data[0], f.data[1], f.data[2]);
	camera_frame_clear(&f);
	/* odd width is not a Bayer frame */
	CHECK(camera_v4l2_convert(camera_v4l2_fmt_find(V4L2_PIX_FMT_SRGGB16),
	                          buf, sizeof(buf), 3, 2, 8, 0, 0, 0, 0,
	                          &f) == OGM_ERR_FORMAT,
	      "odd");
	{
		uint32_t w, h, c;
		camera_v4l2_out_size(camera_v4l2_fmt_find(V4L2_PIX_FMT_SRGGB8),
		                     1024, 768, &w, &h, &c);
		CHECK(w == 512 && h == 384 && c == 3, "out size");
	}
}

static void test_yuyv_rgb(void)
{
	/* white, black; red-ish (Y 81, U 90, V 240 = BT.601 red) */
	uint8_t yuyv[8] = {235, 128, 16, 128, 81, 90, 81, 240};
	uint8_t rgb[6] = {1, 2, 3, 250, 251, 252};
	struct camera_frame f = {0};

	CHECK(camera_v4l2_convert(camera_v4l2_fmt_find(V4L2_PIX_FMT_YUYV), yuyv,
	                          sizeof(yuyv), 2, 3, 4, 0, 0, 0, 0,
	                          &f) == OGM_ERR_FORMAT,
	      "yuyv short");
	CHECK(camera_v4l2_convert(camera_v4l2_fmt_find(V4L2_PIX_FMT_YUYV), yuyv,
	                          sizeof(yuyv), 3, 1, 0, 0, 0, 0, 0,
	                          &f) == OGM_ERR_FORMAT,
	      "yuyv odd width");
	CHECK(camera_v4l2_convert(camera_v4l2_fmt_find(V4L2_PIX_FMT_YUYV), yuyv,
	                          sizeof(yuyv), 4, 1, 0, 0, 0, 0, 0,
	                          &f) == OGM_OK,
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
	CHECK(camera_v4l2_convert(camera_v4l2_fmt_find(V4L2_PIX_FMT_RGB24), rgb,
	                          sizeof(rgb), 2, 1, 0, 0, 0, 0, 0,
	                          &f) == OGM_OK,
	      "rgb24");
	CHECK(f.data[0] == 1 && f.data[5] == 252, "rgb values");
	camera_frame_clear(&f);
}

static void test_exposure_units(void)
{
	uint32_t a;

	/* the paper's bracket in 100 us units, wide range */
	CHECK(camera_v4l2_exposure_value(2500, 1, 2000000, 1, &a) == 25 &&
	              a == 2500,
	      "1/400");
	CHECK(camera_v4l2_exposure_value(20000, 1, 2000000, 1, &a) == 200,
	      "1/50");
	CHECK(camera_v4l2_exposure_value(15000000, 1, 2000000, 1, &a) ==
	                      150000 &&
	              a == 15000000,
	      "15 s");
	/* rounding to nearest */
	CHECK(camera_v4l2_exposure_value(149, 1, 100, 1, &a) == 1 && a == 100,
	      "149");
	CHECK(camera_v4l2_exposure_value(150, 1, 100, 1, &a) == 2 && a == 200,
	      "150");
	/* clamped to the control's range (a UVC camera's 5000 = 0.5 s) */
	CHECK(camera_v4l2_exposure_value(15000000, 3, 5000, 1, &a) == 5000 &&
	              a == 500000,
	      "clamp max");
	CHECK(camera_v4l2_exposure_value(10, 3, 5000, 1, &a) == 3 && a == 300,
	      "clamp min");
	/* step 5 from min 1: 25 -> 26 (nearest of 21, 26) */
	CHECK(camera_v4l2_exposure_value(2500, 1, 5000, 5, &a) == 26 &&
	              a == 2600,
	      "step %u", a);
	/* snapping never leaves the range */
	CHECK(camera_v4l2_exposure_value(10000000, 1, 10, 4, &a) == 9, "top");
}

static void test_policy(void)
{
	struct camera_v4l2_expctl none = {0, 0, 0}, ok = {1, 1, 1},
	                          abs_only = {0, 0, 1}, no_manual = {1, 0, 1};
	char msg[400];

	CHECK(camera_v4l2_exposure_policy(&ok, "/dev/video0", 0, msg,
	                                  sizeof(msg)) == OGM_OK &&
	              msg[0] == 0,
	      "ok");
	CHECK(camera_v4l2_exposure_policy(&abs_only, "/dev/video0", 0, msg,
	                                  sizeof(msg)) == OGM_OK,
	      "absolute without auto");
	CHECK(camera_v4l2_exposure_policy(&none, "/dev/video3", 0, msg,
	                                  sizeof(msg)) == OGM_ERR_NOT_SUPPORTED,
	      "refused");
	CHECK(strstr(msg, "/dev/video3") &&
	              strstr(msg, "V4L2_CID_EXPOSURE_ABSOLUTE") &&
	              strstr(msg, "refused") &&
	              strstr(msg, "allow_no_exposure_control"),
	      "message: %s", msg);
	CHECK(camera_v4l2_exposure_policy(&none, "/dev/video3", 1, msg,
	                                  sizeof(msg)) == OGM_OK,
	      "allowed");
	CHECK(strstr(msg, "nominal") && strstr(msg, "plan allows"),
	      "warning: %s", msg);
	CHECK(camera_v4l2_exposure_policy(&no_manual, "/dev/video1", 0, msg,
	                                  sizeof(msg)) == OGM_ERR_NOT_SUPPORTED,
	      "no manual mode");
	CHECK(strstr(msg, "V4L2_CID_EXPOSURE_AUTO"), "message: %s", msg);
}

static void test_rules(void)
{
	CHECK(camera_v4l2_seq_gap(5, 6) == 0, "consecutive");
	CHECK(camera_v4l2_seq_gap(5, 8) == 2, "two lost");
	CHECK(camera_v4l2_seq_gap(0xffffffffu, 0) == 0, "wrap");
	CHECK(camera_v4l2_seq_gap(0xfffffffeu, 1) == 2, "wrap gap");
	/* change at t=1 s, exposure 0.1 s, period 0.12 s, pipeline 2:
	 * trusted from 1.0 + 0.1 + 0.24 = 1.34 s */
	CHECK(camera_v4l2_may_be_stale(1339999, 1000000, 5, 100000, 120000, 2,
	                               1),
	      "just before");
	CHECK(!camera_v4l2_may_be_stale(1340000, 1000000, 5, 100000, 120000, 2,
	                                1),
	      "at");
	CHECK(camera_v4l2_may_be_stale(9000000, 1000000, 0, 100000, 120000, 2,
	                               1),
	      "min frames");
	CHECK(camera_v4l2_period_us(15000000, 50000, 33333) == 15050000,
	      "long");
	CHECK(camera_v4l2_period_us(2500, 1000, 33333) == 33333, "short");
}

static void test_dispatch(void)
{
	struct camera *cam = (struct camera *)0x1;
	struct camera_open_opts o = {0};
	struct camera_info info[8];
	size_t n = 99;

	CHECK(camera_open("bogus:x", &o, &cam) == OGM_ERR_INVAL &&
	              cam == (struct camera *)0x1,
	      "unknown scheme");
	CHECK(camera_open("v4l2:", &o, &cam) == OGM_ERR_INVAL, "no path");
	CHECK(camera_open("v4l2:/dev/does-not-exist", &o, &cam) ==
	              OGM_ERR_NODEV,
	      "no device");
	CHECK(camera_open("v4l2:/dev/null", &o, &cam) == OGM_ERR_NODEV,
	      "not v4l2");
	CHECK(camera_open("sim", &o, &cam) == OGM_ERR_NODEV, "sim w/o link");
	CHECK(camera_open("sim:x", &o, &cam) == OGM_ERR_INVAL, "sim path");
	CHECK(camera_open(NULL, &o, &cam) == OGM_ERR_INVAL, "NULL");
	/* libcamera without cameras (this machine, the VM): a clear
	 * NODEV, not a crash */
	CHECK(camera_open("libcamera:", &o, &cam) == OGM_ERR_NODEV,
	      "libcamera first");
	CHECK(camera_open("libcamera:/base/nothing", &o, &cam) == OGM_ERR_NODEV,
	      "libcamera id");
	CHECK(!strcmp(camera_lc_version(), LIBCAMERA_VERSION_STR),
	      "built against %s", camera_lc_version());
	/* listing must work (and say so) with no cameras at all */
	CHECK(camera_list(info, 8, &n) == OGM_OK, "list");
	CHECK(n < 99, "count set: %zu", n);
	CHECK(camera_list(NULL, 0, &n) == OGM_OK, "count only");
	CHECK(camera_list(NULL, 1, &n) == OGM_ERR_INVAL, "bad args");
	camera_free(NULL);
	camera_frame_clear(NULL);
}

int main(void)
{
	test_formats();
	test_grey();
	test_y12();
	test_bayer();
	test_yuyv_rgb();
	test_exposure_units();
	test_policy();
	test_rules();
	test_dispatch();
	return check_report();
}
