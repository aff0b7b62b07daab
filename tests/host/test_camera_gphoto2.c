/* test_camera_gphoto2.c - the gphoto2 backend (camera/camera_gphoto2.c)
 * against ogm-sim's PTP/IP camera (hil/ptpcam.c)
 *
 * Peer-implementation test: everything between the backend and our
 * responder is libgphoto2 2.5.30 (its ptp2 camlib and ptpip port, loaded
 * with dlopen as on any system) and LibRaw decodes the files: neither is
 * ours. Modes (one ogm-sim each):
 *   soft      open (test exposure, RAW size), controls = the widget tree,
 *             speed snapping and its limits, software release, frames
 *             linear in exposure, ROI, ISO as gain; the host's clock is
 *             the sim's (the rig's time moves in its WAITs)
 *   external  the controller's trigger pin releases the camera (remote
 *             release) while the host's clock is the sim's virtual time
 *   busy      InitiateCapture answered DeviceBusy: retried within the bound,
 *             and beyond it OGM_ERR_BUSY
 *   drop      the camera is unplugged at a release: OGM_ERR_DISCONNECTED,
 *             and it stays so; plugged in again it reopens
 *   jpeg      a JPEG-only camera: no RAW, frames non-linear 8-bit
 *   corrupt   a truncated file: OGM_ERR_FORMAT, the next frame is fine
 * The fault modes use no host clock: ogm-sim runs the rig through a
 * software-released exposure itself, as for a bare gphoto2 client.
 *
 *   test_camera_gphoto2 PATH-TO-OGM-SIM MODE
 */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "camera/camera.h"
#include "link/clock.h"
#include "link/ctrl.h"
#include "link/simlink.h"
#include "ogm_err.h"
#include "ogm_msg.h"
#include "rig/rig.h"

static char msg[512];
#define CHECK_DETAIL msg
#include "../check.h"

struct env {
	pid_t pid;
	char dir[64], link[128], ep[128];
	int port;
	char uri[64];
	struct simlink *sl;
	struct clock *clk;
	struct ctrl *ct;
	struct camera *cam;
};

/* A TCP port on 127.0.0.1 that nobody listens on now, or -1. */
static int free_port(void)
{
	struct sockaddr_in a = {.sin_family = AF_INET};
	socklen_t n = sizeof(a);
	int fd = socket(AF_INET, SOCK_STREAM, 0), port = -1;

	a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	if (fd >= 0 && !bind(fd, (struct sockaddr *)&a, sizeof(a)) &&
	    !getsockname(fd, (struct sockaddr *)&a, &n))
		port = ntohs(a.sin_port);
	if (fd >= 0)
		close(fd);
	return port;
}

/* ogm-sim serve with a PTP/IP camera of 32x24 superpixels. */
static int start_sim(struct env *e, const char *sim, const char *extra1,
                     const char *extra2)
{
	char port[16];

	if (check_tmpdir(e->dir, sizeof(e->dir), "ogm-test-gphoto2"))
		return -1;
	snprintf(e->link, sizeof(e->link), "%s/link", e->dir);
	snprintf(e->ep, sizeof(e->ep), "%s/ep", e->dir);
	e->port = free_port();
	if (e->port < 0)
		return -1;
	snprintf(port, sizeof(port), "%d", e->port);
	snprintf(e->uri, sizeof(e->uri), "gphoto2:ptpip:127.0.0.1:%d", e->port);
	e->pid = fork();
	if (e->pid == 0) {
		execl(sim, sim, "serve", "--link", e->link, "--socket", e->ep,
		      "-W", "64", "-H", "48", "--ptpip", port, "--ptp-size",
		      "32x24", extra1 ? extra1 : "--seed",
		      extra1 ? extra2 : "1", (char *)NULL);
		_exit(127);
	}
	for (int i = 0; i < 500; i++) {
		struct stat sb;
		if (!stat(e->ep, &sb) && !stat(e->link, &sb))
			return 0;
		usleep(10000);
	}
	return -1;
}

static void stop_sim(struct env *e)
{
	int status;

	camera_free(e->cam);
	ctrl_free(e->ct);
	clock_free(e->clk);
	simlink_free(e->sl);
	if (e->pid > 0) {
		kill(e->pid, SIGTERM);
		waitpid(e->pid, &status, 0);
	}
	check_rmtree(e->dir);
}

