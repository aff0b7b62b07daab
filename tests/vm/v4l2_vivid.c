/* v4l2_vivid.c - VM test: the host's V4L2 backend against the kernel's
 * vivid driver
 *
 * Lists the device, refuses it without exposure control unless allowed,
 * negotiates a format, streams with mmap, checks sequence numbers and
 * timestamps, survives a timeout, and ends cleanly when the device is
 * disconnected under it (vivid's "Disconnect" control simulates an unplug).
 * Usage: v4l2_vivid /dev/videoN   (inside tests/vm, vivid loaded)
 */
#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include "camera/camera.h"
#include "ogm_err.h"

#include "../check.h"

#define FRAMES 12

/* Presses vivid's "Disconnect" button control: the driver then behaves
 * as an unplugged device (every ioctl and dequeue fails with ENODEV). */
static int vivid_disconnect(const char *node)
{
	struct v4l2_queryctrl q = {.id = V4L2_CTRL_FLAG_NEXT_CTRL};
	int fd = open(node, O_RDWR), found = 0;

	if (fd < 0)
		return -1;
	while (!ioctl(fd, VIDIOC_QUERYCTRL, &q)) {
		if (!strcmp((char *)q.name, "Disconnect")) {
			found = 1;
			break;
		}
		q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
	}
	int r = -1;
	if (found) {
		struct v4l2_control c = {.id = q.id, .value = 1};
		r = ioctl(fd, VIDIOC_S_CTRL, &c);
	}
	close(fd);
	return r;
}

int main(int argc, char **argv)
{
	const char *node = argc > 1 ? argv[1] : "/dev/video0";
	char uri[128];
	struct camera_info list[16], info;
	size_t n = 0;
	struct camera *cam = NULL;
	struct camera_open_opts opts = {0};
	char why[256] = "";
	int err;

	snprintf(uri, sizeof(uri), "v4l2:%s", node);

	/* 1. Listed, as a V4L2 device of the vivid driver. */
	CHECK(camera_list(list, 16, &n) == OGM_OK, "camera_list");
	int listed = 0;
	for (size_t i = 0; i < n && i < 16; i++) {
		printf("v4l2_vivid: listed %s (%s, %s)\n", list[i].uri,
		       list[i].name, list[i].driver);
		if (!strcmp(list[i].uri, uri))
			listed = 1;
	}
	CHECK(listed, "%s not listed", uri);

	/* 2. vivid has no manual exposure: refused unless the plan allows. */
	err = camera_open(uri, &opts, &cam, why, sizeof why);
	CHECK(err == OGM_ERR_NOT_SUPPORTED && !cam,
	      "open without exposure control: %s", ogm_errname(err));
	CHECK(strstr(why, node) != NULL, "the reason names the node: %s", why);
	opts.allow_no_exposure_control = 1;
	err = camera_open(uri, &opts, &cam, why, sizeof why);
	CHECK(err == OGM_OK && cam, "open allowed: %s %s", ogm_errname(err),
	      why);
	if (!cam)
		return 1;
	CHECK(camera_get_info(cam, &info) == OGM_OK, "info");
	CHECK(!info.has_exposure_control, "vivid claims exposure control");

	/* 3. Negotiate a small RGB frame and stream. The exposure is nominal
	 * on vivid, but a capture needs one set, as in every bracket. */
	uint32_t actual = 0;
	err = camera_set_exposure(cam, 10000, &actual);
	CHECK(err == OGM_OK, "set_exposure: %s", ogm_errname(err));
	err = camera_set_format(cam, CAMERA_FMT_RGB);
	CHECK(err == OGM_OK, "set_format RGB: %s", ogm_errname(err));
	err = camera_set_roi(cam, UINT32_MAX, UINT32_MAX, 320, 240);
	CHECK(err == OGM_OK, "set_roi: %s", ogm_errname(err));
	uint32_t last_seq = 0;
	int64_t last_ts = 0;
	for (int i = 0; i < FRAMES; i++) {
		struct camera_frame f = {0};
		err = camera_capture(cam, &f);
		CHECK(err == OGM_OK, "capture %d: %s", i, ogm_errname(err));
		if (err)
			break;
		CHECK(f.width == 320 && f.height == 240 && f.channels == 3,
		      "frame %ux%ux%u", f.width, f.height, f.channels);
		if (i > 0) {
			CHECK(f.driver_seq > last_seq, "seq %u after %u",
			      f.driver_seq, last_seq);
			CHECK(f.timestamp_us > last_ts,
			      "timestamp %lld after %lld",
			      (long long)f.timestamp_us, (long long)last_ts);
		}
		/* vivid's test pattern is not black: the data is real. */
		uint64_t sum = 0;
		for (size_t k = 0; k < (size_t)f.width * f.height * 3; k++)
			sum += f.data[k];
		CHECK(sum > 0, "frame %d is all zero", i);
		printf("v4l2_vivid: frame %d seq %u driver_seq %u t %lld us\n",
		       i, f.seq, f.driver_seq, (long long)f.timestamp_us);
		last_seq = f.driver_seq;
		last_ts = f.timestamp_us;
		camera_frame_clear(&f);
	}
	struct camera_stats st;
	camera_get_stats(cam, &st);
	printf("v4l2_vivid: %llu frames, %llu drops, %llu discarded\n",
	       (unsigned long long)st.frames, (unsigned long long)st.drops,
	       (unsigned long long)st.discarded);
	CHECK(st.frames >= FRAMES, "stats.frames %llu",
	      (unsigned long long)st.frames);

	/* 4. A timeout is reported as such, and streaming goes on after it. */
	struct camera_arming arm = {
	        .seq = 1, .exposure_us = 10000, .mode = CAMERA_TRIGGER_NONE};
	struct camera_frame f = {0};
	CHECK(camera_arm(cam, &arm) == OGM_OK, "arm");
	err = camera_wait_frame(cam, 1, &f);
	CHECK(err == OGM_ERR_TIMEOUT, "1 us wait: %s", ogm_errname(err));
	camera_frame_clear(&f);
	err = camera_capture(cam, &f);
	CHECK(err == OGM_OK, "capture after timeout: %s", ogm_errname(err));
	camera_frame_clear(&f);

	/* 5. Unplug under a streaming handle: an error, not a crash or hang. */
	CHECK(vivid_disconnect(node) == 0, "vivid Disconnect control: %s",
	      strerror(errno));
	err = camera_capture(cam, &f);
	CHECK(err == OGM_ERR_DISCONNECTED || err == OGM_ERR_NODEV,
	      "capture after disconnect: %s", ogm_errname(err));
	camera_frame_clear(&f);
	camera_free(cam);

	printf("v4l2_vivid: %s\n", check_failures ? "FAILED" : "ok");
	return check_report();
}
