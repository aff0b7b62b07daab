/* camera_genicam.c - machine-vision cameras (GigE Vision, USB3 Vision)
 * through Aravis 0.8 and their GenICam feature trees
 *
 * URIs: "genicam:" (the first camera Aravis finds), "genicam:ID" (an
 * Aravis device id as `ogm list` prints it, a serial number, or an IP
 * address), each optionally followed by "?key=value&...":
 *   line=LineN          the camera's trigger input wired to the
 *                       controller's trigger output: hardware trigger
 *                       (camera_arm PULSE/LEVEL); without it the camera
 *                       is software-triggered (TriggerSoftware)
 *   activation=NAME     TriggerActivation for the line (default
 *                       RisingEdge; level mode: LevelHigh if offered)
 *   black=DN            BlackLevel to set (BlackLevelAuto off)
 *   packet=BYTES        GigE packet size (default: negotiated)
 *
 * What is set on open and verified by reading it back: ExposureAuto,
 * GainAuto, BlackLevelAuto and BalanceWhiteAuto Off where they exist,
 * TriggerSelector=FrameStart, TriggerMode=On. The exposure node is the
 * SFNC ExposureTime or the older ExposureTimeAbs (both microseconds); the
 * value the camera reports after each change is the frame's exposure.
 * Gain is the SFNC Gain in dB (a camera with only GainRaw, whose unit is
 * the vendor's, runs at its current gain: other values are refused).
 *
 * Frames are matched by the stream's frame id: an arm records the last id
 * the stream delivered and drops everything queued before it; the first
 * complete frame with a newer id is the armed one, unless the camera
 * stamped it before the software trigger was sent (an earlier trigger's,
 * handed over late by Aravis' stream thread or sent for a trigger write
 * Aravis repeated): that one is discarded. After a wait that timed
 * out, the next arm first waits for the stream to fall quiet (the late
 * frame of that trigger is discarded, never taken for the next one). An
 * incomplete frame
 * (missing packets) is retaken once by software trigger, or reported as
 * OGM_ERR_DROPPED for the caller's retake when hardware-triggered.
 *
 * Waits are in real time (CLOCK_MONOTONIC), whatever clock the caller
 * runs on: the frame crosses a real network, and a wait on the
 * simulator's virtual clock would run the rig's time ahead by the whole
 * timeout in an instant. That virtual time stands still meanwhile; the
 * capture (expose.c) holds the rig for the rest of the exposure after
 * the frame, with the controller's dead-man fed.
 *
 * A camera that stops answering (no frame, and its registers do not read)
 * is OGM_ERR_DISCONNECTED from then on, as is Aravis' "control-lost".
 */
#include <arpa/inet.h> // inet_pton
#include <arv.h>
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <linux/videodev2.h> // the fourccs pixfmt.c converts

#include "camera/internal.h"
#include "camera/pixfmt.h" // pixfmt_find, pixfmt_convert
#include "link/clock.h"    // clock_now_us, clock_sleep_us
#include "util/log.h"
#include "ogm_err.h"

#define GC_BUFFERS_MIN 4
#define GC_RETAKES 1 /* software retakes of an incomplete frame */
#define GC_OFFSETS 8 /* frames the camera clock's offset is taken over */

/* A GenICam pixel format we take, the fourcc pixfmt.c converts it as
 * after unpacking, and whether it is 12-bit packed (GenICam "p": two
 * pixels in three bytes, LSB first). */
struct gc_format {
	const char *name;
	uint32_t fourcc;
	int packed12;
};

static const struct gc_format gc_formats[] = {
        {"BayerRG16", V4L2_PIX_FMT_SRGGB16, 0},
        {"BayerGR16", V4L2_PIX_FMT_SGRBG16, 0},
        {"BayerGB16", V4L2_PIX_FMT_SGBRG16, 0},
        {"BayerBG16", V4L2_PIX_FMT_SBGGR16, 0},
        {"BayerRG12", V4L2_PIX_FMT_SRGGB12, 0},
        {"BayerGR12", V4L2_PIX_FMT_SGRBG12, 0},
        {"BayerGB12", V4L2_PIX_FMT_SGBRG12, 0},
        {"BayerBG12", V4L2_PIX_FMT_SBGGR12, 0},
        {"BayerRG12p", V4L2_PIX_FMT_SRGGB12, 1},
        {"BayerGR12p", V4L2_PIX_FMT_SGRBG12, 1},
        {"BayerGB12p", V4L2_PIX_FMT_SGBRG12, 1},
        {"BayerBG12p", V4L2_PIX_FMT_SBGGR12, 1},
        {"Mono16", V4L2_PIX_FMT_Y16, 0},
        {"Mono12", V4L2_PIX_FMT_Y12, 0},
        {"Mono12p", V4L2_PIX_FMT_Y12, 1},
        {"BayerRG8", V4L2_PIX_FMT_SRGGB8, 0},
        {"BayerGR8", V4L2_PIX_FMT_SGRBG8, 0},
        {"BayerGB8", V4L2_PIX_FMT_SGBRG8, 0},
        {"BayerBG8", V4L2_PIX_FMT_SBGGR8, 0},
        {"Mono8", V4L2_PIX_FMT_GREY, 0},
        {"RGB8", V4L2_PIX_FMT_RGB24, 0},
};
#define N_GC_FORMATS (sizeof(gc_formats) / sizeof(gc_formats[0]))

struct gcam {
	ArvCamera *cam;
	ArvDevice *dev;
	ArvStream *stream;
	gulong lost_handler;
	atomic_int lost;      /* set by Aravis' heartbeat thread */
	const char *exp_node; /* "ExposureTime" or "ExposureTimeAbs" */
	int gain_db;          /* an SFNC Gain node in dB exists */
	const struct gc_format *fmt;
	ArvPixelFormat fmt_value; /* fmt's PFNC code as the camera reports it */
	const struct pixfmt *pf;
	uint32_t sensor_w, sensor_h; /* device pixels */
	uint32_t div; /* device pixels per output pixel: 2 Bayer */
	uint32_t roi_x, roi_y, roi_w, roi_h; /* output pixels */
	char line[32], activation[32];
	long black; /* black= option, -1 none */
	unsigned packet;
	size_t payload;
	int software; /* current trigger source is Software */
	int mode_set; /* trigger mode of the last arm, -1 none */
	int armed;
	struct camera_arming arm;
	uint32_t exposure_rb; /* exposure read back, us */
	guint64 last_id;      /* last frame id delivered */
	/* Which frame is the trigger's: host real time (Aravis' clock for
	 * system time stamps) when the software trigger was sent, 0 none;
	 * the camera clock's offset to it seen in the last frames. */
	int64_t trig_real_us;
	int64_t real_minus_mono_us;
	int64_t offsets_us[GC_OFFSETS];
	unsigned n_offsets;
	int64_t unanswered_us; /* the last armed wait ended without its frame
	                        * after this long (0: it was answered) */
	uint8_t *unpacked;     /* 12p -> 16-bit container */
	size_t unpacked_len;
};

static void list_formats(struct camera *cam, struct gcam *g);

