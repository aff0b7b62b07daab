/* cmd_calibrate.c - `ogm calibrate`: a non-linear 8-bit camera's response
 * curve from a bracket of a static scene, read from raw frame files or
 * captured with the camera's software trigger
 *
 * The recovery and the response file are response.h's, the frame files
 * rawfile.h's; this file parses the options, takes the bracket and
 * prints what went wrong.
 */
#include "cli/commands.h"
#include "common/errmsg.h" // ogm_errmsg_status
#include "common/outdir.h" // ogm_outdir_check_file

#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"  // camera_open, camera_capture (--camera)
#include "cli/cmd_args.h"   // cmd_args_list
#include "common/errmsg.h"  // ogm_errmsg_status
#include "radiometry/hdr.h" // HDR_MAX_FRAMES
#include "radiometry/profile.h"
#include "radiometry/rawfile.h"
#include "radiometry/response.h"
#include "util/log.h"
#include "ogm_err.h"

/* The command line, parsed. */
struct calibrate_args {
	const char *out; /* -o */
	const char *uri; /* --camera, or NULL: the files */
	int profile;     /* --profile: write a camera profile */
	double exps[HDR_MAX_FRAMES];
	int nexp;
	struct response_params rp;
	char **files; /* FRAME.exr arguments without --camera */
	int nfiles;
};

/* The bracket, as response_recover() takes it. */
struct bracket {
	struct response_frame rf[HDR_MAX_FRAMES];
	int n;
	uint32_t w, h, ch;
};

static void calibrate_usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm calibrate [OPTIONS] -o RESPONSE FRAME.exr...\n"
	        "       ogm calibrate [OPTIONS] -o RESPONSE --camera URI "
	        "--exposures LIST\n"
	        "Recover a non-linear 8-bit camera's response curve (Debevec "
	        "& Malik) from a\nbracket of a static, high-contrast scene, "
	        "for `ogm merge --response`.\nFrames hold codes 0..255 in R, "
	        "G, B (or Y), exposure in ogm:exposure.\n\n"
	        "  -o, --output FILE      the response file to write\n"
	        "  -c, --camera URI       capture the bracket (software "
	        "trigger)\n"
	        "  -e, --exposures LIST   exposures in s (with --camera, or "
	        "for the files)\n"
	        "  -l, --lambda L         Debevec-Malik smoothness weight "
	        "(50)\n"
	        "  -n, --samples N        pixels Debevec-Malik samples "
	        "(150)\n"
	        "  -r, --refine N         passes of the all-pixel refinement "
	        "after it (4;\n"
	        "                         0: Debevec-Malik's curve alone, "
	        "worse: docs/hdr.md)\n"
	        "  -p, --profile          write a camera profile (JSON, for "
	        "the plan's\n"
	        "                         camera.profile and `ogm merge "
	        "--profile`) instead of\n"
	        "                         a response file: the capture then "
	        "merges this 8-bit\n"
	        "                         camera's brackets through the "
	        "curve\n"
	        "  -h, --help             this help\n");
}

/* Fill a from the command line; -1 to go on, else the exit status. */
static int parse_args(int argc, char **argv, struct calibrate_args *a)
{
	static const struct option opts[] = {
	        {"output", required_argument, NULL, 'o'},
	        {"camera", required_argument, NULL, 'c'},
	        {"exposures", required_argument, NULL, 'e'},
	        {"lambda", required_argument, NULL, 'l'},
	        {"samples", required_argument, NULL, 'n'},
	        {"refine", required_argument, NULL, 'r'},
	        {"profile", no_argument, NULL, 'p'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0}};
	int opt, n;

	memset(a, 0, sizeof(*a));
	response_params_default(&a->rp);
	optind = 1;
	while ((opt = getopt_long(argc, argv, "o:c:e:l:n:r:ph", opts, NULL)) !=
	       -1) {
		switch (opt) {
		case 'o':
			a->out = optarg;
			break;
		case 'c':
			a->uri = optarg;
			break;
		case 'e':
			a->nexp =
			        cmd_args_list(optarg, a->exps, HDR_MAX_FRAMES);
			if (a->nexp <= 0) {
				fprintf(stderr, "ogm calibrate: bad "
				                "--exposures\n");
				return 2;
			}
			break;
		case 'l':
			if (cmd_args_number("calibrate", "--lambda", optarg, 0,
			                    1e9, &a->rp.lambda))
				return 2;
			break;
		case 'n':
			if (cmd_args_int("calibrate", "--samples", optarg, 2,
			                 1000000, &n))
				return 2;
			a->rp.samples = (unsigned)n;
			break;
		case 'r':
			if (cmd_args_int("calibrate", "--refine", optarg, 0, 50,
			                 &n))
				return 2;
			a->rp.refine = (unsigned)n;
			break;
		case 'p':
			a->profile = 1;
			break;
		case 'h':
			calibrate_usage(stdout);
			return 0;
		default:
			calibrate_usage(stderr);
			return 2;
		}
	}
	a->files = argv + optind;
	a->nfiles = argc - optind;
	if (!a->out || (a->uri && (!a->nexp || a->nfiles)) ||
	    (!a->uri && (a->nfiles < 2 || (a->nexp && a->nexp != a->nfiles)))) {
		calibrate_usage(stderr);
		return 2;
	}
	char msg[PATH_MAX + 128];
	int err = ogm_outdir_check_file(a->out, (const char *const *)a->files,
	                                (size_t)a->nfiles, msg, sizeof msg);
	return err ? ogm_errmsg_status("calibrate", err, msg) : -1;
}

