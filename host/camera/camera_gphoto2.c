/* camera_gphoto2.c - DSLR and mirrorless cameras through libgphoto2, RAW
 * files decoded linearly by rawdecode.c
 *
 * URIs (camera.h):
 *   "gphoto2:"                    the first camera libgphoto2 detects (USB)
 *   "gphoto2:usb:BUS,DEV"         a USB camera as `gphoto2 --auto-detect`
 *                                 names its port ("usb:001,005"; the
 *                                 kernel numbers it anew at each plugging)
 *   "gphoto2:ptpip:HOST[:PORT]"   a PTP/IP camera (port 15740 default)
 * The camera driver (camlib) comes from libgphoto2's abilities list: the
 * model auto-detection names for USB, "PTP/IP Camera" for PTP/IP.
 *
 * Exposure is the camera's `shutterspeed` widget: a requested time snaps
 * to the nearest speed the camera offers (in stops), within a third of a
 * stop of the shortest/longest; the speed read back is what each frame
 * records. Bulb (longer than the longest speed) is refused: libgphoto2
 * has bulb only as vendor extensions, which nothing here can test. ISO is
 * the gain (gain 1 = the lowest ISO offered); the `expprogram` widget, if
 * the camera has one, must be (or be set to) manual.
 *
 * Frames: the camera writes a file; the backend downloads it, deletes it
 * from the camera and decodes it. RAW files give linear superpixels
 * (rawdecode.h, the file's black level replaced by a pedestal that the
 * sensor model reports as black level); a camera that only writes JPEG
 * gives CAMERA_ENC_NONLINEAR 8-bit RGB (through a response curve only).
 * Opening the camera takes one exposure to learn the file format and the
 * size (a DSLR reports neither before it wrote a file) and deletes it.
 *
 * Releases: arm(NONE) is a software release (PTP InitiateCapture through
 * gp_camera_trigger_capture); arm(PULSE) expects the controller's trigger
 * output on the camera's remote-release input, the camera exposing with
 * its set speed. Either way the frame is the next file-added event.
 * Waiting polls libgphoto2's events between short waits on the host clock,
 * so with ogm-sim the rig's virtual time moves while the camera works.
 * A busy camera is retried BUSY_TRIES times; an I/O error (cable pulled)
 * is OGM_ERR_DISCONNECTED and stays so until the camera is reopened.
 */
#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <glob.h>
#include <limits.h>
#include <math.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gphoto2/gphoto2.h>
#include <jpeglib.h>

#include "camera/internal.h"
#include "camera/pixfmt.h"    // pixfmt_sensor_default
#include "camera/rawdecode.h" // rawdecode_frame
#include "link/clock.h"       // clock_now_us, clock_wait, clock_sleep_us
#include "util/log.h"
#include "ogm_err.h"

#define SPEEDS_MAX 128
#define BUSY_TRIES 10        /* busy/not-ready answers before giving up */
#define BUSY_PAUSE_US 200000 /* between them */
#define POLL_STEP_US 20000   /* host-clock wait between event polls */
#define THIRD_STOP 1.26      /* 2^(1/3): snapping tolerance at the ends */

struct gp2 {
	Camera *cam;
	GPContext *ctx;
	char port[128];  /* libgphoto2 port path */
	char model[96];  /* abilities model name */
	char gperr[256]; /* libgphoto2's last error text */
	int gone;        /* disconnected: every call fails */
	/* shutterspeed widget: choices and their times */
	size_t nspeeds;
	char speed_text[SPEEDS_MAX][24];
	uint32_t speed_us[SPEEDS_MAX];
	uint32_t cur_us; /* speed set now (read back), 0 unknown */
	int has_bulb;
	int have_iso;
	double iso_base; /* lowest numeric ISO choice */
	/* what the camera writes */
	int jpeg_only;
	uint32_t pedestal; /* black level of the delivered frames */
	uint32_t roi_x, roi_y, roi_w, roi_h;
	/* the arm */
	int armed;
	struct camera_arming arm;
	uint32_t frames;
};

/* libgphoto2 reports errors through the context; keep the last one. */
static void on_gp_error(GPContext *ctx, const char *text, void *data)
{
	struct gp2 *g = data;
	(void)ctx;
	snprintf(g->gperr, sizeof(g->gperr), "%s", text);
}

static int is_io_error(int r)
{
	return r == GP_ERROR_IO || r == GP_ERROR_IO_READ ||
	       r == GP_ERROR_IO_WRITE || r == GP_ERROR_IO_USB_FIND ||
	       r == GP_ERROR_IO_USB_CLAIM || r == GP_ERROR_IO_INIT ||
	       r == GP_ERROR_TIMEOUT || r == GP_ERROR_IO_LOCK;
}

/* A libgphoto2 result as our error, with its text, in the handle. */
static int gp_fail(struct camera *cam, int r, const char *what)
{
	struct gp2 *g = cam->priv;
	int err = r == GP_ERROR_CAMERA_BUSY       ? OGM_ERR_BUSY
	          : r == GP_ERROR_NOT_SUPPORTED   ? OGM_ERR_NOT_SUPPORTED
	          : r == GP_ERROR_BAD_PARAMETERS  ? OGM_ERR_INVAL
	          : r == GP_ERROR_MODEL_NOT_FOUND ? OGM_ERR_NODEV
	          : is_io_error(r)                ? OGM_ERR_DISCONNECTED
	                                          : OGM_ERR_CAMERA;

	if (err == OGM_ERR_DISCONNECTED)
		g->gone = 1;
	return camera_fail(cam, err, "gphoto2: %s: %s: %s%s%s", g->port, what,
	                   gp_result_as_string(r), g->gperr[0] ? ": " : "",
	                   g->gperr);
}

/* Whether the camera still answers at its port: for PTP/IP a TCP
 * connection is accepted, for USB autodetection still lists the port.
 * (Not a second gp_camera_init: a failing one leaks in libgphoto2.) */