static int64_t mono_us(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* Aravis errors into the handle's message; frees the GError. A register
 * access that timed out after Aravis' retries, or a connection gone, is a
 * lost camera whatever was being done (err is for everything else). */
static int gfail(struct camera *cam, GError **e, int err, const char *what)
{
	struct gcam *g = cam->priv;
	int r;

	if (e && *e && (*e)->domain == ARV_DEVICE_ERROR &&
	    ((*e)->code == ARV_DEVICE_ERROR_TIMEOUT ||
	     (*e)->code == ARV_DEVICE_ERROR_NOT_CONNECTED ||
	     (*e)->code == ARV_DEVICE_ERROR_TRANSFER_ERROR)) {
		err = OGM_ERR_DISCONNECTED;
		if (g)
			atomic_store(&g->lost, 1);
	}
	r = camera_fail(cam, err, "genicam: %s: %s", what,
	                e && *e ? (*e)->message : "failed");
	if (e)
		g_clear_error(e);
	return r;
}

/* A camera that stopped answering stays lost: every operation says so at
 * once instead of waiting out Aravis' register retries again (2.5 s). */
static int lost(struct camera *cam, struct gcam *g)
{
	if (!atomic_load(&g->lost))
		return 0;
	return camera_fail(cam, OGM_ERR_DISCONNECTED,
	                   "genicam: %s: control lost", cam->info.uri);
}

static int has_feature(struct gcam *g, const char *name)
{
	ArvGcNode *n = arv_device_get_feature(g->dev, name);
	GError *e = NULL;
	int ok;

	if (!n || !ARV_IS_GC_FEATURE_NODE(n))
		return 0;
	ok = arv_gc_feature_node_is_implemented(ARV_GC_FEATURE_NODE(n), &e) &&
	     arv_gc_feature_node_is_available(ARV_GC_FEATURE_NODE(n), &e);
	g_clear_error(&e);
	return ok;
}

/* Set an enumeration feature to value if it exists and offers it, and
 * read it back. OGM_OK (also when absent and !required). */
static int set_enum(struct camera *cam, struct gcam *g, const char *name,
                    const char *value, int required)
{
	GError *e = NULL;
	const char *rb;
	char what[96];

	if (!has_feature(g, name)) {
		if (!required)
			return OGM_OK;
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "genicam: the camera has no %s feature",
		                   name);
	}
	snprintf(what, sizeof what, "%s=%s", name, value);
	arv_device_set_string_feature_value(g->dev, name, value, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_CAMERA, what);
	rb = arv_device_get_string_feature_value(g->dev, name, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_CAMERA, what);
	if (!rb || strcmp(rb, value))
		return camera_fail(cam, OGM_ERR_CAMERA,
		                   "genicam: %s reads back as %s", what,
		                   rb ? rb : "(nothing)");
	return OGM_OK;
}

/* ---- formats, ROI, the stream ---------------------------------------- */

static const struct gc_format *find_format(const char *name)
{
	for (size_t i = 0; i < N_GC_FORMATS; i++)
		if (!strcmp(gc_formats[i].name, name))
			return &gc_formats[i];
	return NULL;
}

/* The best format of the family the device offers (NULL: none). */
static const struct gc_format *choose_format(struct gcam *g,
                                             enum camera_pixfmt want)
{
	const struct gc_format *best = NULL;
	GError *e = NULL;
	guint n = 0;
	const char **names = arv_camera_dup_available_pixel_formats_as_strings(
	        g->cam, &n, &e);
	int best_rank = -1;

	g_clear_error(&e);
	for (guint i = 0; names && i < n; i++) {
		const struct gc_format *f = find_format(names[i]);
		const struct pixfmt *p = f ? pixfmt_find(f->fourcc) : NULL;
		int rank;
		if (!p || (want != CAMERA_FMT_AUTO && p->family != want))
			continue;
		/* unpacked before packed at equal depth: less work */
		rank = p->rank * 2 + !f->packed12;
		if (rank > best_rank) {
			best = f;
			best_rank = rank;
		}
	}
	g_free(names);
	return best;
}

static void stop_stream(struct gcam *g)
{
	GError *e = NULL;

	if (!g->stream)
		return;
	/* a lost camera would only cost Aravis' retries (2.5 s) */
	if (!atomic_load(&g->lost))
		arv_camera_stop_acquisition(g->cam, &e);
	g_clear_error(&e);
	g_object_unref(g->stream);
	g->stream = NULL;
	g->armed = 0;
}

static int start_stream(struct camera *cam, struct gcam *g)
{
	GError *e = NULL;
	gint payload;

	payload = arv_camera_get_payload(g->cam, &e);
	if (e || payload <= 0)
		return gfail(cam, &e, OGM_ERR_CAMERA, "PayloadSize");
	g->payload = (size_t)payload;
	/* some cameras start their clock again with an acquisition */
	g->n_offsets = 0;
	g->stream = arv_camera_create_stream(g->cam, NULL, NULL, &e);
	if (!g->stream)
		return gfail(cam, &e, OGM_ERR_CAMERA, "creating the stream");
	for (unsigned i = 0; i < GC_BUFFERS_MIN || i < cam->opts.buffers; i++)
		arv_stream_push_buffer(g->stream,
		                       arv_buffer_new(g->payload, NULL));
	arv_camera_set_acquisition_mode(g->cam, ARV_ACQUISITION_MODE_CONTINUOUS,
	                                &e);
	g_clear_error(&e); /* not every camera has the node */
	arv_camera_start_acquisition(g->cam, &e);
	if (e) {
		stop_stream(g);
		return gfail(cam, &e, OGM_ERR_CAMERA, "AcquisitionStart");
	}
	return OGM_OK;
}

/* Device ROI from the output ROI (Bayer: 2x2 device pixels each). */
static int apply_roi(struct camera *cam, struct gcam *g)
{
	GError *e = NULL;
	gint x, y, w, h;
	int restart = g->stream != NULL;

	stop_stream(g);
	/* Shrink first so the offsets fit, then place. */
	arv_camera_set_region(g->cam, 0, 0, (gint)(g->roi_w * g->div),
	                      (gint)(g->roi_h * g->div), &e);
	g_clear_error(&e);
	arv_camera_set_region(
	        g->cam, (gint)(g->roi_x * g->div), (gint)(g->roi_y * g->div),
	        (gint)(g->roi_w * g->div), (gint)(g->roi_h * g->div), &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_RANGE, "ROI");
	arv_camera_get_region(g->cam, &x, &y, &w, &h, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_CAMERA, "reading the ROI back");
	if ((uint32_t)x != g->roi_x * g->div ||
	    (uint32_t)y != g->roi_y * g->div ||
	    (uint32_t)w != g->roi_w * g->div ||
	    (uint32_t)h != g->roi_h * g->div)
		return camera_fail(cam, OGM_ERR_RANGE,
		                   "genicam: ROI %ux%u+%u+%u (device pixels) "
		                   "reads back as %dx%d+%d+%d",
		                   g->roi_w * g->div, g->roi_h * g->div,
		                   g->roi_x * g->div, g->roi_y * g->div, w, h,
		                   x, y);
	return restart ? start_stream(cam, g) : OGM_OK;
}

static void sensor_for_format(struct camera *cam, struct gcam *g)
{
	GError *e = NULL;

	pixfmt_sensor_default(&cam->info.sensor, g->pf->bits);
	if (has_feature(g, "BlackLevel")) {
		/* an Integer on some cameras, a Float on others */
		ArvGcNode *n = arv_device_get_feature(g->dev, "BlackLevel");
		double b = ARV_IS_GC_FLOAT(n)
		                   ? arv_gc_float_get_value(ARV_GC_FLOAT(n), &e)
		                   : (double)arv_gc_integer_get_value(
		                             ARV_GC_INTEGER(n), &e);
		/* 12-bit data in a 16-bit container keeps its own scale */
		if (!e && b >= 0 && b < cam->info.sensor.white_level_dn)
			cam->info.sensor.black_level_dn = b;
		g_clear_error(&e);
	}
}

