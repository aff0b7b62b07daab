/* cmd_characterize.c - `ogm characterize`: EMVA 1288 measurement of the
 * connected camera through the rig, into a camera profile and plots
 *
 * The measurement is characterize.h's, the file profile.h's, the plots
 * plot.h's; this file parses the options, drives the rig (home, light to
 * the chosen direction, shutter, hardware or software trigger) as the
 * frame source, and prints the result.
 */
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "camera/camera.h"
#include "cli/cmd_args.h"
#include "cli/commands.h"
#include "common/text.h"         // ogm_text_fprintf
#include "common/errmsg.h"       // ogm_errmsg_status
#include "common/colorchecker.h" // ogm_colorchecker_name
#include "common/outdir.h"       // ogm_outdir_*
#include "link/clock.h"          // clock_now_us
#include "link/ctrl.h"           // ctrl_trigger, ctrl_shutter, ctrl_wait_event
#include "link/rigmove.h"        // rigmove_home_all, rigmove_axes
#include "link/session.h"
#include "link/simlink.h" // simlink_set_sample
#include "ogm_err.h"
#include "process/plot.h"
#include "radiometry/characterize.h"
#include "radiometry/colour.h"
#include "radiometry/fpnmap.h" // fpnmap_clear
#include "radiometry/profile.h"
#include "util/log.h"

#define SHUTTER_SETTLE_US 300000 /* after a shutter command */

/* The command line, parsed. */
struct char_args {
	const char *out, *uri;
	double theta, phi, gain;
	uint32_t roi_w, roi_h;
	struct characterize_params cp;
	struct session_opts so;
	int chart;    /* --chart */
	int no_maps;  /* --no-maps */
	double plate; /* --plate: the white plate's reflectance factor */
};

/* The chart's colour fit, for the profile and the table. */
struct chart_fit {
	double m[3][3];
	double before[COLOUR_PATCHES], after[COLOUR_PATCHES];
	double t; /* exposure used, s */
};

/* The rig as the frame source. */
struct rig_src {
	struct session *s;
	struct camera *cam;
	int hw;      /* hardware trigger */
	int shutter; /* -1 unknown, else where it is */
};

static void usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm characterize [OPTIONS] -o OUTDIR\n"
	        "Measure the camera's sensor by EMVA 1288 (Release 4.0, "
	        "linear model): the white\nplate (or a diffuser) at one fixed "
	        "light direction, an exposure series from\ndark to beyond "
	        "saturation, dark series with the shutter closed. Writes\n"
	        "OUTDIR/profile.json (for `ogm merge --profile` and the plan's "
	        "camera.profile)\nand OUTDIR/ptc.png, snr.png, linearity.png. "
	        "docs/characterize.md has the procedure.\n\n"
	        "  -o, --output DIR       output directory (new, or one ogm "
	        "wrote)\n"
	        "  -c, --camera URI       camera (default sim with --sim)\n"
	        "      --theta DEG        light elevation (default 15)\n"
	        "      --phi DEG          light azimuth (default 180)\n"
	        "      --roi WxH          centred region measured (default "
	        "128x96)\n"
	        "      --gain G           analogue gain multiplier (default "
	        "1)\n"
	        "      --points N         light series exposures (40)\n"
	        "      --dark-max S       longest dark exposure, s (10)\n"
	        "      --max-exposure S   longest exposure allowed, s (30)\n"
	        "      --fpn-frames N     frames averaged for DSNU/PRNU "
	        "(16)\n"
	        "      --no-maps          no per-pixel maps (by default "
	        "OUTDIR/dark_map.exr and\n"
	        "                         prnu_map.exr from the DSNU/PRNU "
	        "frames, referenced and\n"
	        "                         checksummed in the profile, for "
	        "`ogm merge --flat-field`)\n"
	        "      --chart            then the colour: the ColorChecker "
	        "(24 patches filling\n"
	        "                         the ROI) in the plate's place, a "
	        "3x3 matrix camera RGB ->\n"
	        "                         linear Rec.709 into the profile "
	        "(applied at white\n"
	        "                         normalization), dE2000 per patch "
	        "before and after\n"
	        "      --plate R          the white plate's reflectance "
	        "factor (0.99; the\n"
	        "                         plan's "
	        "plate_reflectance)\n" SESSION_HELP
	        "  -h, --help             this help\n");
}