static int still_there(struct gp2 *g)
{
	char host[64];
	unsigned port = 0;
	int there = 0;

	if (sscanf(g->port, "ptpip:%63[^:]:%u", host, &port) == 2) {
		struct sockaddr_in a = {.sin_family = AF_INET,
		                        .sin_port = htons((uint16_t)port)};
		int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
		there = fd >= 0 && inet_pton(AF_INET, host, &a.sin_addr) == 1 &&
		        !connect(fd, (struct sockaddr *)&a, sizeof(a));
		if (fd >= 0)
			close(fd);
		return there;
	}
	CameraList *l = NULL;
	if (gp_list_new(&l) < GP_OK)
		return 0;
	if (gp_camera_autodetect(l, g->ctx) >= GP_OK)
		for (int i = 0; i < gp_list_count(l); i++) {
			const char *v = NULL;
			gp_list_get_value(l, i, &v);
			there |= v && !strcmp(v, g->port);
		}
	gp_list_free(l);
	return there;
}

/* A release, event or download failed without saying why (PTP/IP reports
 * a closed connection as a general error): a camera that is gone (cable,
 * power) is told from one that hiccuped, which is reconnected. */
static int io_fail(struct camera *cam, int r, const char *what)
{
	struct gp2 *g = cam->priv;

	if (r != GP_ERROR || g->gone)
		return gp_fail(cam, r, what);
	if (!still_there(g)) {
		g->gone = 1;
		return camera_fail(cam, OGM_ERR_DISCONNECTED,
		                   "gphoto2: %s: %s failed and the camera is "
		                   "gone (cable, power?)",
		                   g->port, what);
	}
	gp_camera_exit(g->cam, g->ctx);
	if (gp_camera_init(g->cam, g->ctx) < GP_OK) {
		g->gone = 1;
		return camera_fail(cam, OGM_ERR_DISCONNECTED,
		                   "gphoto2: %s: %s failed and the camera does "
		                   "not answer any more",
		                   g->port, what);
	}
	log_warn("gphoto2: %s: %s failed, reconnected", g->port, what);
	return gp_fail(cam, r, what);
}

/* ---- speeds ---- */

/* "1/400", "0.5", "15", "1 1/3", "0.0200s", "30\"" -> microseconds, 0
 * for what is no time (bulb, auto). */
static uint32_t parse_speed(const char *s)
{
	double a = 0, b = 0, c = 0, v;
	char tail[8] = "";

	while (isspace((unsigned char)*s))
		s++;
	if (sscanf(s, "%lf %lf/%lf", &a, &b, &c) == 3 && c > 0)
		v = a + b / c;
	else if (sscanf(s, "%lf/%lf", &a, &b) == 2 && b > 0)
		v = a / b;
	else if (sscanf(s, "%lf%7s", &a, tail) >= 1 &&
	         (!tail[0] || !strcmp(tail, "s") || !strcmp(tail, "\"")))
		v = a;
	else
		return 0;
	if (!(v > 0) || v > 4000)
		return 0;
	return (uint32_t)lround(v * 1e6);
}

/* The speed choice nearest to us in stops; -1 more than a third of a
 * stop beyond the shortest or the longest. */
static int snap(const struct gp2 *g, uint32_t us)
{
	uint32_t lo = UINT32_MAX, hi = 0;
	int best = -1;
	double bd = 1e9;

	for (size_t i = 0; i < g->nspeeds; i++) {
		double d = fabs(log2((double)us / g->speed_us[i]));
		lo = g->speed_us[i] < lo ? g->speed_us[i] : lo;
		hi = g->speed_us[i] > hi ? g->speed_us[i] : hi;
		if (d < bd) {
			bd = d;
			best = (int)i;
		}
	}
	if (best < 0 || us < lo / THIRD_STOP || us > hi * THIRD_STOP)
		return -1;
	return best;
}

static int read_speeds(struct camera *cam, struct gp2 *g)
{
	CameraWidget *w = NULL;
	const char *cur = NULL;
	int r = gp_camera_get_single_config(g->cam, "shutterspeed", &w, g->ctx);

	if (r < GP_OK)
		return gp_fail(cam, r, "no shutterspeed setting");
	g->nspeeds = 0;
	for (int i = 0; i < gp_widget_count_choices(w); i++) {
		const char *c = NULL;
		uint32_t us;
		if (gp_widget_get_choice(w, i, &c) < GP_OK || !c)
			continue;
		us = parse_speed(c);
		if (!us) {
			if (!strcasecmp(c, "bulb"))
				g->has_bulb = 1;
			continue;
		}
		if (g->nspeeds < SPEEDS_MAX) {
			snprintf(g->speed_text[g->nspeeds],
			         sizeof(g->speed_text[0]), "%s", c);
			g->speed_us[g->nspeeds++] = us;
		}
	}
	if (gp_widget_get_value(w, &cur) >= GP_OK && cur)
		g->cur_us = parse_speed(cur);
	gp_widget_free(w);
	if (!g->nspeeds)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "gphoto2: %s: the shutterspeed setting "
		                   "offers no speeds (a camera in an automatic "
		                   "mode? set it to M)",
		                   g->model);
	return OGM_OK;
}

/* Set a widget from text (RADIO/MENU/TEXT: as is; TOGGLE: 0/1; RANGE:
 * a number). */