static int use_format(struct camera *cam, struct gcam *g,
                      const struct gc_format *f)
{
	GError *e = NULL;
	const char *rb;

	stop_stream(g);
	arv_device_set_string_feature_value(g->dev, "PixelFormat", f->name, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_CAMERA, f->name);
	rb = arv_camera_get_pixel_format_as_string(g->cam, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_CAMERA, "reading PixelFormat");
	if (!rb || strcmp(rb, f->name))
		return camera_fail(cam, OGM_ERR_FORMAT,
		                   "genicam: PixelFormat=%s reads back as %s",
		                   f->name, rb ? rb : "(nothing)");
	g->fmt_value = arv_camera_get_pixel_format(g->cam, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_CAMERA, "reading PixelFormat");
	g->fmt = f;
	g->pf = pixfmt_find(f->fourcc);
	g->div = g->pf->family == CAMERA_FMT_BAYER ? 2 : 1;
	cam->info.max_width = g->sensor_w / g->div;
	cam->info.max_height = g->sensor_h / g->div;
	cam->info.has_raw = g->pf->encoding == CAMERA_ENC_LINEAR;
	g->roi_x = g->roi_y = 0;
	g->roi_w = cam->info.max_width;
	g->roi_h = cam->info.max_height;
	sensor_for_format(cam, g);
	if (f->packed12 && (g->roi_w * g->div) % 2)
		return camera_fail(cam, OGM_ERR_FORMAT,
		                   "genicam: %s needs an even width", f->name);
	return apply_roi(cam, g);
}

/* ---- opening ---------------------------------------------------------- */

static void on_control_lost(ArvDevice *dev, gpointer data)
{
	struct gcam *g = data;
	(void)dev;
	atomic_store(&g->lost, 1);
}

/* "ID?key=value&..." into the id and g's options. */
static int parse_path(struct camera *cam, struct gcam *g, const char *path,
                      char *id, size_t idlen)
{
	const char *q = strchr(path, '?');
	size_t n = q ? (size_t)(q - path) : strlen(path);
	char opts[256];
	char *save = NULL;

	if (n >= idlen)
		return camera_fail(cam, OGM_ERR_INVAL, "genicam: id too long");
	memcpy(id, path, n);
	id[n] = 0;
	g->black = -1;
	snprintf(g->activation, sizeof g->activation, "RisingEdge");
	if (!q)
		return OGM_OK;
	snprintf(opts, sizeof opts, "%s", q + 1);
	for (char *kv = strtok_r(opts, "&", &save); kv;
	     kv = strtok_r(NULL, "&", &save)) {
		char *v = strchr(kv, '=');
		char *end = NULL;
		if (!v)
			goto bad;
		*v++ = 0;
		if (!strcmp(kv, "line") && strlen(v) < sizeof g->line)
			snprintf(g->line, sizeof g->line, "%s", v);
		else if (!strcmp(kv, "activation") &&
		         strlen(v) < sizeof g->activation)
			snprintf(g->activation, sizeof g->activation, "%s", v);
		else if (!strcmp(kv, "black") &&
		         (g->black = strtol(v, &end, 10)) >= 0 && !*end)
			;
		else if (!strcmp(kv, "packet") &&
		         (g->packet = (unsigned)strtoul(v, &end, 10)) >= 576 &&
		         g->packet <= 16384 && !*end)
			;
		else
			goto bad;
	}
	return OGM_OK;
bad:
	return camera_fail(cam, OGM_ERR_INVAL,
	                   "genicam: bad option in '%s' (expected line=LineN, "
	                   "activation=NAME, black=DN, packet=576..16384)",
	                   q + 1);
}

/* Auto modes off and verified; manual black level. */
static int manual_modes(struct camera *cam, struct gcam *g)
{
	static const char *const autos[] = {"ExposureAuto", "GainAuto",
	                                    "BlackLevelAuto",
	                                    "BalanceWhiteAuto"};
	GError *e = NULL;
	int err;

	for (size_t i = 0; i < sizeof autos / sizeof autos[0]; i++)
		if ((err = set_enum(cam, g, autos[i], "Off", 0)))
			return err;
	if (g->black >= 0) {
		if (!has_feature(g, "BlackLevel"))
			return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
			                   "genicam: black=%ld but the camera "
			                   "has no BlackLevel",
			                   g->black);
		if (ARV_IS_GC_FLOAT(
		            arv_device_get_feature(g->dev, "BlackLevel")))
			arv_device_set_float_feature_value(
			        g->dev, "BlackLevel", (double)g->black, &e);
		else
			arv_device_set_integer_feature_value(
			        g->dev, "BlackLevel", g->black, &e);
		if (e)
			return gfail(cam, &e, OGM_ERR_RANGE, "BlackLevel");
	}
	return OGM_OK;
}

static int gige_setup(struct camera *cam, struct gcam *g)
{
	GError *e = NULL;

	if (!arv_camera_is_gv_device(g->cam))
		return OGM_OK;
	if (g->packet)
		arv_camera_gv_set_packet_size(g->cam, (gint)g->packet, &e);
	else
		arv_camera_gv_auto_packet_size(g->cam, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_CAMERA, "GigE packet size");
	log_debug("genicam: %s: GigE packet size %d bytes", cam->info.uri,
	          arv_camera_gv_get_packet_size(g->cam, &e));
	g_clear_error(&e);
	return OGM_OK;
}

/* A string feature's value, or NULL when reading it failed: Aravis 0.8's
 * StringReg then still returns its buffer, unterminated and unfilled. */
static const char *string_or_null(const char *v, GError **e)
{
	if (*e) {
		g_clear_error(e);
		return NULL;
	}
	return v;
}

static void fill_identity(struct camera *cam, struct gcam *g, const char *id)
{
	GError *e = NULL;
	const char *model =
	        string_or_null(arv_camera_get_model_name(g->cam, &e), &e);
	const char *serial = string_or_null(
	        arv_camera_get_device_serial_number(g->cam, &e), &e);

	snprintf(cam->info.name, sizeof cam->info.name, "%s",
	         model ? model : "GenICam camera");
	snprintf(cam->info.serial, sizeof cam->info.serial, "%s",
	         serial ? serial : "");
	snprintf(cam->info.driver, sizeof cam->info.driver, "genicam:%s",
	         arv_camera_is_gv_device(g->cam)   ? "gige"
	         : arv_camera_is_uv_device(g->cam) ? "usb3"
	                                           : "aravis");
	snprintf(cam->info.uri, sizeof cam->info.uri, "genicam:%.150s", id);
}

