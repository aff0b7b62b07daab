/* cmd_camera.c - camera bring-up: `ogm camera URI` (controls, --get,
 * --set) and `ogm snap URI` (one linear frame to EXR)
 *
 * The controls are the backend's own (GenICam feature names, V4L2 control
 * names), so what users know from arv-tool and v4l2-ctl applies. The sim
 * camera needs `--sim PATH` (it lives in ogm-sim).
 */
#include "cli/cmd_camera.h"
#include "cli/commands.h"

#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cmd_args.h"  // cmd_args_list
#include "common/errmsg.h" // ogm_errmsg_status
#include "common/exr.h"
#include "common/outdir.h" // ogm_outdir_check_file
#include "common/text.h"
#include "link/session.h"
#include "ogm_err.h"

#define MAX_CONTROLS 512

json_t *cmd_camera_jstr(const char *s)
{
	char buf[1024];

	if (ogm_text_utf8(s, strlen(s), NULL))
		return json_string(s);
	return json_string(ogm_text_terminal(buf, sizeof buf, s));
}

json_t *cmd_camera_info_json(const struct camera_info *ci)
{
	json_t *o = json_object();

	json_object_set_new(o, "uri", cmd_camera_jstr(ci->uri));
	json_object_set_new(o, "model", cmd_camera_jstr(ci->name));
	json_object_set_new(o, "driver", cmd_camera_jstr(ci->driver));
	json_object_set_new(o, "serial", cmd_camera_jstr(ci->serial));
	json_object_set_new(o, "formats", cmd_camera_jstr(ci->formats));
	json_object_set_new(o, "max_width", json_integer(ci->max_width));
	json_object_set_new(o, "max_height", json_integer(ci->max_height));
	json_object_set_new(o, "exposure_control",
	                    json_boolean(ci->has_exposure_control));
	json_object_set_new(o, "min_exposure_us",
	                    json_integer(ci->min_exposure_us));
	json_object_set_new(o, "max_exposure_us",
	                    json_integer(ci->max_exposure_us));
	json_object_set_new(o, "min_gain", json_real(ci->min_gain));
	json_object_set_new(o, "max_gain", json_real(ci->max_gain));
	json_object_set_new(o, "hw_trigger", json_boolean(ci->has_hw_trigger));
	json_object_set_new(o, "linear_raw", json_boolean(ci->has_raw));
	return o;
}

void cmd_camera_info_print(FILE *f, const struct camera_info *ci)
{
	fputs("  ", f);
	ogm_text_put_terminal(f, ci->uri);
	fputs("\n    model ", f);
	ogm_text_put_terminal(f, ci->name);
	fputs(" (", f);
	ogm_text_put_terminal(f, ci->driver);
	fputs(")", f);
	if (ci->serial[0]) {
		fputs(", serial ", f);
		ogm_text_put_terminal(f, ci->serial);
	}
	fputc('\n', f);
	if (ci->formats[0]) {
		fputs("    formats ", f);
		ogm_text_put_terminal(f, ci->formats);
		fputc('\n', f);
	}
	if (ci->has_exposure_control)
		fprintf(f, "    exposure %u..%u us", ci->min_exposure_us,
		        ci->max_exposure_us);
	else
		fputs("    no manual exposure", f);
	if (ci->max_gain > 0)
		fprintf(f, ", gain %.3g..%.3g x", ci->min_gain, ci->max_gain);
	fprintf(f, ", %s, %s\n",
	        ci->has_hw_trigger ? "hardware trigger" : "software trigger",
	        ci->has_raw ? "linear raw" : "no linear raw format");
}

static const char *type_name(enum camera_control_type t)
{
	static const char *const n[] = {"int",  "float",  "bool",
	                                "enum", "string", "command"};
	return (unsigned)t < 6 ? n[t] : "?";
}