static int parse_roi(const char *s, uint32_t *w, uint32_t *h)
{
	unsigned a, b;
	char x;
	if (sscanf(s, "%u%c%u", &a, &x, &b) != 3 || x != 'x' || a < 8 ||
	    b < 8 || a > 16384 || b > 16384)
		return -1;
	*w = a;
	*h = b;
	return 0;
}

/* -1 to go on, else the exit status. */
static int parse_args(int argc, char **argv, struct char_args *a)
{
	static const struct option opts[] = {
	        {"output", required_argument, NULL, 'o'},
	        {"camera", required_argument, NULL, 'c'},
	        {"theta", required_argument, NULL, 1},
	        {"phi", required_argument, NULL, 2},
	        {"roi", required_argument, NULL, 3},
	        {"gain", required_argument, NULL, 4},
	        {"points", required_argument, NULL, 5},
	        {"dark-max", required_argument, NULL, 6},
	        {"max-exposure", required_argument, NULL, 7},
	        {"fpn-frames", required_argument, NULL, 8},
	        {"chart", no_argument, NULL, 9},
	        {"plate", required_argument, NULL, 10},
	        {"no-maps", no_argument, NULL, 11},
	        {"help", no_argument, NULL, 'h'},
	        SESSION_LONGOPTS,
	        {NULL, 0, NULL, 0}};
	int opt, bad = 0;
	memset(a, 0, sizeof(*a));
	characterize_params_default(&a->cp);
	a->theta = 15;
	a->phi = 180;
	a->gain = 1;
	a->plate = 0.99;
	a->roi_w = 128;
	a->roi_h = 96;
	optind = 1;
	while ((opt = getopt_long(argc, argv, "o:c:h", opts, NULL)) != -1) {
		if (session_getopt(&a->so, opt, optarg))
			continue;
		char *end = NULL;
		double v = optarg ? strtod(optarg, &end) : 0;
		int num = optarg && end != optarg && !*end && isfinite(v);
		switch (opt) {
		case 'o':
			a->out = optarg;
			break;
		case 'c':
			a->uri = optarg;
			break;
		case 1:
		case 2:
			bad |= !num;
			*(opt == 1 ? &a->theta : &a->phi) = v;
			break;
		case 3:
			bad |= parse_roi(optarg, &a->roi_w, &a->roi_h) != 0;
			break;
		case 4:
			bad |= !num || !(v > 0);
			a->gain = v;
			break;
		case 5:
		case 8:
			bad |= !num || v < 2 || v > 100;
			*(opt == 5 ? &a->cp.points : &a->cp.fpn_frames) =
			        (unsigned)v;
			break;
		case 6:
		case 7:
			bad |= !num || !(v > 0);
			*(opt == 6 ? &a->cp.dark_max_s : &a->cp.t_limit_s) = v;
			break;
		case 9:
			a->chart = 1;
			break;
		case 10:
			bad |= !num || !(v > 0) || v > 2;
			a->plate = v;
			break;
		case 11:
			a->no_maps = 1;
			break;
		case 'h':
			usage(stdout);
			return 0;
		default:
			usage(stderr);
			return 2;
		}
		if (bad) {
			cmd_args_error("ogm characterize: bad value '%s'",
			               optarg);
			return 2;
		}
	}
	if (!a->out || optind < argc) {
		usage(stderr);
		return 2;
	}
	return -1;
}

/* The frame of seq after a hardware trigger; older frames are dropped. */
static int wait_seq(struct rig_src *r, uint32_t seq, uint32_t us,
                    struct camera_frame *fr)
{
	for (int k = 0; k < 8; k++) {
		int err = camera_wait_frame(
		        r->cam, camera_frame_timeout_us(r->cam, us), fr);
		if (err || fr->seq == seq)
			return err;
		camera_frame_clear(fr);
	}
	return OGM_ERR_DROPPED;
}