/* Exposure and gain nodes, ranges, the sensor size. */
static int probe(struct camera *cam, struct gcam *g)
{
	GError *e = NULL;
	double lo = 0, hi = 0;
	gint w = 0, h = 0;

	g->exp_node = has_feature(g, "ExposureTime")      ? "ExposureTime"
	              : has_feature(g, "ExposureTimeAbs") ? "ExposureTimeAbs"
	                                                  : NULL;
	cam->info.has_exposure_control = g->exp_node != NULL;
	if (g->exp_node) {
		arv_device_get_float_feature_bounds(g->dev, g->exp_node, &lo,
		                                    &hi, &e);
		g_clear_error(&e);
		cam->info.min_exposure_us = lo > 1 ? (uint32_t)ceil(lo) : 1;
		cam->info.max_exposure_us =
		        hi > 0 && hi < 4e9 ? (uint32_t)hi : UINT32_MAX;
	}
	g->gain_db = has_feature(g, "Gain") &&
	             ARV_IS_GC_FLOAT(arv_device_get_feature(g->dev, "Gain"));
	if (g->gain_db) {
		arv_device_get_float_feature_bounds(g->dev, "Gain", &lo, &hi,
		                                    &e);
		if (!e) {
			cam->info.min_gain = pow(10, lo / 20);
			cam->info.max_gain = pow(10, hi / 20);
		}
		g_clear_error(&e);
	}
	cam->info.has_hw_trigger = g->line[0] != 0;
	arv_camera_get_sensor_size(g->cam, &w, &h, &e);
	if (e || w <= 0 || h <= 0)
		return gfail(cam, &e, OGM_ERR_CAMERA, "SensorWidth/Height");
	g->sensor_w = (uint32_t)w;
	g->sensor_h = (uint32_t)h;
	return OGM_OK;
}

static void gc_close(struct camera *cam)
{
	struct gcam *g = cam->priv;

	if (!g)
		return;
	if (g->stream && ARV_IS_GV_STREAM(g->stream)) {
		guint64 resent = 0, missing = 0;
		arv_gv_stream_get_statistics(ARV_GV_STREAM(g->stream), &resent,
		                             &missing);
		log_msg(resent || missing ? LOG_INFO : LOG_DEBUG,
		        "genicam: %s: %llu packets resent, %llu missing",
		        cam->info.uri, (unsigned long long)resent,
		        (unsigned long long)missing);
	}
	stop_stream(g);
	if (g->lost_handler)
		g_signal_handler_disconnect(g->dev, g->lost_handler);
	if (g->cam)
		g_object_unref(g->cam);
	free(g->unpacked);
	free(g);
	cam->priv = NULL;
}

/* The device an id names in Aravis' list: its device id, serial number,
 * physical id (MAC), address or "MODEL-SERIAL"; "" is the first. A GigE
 * camera is opened by its IP address, so that Aravis picks the host
 * interface that routes to it (found by a broadcast on another interface,
 * a camera on loopback would otherwise be told to stream to that one).
 * *which is set to the listed device id. 0, or -1 when none matches. */
static int resolve(const char *id, char *open_as, size_t len, char *which,
                   size_t wlen)
{
	arv_update_device_list();
	for (unsigned i = 0; i < arv_get_n_devices(); i++) {
		const char *f[] = {arv_get_device_id(i),
		                   arv_get_device_serial_nbr(i),
		                   arv_get_device_physical_id(i),
		                   arv_get_device_address(i)};
		const char *proto = arv_get_device_protocol(i);
		const char *addr = arv_get_device_address(i);
		char ms[160];
		int hit = !id[0];
		snprintf(ms, sizeof ms, "%s-%s",
		         arv_get_device_model(i) ? arv_get_device_model(i) : "",
		         f[1] ? f[1] : "");
		for (size_t k = 0; k < 4 && !hit; k++)
			hit = f[k] && !strcmp(f[k], id);
		if (!hit && strcmp(ms, id))
			continue;
		snprintf(which, wlen, "%s", f[0] ? f[0] : id);
		snprintf(open_as, len, "%s",
		         proto && !strcmp(proto, "GigEVision") && addr ? addr
		                                                       : f[0]);
		return 0;
	}
	return -1;
}

static int gc_open_camera(struct camera *cam, struct gcam *g, const char *id,
                          char *which, size_t wlen)
{
	GError *e = NULL;
	char open_as[160];
	struct in_addr ip;

	/* An address needs no discovery (a whole device list costs Aravis'
	 * 1 s discovery timeout): Aravis asks that address directly. */
	if (inet_pton(AF_INET, id, &ip) == 1) {
		snprintf(open_as, sizeof open_as, "%s", id);
		snprintf(which, wlen, "%s", id);
	} else if (resolve(id, open_as, sizeof open_as, which, wlen)) {
		/* not listed (discovery may not reach it): Aravis by name */
		snprintf(open_as, sizeof open_as, "%s", id);
		snprintf(which, wlen, "%s", id);
		if (!id[0])
			return camera_fail(cam, OGM_ERR_NODEV,
			                   "genicam: no GigE Vision or USB3 "
			                   "Vision camera found");
	}
	g->cam = arv_camera_new(open_as, &e);
	if (!g->cam)
		return gfail(cam, &e, OGM_ERR_NODEV, id[0] ? id : open_as);
	g->dev = arv_camera_get_device(g->cam);
	g->lost_handler = g_signal_connect(g->dev, "control-lost",
	                                   G_CALLBACK(on_control_lost), g);
	return OGM_OK;
}

/* What `ogm list` shows without changing the camera: the format ogm
 * would choose and the sizes in it, nothing written, no stream. */
static int describe_only(struct camera *cam, struct gcam *g)
{
	const struct gc_format *f = choose_format(g, CAMERA_FMT_AUTO);

	if (!f)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "genicam: %s offers no pixel format ogm "
		                   "can convert",
		                   cam->info.uri);
	g->fmt = f;
	g->pf = pixfmt_find(f->fourcc);
	g->div = g->pf->family == CAMERA_FMT_BAYER ? 2 : 1;
	cam->info.max_width = g->sensor_w / g->div;
	cam->info.max_height = g->sensor_h / g->div;
	cam->info.has_raw = g->pf->encoding == CAMERA_ENC_LINEAR;
	sensor_for_format(cam, g);
	list_formats(cam, g);
	return OGM_OK;
}

/* Everything the capture relies on, set and read back; the stream. */
static int setup(struct camera *cam, struct gcam *g)
{
	const struct gc_format *f;
	int err = manual_modes(cam, g);

	if (!err)
		err = set_enum(cam, g, "TriggerSelector", "FrameStart", 1);
	if (!err)
		err = set_enum(cam, g, "TriggerMode", "On", 1);
	if (!err)
		err = gige_setup(cam, g);
	if (!err) {
		f = choose_format(g, CAMERA_FMT_AUTO);
		err = f ? use_format(cam, g, f)
		        : camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                      "genicam: %s offers no pixel format ogm "
		                      "can convert",
		                      cam->info.uri);
	}
	if (!err) {
		list_formats(cam, g);
		err = start_stream(cam, g);
	}
	return err;
}

/* listing: only read (`ogm list` must not change a camera, and may meet
 * one another application controls). */
static int open_common(struct camera *cam, const char *path, int listing)
{
	struct gcam *g = calloc(1, sizeof *g);
	char id[160], which[160] = "";
	int err;

	if (!g)
		return camera_fail(cam, OGM_ERR_NOMEM,
		                   "genicam: out of memory");
	cam->priv = g;
	g->mode_set = -1;
	err = parse_path(cam, g, path, id, sizeof id);
	if (!err)
		err = gc_open_camera(cam, g, id, which, sizeof which);
	if (!err) {
		fill_identity(cam, g, id[0] ? id : which);
		err = probe(cam, g);
	}
	/* GigE Vision grants one controller; the others' writes are
	 * ignored (unanswered), so find out before writing anything. */
	if (!err && !listing && ARV_IS_GV_DEVICE(g->dev) &&
	    !arv_gv_device_is_controller(ARV_GV_DEVICE(g->dev)))
		err = camera_fail(cam, OGM_ERR_BUSY,
		                  "genicam: %s is controlled by another "
		                  "application",
		                  cam->info.uri);
	if (!err && !g->exp_node && !cam->opts.allow_no_exposure_control)
		err = camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                  "genicam: %s has neither ExposureTime nor "
		                  "ExposureTimeAbs",
		                  cam->info.uri);
	if (!err)
		err = listing ? describe_only(cam, g) : setup(cam, g);
	if (err)
		gc_close(cam);
	return err;
}