static int set_widget(struct camera *cam, const char *name, const char *val)
{
	struct gp2 *g = cam->priv;
	CameraWidget *w = NULL;
	CameraWidgetType t;
	int r = gp_camera_get_single_config(g->cam, name, &w, g->ctx);
	int ro = 0;

	if (r < GP_OK)
		return r == GP_ERROR_BAD_PARAMETERS
		               ? camera_fail(cam, OGM_ERR_NOT_FOUND,
		                             "gphoto2: %s: no setting '%s'",
		                             g->model, name)
		               : gp_fail(cam, r, name);
	gp_widget_get_type(w, &t);
	gp_widget_get_readonly(w, &ro);
	if (ro) {
		gp_widget_free(w);
		return camera_fail(cam, OGM_ERR_STATE,
		                   "gphoto2: %s: '%s' is read-only", g->model,
		                   name);
	}
	if (t == GP_WIDGET_RADIO || t == GP_WIDGET_MENU) {
		int found = 0;
		for (int i = 0; i < gp_widget_count_choices(w); i++) {
			const char *c = NULL;
			if (gp_widget_get_choice(w, i, &c) >= GP_OK && c &&
			    !strcmp(c, val))
				found = 1;
		}
		if (!found) {
			gp_widget_free(w);
			return camera_fail(
			        cam, OGM_ERR_RANGE,
			        "gphoto2: %s: '%s' is not a choice of "
			        "'%s' (`ogm camera` lists them)",
			        g->model, val, name);
		}
		r = gp_widget_set_value(w, val);
	} else if (t == GP_WIDGET_TEXT) {
		r = gp_widget_set_value(w, val);
	} else if (t == GP_WIDGET_TOGGLE || t == GP_WIDGET_DATE) {
		char *end;
		errno = 0;
		long v = strtol(val, &end, 10);
		if (!*val || *end || errno || v < 0 ||
		    v > (t == GP_WIDGET_TOGGLE ? 1 : INT_MAX)) {
			gp_widget_free(w);
			return camera_fail(cam, OGM_ERR_RANGE,
			                   "gphoto2: %s: %s wants %s, not '%s'",
			                   g->model, name,
			                   t == GP_WIDGET_TOGGLE
			                           ? "0 or 1"
			                           : "seconds since 1970",
			                   val);
		}
		int iv = (int)v;
		r = gp_widget_set_value(w, &iv);
	} else if (t == GP_WIDGET_RANGE) {
		char *end;
		float v = strtof(val, &end), lo, hi, inc;
		gp_widget_get_range(w, &lo, &hi, &inc);
		if (!*val || *end || !isfinite(v) || v < lo || v > hi) {
			gp_widget_free(w);
			return camera_fail(
			        cam, OGM_ERR_RANGE,
			        "gphoto2: %s: %s = %s outside %g..%g", g->model,
			        name, val, lo, hi);
		}
		r = gp_widget_set_value(w, &v);
	} else { /* a button: press it */
		int v = 1;
		r = gp_widget_set_value(w, &v);
	}
	if (r >= GP_OK)
		r = gp_camera_set_single_config(g->cam, name, w, g->ctx);
	gp_widget_free(w);
	return r < GP_OK ? gp_fail(cam, r, name) : OGM_OK;
}

/* The text value of a widget into buf ("" if it has none). */
static int get_text(struct gp2 *g, const char *name, char *buf, size_t n)
{
	CameraWidget *w = NULL;
	const char *v = NULL;
	int r = gp_camera_get_single_config(g->cam, name, &w, g->ctx);

	buf[0] = 0;
	if (r < GP_OK)
		return r;
	if (gp_widget_get_value(w, &v) >= GP_OK && v)
		snprintf(buf, n, "%s", v);
	gp_widget_free(w);
	return GP_OK;
}

/* Manual mode, where the camera has a program setting. */
static int need_manual(struct camera *cam, struct gp2 *g)
{
	char v[64];

	if (get_text(g, "expprogram", v, sizeof(v)) < GP_OK || !v[0] ||
	    !strcmp(v, "M"))
		return OGM_OK;
	if (set_widget(cam, "expprogram", "M") == OGM_OK &&
	    get_text(g, "expprogram", v, sizeof(v)) >= GP_OK && !strcmp(v, "M"))
		return OGM_OK;
	return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
	                   "gphoto2: %s is in exposure program '%s' and "
	                   "cannot be switched to manual from here: turn its "
	                   "mode dial to M (an automatic mode picks its own "
	                   "exposure, which an HDR bracket cannot use)",
	                   g->model, v);
}

/* Lowest numeric ISO: gain 1. */
static void read_iso(struct gp2 *g, struct camera_info *in)
{
	CameraWidget *w = NULL;
	double lo = 0, hi = 0;

	if (gp_camera_get_single_config(g->cam, "iso", &w, g->ctx) < GP_OK)
		return;
	for (int i = 0; i < gp_widget_count_choices(w); i++) {
		const char *c = NULL;
		double v;
		if (gp_widget_get_choice(w, i, &c) < GP_OK || !c)
			continue;
		v = atof(c);
		if (v <= 0)
			continue;
		lo = lo == 0 || v < lo ? v : lo;
		hi = v > hi ? v : hi;
	}
	gp_widget_free(w);
	if (lo > 0) {
		g->have_iso = 1;
		g->iso_base = lo;
		in->min_gain = 1;
		in->max_gain = hi / lo;
	}
}

/* ---- files ---- */

/* A JPEG into 8-bit RGB, cropped to the ROI (in pixels). */
static int decode_jpeg(struct camera *cam, const uint8_t *d, size_t n,
                       struct camera_frame *f, uint32_t *w, uint32_t *h)
{
	struct gp2 *g = cam->priv;
	struct jpeg_decompress_struct dj;
	struct jpeg_error_mgr jerr;
	uint8_t *row;
	uint32_t rx = g->roi_x, ry = g->roi_y, rw = g->roi_w, rh = g->roi_h;

	dj.err = jpeg_std_error(&jerr);
	jpeg_create_decompress(&dj);
	jpeg_mem_src(&dj, d, (unsigned long)n);
	if (jpeg_read_header(&dj, TRUE) != JPEG_HEADER_OK) {
		jpeg_destroy_decompress(&dj);
		return camera_fail(cam, OGM_ERR_FORMAT,
		                   "gphoto2: %s: not a JPEG file", g->model);
	}
	dj.out_color_space = JCS_RGB;
	jpeg_start_decompress(&dj);
	*w = dj.output_width;
	*h = dj.output_height;
	if (!rw) {
		rx = ry = 0;
		rw = *w;
		rh = *h;
	}
	row = malloc((size_t)*w * 3);
	f->data = row && (uint64_t)rx + rw <= *w && (uint64_t)ry + rh <= *h
	                  ? malloc((size_t)rw * rh * 3 * sizeof(uint16_t))
	                  : NULL;
	for (uint32_t y = 0; f->data && y < *h; y++) {
		JSAMPROW r = row;
		jpeg_read_scanlines(&dj, &r, 1);
		if (y < ry || y >= ry + rh)
			continue;
		for (uint32_t i = 0; i < rw * 3; i++)
			f->data[(size_t)(y - ry) * rw * 3 + i] =
			        row[rx * 3 + i];
	}
	jpeg_abort_decompress(&dj);
	jpeg_destroy_decompress(&dj);
	free(row);
	if (!f->data)
		return camera_fail(cam, OGM_ERR_RANGE,
		                   "gphoto2: %s: JPEG %ux%u: ROI does not fit "
		                   "or out of memory",
		                   g->model, *w, *h);
	f->width = rw;
	f->height = rh;
	f->channels = 3;
	f->bit_depth = 8;
	f->encoding = CAMERA_ENC_NONLINEAR;
	return OGM_OK;
}

