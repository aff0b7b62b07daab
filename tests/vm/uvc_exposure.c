/* uvc_exposure.c - VM test: exposure changes through the V4L2 backend on
 * uvcvideo, against the simulator's truth
 *
 * Peer-implementation test: the kernel's uvcvideo between ogm's V4L2
 * backend and ogm-sim's UVC camera (tests/vm/uvc.sh starts both). With a
 * camera of --uvc-latency N, an exposure change shows in the image only N
 * frames later: the backend must discard those frames (never return one
 * from before the change), which the frame level says (the scene is
 * static, so the signal above the sensor's black level of 1024 DN scales
 * with the exposure) and the truth file (--uvc-truth: what each frame
 * really had) confirms. With --uvc-fault ignore-exposure the camera
 * reports every exposure set but keeps its own: the backend must notice
 * and fail with OGM_ERR_CAMERA.
 *
 *   vm_uvc_exposure /dev/videoN TRUTH.csv LATENCY [ignored|grey]
 *   vm_uvc_exposure libcamera:ID TRUTH.csv LATENCY [grey]
 *
 * A camera URI instead of a node runs the same checks through that
 * backend (tests/vm/libcamera.sh: libcamera's UVC pipeline on uvcvideo).
 * `grey` negotiates the grey family first (the camera's Y16: libcamera
 * 0.3's R16), and the truth file must show Y16 frames.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"
#include "ogm_err.h"

#include "../check.h"

#define BLACK 1024.0 /* hil/uvcdev.h: the raw formats' black level */

static double green_signal(const struct camera_frame *f)
{
	double sum = 0;
	size_t n = (size_t)f->width * f->height;

	for (size_t i = 0; i < n; i++)
		sum += f->data[i * f->channels + (f->channels == 3)];
	return sum / (double)n - BLACK;
}

/* Set the exposure, take a frame, return its signal (or -1 and the
 * error in *err). */
static double take(struct camera *cam, uint32_t us, int *err)
{
	struct camera_frame f = {0};
	uint32_t actual = 0;
	double s = -1;

	*err = camera_set_exposure(cam, us, &actual);
	if (!*err)
		*err = camera_capture(cam, &f);
	if (!*err) {
		s = green_signal(&f);
		printf("exposure %u us (read back %u): signal %.1f DN, %u "
		       "channel(s)\n",
		       us, f.exposure_us, s, f.channels);
		CHECK(f.exposure_us == actual && actual == us,
		      "frame records the read-back exposure %u", f.exposure_us);
	} else {
		printf("exposure %u us: %s\n", us, camera_errmsg(cam));
	}
	camera_frame_clear(&f);
	return s;
}

/* Truth rows with requested_us == req: how many had exposure_us == had
 * (and format fmt, unless NULL). */
static int truth_count(const char *path, unsigned req, unsigned had,
                       const char *want_fmt)
{
	char line[256];
	unsigned long long fr;
	char fmt[16];
	unsigned w, h, e, r;
	double g;
	int n = 0;
	FILE *f = fopen(path, "r");

	if (!f)
		return -1;
	while (fgets(line, sizeof line, f))
		if (sscanf(line, "%llu,%15[^,],%u,%u,%u,%lf,%u", &fr, fmt, &w,
		           &h, &e, &g, &r) == 7 &&
		    r == req && e == had &&
		    (!want_fmt || !strcmp(fmt, want_fmt)))
			n++;
	fclose(f);
	return n;
}

int main(int argc, char **argv)
{
	char uri[160], why[400];
	struct camera *cam = NULL;
	struct camera_open_opts o = {0};
	struct camera_stats st;
	int err, latency, ignored, grey;
	double s1, s2, s3;

	if (argc < 4) {
		fprintf(stderr,
		        "usage: %s /dev/videoN|URI TRUTH LATENCY "
		        "[ignored|grey]\n",
		        argv[0]);
		return 2;
	}
	latency = atoi(argv[3]);
	ignored = argc > 4 && !strcmp(argv[4], "ignored");
	grey = argc > 4 && !strcmp(argv[4], "grey");
	snprintf(uri, sizeof uri, "%s%s",
	         strchr(argv[1], ':') ? "" : "v4l2:", argv[1]);
	err = camera_open(uri, &o, &cam, why, sizeof why);
	CHECK(!err, "open %s: %s", uri, why);
	if (err)
		return check_report();
	if (grey) {
		err = camera_set_format(cam, CAMERA_FMT_GREY);
		CHECK(!err, "the grey format: %s",
		      err ? camera_errmsg(cam) : "negotiated");
		if (err) {
			camera_free(cam);
			return check_report();
		}
	}
	s1 = take(cam, 8000, &err);
	CHECK(!err && s1 > 1000, "a lit frame at 8 ms (%.0f DN)", s1);
	s2 = take(cam, 32000, &err);
	if (ignored) {
		CHECK(err == OGM_ERR_CAMERA && strstr(camera_errmsg(cam),
		                                      "ignored the exposure"),
		      "the backend notices the ignored change (%s: %s)",
		      ogm_strerror(err), camera_errmsg(cam));
		CHECK(truth_count(argv[2], 32000, 8000, NULL) == 0 &&
		              truth_count(argv[2], 32000, 10000, NULL) > 0,
		      "truth: the camera kept its 10 ms while 32 ms was set");
		camera_free(cam);
		return check_report();
	}
	CHECK(!err && s2 > 0 && s2 / s1 > 3.8 && s2 / s1 < 4.2,
	      "32 ms frame has 4x the 8 ms signal (%.3f): not a frame from "
	      "before the change",
	      s2 / s1);
	s3 = take(cam, 8000, &err);
	CHECK(!err && s3 / s1 > 0.95 && s3 / s1 < 1.05,
	      "back at 8 ms: the 8 ms signal again (%.3f)", s3 / s1);
	camera_get_stats(cam, &st);
	printf("frames %llu, discarded %llu, drops %llu\n",
	       (unsigned long long)st.frames, (unsigned long long)st.discarded,
	       (unsigned long long)st.drops);
	/* the latency frames existed (truth) and were thrown away */
	CHECK(truth_count(argv[2], 32000, 8000, NULL) >= latency,
	      "truth: %d frame(s) still at 8 ms after 32 ms was set",
	      truth_count(argv[2], 32000, 8000, NULL));
	if (grey) {
		int y16 = truth_count(argv[2], 32000, 32000, "Y16");
		printf("truth: %d Y16 frame(s) at 32 ms\n", y16);
		CHECK(y16 > 0, "truth: the 32 ms frames were Y16");
	}
	CHECK(st.discarded >= 2 * (unsigned)latency,
	      "discarded %llu >= 2 x latency",
	      (unsigned long long)st.discarded);
	camera_free(cam);
	return check_report();
}