static int gc_open(struct camera *cam, const char *path)
{
	return open_common(cam, path, 0);
}

/* ---- settings ---------------------------------------------------------- */

static int gc_set_roi(struct camera *cam, uint32_t x, uint32_t y, uint32_t w,
                      uint32_t h)
{
	struct gcam *g = cam->priv;

	if (lost(cam, g))
		return OGM_ERR_DISCONNECTED;
	if (g->fmt->packed12 && (w * g->div) % 2)
		return camera_fail(cam, OGM_ERR_RANGE,
		                   "genicam: %s needs an even width (got %u)",
		                   g->fmt->name, w);
	g->roi_x = x;
	g->roi_y = y;
	g->roi_w = w;
	g->roi_h = h;
	return apply_roi(cam, g);
}

static int gc_set_format(struct camera *cam, enum camera_pixfmt fmt)
{
	struct gcam *g = cam->priv;
	const struct gc_format *f = choose_format(g, fmt);
	int err;

	if (!f)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "genicam: %s has no pixel format of the "
		                   "requested family",
		                   cam->info.uri);
	err = use_format(cam, g, f);
	return err ? err : start_stream(cam, g);
}

static int gc_set_gain(struct camera *cam, double gain)
{
	struct gcam *g = cam->priv;
	GError *e = NULL;
	double db = 20 * log10(gain), rb;

	if (lost(cam, g))
		return OGM_ERR_DISCONNECTED;
	if (!g->gain_db) {
		if (gain == 1.0)
			return OGM_OK;
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "genicam: %s has no Gain in dB (only a "
		                   "vendor-unit GainRaw, if anything)",
		                   cam->info.uri);
	}
	if (gain < cam->info.min_gain * 0.999 ||
	    gain > cam->info.max_gain * 1.001)
		return camera_fail(cam, OGM_ERR_RANGE,
		                   "genicam: gain %g outside %g..%g", gain,
		                   cam->info.min_gain, cam->info.max_gain);
	arv_device_set_float_feature_value(g->dev, "Gain", db, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_RANGE, "Gain");
	rb = arv_device_get_float_feature_value(g->dev, "Gain", &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_CAMERA, "Gain");
	if (fabs(rb - db) > 0.05)
		return camera_fail(
		        cam, OGM_ERR_CAMERA,
		        "genicam: Gain %.2f dB reads back as %.2f dB", db, rb);
	return OGM_OK;
}

static int gc_set_exposure(struct camera *cam, uint32_t us, uint32_t *actual)
{
	struct gcam *g = cam->priv;
	GError *e = NULL;
	double rb;

	if (lost(cam, g))
		return OGM_ERR_DISCONNECTED;
	if (!g->exp_node)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "genicam: no exposure control");
	if (us < cam->info.min_exposure_us || us > cam->info.max_exposure_us)
		return camera_fail(cam, OGM_ERR_RANGE,
		                   "genicam: exposure %u us outside %u..%u us",
		                   us, cam->info.min_exposure_us,
		                   cam->info.max_exposure_us);
	arv_device_set_float_feature_value(g->dev, g->exp_node, (double)us, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_RANGE, g->exp_node);
	rb = arv_device_get_float_feature_value(g->dev, g->exp_node, &e);
	if (e)
		return gfail(cam, &e, OGM_ERR_CAMERA, g->exp_node);
	g->exposure_rb = (uint32_t)lround(rb);
	*actual = g->exposure_rb;
	return OGM_OK;
}

/* ---- frames ------------------------------------------------------------ */

/* Trigger source and exposure mode for an arm's mode. */
static int trigger_setup(struct camera *cam, struct gcam *g,
                         enum camera_trigger mode)
{
	int err;

	if ((int)mode == g->mode_set)
		return OGM_OK;
	if (mode == CAMERA_TRIGGER_NONE) {
		err = set_enum(cam, g, "TriggerSource", "Software", 1);
		if (!err)
			err = set_enum(cam, g, "ExposureMode", "Timed", 0);
	} else {
		if (!g->line[0])
			return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
			                   "genicam: %s has no trigger line "
			                   "(add ?line=LineN to the URI)",
			                   cam->info.uri);
		err = set_enum(cam, g, "TriggerSource", g->line, 1);
		if (!err)
			err = set_enum(cam, g, "TriggerActivation",
			               mode == CAMERA_TRIGGER_LEVEL &&
			                               !strcmp(g->activation,
			                                       "RisingEdge")
			                       ? "LevelHigh"
			                       : g->activation,
			               0);
		if (!err)
			err = set_enum(cam, g, "ExposureMode",
			               mode == CAMERA_TRIGGER_LEVEL
			                       ? "TriggerWidth"
			                       : "Timed",
			               mode == CAMERA_TRIGGER_LEVEL);
	}
	if (err)
		return err;
	g->software = mode == CAMERA_TRIGGER_NONE;
	g->mode_set = (int)mode;
	return OGM_OK;
}