static int take(void *ctx, double t, int dark, uint32_t index,
                struct camera_frame *fr, char *msg, size_t len)
{
	struct rig_src *r = ctx;
	uint32_t us = (uint32_t)(t * 1e6 + 0.5), got = us;
	int err;
	if (us < 10)
		us = 10;
	/* The controller refuses a trigger whose shutter is not where the
	 * frame needs it, so it is moved first in both modes. */
	err = r->shutter == !dark ? OGM_OK : ctrl_shutter(r->s->ctrl, !dark);
	/* ... and given time to get there (a shutter still moving would
	 * light a dark frame partly). */
	if (!err && r->shutter != !dark)
		err = ctrl_idle(r->s->ctrl,
		                clock_now_us(r->s->clk) + SHUTTER_SETTLE_US);
	if (err)
		return ogm_errmsg_set(msg, len, err, "shutter: %s",
		                      ctrl_errmsg(r->s->ctrl));
	r->shutter = !dark;
	if (r->hw) {
		struct camera_arming arm = {.seq = index + 1,
		                            .exposure_us = us,
		                            .mode = CAMERA_TRIGGER_PULSE};
		err = camera_arm(r->cam, &arm);
		if (!err)
			err = ctrl_trigger(r->s->ctrl, arm.seq, OGM_TRIG_PULSE,
			                   us, dark);
		/* Waiting for trigger_done services the link, so a long
		 * dark exposure does not trip the controller's dead-man. */
		struct ogm_msg done = {0};
		uint64_t until = clock_now_us(r->s->clk) + us + 2000000ull;
		while (!err) {
			err = ctrl_wait_event(r->s->ctrl,
			                      OGM_MSG_ID_trigger_done, &done,
			                      until);
			if (!err && done.u.trigger_done.token == arm.seq)
				break;
		}
		if (err == OGM_ERR_TIMEOUT)
			err = OGM_OK; /* the frame settles it */
		if (!err)
			err = wait_seq(r, arm.seq, us, fr);
	} else {
		err = camera_set_exposure(r->cam, us, &got);
		if (!err)
			err = camera_capture(r->cam, fr);
	}
	if (err)
		return ogm_errmsg_set(msg, len, err, "frame %u (%.4g s%s): %s",
		                      index, t, dark ? ", dark" : "",
		                      camera_errmsg(r->cam));
	if (fr->encoding != CAMERA_ENC_LINEAR) {
		camera_frame_clear(fr);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOT_SUPPORTED,
		                      "the camera delivers non-linear codes: "
		                      "EMVA 1288's linear model needs raw "
		                      "data (choose a raw format)");
	}
	return OGM_OK;
}

/* Home, put the light at (theta, phi), open the camera. 0 or 1. */
static int rig_setup(const struct char_args *a, struct session *s,
                     struct rig_src *r, struct camera_info *ci)
{
	char msg[512];
	double deg[OGM_NAXES] = {0};
	struct camera_open_opts co = {.clock = s->clk, .sim = s->sim};
	const char *uri = a->uri ? a->uri : "sim";
	int err = rigmove_home_all(s, msg, sizeof msg);
	deg[OGM_AXIS_LIGHT_EL] = a->theta;
	deg[OGM_AXIS_LIGHT_AZ] = a->phi;
	if (!err)
		err = rigmove_axes(s,
		                   (1u << OGM_AXIS_LIGHT_EL) |
		                           (1u << OGM_AXIS_LIGHT_AZ),
		                   deg, 1, msg, sizeof msg);
	if (err)
		return ogm_errmsg_status("characterize", err, msg), 1;
	err = camera_open(uri, &co, &r->cam, msg, sizeof msg);
	if (!err)
		err = camera_set_roi(r->cam, UINT32_MAX, UINT32_MAX, a->roi_w,
		                     a->roi_h);
	if (!err && a->gain != 1)
		err = camera_set_gain(r->cam, a->gain);
	if (!err)
		err = camera_get_info(r->cam, ci);
	if (err) {
		char m2[640];
		snprintf(m2, sizeof m2, "camera %s: %s", uri,
		         r->cam ? camera_errmsg(r->cam) : msg);
		return ogm_errmsg_status("characterize", err, m2), 1;
	}
	r->s = s;
	r->hw = ci->has_hw_trigger;
	r->shutter = -1;
	return 0;
}

/* The three figures (characterize.h's curves), green channel's colours
 * as in the report: R, G, B lines. */