static json_t *control_json(const struct camera_control *c)
{
	json_t *o = json_object();

	json_object_set_new(o, "name", cmd_camera_jstr(c->name));
	json_object_set_new(o, "type", json_string(type_name(c->type)));
	json_object_set_new(o, "value", cmd_camera_jstr(c->value));
	if (c->min[0])
		json_object_set_new(o, "min", cmd_camera_jstr(c->min));
	if (c->max[0])
		json_object_set_new(o, "max", cmd_camera_jstr(c->max));
	if (c->step[0])
		json_object_set_new(o, "step", cmd_camera_jstr(c->step));
	if (c->unit[0])
		json_object_set_new(o, "unit", cmd_camera_jstr(c->unit));
	if (c->type == CAMERA_CTRL_ENUM) {
		json_t *a = json_array();
		char ch[sizeof c->choices], *save = NULL;
		snprintf(ch, sizeof ch, "%s", c->choices);
		for (char *t = strtok_r(ch, "\n", &save); t;
		     t = strtok_r(NULL, "\n", &save))
			json_array_append_new(a, cmd_camera_jstr(t));
		json_object_set_new(o, "choices", a);
	}
	json_object_set_new(o, "writable", json_boolean(c->writable));
	if (c->origin[0])
		json_object_set_new(o, "value_origin",
		                    cmd_camera_jstr(c->origin));
	return o;
}

static void control_print(const struct camera_control *c)
{
	printf("  ");
	ogm_text_put_terminal(stdout, c->name);
	printf(" = ");
	ogm_text_put_terminal(stdout, c->value);
	if (c->unit[0]) {
		putchar(' ');
		ogm_text_put_terminal(stdout, c->unit);
	}
	if (c->min[0] || c->max[0]) {
		printf("  [");
		ogm_text_put_terminal(stdout, c->min);
		printf("..");
		ogm_text_put_terminal(stdout, c->max);
		printf("]");
	}
	if (c->type == CAMERA_CTRL_ENUM) {
		char ch[sizeof c->choices];
		snprintf(ch, sizeof ch, "%s", c->choices);
		for (char *p = ch; *p; p++)
			if (*p == '\n')
				*p = '|';
		printf("  {");
		ogm_text_put_terminal(stdout, ch);
		printf("}");
	}
	printf("  (%s%s", type_name(c->type), c->writable ? "" : ", read-only");
	if (c->origin[0]) {
		printf(", ");
		ogm_text_put_terminal(stdout, c->origin);
	}
	printf(")\n");
}

static void dump_json(json_t *o)
{
	json_dumpf(o, stdout, JSON_INDENT(2) | JSON_ENSURE_ASCII);
	putchar('\n');
	json_decref(o);
}

/* Open the session (only for --sim) and the camera; 0 or exit status. */
static int open_cam(const char *cmd, const char *uri, struct session *s,
                    const struct session_opts *so, struct camera **cam)
{
	struct camera_open_opts co = {0};
	char msg[512], why[400];
	int err = session_open(s, so, 0, msg, sizeof msg);

	if (err)
		return ogm_errmsg_status(cmd, err, msg);
	co.clock = s->clk;
	co.sim = s->sim;
	co.allow_no_exposure_control = 1;
	err = camera_open(uri, &co, cam, why, sizeof why);
	if (err) {
		snprintf(msg, sizeof msg, "cannot open %s: %s", uri, why);
		session_close(s);
		return ogm_errmsg_status(cmd, err, msg);
	}
	return 0;
}

static int list_controls(struct camera *cam, int json)
{
	struct camera_control *c = calloc(MAX_CONTROLS, sizeof *c);
	struct camera_info ci;
	size_t n = 0;
	int err;

	if (!c)
		return ogm_errmsg_status("camera", OGM_ERR_NOMEM,
		                         "out of memory");
	camera_get_info(cam, &ci);
	err = camera_controls(cam, c, MAX_CONTROLS, &n);
	if (err) {
		free(c);
		return ogm_errmsg_status("camera", err, camera_errmsg(cam));
	}
	if (n > MAX_CONTROLS)
		n = MAX_CONTROLS;
	if (json) {
		json_t *o = cmd_camera_info_json(&ci), *a = json_array();
		for (size_t i = 0; i < n; i++)
			json_array_append_new(a, control_json(&c[i]));
		json_object_set_new(o, "controls", a);
		dump_json(o);
	} else {
		cmd_camera_info_print(stdout, &ci);
		printf("Controls:\n");
		for (size_t i = 0; i < n; i++)
			control_print(&c[i]);
	}
	free(c);
	return 0;
}

