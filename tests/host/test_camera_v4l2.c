/* test_camera_v4l2.c - the V4L2 backend's device-free paths (exposure
 * units, the refusal rule, drop/stale rules) and the camera dispatch's
 * argument handling. Pixel formats: test_camera_pixfmt.c. Against a real
 * kernel driver: tests/vm (vivid). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <linux/videodev2.h>

#include "camera/camera.h"
#include "camera/camera_libcamera.h" // camera_libcamera_version
#include "camera/camera_v4l2.h"
#include "ogm_err.h"
#include "../check.h"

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
	char m[256];

	CHECK(camera_open("bogus:x", &o, &cam, m, sizeof m) == OGM_ERR_INVAL &&
	              cam == (struct camera *)0x1,
	      "unknown scheme");
	CHECK(strstr(m, "unknown camera 'bogus:x'"), "why: %s", m);
	CHECK(camera_open("v4l2:", &o, &cam, NULL, 0) == OGM_ERR_INVAL,
	      "no path");
	CHECK(camera_open("v4l2:/dev/does-not-exist", &o, &cam, m, sizeof m) ==
	              OGM_ERR_NODEV,
	      "no device");
	CHECK(strstr(m, "/dev/does-not-exist"), "why: %s", m);
	CHECK(camera_open("v4l2:/dev/null", &o, &cam, m, sizeof m) ==
	              OGM_ERR_NODEV,
	      "not v4l2");
	CHECK(strstr(m, "not a V4L2 device"), "why: %s", m);
	CHECK(camera_open("sim", &o, &cam, NULL, 0) == OGM_ERR_NODEV,
	      "sim w/o link");
	CHECK(camera_open("sim:x", &o, &cam, NULL, 0) == OGM_ERR_INVAL,
	      "sim path");
	CHECK(camera_open(NULL, &o, &cam, NULL, 0) == OGM_ERR_INVAL, "NULL");
	/* libcamera without cameras (this machine, the VM): a clear
	 * NODEV, not a crash */
	CHECK(camera_open("libcamera:", &o, &cam, NULL, 0) == OGM_ERR_NODEV,
	      "libcamera first");
	CHECK(camera_open("libcamera:/base/nothing", &o, &cam, NULL, 0) ==
	              OGM_ERR_NODEV,
	      "libcamera id");
	CHECK(!strcmp(camera_libcamera_version(), LIBCAMERA_VERSION_STR),
	      "built against %s", camera_libcamera_version());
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
	test_exposure_units();
	test_policy();
	test_rules();
	test_dispatch();
	return check_report();
}