static int plots(const char *dir, const struct characterize_result *r)
{
	static const double col[3][4] = {
	        {0.85, 0.2, 0.2, 1}, {0.2, 0.6, 0.2, 1}, {0.2, 0.3, 0.85, 1}};
	static const char *const name[3] = {"R", "G", "B"};
	double x[3][CHARACTERIZE_MAX_POINTS], y[3][CHARACTERIZE_MAX_POINTS],
	        snr[3][CHARACTERIZE_MAX_POINTS], t[CHARACTERIZE_MAX_POINTS],
	        e[3][CHARACTERIZE_MAX_POINTS];
	struct plot_series s[3][3];
	char path[PATH_MAX + 32];
	unsigned n = r->nlight, nc = r->channels;
	for (unsigned i = 0; i < n; i++) {
		t[i] = r->light[i].t * 1e3;
		for (unsigned c = 0; c < nc; c++) {
			double k = r->ch[c].k_dn_per_e;
			x[c][i] = r->light[i].mean[c] - r->light[i].dmean[c];
			y[c][i] = r->light[i].var[c] - r->light[i].dvar[c];
			e[c][i] = x[c][i] > 0 ? x[c][i] / k : 1e-3;
			snr[c][i] = r->light[i].var[c] > 0
			                    ? x[c][i] / sqrt(r->light[i].var[c])
			                    : 0;
		}
	}
	for (unsigned c = 0; c < nc; c++) {
		s[0][c] = (struct plot_series){x[c], y[c],    (int)n, {0},
		                               0,    name[c], 0,      1};
		s[1][c] = (struct plot_series){e[c], snr[c],  (int)n, {0},
		                               0,    name[c], 0,      1};
		s[2][c] = (struct plot_series){t, x[c],    (int)n, {0},
		                               0, name[c], 0,      1};
		for (int f = 0; f < 3; f++)
			memcpy(s[f][c].rgba, col[c], sizeof(col[c]));
	}
	static const struct plot_axes ax[3] = {
	        {"Photon transfer (EMVA 1288)", "mean - dark (DN)",
	         "variance - dark variance (DN^2)", 0, 0, 0, 0, 0, 0},
	        {"Signal-to-noise ratio", "signal (electrons)", "SNR", 0, 0, 0,
	         0, 0, 0},
	        {"Linearity", "exposure (ms)", "mean - dark (DN)", 0, 0, 0, 0,
	         0, 0}};
	static const char *const file[3] = {"ptc.png", "snr.png",
	                                    "linearity.png"};
	int err = OGM_OK;
	for (int f = 0; f < 3 && !err; f++) {
		snprintf(path, sizeof path, "%s/%s", dir, file[f]);
		err = plot_lines(path, &ax[f], s[f], (int)nc);
	}
	plot_cleanup();
	return err;
}

static void print_result(const struct characterize_result *r)
{
	static const char *const name[3] = {"R", "G", "B"};
	printf("EMVA 1288 (linear model), %ux%u, %u-bit, %u frames\n"
	       "ch  K DN/e-  dark noise e-  dark current e-/s  black DN  "
	       "saturation e-  full well e-  LE %%  DSNU e-  PRNU %%\n",
	       r->width, r->height, r->bit_depth, r->frames);
	for (unsigned c = 0; c < r->channels; c++) {
		const struct characterize_channel *h = &r->ch[c];
		printf("%-2s  %8.5f  %13.3f  %17.3f  %8.2f  %13.0f  %12.0f  "
		       "%4.2f  %7.3f  %6.3f\n",
		       r->channels == 1 ? "Y" : name[c], h->k_dn_per_e,
		       h->read_noise_e, h->dark_current_e_s, h->black_dn,
		       h->sat_e, h->full_well_e, h->linearity_pct, h->dsnu_e,
		       h->prnu_pct);
	}
}

/* The mean of n frames at t (dark or lit) into out, as floats; frame
 * indices from *index on. */
static int average(struct rig_src *src, double t, int dark, unsigned n,
                   uint32_t *index, float *out, size_t count, char *msg,
                   size_t len)
{
	memset(out, 0, count * sizeof(float));
	for (unsigned k = 0; k < n; k++) {
		struct camera_frame fr = {0};
		int err = take(src, t, dark, (*index)++, &fr, msg, len);
		if (!err && (size_t)fr.width * fr.height * fr.channels != count)
			err = ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
			                     "chart: the frame size changed");
		for (size_t i = 0; !err && i < count; i++)
			out[i] += (float)fr.data[i] / (float)n;
		camera_frame_clear(&fr);
		if (err)
			return err;
	}
	return OGM_OK;
}