static int64_t real_us(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_REALTIME, &ts);
	return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* The camera stamps a frame (GVSP/U3V leader) on its own clock; the host
 * stamps it (Aravis' system time stamp) when the leader is handled, at
 * least the transfer later. The least difference over the last frames is
 * the offset plus the shortest transfer, so camera stamp + that offset is
 * never earlier than the host time the camera stamped it. */
static void note_offset(struct gcam *g, ArvBuffer *b)
{
	guint64 cam_ns = arv_buffer_get_timestamp(b);
	guint64 sys_ns = arv_buffer_get_system_timestamp(b);

	if (!cam_ns || !sys_ns)
		return; /* a camera without time stamps */
	g->offsets_us[g->n_offsets++ % GC_OFFSETS] =
	        (int64_t)(sys_ns / 1000) - (int64_t)(cam_ns / 1000);
}

/* A frame the camera stamped before the software trigger was sent is an
 * earlier trigger's (late, or a repeat): arrival order cannot tell, the
 * host's stream thread may hand it over after this arm. */
static int before_trigger(const struct gcam *g, ArvBuffer *b, int64_t *early_us)
{
	guint64 cam_ns = arv_buffer_get_timestamp(b);
	int64_t off;
	unsigned n = g->n_offsets < GC_OFFSETS ? g->n_offsets : GC_OFFSETS;

	if (!g->software || !g->trig_real_us || !cam_ns || n < 2)
		return 0;
	off = g->offsets_us[0];
	for (unsigned i = 1; i < n; i++)
		if (g->offsets_us[i] < off)
			off = g->offsets_us[i];
	/* 1 ms for the two clocks' reading */
	*early_us = g->trig_real_us - ((int64_t)(cam_ns / 1000) + off);
	return *early_us > 1000;
}

static void discard(struct camera *cam, struct gcam *g, ArvBuffer *b)
{
	if (arv_buffer_get_status(b) == ARV_BUFFER_STATUS_SUCCESS) {
		g->last_id = arv_buffer_get_frame_id(b);
		note_offset(g, b);
	}
	cam->stats.discarded++;
	arv_stream_push_buffer(g->stream, b);
}

/* One step of a wait that ends at deadline (mono_us): a frame in *b, or
 * *b NULL after a step without one (the rig kept alive, so waits longer
 * than the controller's dead-man are fine). 1 once the deadline has
 * passed, else OGM_OK or the keepalive's error. */
static int pop_step(struct camera *cam, struct gcam *g, int64_t deadline,
                    ArvBuffer **b)
{
	int64_t left = deadline - mono_us();

	*b = NULL;
	if (left <= 0)
		return 1;
	*b = arv_stream_timeout_pop_buffer(
	        g->stream, (guint64)camera_wait_step(cam, 0, (uint64_t)left));
	return *b ? OGM_OK : camera_keepalive(cam);
}

/* Frames that arrived before this arm go back to the pool unused. After
 * a wait that timed out, the frame of that trigger may still be on its
 * way: it would arrive after this arm and pass for the new one (another
 * exposure, or another sample after a manual step). So wait for the
 * stream to fall quiet for as long as that wait lasted, discarding what
 * comes; a camera that never falls quiet sends frames untriggered. */
static int drain(struct camera *cam, struct gcam *g)
{
	ArvBuffer *b;
	int late = 0;

	while ((b = arv_stream_try_pop_buffer(g->stream)))
		discard(cam, g, b);
	if (!g->unanswered_us)
		return OGM_OK;
	/* in steps, the rig kept alive: the quiet wait is as long as a
	 * frame's whole timeout, a long exposure's longer than the dead-man */
	for (int64_t end = mono_us() + g->unanswered_us;;) {
		int err = pop_step(cam, g, end, &b);
		if (err > 0)
			break;
		if (err)
			return err;
		if (!b)
			continue;
		log_warn("genicam: %s: frame %llu came after its wait ended: "
		         "discarded",
		         cam->info.uri,
		         (unsigned long long)arv_buffer_get_frame_id(b));
		discard(cam, g, b);
		if (++late > GC_BUFFERS_MIN)
			return camera_fail(cam, OGM_ERR_CAMERA,
			                   "genicam: %s sends frames without "
			                   "a trigger",
			                   cam->info.uri);
		end = mono_us() + g->unanswered_us;
	}
	g->unanswered_us = 0;
	return OGM_OK;
}

static int software_trigger(struct camera *cam, struct gcam *g)
{
	GError *e = NULL;
	int64_t rm = real_us() - mono_us();

	/* the real-time clock stepped: the offsets seen are void */
	if (llabs(rm - g->real_minus_mono_us) > 10000)
		g->n_offsets = 0;
	g->real_minus_mono_us = rm;
	g->trig_real_us = real_us();
	arv_camera_software_trigger(g->cam, &e);
	return e ? gfail(cam, &e, OGM_ERR_CAMERA, "TriggerSoftware") : OGM_OK;
}

static int gc_arm(struct camera *cam, const struct camera_arming *arm)
{
	struct gcam *g = cam->priv;
	uint32_t actual;
	int err;

	if ((err = lost(cam, g)))
		return err;
	if (!g->stream && (err = start_stream(cam, g)))
		return err;
	if ((err = trigger_setup(cam, g, arm->mode)))
		return err;
	if (g->exp_node && (arm->exposure_us != g->exposure_rb ||
	                    arm->mode != CAMERA_TRIGGER_NONE)) {
		if ((err = gc_set_exposure(cam, arm->exposure_us, &actual)))
			return err;
	}
	if ((err = drain(cam, g)))
		return err;
	g->arm = *arm;
	g->armed = 1;
	return g->software ? software_trigger(cam, g) : OGM_OK;
}

/* GenICam 12p: pixel pairs in three bytes, LSB first. */
static const uint8_t *unpack12(struct camera *cam, struct gcam *g,
                               const uint8_t *src, size_t len, size_t npix)
{
	if (len < npix * 3 / 2) {
		camera_fail(cam, OGM_ERR_FORMAT,
		            "genicam: %s frame of %zu bytes, %zu expected",
		            g->fmt->name, len, npix * 3 / 2);
		return NULL;
	}
	if (g->unpacked_len < npix * 2) {
		uint8_t *p = realloc(g->unpacked, npix * 2);
		if (!p) {
			camera_fail(cam, OGM_ERR_NOMEM,
			            "genicam: out of memory");
			return NULL;
		}
		g->unpacked = p;
		g->unpacked_len = npix * 2;
	}
	for (size_t i = 0; i + 1 < npix; i += 2) {
		const uint8_t *s = src + i / 2 * 3;
		uint16_t a = (uint16_t)(s[0] | (s[1] & 0x0f) << 8);
		uint16_t b = (uint16_t)(s[1] >> 4 | s[2] << 4);
		g->unpacked[2 * i] = (uint8_t)a;
		g->unpacked[2 * i + 1] = (uint8_t)(a >> 8);
		g->unpacked[2 * i + 2] = (uint8_t)b;
		g->unpacked[2 * i + 3] = (uint8_t)(b >> 8);
	}
	return g->unpacked;
}

/* A frame whose leader names another pixel format than the one set (and
 * read back): its bytes would be read in the wrong layout. The camera's
 * own name for the code where it has one. */
static int wrong_format(struct camera *cam, struct gcam *g, ArvPixelFormat got)
{
	guint n = 0, m = 0;
	gint64 *codes =
	        arv_camera_dup_available_pixel_formats(g->cam, &n, NULL);
	const char **names = arv_camera_dup_available_pixel_formats_as_strings(
	        g->cam, &m, NULL);
	const char *name = NULL;
	int r;

	for (guint i = 0; codes && names && i < n && i < m; i++)
		if ((ArvPixelFormat)codes[i] == got)
			name = names[i];
	r = camera_fail(cam, OGM_ERR_FORMAT,
	                "genicam: frame in pixel format %s (0x%08x), not the "
	                "%s set",
	                name ? name : "unknown", (unsigned)got, g->fmt->name);
	g_free(codes);
	g_free(names);
	return r;
}

static int convert(struct camera *cam, struct gcam *g, ArvBuffer *b,
                   struct camera_frame *frame)
{
	size_t len = 0;
	const uint8_t *src = arv_buffer_get_data(b, &len);
	gint w = arv_buffer_get_image_width(b);
	gint h = arv_buffer_get_image_height(b);
	uint32_t bpl;

	if ((uint32_t)w != g->roi_w * g->div ||
	    (uint32_t)h != g->roi_h * g->div)
		return camera_fail(cam, OGM_ERR_FORMAT,
		                   "genicam: frame %dx%d, expected %ux%u", w, h,
		                   g->roi_w * g->div, g->roi_h * g->div);
	if (arv_buffer_get_image_pixel_format(b) != g->fmt_value)
		return wrong_format(cam, g,
		                    arv_buffer_get_image_pixel_format(b));
	bpl = (uint32_t)w * g->pf->bytes_per_sample *
	      (g->pf->family == CAMERA_FMT_RGB ? 3 : 1);
	if (g->fmt->packed12) {
		src = unpack12(cam, g, src, len, (size_t)w * h);
		if (!src)
			return OGM_ERR_FORMAT;
		len = (size_t)w * h * 2;
	}
	if (pixfmt_convert(g->pf, src, len, (uint32_t)w, (uint32_t)h, bpl, 0, 0,
	                   0, 0, frame))
		return camera_fail(cam, OGM_ERR_FORMAT,
		                   "genicam: a %s frame of %zu bytes does not "
		                   "convert (short, or samples beyond %u bits)",
		                   g->fmt->name, len, g->pf->bits);
	return OGM_OK;
}

/* After a timeout: is the camera still there? */
static int still_there(struct gcam *g)
{
	GError *e = NULL;

	if (atomic_load(&g->lost))
		return 0;
	arv_device_get_integer_feature_value(g->dev, "Width", &e);
	if (e) {
		g_clear_error(&e);
		atomic_store(&g->lost, 1);
		return 0;
	}
	return 1;
}

static int take_buffer(struct camera *cam, struct gcam *g, ArvBuffer *b,
                       struct camera_frame *frame, int *retakes)
{
	ArvBufferStatus st = arv_buffer_get_status(b);
	guint64 id = arv_buffer_get_frame_id(b);
	int64_t early = 0;
	int err;

	if (st != ARV_BUFFER_STATUS_SUCCESS) {
		cam->stats.drops++;
		log_warn("genicam: %s: frame %llu incomplete (status %d)%s",
		         cam->info.uri, (unsigned long long)id, (int)st,
		         g->software && *retakes < GC_RETAKES ? ": retaking"
		                                              : "");
		if (g->software && (*retakes)++ < GC_RETAKES) {
			cam->stats.retakes++;
			return software_trigger(cam, g) ? -1 : 1;
		}
		g->armed = 0;
		return camera_fail(cam, OGM_ERR_DROPPED,
		                   "genicam: frame %llu incomplete (status %d)",
		                   (unsigned long long)id, (int)st);
	}
	if (id == g->last_id) {
		cam->stats.discarded++;
		return 1; /* a repeat of a frame already seen */
	}
	g->last_id = id;
	note_offset(g, b);
	if (before_trigger(g, b, &early)) {
		cam->stats.discarded++;
		log_warn("genicam: %s: frame %llu was exposed %.1f ms before "
		         "its trigger: an earlier trigger's, discarded",
		         cam->info.uri, (unsigned long long)id, early / 1e3);
		return 1;
	}
	err = convert(cam, g, b, frame);
	if (err)
		return err;
	g->armed = 0;
	frame->seq = g->arm.seq;
	frame->driver_seq = (uint32_t)id;
	frame->exposure_us =
	        g->exposure_rb ? g->exposure_rb : g->arm.exposure_us;
	frame->exposure_reported = g->exposure_rb != 0;
	return 0;
}

static int gc_wait(struct camera *cam, int64_t timeout_us,
                   struct camera_frame *frame)
{
	struct gcam *g = cam->priv;
	int64_t deadline = mono_us() + timeout_us;
	int retakes = 0;

	if (!g->armed)
		return camera_fail(cam, OGM_ERR_STATE,
		                   "genicam: wait without an arm");
	for (;;) {
		ArvBuffer *b;
		int r;

		if ((r = lost(cam, g)))
			return r;
		r = pop_step(cam, g, deadline, &b);
		if (r > 0)
			break;
		if (r)
			return r;
		if (!b)
			continue;
		r = take_buffer(cam, g, b, frame, &retakes);
		arv_stream_push_buffer(g->stream, b);
		if (r < 0)
			return r == -1 ? OGM_ERR_CAMERA : r;
		if (r == 0) {
			frame->timestamp_us =
			        (int64_t)clock_now_us(cam->opts.clock);
			return OGM_OK;
		}
	}
	g->unanswered_us = timeout_us > 0 ? timeout_us : 1;
	if (!still_there(g))
		return camera_fail(cam, OGM_ERR_DISCONNECTED,
		                   "genicam: %s does not answer any more",
		                   cam->info.uri);
	return camera_fail(cam, OGM_ERR_TIMEOUT,
	                   "genicam: no frame for seq %u within %lld us%s",
	                   g->arm.seq, (long long)timeout_us,
	                   g->software ? "" : " (was the trigger line fired?)");
}

static int64_t gc_overhead(const struct camera *cam, uint32_t exposure_us)
{
	const struct gcam *g = cam->priv;
	(void)exposure_us;
	/* Readout plus transfer at a conservative 50 MB/s (GigE with
	 * resends), at least 100 ms. */
	return 100000 + (int64_t)(g->payload / 50);
}

/* ---- listing ----------------------------------------------------------- */

/* One found device, opened briefly for its formats and ranges. */
static void list_one(unsigned i, struct camera_info *ci)
{
	struct camera tmp = {0};
	char uri[160];

	memset(ci, 0, sizeof *ci);
	/* the serial number is the short stable name where there is one */
	snprintf(uri, sizeof uri, "genicam:%s",
	         arv_get_device_serial_nbr(i) && arv_get_device_serial_nbr(i)[0]
	                 ? arv_get_device_serial_nbr(i)
	                 : arv_get_device_id(i));
	snprintf(ci->uri, sizeof ci->uri, "%s", uri);
	snprintf(ci->name, sizeof ci->name, "%s %s",
	         arv_get_device_vendor(i) ? arv_get_device_vendor(i) : "",
	         arv_get_device_model(i) ? arv_get_device_model(i) : "");
	snprintf(ci->serial, sizeof ci->serial, "%s",
	         arv_get_device_serial_nbr(i) ? arv_get_device_serial_nbr(i)
	                                      : "");
	snprintf(ci->driver, sizeof ci->driver, "genicam:%s",
	         arv_get_device_protocol(i) ? arv_get_device_protocol(i) : "");
	tmp.opts.allow_no_exposure_control = 1;
	if (open_common(&tmp, uri + strlen("genicam:"), 1)) {
		log_info("%s", tmp.errmsg);
		return;
	}
	*ci = tmp.info;
	gc_close(&tmp);
}

/* "NAME:WxH" of every format ogm can convert, for `ogm list`. */
static void list_formats(struct camera *cam, struct gcam *g)
{
	GError *e = NULL;
	guint n = 0;
	const char **names = arv_camera_dup_available_pixel_formats_as_strings(
	        g->cam, &n, &e);
	size_t used = 0;

	g_clear_error(&e);
	cam->info.formats[0] = 0;
	for (guint i = 0; names && i < n; i++) {
		int k;
		if (!find_format(names[i]))
			continue;
		k = snprintf(cam->info.formats + used,
		             sizeof cam->info.formats - used, "%s%s:%ux%u",
		             used ? " " : "", names[i], g->sensor_w,
		             g->sensor_h);
		if (k < 0 || (size_t)k >= sizeof cam->info.formats - used) {
			cam->info.formats[used] = 0;
			break;
		}
		used += (size_t)k;
	}
	g_free(names);
}

static int gc_list(struct camera_info *out, size_t max, size_t *count)
{
	unsigned n;

	arv_update_device_list();
	n = arv_get_n_devices();
	if (!n)
		log_info("genicam: no GigE Vision / USB3 Vision cameras found");
	for (unsigned i = 0; i < n && i < max; i++)
		list_one(i, &out[i]);
	*count = n;
	return OGM_OK;
}

/* ---- controls (`ogm camera`) ------------------------------------------ */

/* One feature node into a camera_control. 0, or 1 for a node that is not
 * a value (a category, a register) or not implemented here. */
static int describe(struct gcam *g, ArvGcNode *n, struct camera_control *c)
{
	ArvGcFeatureNode *f = ARV_GC_FEATURE_NODE(n);
	ArvGcAccessMode am = arv_gc_feature_node_get_actual_access_mode(f);
	GError *e = NULL;
	const char *v;

	(void)g;
	memset(c, 0, sizeof *c);
	if (!arv_gc_feature_node_is_implemented(f, &e) || e) {
		g_clear_error(&e);
		return 1;
	}
	snprintf(c->name, sizeof c->name, "%s",
	         arv_gc_feature_node_get_name(f));
	c->writable =
	        am == ARV_GC_ACCESS_MODE_RW || am == ARV_GC_ACCESS_MODE_WO;
	if (c->writable && arv_gc_feature_node_is_locked(f, &e))
		c->writable = 0;
	g_clear_error(&e);
	if (ARV_IS_GC_COMMAND(n)) {
		c->type = CAMERA_CTRL_COMMAND;
		return 0;
	}
	if (ARV_IS_GC_ENUMERATION(n)) {
		guint k = 0;
		size_t used = 0;
		const char **ch =
		        arv_gc_enumeration_dup_available_string_values(
		                ARV_GC_ENUMERATION(n), &k, &e);
		c->type = CAMERA_CTRL_ENUM;
		for (guint i = 0; ch && i < k; i++) {
			int w = snprintf(c->choices + used,
			                 sizeof c->choices - used, "%s%s",
			                 used ? "\n" : "", ch[i]);
			if (w < 0 || (size_t)w >= sizeof c->choices - used)
				break;
			used += (size_t)w;
		}
		g_free(ch);
		g_clear_error(&e);
	} else if (ARV_IS_GC_FLOAT(n)) {
		ArvGcFloat *x = ARV_GC_FLOAT(n);
		c->type = CAMERA_CTRL_FLOAT;
		snprintf(c->min, sizeof c->min, "%g",
		         arv_gc_float_get_min(x, &e));
		g_clear_error(&e);
		snprintf(c->max, sizeof c->max, "%g",
		         arv_gc_float_get_max(x, &e));
		g_clear_error(&e);
		snprintf(c->unit, sizeof c->unit, "%s",
		         arv_gc_float_get_unit(x) ? arv_gc_float_get_unit(x)
		                                  : "");
	} else if (ARV_IS_GC_BOOLEAN(n)) {
		c->type = CAMERA_CTRL_BOOL;
	} else if (ARV_IS_GC_INTEGER(n)) {
		ArvGcInteger *x = ARV_GC_INTEGER(n);
		c->type = CAMERA_CTRL_INT;
		snprintf(c->min, sizeof c->min, "%lld",
		         (long long)arv_gc_integer_get_min(x, &e));
		g_clear_error(&e);
		snprintf(c->max, sizeof c->max, "%lld",
		         (long long)arv_gc_integer_get_max(x, &e));
		g_clear_error(&e);
		snprintf(c->step, sizeof c->step, "%lld",
		         (long long)arv_gc_integer_get_inc(x, &e));
		g_clear_error(&e);
		snprintf(c->unit, sizeof c->unit, "%s",
		         arv_gc_integer_get_unit(x) ? arv_gc_integer_get_unit(x)
		                                    : "");
	} else if (ARV_IS_GC_STRING(n)) {
		c->type = CAMERA_CTRL_STRING;
	} else {
		return 1;
	}
	if (am != ARV_GC_ACCESS_MODE_WO) {
		v = arv_gc_feature_node_get_value_as_string(f, &e);
		snprintf(c->value, sizeof c->value, "%s", !e && v ? v : "");
		g_clear_error(&e);
	}
	return 0;
}

/* Depth-first through the categories from Root, as arv-tool shows them. */
static void walk(struct gcam *g, ArvGc *gc, const char *cat, int depth,
                 struct camera_control *out, size_t max, size_t *count)
{
	ArvGcNode *n = arv_gc_get_node(gc, cat);

	if (!n || !ARV_IS_GC_CATEGORY(n) || depth > 8)
		return;
	for (const GSList *l = arv_gc_category_get_features(ARV_GC_CATEGORY(n));
	     l; l = l->next) {
		ArvGcNode *f = arv_gc_get_node(gc, l->data);
		struct camera_control c;
		if (!f || !ARV_IS_GC_FEATURE_NODE(f))
			continue;
		if (ARV_IS_GC_CATEGORY(f)) {
			walk(g, gc, l->data, depth + 1, out, max, count);
			continue;
		}
		if (describe(g, f, &c))
			continue;
		if (*count < max)
			out[*count] = c;
		(*count)++;
	}
}

static int gc_controls(struct camera *cam, struct camera_control *out,
                       size_t max, size_t *count)
{
	struct gcam *g = cam->priv;

	*count = 0;
	walk(g, arv_device_get_genicam(g->dev), "Root", 0, out, max, count);
	return OGM_OK;
}

static ArvGcNode *named(struct camera *cam, struct gcam *g, const char *name)
{
	ArvGcNode *n = arv_device_get_feature(g->dev, name);

	if (!n || !ARV_IS_GC_FEATURE_NODE(n) || ARV_IS_GC_CATEGORY(n)) {
		camera_fail(cam, OGM_ERR_NOT_FOUND,
		            "genicam: %s has no feature '%s'", cam->info.uri,
		            name);
		return NULL;
	}
	return n;
}

static int gc_get_control(struct camera *cam, const char *name,
                          struct camera_control *out)
{
	struct gcam *g = cam->priv;
	ArvGcNode *n = named(cam, g, name);

	if (!n)
		return OGM_ERR_NOT_FOUND;
	if (describe(g, n, out))
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "genicam: '%s' is not a value feature",
		                   name);
	return OGM_OK;
}