/* Open without a host clock: ogm-sim runs its rig for the camera. */
static int open_cam(struct env *e)
{
	struct camera_open_opts co = {.clock = e->clk, .sim = e->sl};
	int err = camera_open(e->uri, &co, &e->cam, msg, sizeof(msg));
	return err;
}

static double mean(const struct camera_frame *f, int c)
{
	double s = 0;
	size_t n = (size_t)f->width * f->height;
	for (size_t i = 0; i < n; i++)
		s += f->data[i * f->channels + (size_t)c];
	return s / n;
}

static int capture(struct env *e, uint32_t us, struct camera_frame *f)
{
	uint32_t actual;
	int err = camera_set_exposure(e->cam, us, &actual);
	if (!err)
		err = camera_capture(e->cam, f);
	snprintf(msg, sizeof(msg), "%s", camera_errmsg(e->cam));
	return err;
}

static const struct camera_control *find(const struct camera_control *c,
                                         size_t n, const char *name)
{
	for (size_t i = 0; i < n; i++)
		if (!strcmp(c[i].name, name))
			return &c[i];
	return NULL;
}

static void check_info_and_controls(struct env *e)
{
	static struct camera_control ctl[64];
	struct camera_control one;
	struct camera_info in;
	size_t n = 0;

	CHECK(camera_get_info(e->cam, &in) == OGM_OK);
	CHECK(!strcmp(in.driver, "gphoto2") && in.has_raw &&
	      in.has_exposure_control && in.has_hw_trigger);
	CHECK(in.max_width == 32 && in.max_height == 24, "%ux%u", in.max_width,
	      in.max_height);
	CHECK(!strcmp(in.formats, "RAW:64x48"), "formats '%s'", in.formats);
	CHECK(in.min_exposure_us == 500 && in.max_exposure_us == 30000000,
	      "%u..%u us", in.min_exposure_us, in.max_exposure_us);
	CHECK(in.min_gain == 1 && in.max_gain == 16, "gain %g..%g", in.min_gain,
	      in.max_gain);
	CHECK(!strcmp(in.serial, "SIMPTP0001"), "serial '%s'", in.serial);
	/* the simulator's 14-bit sensor: black 256, full well at 16256 */
	CHECK(in.sensor.black_level_dn == 256 &&
	              in.sensor.white_level_dn == 16256,
	      "black %g white %g", in.sensor.black_level_dn,
	      in.sensor.white_level_dn);
	CHECK(camera_controls(e->cam, ctl, 64, &n) == OGM_OK);
	const struct camera_control *s =
	        find(ctl, n < 64 ? n : 64, "shutterspeed");
	CHECK(s && s->type == CAMERA_CTRL_ENUM && s->writable &&
	      strstr(s->choices, "\n") && !strcmp(s->unit, "s"));
	CHECK(find(ctl, n < 64 ? n : 64, "iso") != NULL);
	CHECK(camera_get_control(e->cam, "iso", &one) == OGM_OK &&
	              !strcmp(one.value, "100"),
	      "iso '%s'", one.value);
	CHECK(camera_get_control(e->cam, "no-such", &one) == OGM_ERR_NOT_FOUND);
	CHECK(camera_set_control(e->cam, "iso", "150") == OGM_ERR_RANGE);
	CHECK(camera_set_control(e->cam, "iso", "200") == OGM_OK);
	CHECK(camera_get_control(e->cam, "iso", &one) == OGM_OK &&
	              !strcmp(one.value, "200"),
	      "iso '%s'", one.value);
	CHECK(camera_set_control(e->cam, "iso", "100") == OGM_OK);
}

/* The plan's times snap to the camera's speeds, within a third of a stop
 * beyond its ends; what it reads back is what is recorded. */