/* Decode a downloaded file into f; *w, *h = the whole image's size (in
 * superpixels for RAW). */
static int decode(struct camera *cam, const uint8_t *d, size_t n,
                  struct camera_frame *f, uint32_t *w, uint32_t *h,
                  struct rawdecode_info *ri)
{
	struct gp2 *g = cam->priv;
	struct rawdecode_opts o = {.roi_x = g->roi_x,
	                           .roi_y = g->roi_y,
	                           .roi_w = g->roi_w,
	                           .roi_h = g->roi_h,
	                           .pedestal = g->pedestal};
	char why[256];
	int err;

	if (n >= 3 && d[0] == 0xff && d[1] == 0xd8 && d[2] == 0xff)
		return decode_jpeg(cam, d, n, f, w, h);
	err = rawdecode_frame(d, n, &o, f, ri, why, sizeof(why));
	if (err)
		return camera_fail(cam, err, "gphoto2: %s: %s", g->model, why);
	*w = ri->sensor_width / 2;
	*h = ri->sensor_height / 2;
	return OGM_OK;
}

/* Download the file at path, delete it from the camera, decode it. */
static int fetch(struct camera *cam, const CameraFilePath *path,
                 struct camera_frame *f, uint32_t *w, uint32_t *h,
                 struct rawdecode_info *ri)
{
	struct gp2 *g = cam->priv;
	CameraFile *file = NULL;
	const char *data = NULL;
	unsigned long size = 0;
	int r = gp_file_new(&file), err;

	if (r >= GP_OK)
		r = gp_camera_file_get(g->cam, path->folder, path->name,
		                       GP_FILE_TYPE_NORMAL, file, g->ctx);
	if (r >= GP_OK)
		r = gp_file_get_data_and_size(file, &data, &size);
	if (r < GP_OK) {
		if (file)
			gp_file_unref(file);
		return io_fail(cam, r, "downloading the frame");
	}
	err = decode(cam, (const uint8_t *)data, size, f, w, h, ri);
	gp_file_unref(file);
	/* deleted even when it did not decode: a corrupt file on the card
	 * is no use and would fill it */
	r = gp_camera_file_delete(g->cam, path->folder, path->name, g->ctx);
	if (r < GP_OK && !err) {
		free(f->data); /* (backends never call camera.c) */
		memset(f, 0, sizeof(*f));
		return gp_fail(cam, r, "deleting the frame from the camera");
	}
	return err;
}

/* Events that are already there (files from an earlier release): their
 * files are deleted, so the next file-added is this arm's. */
static int drain_events(struct camera *cam)
{
	struct gp2 *g = cam->priv;

	for (int i = 0; i < 64; i++) {
		CameraEventType t;
		void *data = NULL;
		int r = gp_camera_wait_for_event(g->cam, 0, &t, &data, g->ctx);
		if (r < GP_OK) {
			free(data);
			return io_fail(cam, r, "reading camera events");
		}
		if (t == GP_EVENT_FILE_ADDED) {
			CameraFilePath *p = data;
			log_warn("gphoto2: %s: stale file %s%s deleted",
			         g->model, p->folder, p->name);
			gp_camera_file_delete(g->cam, p->folder, p->name,
			                      g->ctx);
		}
		free(data);
		if (t == GP_EVENT_TIMEOUT)
			return OGM_OK;
	}
	return OGM_OK;
}

/* Wait up to timeout_us (host clock) for a file-added event. 1 with
 * *path, 0 on timeout, or an error. */
static int wait_file(struct camera *cam, int64_t timeout_us,
                     CameraFilePath *path)
{
	struct gp2 *g = cam->priv;
	uint64_t deadline =
	        clock_now_us(cam->opts.clock) + (uint64_t)timeout_us;

	for (;;) {
		CameraEventType t;
		void *data = NULL;
		uint64_t now;
		int r = gp_camera_wait_for_event(g->cam, 1, &t, &data, g->ctx);

		if (r < GP_OK) {
			free(data);
			return io_fail(cam, r, "waiting for the frame");
		}
		if (t == GP_EVENT_FILE_ADDED) {
			*path = *(CameraFilePath *)data;
			free(data);
			return 1;
		}
		free(data);
		if (t != GP_EVENT_TIMEOUT)
			continue; /* capture complete, property changes */
		if ((r = camera_keepalive(cam)))
			return r;
		now = clock_now_us(cam->opts.clock);
		if (now >= deadline)
			return 0;
		r = clock_wait(cam->opts.clock, NULL, 0,
		               deadline - now > POLL_STEP_US
		                       ? now + POLL_STEP_US
		                       : deadline);
		if (r < 0)
			return camera_fail(cam, r, "gphoto2: waiting: %s",
			                   ogm_strerror(r));
	}
}

/* A software release, retried while the camera is busy. */
static int release(struct camera *cam)
{
	struct gp2 *g = cam->priv;
	int r = GP_OK;

	for (int i = 0; i < BUSY_TRIES; i++) {
		r = gp_camera_trigger_capture(g->cam, g->ctx);
		if (r != GP_ERROR_CAMERA_BUSY)
			break;
		log_warn("gphoto2: %s busy, release retried (%d/%d)", g->model,
		         i + 1, BUSY_TRIES);
		int e = clock_sleep_us(cam->opts.clock, BUSY_PAUSE_US);
		if (e)
			return camera_fail(cam, e, "gphoto2: %s",
			                   ogm_strerror(e));
	}
	if (r == GP_ERROR_CAMERA_BUSY)
		return camera_fail(cam, OGM_ERR_BUSY,
		                   "gphoto2: %s still busy after %d releases "
		                   "%.1f s apart",
		                   g->model, BUSY_TRIES, BUSY_PAUSE_US / 1e6);
	return r < GP_OK ? io_fail(cam, r, "release") : OGM_OK;
}

/* ---- opening ---- */