/* Streaming parameters (format, size) are locked while the stream runs:
 * a set that is refused is retried with the stream stopped. */
static int gc_set_control(struct camera *cam, const char *name,
                          const char *value)
{
	struct gcam *g = cam->priv;
	ArvGcNode *n = named(cam, g, name);
	struct camera_control c;
	GError *e = NULL;

	if (!n)
		return OGM_ERR_NOT_FOUND;
	if (describe(g, n, &c))
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "genicam: '%s' is not a value feature",
		                   name);
	if (!c.writable)
		return camera_fail(cam, OGM_ERR_STATE,
		                   "genicam: '%s' is read-only or locked now",
		                   name);
	if (c.type == CAMERA_CTRL_ENUM) {
		int ok = 0;
		char *save = NULL;
		for (char *t = strtok_r(c.choices, "\n", &save); t && !ok;
		     t = strtok_r(NULL, "\n", &save))
			ok = !strcmp(t, value);
		if (!ok)
			return camera_fail(
			        cam, OGM_ERR_RANGE,
			        "genicam: '%s' is not a choice of %s", value,
			        name);
	}
	if (c.type == CAMERA_CTRL_COMMAND)
		arv_gc_command_execute(ARV_GC_COMMAND(n), &e);
	else
		arv_gc_feature_node_set_value_from_string(
		        ARV_GC_FEATURE_NODE(n), value, &e);
	if (e) {
		int range = e->domain == ARV_GC_ERROR;
		return gfail(cam, &e, range ? OGM_ERR_RANGE : OGM_ERR_CAMERA,
		             name);
	}
	/* the camera's own state may have changed under us */
	g->mode_set = -1;
	g->exposure_rb = 0;
	return OGM_OK;
}

const struct camera_ops camera_genicam_ops = {
        .scheme = "genicam",
        .list = gc_list,
        .open = gc_open,
        .close = gc_close,
        .set_roi = gc_set_roi,
        .set_format = gc_set_format,
        .set_gain = gc_set_gain,
        .set_exposure = gc_set_exposure,
        .arm = gc_arm,
        .wait = gc_wait,
        .overhead_us = gc_overhead,
        .controls = gc_controls,
        .get_control = gc_get_control,
        .set_control = gc_set_control,
};