/* The chart in the plate's place: the simulator's operator swaps it, a
 * person is asked to (Enter, with the link alive). */
static int place_chart(struct rig_src *src, char *msg, size_t len)
{
	char text[256] = "", line[256];
	if (src->s->sim) {
		int err = simlink_set_sample(src->s->sim, "colorchecker", text,
		                             sizeof text);
		return err ? ogm_errmsg_set(msg, len, err,
		                            "simulator refused the chart: %s",
		                            text)
		           : OGM_OK;
	}
	fprintf(stderr, "ogm: put the ColorChecker where the white plate is "
	                "(filling the ROI, patch 'dark skin' top left), then "
	                "press Enter ");
	for (;;) {
		int err = ctrl_wait_fd(src->s->ctrl, STDIN_FILENO,
		                       clock_now_us(src->s->clk) + 1000000);
		if (err == 1)
			break;
		if (err < 0)
			return ogm_errmsg_set(msg, len, err,
			                      "waiting for Enter");
	}
	return fgets(line, sizeof line, stdin)
	               ? OGM_OK
	               : ogm_errmsg_set(msg, len, OGM_ERR_INTERRUPTED,
	                                "no chart placed");
}

/* White plate (in place), then the chart, at one exposure that puts the
 * plate at half its saturation; dark frames subtracted; the fit. */
static int chart_run(struct rig_src *src, const struct characterize_result *r,
                     double plate, struct chart_fit *f, char *msg, size_t len)
{
	size_t count = (size_t)r->width * r->height * r->channels;
	float *white = malloc(count * sizeof(float)),
	      *chart = malloc(count * sizeof(float)),
	      *dark = malloc(count * sizeof(float));
	uint32_t index = r->frames + 1000;
	double rate = 0, sat = INFINITY;
	int err = white && chart && dark ? OGM_OK : OGM_ERR_NOMEM;
	if (!err && r->channels != 3)
		err = ogm_errmsg_set(msg, len, OGM_ERR_NOT_SUPPORTED,
		                     "chart: a colour camera is needed");
	for (unsigned c = 0; c < r->channels; c++) {
		rate = fmax(rate, r->ch[c].rate_e_s);
		sat = fmin(sat, r->ch[c].sat_e);
	}
	f->t = rate > 0 ? 0.5 * sat / rate : 0;
	if (!err && !(f->t > 0))
		err = ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                     "chart: the plate's light is unknown");
	if (!err)
		err = average(src, f->t, 1, 8, &index, dark, count, msg, len);
	if (!err)
		err = average(src, f->t, 0, 8, &index, white, count, msg, len);
	if (!err)
		err = place_chart(src, msg, len);
	if (!err)
		err = average(src, f->t, 0, 8, &index, chart, count, msg, len);
	for (size_t i = 0; !err && i < count; i++) {
		white[i] -= dark[i];
		chart[i] -= dark[i];
	}
	if (!err)
		err = colour_chart_fit(chart, white, r->width, r->height, plate,
		                       f->m, f->before, f->after, msg, len);
	free(white);
	free(chart);
	free(dark);
	return err;
}

static void print_chart(const struct chart_fit *f)
{
	double b = 0, a = 0;
	printf("ColorChecker at %.4g s: CIEDE2000 to the references\n"
	       "patch                 before   after\n",
	       f->t);
	for (int p = 0; p < COLOUR_PATCHES; p++) {
		printf("%-20s  %6.2f  %6.2f\n", ogm_colorchecker_name(p),
		       f->before[p], f->after[p]);
		b += f->before[p] / COLOUR_PATCHES;
		a += f->after[p] / COLOUR_PATCHES;
	}
	printf("mean                  %6.2f  %6.2f\n", b, a);
	printf("colour matrix (camera RGB -> linear Rec.709):\n");
	for (int i = 0; i < 3; i++)
		printf("  %9.5f %9.5f %9.5f\n", f->m[i][0], f->m[i][1],
		       f->m[i][2]);
}