static void check_snapping(struct env *e)
{
	static const uint32_t ask[] = {2500, 2600,     800000, 15000000,
	                               450,  31000000, 1100000};
	static const uint32_t get[] = {2500, 2500,     800000, 15000000,
	                               500,  30000000, 1000000};
	uint32_t a = 0;

	for (size_t i = 0; i < sizeof(ask) / sizeof(ask[0]); i++) {
		CHECK(camera_set_exposure(e->cam, ask[i], &a) == OGM_OK &&
		              a == get[i],
		      "%u us -> %u, expected %u", ask[i], a, get[i]);
	}
	CHECK(camera_set_exposure(e->cam, 300, &a) == OGM_ERR_RANGE);
	CHECK(camera_set_exposure(e->cam, 45000000, &a) == OGM_ERR_RANGE);
	CHECK(strstr(camera_errmsg(e->cam), "bulb") != NULL, "%s",
	      camera_errmsg(e->cam));
}

static void run_soft(struct env *e)
{
	struct camera_frame f1 = {0}, f2 = {0};
	struct camera_info in;

	check_info_and_controls(e);
	check_snapping(e);
	camera_get_info(e->cam, &in);
	CHECK(capture(e, 20000, &f1) == OGM_OK);
	CHECK(capture(e, 40000, &f2) == OGM_OK);
	if (f1.data && f2.data) {
		CHECK(f1.exposure_us == 20000 && f2.exposure_us == 40000 &&
		      f1.exposure_reported &&
		      f1.encoding == CAMERA_ENC_LINEAR && f1.channels == 3 &&
		      f1.width == 32 && f1.height == 24);
		for (int c = 0; c < 3; c++) {
			double b = in.sensor.black_level_dn;
			double r = (mean(&f2, c) - b) / (mean(&f1, c) - b);
			/* shot noise of ~2000 e- over 768 pixels: 0.1% */
			CHECK(r > 1.98 && r < 2.02, "channel %d: %.4f x", c, r);
			CHECK(mean(&f1, c) - b > 500, "channel %d: %.1f DN", c,
			      mean(&f1, c) - b);
		}
	}
	camera_frame_clear(&f1);
	camera_frame_clear(&f2);
	CHECK(camera_set_roi(e->cam, 4, 2, 8, 6) == OGM_OK);
	CHECK(capture(e, 20000, &f1) == OGM_OK && f1.width == 8 &&
	      f1.height == 6);
	camera_frame_clear(&f1);
	CHECK(camera_set_gain(e->cam, 4) == OGM_OK);
	CHECK(camera_set_gain(e->cam, 3) == OGM_ERR_RANGE);
	CHECK(camera_set_format(e->cam, CAMERA_FMT_YUYV) ==
	      OGM_ERR_NOT_SUPPORTED);
}

/* The host's clock becomes the sim's, the controller opens the light
 * shutter, then the camera opens. */
static int connect_rig(struct env *e)
{
	static struct rig rig;
	char spec[160];

	CHECK(simlink_open(e->ep, &e->sl, NULL, 0) == OGM_OK);
	if (!e->sl)
		return -1;
	e->clk = clock_new_sim(e->sl);
	rig_defaults(&rig);
	snprintf(spec, sizeof(spec), "sim:%s", e->link);
	CHECK(e->clk &&
	      ctrl_open(spec, &rig, e->clk, &e->ct, NULL, 0) == OGM_OK);
	if (!e->ct)
		return -1;
	CHECK(ctrl_shutter(e->ct, 1) == OGM_OK);
	CHECK(open_cam(e) == OGM_OK, "open: %s", msg);
	return e->cam ? 0 : -1;
}