/* URI path -> libgphoto2 port and model. */
static int resolve(struct camera *cam, struct gp2 *g, const char *path)
{
	CameraList *l = NULL;
	int r, found = 0;

	if (!strncmp(path, "ptpip:", 6)) {
		char host[64];
		unsigned port = 15740;
		const char *h = path + 6, *c = strchr(h, ':');
		size_t n = c ? (size_t)(c - h) : strlen(h);
		char *end = NULL;
		if (c) {
			unsigned long v = strtoul(c + 1, &end, 10);
			port = *end || v < 1 || v > 65535 ? 0 : (unsigned)v;
		}
		if (!n || n >= sizeof(host) || !port)
			return camera_fail(
			        cam, OGM_ERR_INVAL,
			        "gphoto2: bad PTP/IP address '%s' "
			        "(expected gphoto2:ptpip:HOST[:PORT])",
			        path);
		memcpy(host, h, n);
		host[n] = 0;
		/* libgphoto2 takes the event port separately, default
		 * 15740 whatever the command port */
		snprintf(g->port, sizeof(g->port), "ptpip:%s:%u:%u", host, port,
		         port);
		snprintf(g->model, sizeof(g->model), "PTP/IP Camera");
		return OGM_OK;
	}
	if (path[0] && strncmp(path, "usb:", 4))
		return camera_fail(cam, OGM_ERR_INVAL,
		                   "gphoto2: unknown camera '%s' (expected "
		                   "gphoto2:, gphoto2:usb:BUS,DEV or "
		                   "gphoto2:ptpip:HOST[:PORT])",
		                   path);
	gp_list_new(&l);
	r = gp_camera_autodetect(l, g->ctx);
	for (int i = 0; r >= GP_OK && i < gp_list_count(l) && !found; i++) {
		const char *name = NULL, *value = NULL;
		gp_list_get_name(l, i, &name);
		gp_list_get_value(l, i, &value);
		if (name && value && (!path[0] || !strcmp(value, path))) {
			snprintf(g->port, sizeof(g->port), "%s", value);
			snprintf(g->model, sizeof(g->model), "%s", name);
			found = 1;
		}
	}
	if (!found && path[0] && r >= GP_OK && gp_list_count(l) > 0) {
		/* the kernel numbers a device anew at every plugging: name
		 * what is there instead */
		char there[160] = "";
		for (int i = 0; i < gp_list_count(l); i++) {
			const char *value = NULL;
			size_t n = strlen(there);
			gp_list_get_value(l, i, &value);
			if (value && n + 1 < sizeof(there))
				snprintf(there + n, sizeof(there) - n,
				         "%sgphoto2:%s", n ? ", " : "", value);
		}
		gp_list_free(l);
		return camera_fail(cam, OGM_ERR_NODEV,
		                   "gphoto2: %s: no such camera; attached now: "
		                   "%s (a USB camera gets a new device number "
		                   "each time it is plugged in: gphoto2: opens "
		                   "the first one)",
		                   path, there);
	}
	gp_list_free(l);
	if (!found)
		return camera_fail(
		        cam, OGM_ERR_NODEV,
		        "gphoto2: %s%s: no such camera (is it on, in "
		        "PTP mode, and not mounted by the desktop? "
		        "`gphoto2 --auto-detect` lists them)",
		        path[0] ? "" : "no camera found", path[0] ? path : "");
	return OGM_OK;
}

/* The model's driver and the port, then gp_camera_init. */
static int connect_camera(struct camera *cam, struct gp2 *g)
{
	CameraAbilitiesList *al = NULL;
	GPPortInfoList *pl = NULL;
	CameraAbilities a;
	GPPortInfo pi;
	int r, m = -1, p = -1;

	r = gp_abilities_list_new(&al);
	if (r >= GP_OK)
		r = gp_abilities_list_load(al, g->ctx);
	if (r >= GP_OK)
		r = m = gp_abilities_list_lookup_model(al, g->model);
	if (r >= GP_OK)
		r = gp_abilities_list_get_abilities(al, m, &a);
	if (r >= GP_OK)
		r = gp_camera_set_abilities(g->cam, a);
	if (al)
		gp_abilities_list_free(al);
	if (r < GP_OK)
		return gp_fail(cam,
		               r == GP_ERROR_MODEL_NOT_FOUND || m < 0
		                       ? GP_ERROR_MODEL_NOT_FOUND
		                       : r,
		               g->model);
	r = gp_port_info_list_new(&pl);
	if (r >= GP_OK)
		r = gp_port_info_list_load(pl);
	if (r >= GP_OK)
		r = p = gp_port_info_list_lookup_path(pl, g->port);
	if (r >= GP_OK)
		r = gp_port_info_list_get_info(pl, p, &pi);
	if (r >= GP_OK)
		r = gp_camera_set_port_info(g->cam, pi);
	if (pl)
		gp_port_info_list_free(pl);
	if (r < GP_OK)
		return gp_fail(cam, r, "port");
	r = gp_camera_init(g->cam, g->ctx);
	return r < GP_OK ? gp_fail(cam, r, "cannot talk to the camera")
	                 : OGM_OK;
}

static void fill_info(struct camera *cam, struct gp2 *g, const char *path)
{
	struct camera_info *in = &cam->info;
	CameraAbilities a;
	uint32_t lo = UINT32_MAX, hi = 0;
	char s[64];

	snprintf(in->uri, sizeof(in->uri), "gphoto2:%s", path);
	snprintf(in->name, sizeof(in->name), "%s", g->model);
	snprintf(in->driver, sizeof(in->driver), "gphoto2");
	if (get_text(g, "cameramodel", s, sizeof(s)) >= GP_OK && s[0])
		snprintf(in->name, sizeof(in->name), "%s", s);
	if (get_text(g, "serialnumber", s, sizeof(s)) >= GP_OK)
		snprintf(in->serial, sizeof(in->serial), "%s", s);
	for (size_t i = 0; i < g->nspeeds; i++) {
		lo = g->speed_us[i] < lo ? g->speed_us[i] : lo;
		hi = g->speed_us[i] > hi ? g->speed_us[i] : hi;
	}
	in->has_exposure_control = g->nspeeds > 0;
	in->min_exposure_us = g->nspeeds ? lo : 0;
	in->max_exposure_us = hi;
	/* the remote-release input: every body libgphoto2 captures with
	 * has one, whether it is wired is the rig's business */
	in->has_hw_trigger = gp_camera_get_abilities(g->cam, &a) >= GP_OK &&
	                     (a.operations & GP_OPERATION_CAPTURE_IMAGE);
	in->pulse_only = in->has_hw_trigger;
	read_iso(g, in);
}