/* The profile and plots into d's temporary directory. 0 or 1. */
static int write_outputs(const struct ogm_outdir *d, const struct char_args *a,
                         const struct camera_info *ci,
                         const struct characterize_result *r,
                         const struct fpnmap *map, const struct chart_fit *f)
{
	struct profile p;
	char path[PATH_MAX + 32], msg[PATH_MAX + 128];
	profile_from_result(r, &p);
	snprintf(p.camera, sizeof p.camera, "%s", a->uri ? a->uri : "sim");
	snprintf(p.name, sizeof p.name, "%s", ci->name);
	snprintf(p.mode, sizeof p.mode, "%s",
	         ci->has_hw_trigger ? "hardware trigger" : "software trigger");
	snprintf(p.format, sizeof p.format, "auto");
	p.gain = a->gain;
	profile_stamp(&p);
	if (f) {
		p.has_colour = 1;
		memcpy(p.colour, f->m, sizeof p.colour);
		memcpy(p.de_before, f->before, sizeof p.de_before);
		memcpy(p.de_after, f->after, sizeof p.de_after);
	}
	snprintf(path, sizeof path, "%s/profile.json", d->tmp);
	int err = map ? profile_maps_save(&p, path, map, msg, sizeof msg)
	              : OGM_OK;
	if (!err)
		err = profile_save(&p, path, msg, sizeof msg);
	if (err)
		return ogm_errmsg_status("characterize", err, msg), 1;
	err = plots(d->tmp, r);
	if (err)
		return ogm_errmsg_status("characterize", err,
		                         "writing the plots"),
		       1;
	return 0;
}

int cmd_characterize(int argc, char **argv)
{
	struct char_args a;
	struct ogm_outdir od;
	struct session s;
	struct rig_src src = {0};
	struct camera_info ci;
	struct characterize_result *r = NULL;
	struct chart_fit fit;
	struct fpnmap map = {0};
	char msg[PATH_MAX + 128];
	int rc = parse_args(argc, argv, &a), err;

	if (rc >= 0)
		return rc;
	err = ogm_outdir_check(&od, "characterize", a.out, NULL, 0, 0, msg,
	                       sizeof msg);
	if (err)
		return ogm_errmsg_status("characterize", err, msg);
	err = session_open(&s, &a.so, 1, msg, sizeof msg);
	if (err) {
		session_close(&s);
		return ogm_errmsg_status("characterize", err, msg);
	}
	rc = rig_setup(&a, &s, &src, &ci);
	r = rc ? NULL : malloc(sizeof(*r));
	if (!rc && !r)
		rc = ogm_errmsg_status("characterize", OGM_ERR_NOMEM, "");
	if (!rc) {
		log_info("characterize: %s, light at (%g, %g), ROI %ux%u",
		         ci.name, a.theta, a.phi, a.roi_w, a.roi_h);
		err = characterize_run_maps(&a.cp, take, &src, r,
		                            a.no_maps ? NULL : &map, msg,
		                            sizeof msg);
		if (!err && a.chart)
			err = chart_run(&src, r, a.plate, &fit, msg,
			                sizeof msg);
		if (err)
			rc = ogm_errmsg_status("characterize", err, msg);
	}
	if (!rc) {
		static const char *const none[] = {NULL};
		err = ogm_outdir_create(&od, none, msg, sizeof msg);
		rc = err ? ogm_errmsg_status("characterize", err, msg)
		         : write_outputs(&od, &a, &ci, r,
		                         a.no_maps ? NULL : &map,
		                         a.chart ? &fit : NULL);
		if (!rc && (err = ogm_outdir_commit(&od, msg, sizeof msg)))
			rc = ogm_errmsg_status("characterize", err, msg);
		if (rc)
			ogm_outdir_abort(&od);
	}
	if (!rc) {
		print_result(r);
		if (a.chart)
			print_chart(&fit);
		ogm_text_fprintf(stdout, "profile: %s/profile.json\n", a.out);
		if (!a.no_maps)
			ogm_text_fprintf(
			        stdout,
			        "maps: %s/dark_map.exr, %s/prnu_map.exr\n",
			        a.out, a.out);
	}
	fpnmap_clear(&map);
	free(r);
	camera_free(src.cam);
	session_close(&s);
	return rc;
}