static int get_one(struct camera *cam, const char *name, int json)
{
	struct camera_control c;
	int err = camera_get_control(cam, name, &c);

	if (err)
		return ogm_errmsg_status("camera", err, camera_errmsg(cam));
	if (json)
		dump_json(control_json(&c));
	else {
		ogm_text_put_terminal(stdout, c.value);
		putchar('\n');
	}
	return 0;
}

static int set_one(struct camera *cam, const char *arg)
{
	char name[128];
	const char *eq = strchr(arg, '=');
	int err;

	if (!eq || eq == arg || (size_t)(eq - arg) >= sizeof name) {
		fprintf(stderr, "ogm camera: --set wants NAME=VALUE\n");
		return 2;
	}
	memcpy(name, arg, (size_t)(eq - arg));
	name[eq - arg] = 0;
	err = camera_set_control(cam, name, eq + 1);
	return err ? ogm_errmsg_status("camera", err, camera_errmsg(cam)) : 0;
}

static const char camera_usage[] =
        "Usage: ogm camera URI [--json] [--set NAME=VALUE]... [--get NAME]\n"
        "Show a camera's controls with their current values and ranges, "
        "in the\nbackend's own names (GenICam features as arv-tool shows "
        "them, V4L2 controls\nas v4l2-ctl does). --set sets one (repeat "
        "for more, applied in order),\n--get prints one; both may be "
        "given (set first).\n"
        "libcamera: the ControlInfoMap's controls (ExposureTime, "
        "AnalogueGain,\nAeEnable, ...) and the camera's properties "
        "(read-only). libcamera reads\nnothing back from the device: "
        "a value is the last frame's metadata, what\n--set sent with "
        "a request, or the default (shown as its origin); a set\nthat "
        "the metadata does not report is said to be unconfirmed.\n"
        "  URI   genicam:[ID], v4l2:/dev/videoN, libcamera:[ID], sim "
        "(with --sim);\n        `ogm list` prints them\n"
        "  --json           machine-readable output\n"
        "  --sim PATH       the ogm-sim endpoint (for the sim camera)\n"
        "Exit status: 0 ok, 1 camera error (unknown control, out of "
        "range, locked),\n2 usage.\n";

int cmd_camera(int argc, char **argv)
{
	static const struct option opts[] = {{"json", no_argument, 0, 'j'},
	                                     {"get", required_argument, 0, 'g'},
	                                     {"set", required_argument, 0, 's'},
	                                     {"sim", required_argument, 0, 'S'},
	                                     {"help", no_argument, 0, 'h'},
	                                     {0, 0, 0, 0}};
	struct session_opts so = {0};
	struct session s;
	struct camera *cam = NULL;
	const char *get = NULL, *sets[32];
	int nset = 0, json = 0, c, rc;

	optind = 0;
	while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		if (c == 'j')
			json = 1;
		else if (c == 'g')
			get = optarg;
		else if (c == 's' && nset < 32)
			sets[nset++] = optarg;
		else if (c == 'S')
			so.sim_endpoint = optarg;
		else {
			fputs(camera_usage, c == 'h' ? stdout : stderr);
			return c == 'h' ? 0 : 2;
		}
	}
	if (optind != argc - 1) {
		fputs(camera_usage, stderr);
		return 2;
	}
	rc = open_cam("camera", argv[optind], &s, &so, &cam);
	if (rc)
		return rc;
	for (int i = 0; i < nset && !rc; i++)
		rc = set_one(cam, sets[i]);
	if (!rc && get)
		rc = get_one(cam, get, json);
	else if (!rc && !nset)
		rc = list_controls(cam, json);
	camera_free(cam);
	session_close(&s);
	return rc;
}

/* ---- snap ------------------------------------------------------------- */

struct snap_args {
	const char *uri, *out;
	double exposure_s, gain;
	double roi[4];
	int has_roi;
	struct session_opts so;
};

static const char snap_usage[] =
        "Usage: ogm snap URI --exposure S [--gain G] [--roi X,Y,W,H] -o "
        "FRAME.exr\n"
        "Take one frame with manual exposure and write it as a linear "
        "float EXR\n(R,G,B or Y, in the camera's DN, black level not "
        "subtracted), with the\nexposure the camera reports, pixel "
        "format, bit depth, black and white\nlevel and camera in its "
        "header. FRAME.exr must not exist.\n"
        "  --exposure S   exposure time in seconds (1/50 or 0.02)\n"
        "  --gain G       analogue gain multiplier (default 1)\n"
        "  --roi X,Y,W,H  region in output pixels (Bayer: 2x2 "
        "superpixels)\n"
        "  --sim PATH     the ogm-sim endpoint (for the sim camera)\n";