/* Take the bracket with the camera into cf[] and b; 0, or 1 after saying
 * why not. */
static int capture_bracket(const struct calibrate_args *a,
                           struct camera_frame *cf, struct bracket *b)
{
	struct camera_open_opts co = {0};
	struct camera *cam = NULL;
	char why[256], msg[512];
	int err, rc = 1;

	err = camera_open(a->uri, &co, &cam, why, sizeof why);
	if (err) {
		snprintf(msg, sizeof msg, "cannot open %s: %s", a->uri, why);
		return ogm_errmsg_status("calibrate", err, msg);
	}
	for (b->n = 0; b->n < a->nexp; b->n++) {
		int i = b->n;
		uint32_t us = (uint32_t)(a->exps[i] * 1e6 + 0.5), got;
		err = camera_set_exposure(cam, us, &got);
		if (!err)
			err = camera_capture(cam, &cf[i]);
		if (err) {
			snprintf(msg, sizeof msg, "capture at %g s: %s",
			         a->exps[i], camera_errmsg(cam));
			ogm_errmsg_status("calibrate", err, msg);
			goto out;
		}
		if (cf[i].bit_depth != 8) {
			cmd_args_error("ogm calibrate: %s delivers %u-bit "
			               "data; a linear raw camera needs no "
			               "response curve",
			               a->uri, cf[i].bit_depth);
			goto out;
		}
		b->rf[i] = (struct response_frame){cf[i].data,
		                                   cf[i].exposure_us / 1e6};
	}
	b->w = cf[0].width;
	b->h = cf[0].height;
	b->ch = cf[0].channels;
	rc = 0;
out:
	camera_free(cam);
	return rc;
}

/* Read the bracket from the files into raw[] and b; 0, or 1 after saying
 * why not. */
static int read_bracket(const struct calibrate_args *a, struct rawfile *raw,
                        struct bracket *b)
{
	char msg[512];

	b->n = a->nfiles;
	if (b->n > HDR_MAX_FRAMES)
		return 1;
	for (int i = 0; i < b->n; i++) {
		if (rawfile_read(a->files[i], 0, &raw[i], msg, sizeof msg)) {
			if (msg[0])
				cmd_args_error("ogm calibrate: %s", msg);
			return 1;
		}
		if (a->nexp)
			raw[i].exposure_s = a->exps[i];
		if (!(raw[i].exposure_s > 0) || raw[i].width != raw[0].width ||
		    raw[i].height != raw[0].height ||
		    raw[i].channels != raw[0].channels) {
			cmd_args_error("ogm calibrate: %s: no "
			               "exposure, or size differs",
			               a->files[i]);
			return 1;
		}
		b->rf[i] =
		        (struct response_frame){raw[i].data, raw[i].exposure_s};
	}
	b->w = (uint32_t)raw[0].width;
	b->h = (uint32_t)raw[0].height;
	b->ch = raw[0].channels;
	return 0;
}

/* Recover the curve from b and write it; 0 or 1. */
static int recover_and_save(const struct calibrate_args *a,
                            const struct bracket *b)
{
	struct response resp;
	char msg[512];
	int err;

	err = response_recover(&a->rp, b->rf, (size_t)b->n, b->w, b->h, b->ch,
	                       &resp, msg, sizeof msg);
	if (err) {
		if (msg[0])
			log_error("%s", msg);
		cmd_args_error("ogm calibrate: %s", ogm_strerror(err));
		return 1;
	}
	if (a->profile) {
		struct profile p;
		profile_from_response(&resp, b->w, b->h, &p);
		snprintf(p.camera, sizeof p.camera, "%s", a->uri ? a->uri : "");
		snprintf(p.mode, sizeof p.mode, "%s",
		         a->uri ? "software trigger" : "files");
		snprintf(p.format, sizeof p.format, "8-bit");
		profile_stamp(&p);
		err = profile_save(&p, a->out, msg, sizeof msg);
	} else {
		err = response_save(&resp, a->out, msg, sizeof msg);
	}
	if (err) {
		if (msg[0])
			log_error("%s", msg);
		return 1;
	}
	log_info("calibrate: response of %d frames written to %s%s", b->n,
	         a->out, a->profile ? " (camera profile)" : "");
	return 0;
}

int cmd_calibrate(int argc, char **argv)
{
	struct calibrate_args a;
	struct rawfile raw[HDR_MAX_FRAMES];
	struct camera_frame cf[HDR_MAX_FRAMES];
	struct bracket b;
	int rc = parse_args(argc, argv, &a);

	if (rc >= 0)
		return rc;
	memset(raw, 0, sizeof(raw));
	memset(cf, 0, sizeof(cf));
	memset(&b, 0, sizeof(b));
	rc = a.uri ? capture_bracket(&a, cf, &b) : read_bracket(&a, raw, &b);
	if (!rc)
		rc = recover_and_save(&a, &b);
	for (int i = 0; i < HDR_MAX_FRAMES; i++) {
		rawfile_clear(&raw[i]);
		camera_frame_clear(&cf[i]);
	}
	return rc;
}