/* One exposure at open: the file format and the image size. */
static int probe(struct camera *cam, struct gp2 *g)
{
	struct camera_frame f = {0};
	struct rawdecode_info ri;
	struct camera_sensor *s = &cam->info.sensor;
	CameraFilePath path;
	uint32_t w = 0, h = 0;
	int err = drain_events(cam);

	if (!err)
		err = release(cam);
	if (!err) {
		err = wait_file(cam, (int64_t)g->cur_us + 30000000, &path);
		if (err == 0)
			err = camera_fail(cam, OGM_ERR_TIMEOUT,
			                  "gphoto2: %s: the test exposure at "
			                  "open never arrived",
			                  g->model);
	}
	if (err < 0)
		return err;
	memset(&ri, 0, sizeof(ri));
	err = fetch(cam, &path, &f, &w, &h, &ri);
	if (err)
		return err;
	cam->info.max_width = w;
	cam->info.max_height = h;
	if (f.encoding == CAMERA_ENC_NONLINEAR) {
		g->jpeg_only = 1;
		pixfmt_sensor_default(s, 8);
		snprintf(cam->info.formats, sizeof(cam->info.formats),
		         "JPEG:%ux%u", w, h);
	} else {
		for (int i = 0; i < 4; i++)
			if (ri.black[i] > g->pedestal)
				g->pedestal = (uint32_t)ri.black[i];
		cam->info.has_raw = 1;
		pixfmt_sensor_default(s, ri.bits);
		s->black_level_dn = g->pedestal;
		/* the probe was decoded without a pedestal */
		s->white_level_dn = ri.saturation + g->pedestal;
		while (s->bit_depth < 16 &&
		       s->white_level_dn >= (double)(1u << s->bit_depth))
			s->bit_depth++;
		snprintf(cam->info.formats, sizeof(cam->info.formats),
		         "RAW:%ux%u", ri.sensor_width, ri.sensor_height);
	}
	free(f.data);
	log_debug("gphoto2: %s: %s, black %u, white %.0f", g->model,
	          cam->info.formats, g->pedestal, s->white_level_dn);
	return OGM_OK;
}

static void gp2_close(struct camera *cam)
{
	struct gp2 *g = cam->priv;

	if (!g)
		return;
	if (g->cam) {
		if (!g->gone)
			gp_camera_exit(g->cam, g->ctx);
		gp_camera_unref(g->cam);
	}
	if (g->ctx)
		gp_context_unref(g->ctx);
	free(g);
	cam->priv = NULL;
}

static int gp2_open(struct camera *cam, const char *path)
{
	struct gp2 *g = calloc(1, sizeof(*g));
	int err;

	if (!g)
		return camera_fail(cam, OGM_ERR_NOMEM,
		                   "gphoto2: out of memory");
	cam->priv = g;
	g->ctx = gp_context_new();
	if (!g->ctx || gp_camera_new(&g->cam) < GP_OK) {
		gp2_close(cam);
		return camera_fail(cam, OGM_ERR_NOMEM,
		                   "gphoto2: libgphoto2 did not start");
	}
	gp_context_set_error_func(g->ctx, on_gp_error, g);
	err = resolve(cam, g, path);
	if (!err)
		err = connect_camera(cam, g);
	if (!err)
		err = need_manual(cam, g);
	if (!err)
		err = read_speeds(cam, g);
	if (!err) {
		fill_info(cam, g, path);
		err = probe(cam, g);
	}
	if (err) {
		gp2_close(cam);
		return err;
	}
	return OGM_OK;
}

/* ---- settings ---- */

static int gp2_set_roi(struct camera *cam, uint32_t x, uint32_t y, uint32_t w,
                       uint32_t h)
{
	struct gp2 *g = cam->priv;

	g->roi_x = x;
	g->roi_y = y;
	g->roi_w = w;
	g->roi_h = h;
	return OGM_OK;
}

static int gp2_set_format(struct camera *cam, enum camera_pixfmt fmt)
{
	struct gp2 *g = cam->priv;

	if (fmt == CAMERA_FMT_AUTO ||
	    fmt == (g->jpeg_only ? CAMERA_FMT_RGB : CAMERA_FMT_BAYER))
		return OGM_OK;
	return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
	                   "gphoto2: %s delivers %s only", g->model,
	                   g->jpeg_only ? "JPEG (RGB)" : "RAW (Bayer)");
}

static int gp2_set_gain(struct camera *cam, double gain)
{
	struct gp2 *g = cam->priv;
	char want[32];
	CameraWidget *w = NULL;
	int found = 0;

	if (!g->have_iso)
		return gain == 1.0 ? OGM_OK
		                   : camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                                 "gphoto2: %s: no ISO setting",
		                                 g->model);
	if (gp_camera_get_single_config(g->cam, "iso", &w, g->ctx) >= GP_OK) {
		for (int i = 0; i < gp_widget_count_choices(w) && !found; i++) {
			const char *c = NULL;
			if (gp_widget_get_choice(w, i, &c) >= GP_OK && c &&
			    fabs(atof(c) - g->iso_base * gain) <=
			            0.01 * g->iso_base * gain) {
				snprintf(want, sizeof(want), "%s", c);
				found = 1;
			}
		}
		gp_widget_free(w);
	}
	if (!found)
		return camera_fail(
		        cam, OGM_ERR_RANGE,
		        "gphoto2: %s: gain %g = ISO %g is not one of "
		        "its ISO speeds (gain 1 = ISO %g)",
		        g->model, gain, g->iso_base * gain, g->iso_base);
	return set_widget(cam, "iso", want);
}