static int parse_fraction(const char *s, double *v)
{
	char *end;
	double a = strtod(s, &end);

	if (*end == '/') {
		double b = strtod(end + 1, &end);
		if (b <= 0)
			return -1;
		a /= b;
	}
	*v = a;
	return *end || !(a > 0) || !isfinite(a) ? -1 : 0;
}

static int snap_parse(int argc, char **argv, struct snap_args *a)
{
	static const struct option opts[] = {
	        {"exposure", required_argument, 0, 'e'},
	        {"gain", required_argument, 0, 'g'},
	        {"roi", required_argument, 0, 'r'},
	        {"output", required_argument, 0, 'o'},
	        {"sim", required_argument, 0, 'S'},
	        {"help", no_argument, 0, 'h'},
	        {0, 0, 0, 0}};
	int c;

	a->gain = 1;
	optind = 0;
	while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
		int bad = 0;
		if (c == 'e')
			bad = parse_fraction(optarg, &a->exposure_s) ||
			      a->exposure_s > 4000;
		else if (c == 'g')
			bad = parse_fraction(optarg, &a->gain);
		else if (c == 'r')
			bad = cmd_args_list(optarg, a->roi, 4) != 4 ||
			      (a->has_roi = 1) == 0;
		else if (c == 'o')
			a->out = optarg;
		else if (c == 'S')
			a->so.sim_endpoint = optarg;
		else {
			fputs(snap_usage, c == 'h' ? stdout : stderr);
			return c == 'h' ? -1 : 2;
		}
		if (bad) {
			cmd_args_error("ogm snap: bad --%s value '%s'",
			               c == 'e'   ? "exposure"
			               : c == 'g' ? "gain"
			                          : "roi",
			               optarg);
			return 2;
		}
	}
	if (optind != argc - 1 || !a->out || !(a->exposure_s > 0)) {
		fputs(snap_usage, stderr);
		return 2;
	}
	a->uri = argv[optind];
	for (int i = 0; a->has_roi && i < 4; i++)
		if (a->roi[i] < 0 || a->roi[i] > 65535 ||
		    a->roi[i] != floor(a->roi[i]) || (i >= 2 && !a->roi[i])) {
			fprintf(stderr, "ogm snap: --roi wants X,Y,W,H in "
			                "whole pixels, W and H > 0\n");
			return 2;
		}
	return 0;
}

static int snap_settings(struct camera *cam, const struct snap_args *a)
{
	uint32_t got;
	int err = 0;

	if (a->has_roi)
		err = camera_set_roi(cam, (uint32_t)a->roi[0],
		                     (uint32_t)a->roi[1], (uint32_t)a->roi[2],
		                     (uint32_t)a->roi[3]);
	if (!err && a->gain != 1)
		err = camera_set_gain(cam, a->gain);
	if (!err)
		err = camera_set_exposure(
		        cam, (uint32_t)lround(a->exposure_s * 1e6), &got);
	return err;
}

/* What the camera says about the frame's format and its temperature,
 * where it has such controls (GenICam SFNC names). */
static int snap_extras(struct camera *cam, struct ogm_exr *img, char *msg,
                       size_t len)
{
	static const char *const temps[] = {"DeviceTemperature",
	                                    "SensorTemperature"};
	struct camera_control c;
	int err = 0;

	if (!camera_get_control(cam, "PixelFormat", &c))
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_PIXEL_FORMAT,
		                         c.value, msg, len);
	for (size_t i = 0; !err && i < 2; i++)
		if (!camera_get_control(cam, temps[i], &c) && c.value[0]) {
			err = ogm_exr_set_float(img, OGM_EXR_ATTR_TEMPERATURE,
			                        strtof(c.value, NULL), msg,
			                        len);
			break;
		}
	return err;
}