/* The controller fires the trigger pin (remote release). */
static void run_external(struct env *e)
{
	struct camera_frame f = {0};
	struct ogm_msg done;
	int err;

	if (connect_rig(e))
		return;
	for (uint32_t k = 0; k < 2; k++) {
		uint32_t exp = k ? 125000 : 2500;
		struct camera_arming arm = {100 + k, exp, CAMERA_TRIGGER_PULSE};
		uint64_t t0;
		CHECK(camera_arm(e->cam, &arm) == OGM_OK);
		/* armed, nothing fired: no frame (no software release) */
		CHECK(camera_wait_frame(e->cam, 500000, &f) == OGM_ERR_TIMEOUT);
		t0 = clock_now_us(e->clk);
		CHECK(camera_arm(e->cam, &arm) == OGM_OK);
		err = ctrl_trigger(e->ct, arm.seq, OGM_TRIG_PULSE, exp, 0);
		CHECK(err == OGM_OK, "trigger: %s", ogm_strerror(err));
		do
			err = ctrl_wait_event(
			        e->ct, OGM_MSG_ID_trigger_done, &done,
			        clock_now_us(e->clk) + exp + 5000000);
		while (!err && done.u.trigger_done.token != arm.seq);
		CHECK(err == OGM_OK);
		err = camera_wait_frame(
		        e->cam, camera_frame_timeout_us(e->cam, exp), &f);
		snprintf(msg, sizeof(msg), "%s", camera_errmsg(e->cam));
		CHECK(err == OGM_OK && f.seq == arm.seq && f.exposure_us == exp,
		      "frame %u, %u us", f.seq, f.exposure_us);
		/* the exposure took its time on the rig's clock */
		CHECK(clock_now_us(e->clk) - t0 >= exp, "%llu us",
		      (unsigned long long)(clock_now_us(e->clk) - t0));
		camera_frame_clear(&f);
	}
}

static void run_faults(struct env *e, const char *mode)
{
	struct camera_frame f = {0};
	struct camera_info in;
	int err;

	if (!strcmp(mode, "busy50")) {
		CHECK(open_cam(e) == OGM_ERR_BUSY, "open: %s", msg);
		return;
	}
	err = open_cam(e);
	CHECK(err == OGM_OK, "open: %s", msg);
	if (!e->cam)
		return;
	camera_get_info(e->cam, &in);
	if (!strcmp(mode, "busy")) {
		CHECK(capture(e, 20000, &f) == OGM_OK);
	} else if (!strcmp(mode, "drop")) {
		CHECK(capture(e, 20000, &f) == OGM_ERR_DISCONNECTED);
		CHECK(capture(e, 20000, &f) == OGM_ERR_DISCONNECTED);
		/* plugged in again after 3 s: reopened, it works */
		camera_free(e->cam);
		e->cam = NULL;
		sleep(4);
		CHECK(open_cam(e) == OGM_OK, "reopen: %s", msg);
		if (e->cam)
			CHECK(capture(e, 20000, &f) == OGM_OK);
	} else if (!strcmp(mode, "jpeg")) {
		CHECK(!in.has_raw && !strcmp(in.formats, "JPEG:32x24"),
		      "formats '%s'", in.formats);
		CHECK(capture(e, 20000, &f) == OGM_OK &&
		      f.encoding == CAMERA_ENC_NONLINEAR && f.bit_depth == 8 &&
		      f.width == 32);
		CHECK(camera_set_format(e->cam, CAMERA_FMT_BAYER) ==
		      OGM_ERR_NOT_SUPPORTED);
	} else if (!strcmp(mode, "corrupt")) {
		CHECK(capture(e, 20000, &f) == OGM_ERR_FORMAT);
		camera_frame_clear(&f);
		CHECK(capture(e, 20000, &f) == OGM_OK);
	}
	camera_frame_clear(&f);
}

int main(int argc, char **argv)
{
	struct env e = {0};
	const char *mode = argc == 3 ? argv[2] : "";
	const char *x1 = NULL, *x2 = NULL;

	if (argc != 3)
		return 2;
	if (!strcmp(mode, "busy")) /* the test exposure at open gets them */
		x1 = "--ptp-fault", x2 = "busy:3";
	else if (!strcmp(mode, "busy50"))
		x1 = "--ptp-fault", x2 = "busy:50";
	else if (!strcmp(mode, "drop"))
		x1 = "--ptp-fault", x2 = "drop:2";
	else if (!strcmp(mode, "corrupt"))
		x1 = "--ptp-fault", x2 = "corrupt:2";
	else if (!strcmp(mode, "jpeg"))
		x1 = "--ptp-jpeg", x2 = NULL;
	if (start_sim(&e, argv[1], x1, x2)) {
		CHECK(0, "ogm-sim did not start");
		stop_sim(&e);
		return check_report();
	}
	if (!strcmp(mode, "external")) {
		run_external(&e);
	} else if (!strcmp(mode, "soft")) {
		if (!connect_rig(&e))
			run_soft(&e);
	} else {
		run_faults(&e, mode);
	}
	stop_sim(&e);
	return check_report();
}