/* Snap and set; *actual = the speed read back. */
static int gp2_set_exposure(struct camera *cam, uint32_t us, uint32_t *actual)
{
	struct gp2 *g = cam->priv;
	char v[32];
	int i, err;

	if (g->gone)
		return camera_fail(cam, OGM_ERR_DISCONNECTED,
		                   "gphoto2: %s: disconnected", g->model);
	i = snap(g, us);
	if (i < 0)
		return camera_fail(
		        cam, OGM_ERR_RANGE,
		        "gphoto2: %s: %.6g s is outside its speeds %.6g .. "
		        "%.6g "
		        "s%s",
		        g->model, us / 1e6, cam->info.min_exposure_us / 1e6,
		        cam->info.max_exposure_us / 1e6,
		        us > cam->info.max_exposure_us
		                ? " (bulb is not driven by ogm: untested)"
		                : "");
	if (g->speed_us[i] != g->cur_us) {
		err = set_widget(cam, "shutterspeed", g->speed_text[i]);
		if (err)
			return err;
		if (get_text(g, "shutterspeed", v, sizeof(v)) < GP_OK)
			return camera_fail(
			        cam, OGM_ERR_CAMERA,
			        "gphoto2: %s: shutterspeed unreadable",
			        g->model);
		g->cur_us = parse_speed(v);
		if (g->cur_us != g->speed_us[i])
			return camera_fail(cam, OGM_ERR_CAMERA,
			                   "gphoto2: %s: set shutterspeed %s, "
			                   "reads back '%s'",
			                   g->model, g->speed_text[i], v);
	}
	if (g->cur_us != us)
		log_debug("gphoto2: %u us snapped to %s", us, g->speed_text[i]);
	*actual = g->cur_us;
	return OGM_OK;
}

/* ---- frames ---- */

static int gp2_arm(struct camera *cam, const struct camera_arming *arm)
{
	struct gp2 *g = cam->priv;
	uint32_t actual;
	int err;

	if (g->gone)
		return camera_fail(cam, OGM_ERR_DISCONNECTED,
		                   "gphoto2: %s: disconnected", g->model);
	if (arm->mode == CAMERA_TRIGGER_LEVEL)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "gphoto2: %s: a level (bulb) release is not "
		                   "supported; use trigger: pulse (the camera "
		                   "times the exposure)",
		                   g->model);
	err = gp2_set_exposure(cam, arm->exposure_us, &actual);
	if (!err)
		err = drain_events(cam);
	if (!err && arm->mode == CAMERA_TRIGGER_NONE)
		err = release(cam);
	if (err)
		return err;
	g->armed = 1;
	g->arm = *arm;
	return OGM_OK;
}

static int gp2_wait(struct camera *cam, int64_t timeout_us,
                    struct camera_frame *frame)
{
	struct gp2 *g = cam->priv;
	struct rawdecode_info ri;
	CameraFilePath path;
	uint32_t w, h;
	int r;

	if (!g->armed)
		return camera_fail(cam, OGM_ERR_STATE,
		                   "gphoto2: wait without an arm");
	r = wait_file(cam, timeout_us, &path);
	if (r == 0)
		return camera_fail(cam, OGM_ERR_TIMEOUT,
		                   "gphoto2: %s: no frame within %.3g s",
		                   g->model, timeout_us / 1e6);
	if (r < 0)
		return r;
	g->armed = 0;
	r = fetch(cam, &path, frame, &w, &h, &ri);
	if (r)
		return r;
	frame->seq = g->arm.seq;
	frame->driver_seq = ++g->frames;
	frame->exposure_us = g->cur_us;
	frame->exposure_reported = 1; /* the speed read back */
	frame->timestamp_us = (int64_t)clock_now_us(cam->opts.clock);
	return OGM_OK;
}

/* Download and decode of a RAW file: about a second over USB 2. */
static int64_t gp2_overhead(const struct camera *cam, uint32_t exposure_us)
{
	(void)cam;
	(void)exposure_us;
	return 2000000;
}

/* ---- bring-up: the widget tree ---- */

static void to_control(CameraWidget *w, struct camera_control *c)
{
	CameraWidgetType t;
	const char *name = NULL, *sv = NULL;
	float f, lo, hi, inc;
	int iv, ro = 0;

	memset(c, 0, sizeof(*c));
	gp_widget_get_name(w, &name);
	gp_widget_get_type(w, &t);
	gp_widget_get_readonly(w, &ro);
	snprintf(c->name, sizeof(c->name), "%s", name ? name : "");
	c->writable = !ro;
	switch (t) {
	case GP_WIDGET_RANGE:
		c->type = CAMERA_CTRL_FLOAT;
		gp_widget_get_range(w, &lo, &hi, &inc);
		if (gp_widget_get_value(w, &f) >= GP_OK)
			snprintf(c->value, sizeof(c->value), "%g", f);
		snprintf(c->min, sizeof(c->min), "%g", lo);
		snprintf(c->max, sizeof(c->max), "%g", hi);
		snprintf(c->step, sizeof(c->step), "%g", inc);
		break;
	case GP_WIDGET_TOGGLE:
	case GP_WIDGET_DATE:
		c->type = t == GP_WIDGET_TOGGLE ? CAMERA_CTRL_BOOL
		                                : CAMERA_CTRL_INT;
		if (gp_widget_get_value(w, &iv) >= GP_OK)
			snprintf(c->value, sizeof(c->value), "%d", iv);
		break;
	case GP_WIDGET_RADIO:
	case GP_WIDGET_MENU: {
		size_t at = 0;
		c->type = CAMERA_CTRL_ENUM;
		for (int i = 0; i < gp_widget_count_choices(w); i++) {
			const char *ch = NULL;
			if (gp_widget_get_choice(w, i, &ch) < GP_OK || !ch)
				continue;
			int k = snprintf(c->choices + at,
			                 sizeof(c->choices) - at, "%s%s",
			                 at ? "\n" : "", ch);
			if (k < 0 || (size_t)k >= sizeof(c->choices) - at)
				break; /* what fits */
			at += (size_t)k;
		}
		if (gp_widget_get_value(w, &sv) >= GP_OK && sv)
			snprintf(c->value, sizeof(c->value), "%s", sv);
		break;
	}
	case GP_WIDGET_TEXT:
		c->type = CAMERA_CTRL_STRING;
		if (gp_widget_get_value(w, &sv) >= GP_OK && sv)
			snprintf(c->value, sizeof(c->value), "%s", sv);
		break;
	default: /* a button */
		c->type = CAMERA_CTRL_COMMAND;
		break;
	}
	if (!strcmp(c->name, "shutterspeed"))
		snprintf(c->unit, sizeof(c->unit), "s");
}