/* The frame as float planes with its metadata. */
static int snap_write(struct camera *cam, const struct snap_args *a,
                      const struct camera_frame *fr, char *msg, size_t len)
{
	static const char *const rgb[] = {"R", "G", "B"}, *const y[] = {"Y"};
	struct camera_info ci;
	struct ogm_exr *img;
	size_t npix = (size_t)fr->width * fr->height;
	int err;

	camera_get_info(cam, &ci);
	img = ogm_exr_new((int)fr->width, (int)fr->height,
	                  fr->channels == 3 ? rgb : y, (int)fr->channels, msg,
	                  len);
	if (!img)
		return OGM_ERR_NOMEM;
	for (uint32_t ch = 0; ch < fr->channels; ch++) {
		float *p =
		        ogm_exr_plane(img, fr->channels == 3 ? rgb[ch] : y[0]);
		for (size_t i = 0; i < npix; i++)
			p[i] = fr->data[i * fr->channels + ch];
	}
	/* the attributes of a raw frame file (radiometry/rawfile.h): what
	 * `ogm merge` and `ogm calibrate` read */
	err = ogm_exr_set_standard(img, NAN, NAN, "DN", msg, len);
	if (!err)
		err = ogm_exr_set_float(img, OGM_EXR_ATTR_EXPOSURE,
		                        fr->exposure_us / 1e6f, msg, len);
	if (!err)
		err = ogm_exr_set_float(img, OGM_EXR_ATTR_EXPTIME,
		                        fr->exposure_us / 1e6f, msg, len);
	if (!err)
		err = ogm_exr_set_int(img, OGM_EXR_ATTR_EXPOSURE_REPORTED,
		                      fr->exposure_reported, msg, len);
	if (!err)
		err = ogm_exr_set_int(img, OGM_EXR_ATTR_BIT_DEPTH,
		                      (int)fr->bit_depth, msg, len);
	if (!err)
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_ENCODING,
		                         fr->encoding == CAMERA_ENC_LINEAR
		                                 ? "linear"
		                                 : "nonlinear",
		                         msg, len);
	if (!err)
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_CAMERA, ci.uri, msg,
		                         len);
	if (!err)
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_CAMERA_MODEL,
		                         ci.name, msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_BLACK,
		                         ci.sensor.black_level_dn, msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_WHITE,
		                         ci.sensor.white_level_dn, msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_CAMERA_GAIN, a->gain,
		                         msg, len);
	if (!err)
		err = snap_extras(cam, img, msg, len);
	/* where the ROI sits on the sensor: the data window */
	if (!err && a->has_roi)
		err = ogm_exr_set_window(img, (int)a->roi[0], (int)a->roi[1],
		                         (int)ci.max_width, (int)ci.max_height,
		                         msg, len);
	if (!err)
		err = ogm_exr_write(img, a->out, msg, len);
	ogm_exr_free(img);
	return err;
}

int cmd_camera_snap(int argc, char **argv)
{
	struct snap_args a = {0};
	struct session s;
	struct camera *cam = NULL;
	struct camera_frame fr = {0};
	char msg[600];
	int rc = snap_parse(argc, argv, &a), err;

	if (rc)
		return rc < 0 ? 0 : rc;
	err = ogm_outdir_check_file(a.out, NULL, 0, msg, sizeof msg);
	if (err)
		return ogm_errmsg_status("snap", err, msg);
	rc = open_cam("snap", a.uri, &s, &a.so, &cam);
	if (rc)
		return rc;
	err = snap_settings(cam, &a);
	if (!err)
		err = camera_capture(cam, &fr);
	if (err) {
		rc = ogm_errmsg_status("snap", err, camera_errmsg(cam));
	} else {
		err = snap_write(cam, &a, &fr, msg, sizeof msg);
		rc = err ? ogm_errmsg_status("snap", err, msg) : 0;
		if (!err)
			ogm_text_fprintf(
			        stdout,
			        "%s: %ux%ux%u, %u bits, exposure %u us (%s)\n",
			        a.out, fr.width, fr.height, fr.channels,
			        fr.bit_depth, fr.exposure_us,
			        fr.exposure_reported ? "reported by the camera"
			                             : "as requested");
	}
	camera_frame_clear(&fr);
	camera_free(cam);
	session_close(&s);
	return rc;
}