static void walk(CameraWidget *w, struct camera_control *out, size_t max,
                 size_t *n)
{
	CameraWidgetType t;

	gp_widget_get_type(w, &t);
	if (t == GP_WIDGET_WINDOW || t == GP_WIDGET_SECTION) {
		for (int i = 0; i < gp_widget_count_children(w); i++) {
			CameraWidget *c = NULL;
			if (gp_widget_get_child(w, i, &c) >= GP_OK)
				walk(c, out, max, n);
		}
		return;
	}
	if (*n < max)
		to_control(w, &out[*n]);
	(*n)++;
}

static int gp2_controls(struct camera *cam, struct camera_control *out,
                        size_t max, size_t *count)
{
	struct gp2 *g = cam->priv;
	CameraWidget *root = NULL;
	int r = gp_camera_get_config(g->cam, &root, g->ctx);

	if (r < GP_OK)
		return gp_fail(cam, r, "reading the settings");
	*count = 0;
	walk(root, out, max, count);
	gp_widget_free(root);
	return OGM_OK;
}

static int gp2_get_control(struct camera *cam, const char *name,
                           struct camera_control *out)
{
	struct gp2 *g = cam->priv;
	CameraWidget *w = NULL;
	int r = gp_camera_get_single_config(g->cam, name, &w, g->ctx);

	if (r == GP_ERROR_BAD_PARAMETERS)
		return camera_fail(cam, OGM_ERR_NOT_FOUND,
		                   "gphoto2: %s: no setting '%s'", g->model,
		                   name);
	if (r < GP_OK)
		return gp_fail(cam, r, name);
	to_control(w, out);
	gp_widget_free(w);
	return OGM_OK;
}

static int gp2_set_control(struct camera *cam, const char *name,
                           const char *value)
{
	struct gp2 *g = cam->priv;
	char v[32];
	int err = set_widget(cam, name, value);

	/* keep the cached speed true when bring-up changes it */
	if (!err && !strcmp(name, "shutterspeed") &&
	    get_text(g, "shutterspeed", v, sizeof(v)) >= GP_OK)
		g->cur_us = parse_speed(v);
	return err;
}

/* ---- listing ---- */

/* A USB interface of the still-image class (6: PTP) is attached. Listing
 * asks libgphoto2 only then: its autodetection loads all its drivers
 * (camlibs) and port drivers, which takes time and leaves what their
 * initialisers allocate behind. A camera in a vendor-class mode is not
 * listed, but opens by its URI. */
static int have_still_image_usb(void)
{
	glob_t gl;
	int found = 0;

	if (glob("/sys/bus/usb/devices/*/bInterfaceClass", 0, NULL, &gl))
		return 0;
	for (size_t i = 0; i < gl.gl_pathc && !found; i++) {
		char v[8] = "";
		FILE *f = fopen(gl.gl_pathv[i], "r");
		if (!f)
			continue;
		found = fgets(v, sizeof(v), f) && !strncmp(v, "06", 2);
		fclose(f);
	}
	globfree(&gl);
	return found;
}

static int gp2_list(struct camera_info *out, size_t max, size_t *count)
{
	GPContext *ctx;
	CameraList *l = NULL;
	int r;

	*count = 0;
	if (!have_still_image_usb()) {
		log_info("gphoto2: no USB still-image (PTP) device; PTP/IP "
		         "cameras are not discovered: open "
		         "gphoto2:ptpip:HOST");
		return OGM_OK;
	}
	ctx = gp_context_new();
	if (!ctx)
		return OGM_ERR_NOMEM;
	gp_list_new(&l);
	r = gp_camera_autodetect(l, ctx);
	for (int i = 0; r >= GP_OK && i < gp_list_count(l); i++) {
		const char *name = NULL, *value = NULL;
		struct camera cam;
		gp_list_get_name(l, i, &name);
		gp_list_get_value(l, i, &value);
		if (!name || !value)
			continue;
		/* opened without the test exposure: speeds and ISOs only */
		memset(&cam, 0, sizeof(cam));
		struct gp2 *g = calloc(1, sizeof(*g));
		if (!g)
			break;
		cam.priv = g;
		g->ctx = gp_context_new();
		snprintf(g->port, sizeof(g->port), "%s", value);
		snprintf(g->model, sizeof(g->model), "%s", name);
		if (g->ctx && gp_camera_new(&g->cam) >= GP_OK &&
		    connect_camera(&cam, g) == OGM_OK &&
		    read_speeds(&cam, g) == OGM_OK)
			fill_info(&cam, g, value);
		else
			log_warn("%s", cam.errmsg);
		if (*count < max) {
			out[*count] = cam.info;
			snprintf(out[*count].uri, sizeof(out[*count].uri),
			         "gphoto2:%s", value);
			/* the body's own model (cameramodel) when it
			 * answered, else the driver's name for it ("USB PTP
			 * Class Camera" for every generic PTP body) */
			if (!out[*count].name[0])
				snprintf(out[*count].name,
				         sizeof(out[*count].name), "%s", name);
			snprintf(out[*count].driver, sizeof(out[*count].driver),
			         "gphoto2");
		}
		(*count)++;
		gp2_close(&cam);
	}
	if (r >= GP_OK && !gp_list_count(l))
		log_info("gphoto2: no USB cameras (PTP/IP cameras are not "
		         "discovered: open gphoto2:ptpip:HOST)");
	gp_list_free(l);
	gp_context_unref(ctx);
	return OGM_OK;
}

const struct camera_ops camera_gphoto2_ops = {
        .scheme = "gphoto2",
        .list = gp2_list,
        .open = gp2_open,
        .close = gp2_close,
        .set_roi = gp2_set_roi,
        .set_format = gp2_set_format,
        .set_gain = gp2_set_gain,
        .set_exposure = gp2_set_exposure,
        .arm = gp2_arm,
        .wait = gp2_wait,
        .overhead_us = gp2_overhead,
        .controls = gp2_controls,
        .get_control = gp2_get_control,
        .set_control = gp2_set_control,
};
