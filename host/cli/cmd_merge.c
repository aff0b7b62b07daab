/* cmd_merge.c - `ogm merge`: an exposure bracket of raw frame files into
 * one HDR image, for re-processing and for labs with their own capture
 *
 * The reading, merging and writing are radiometry/'s (rawfile.h,
 * hdrfile.h); this file parses the options, checks that the frames fit
 * together and prints what went wrong.
 */
#include "cli/commands.h"
#include "common/errmsg.h" // ogm_errmsg_status
#include "common/outdir.h" // ogm_outdir_check_file

#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h" // camera_sensor_default
#include "cli/cmd_args.h"  // cmd_args_list
#include "common/exr.h"
#include "radiometry/hdr.h"
#include "radiometry/hdrfile.h"
#include "radiometry/fpnmap.h" // fpnmap_clear
#include "radiometry/profile.h"
#include "radiometry/rawfile.h"
#include "radiometry/response.h"
#include "util/log.h"
#include "ogm_err.h"

/* The command line, parsed. */
struct merge_args {
	const char *out;                   /* -o */
	const char *response;              /* --response, or NULL */
	const char *profile;               /* --profile, or NULL */
	int flat_field;                    /* --flat-field */
	int have_sensor;                   /* -s given */
	const char *darks[HDR_MAX_FRAMES]; /* -d, in order */
	int ndark;
	double exps[HDR_MAX_FRAMES]; /* -e, seconds */
	int nexp;
	double sensor[4]; /* -s gain, read noise, black, white */
	unsigned dark_count;
	double margin, min_snr;
	int baseline;
	char **frames; /* the FRAME.exr arguments */
	int nf;
};

static void merge_usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm merge [OPTIONS] -o OUT.exr FRAME.exr...\n"
	        "Merge an exposure bracket of raw frames into one HDR "
	        "image (DN/s, dark\nsubtracted) with a validity mask "
	        "(0 valid, 1 saturated everywhere, 2 low SNR).\n\n"
	        "Each FRAME.exr holds the camera's raw DN in R, G, B (or Y) "
	        "and its exposure\nin seconds in the float attribute "
	        "ogm:exposure.\n\n"
	        "  -o, --output FILE        the HDR EXR to write\n"
	        "  -e, --exposures LIST     exposures in s, one per frame "
	        "(instead of ogm:exposure)\n"
	        "  -d, --dark FILE          dark frame (same exposure), "
	        "one per frame, in order;\n"
	        "                           without: the black level is "
	        "subtracted\n"
	        "      --dark-count N       frames averaged into each dark "
	        "(noise model; 1)\n"
	        "  -s, --sensor G,R,B,W     gain e-/DN, read noise DN, black "
	        "and white level DN\n"
	        "                           (default 1,1,0,65535: measure "
	        "yours)\n"
	        "  -p, --profile FILE       the camera profile of `ogm "
	        "characterize`: its measured\n"
	        "                           gain, read noise, dark current, "
	        "black and white level\n"
	        "                           (instead of -s); with a response "
	        "curve in it, the\n"
	        "                           8-bit merge through that curve\n"
	        "      --flat-field         with --profile: correct with its "
	        "per-pixel maps\n"
	        "                           (ogm characterize): frames "
	        "without -d get the\n"
	        "                           dark map's frame, the result is "
	        "divided by the\n"
	        "                           PRNU map; the frames must be the "
	        "profile's ROI\n"
	        "      --margin F           saturation margin below white, "
	        "fraction (0.02)\n"
	        "      --min-snr X          flag samples below this SNR (0 = "
	        "off)\n"
	        "      --response FILE      8-bit non-linear frames: merge "
	        "through this curve\n"
	        "                           from `ogm calibrate` (relative "
	        "radiance)\n"
	        "      --baseline           weights from the observed values "
	        "(comparison only)\n"
	        "  -h, --help               this help\n");
}

/* Fill a from the command line; -1 to go on, else the exit status. */

/* OUT is never one of the frames or darks and never replaces a file;
 * -1 when it may be written, else the exit status after saying why. */
static int check_output(const struct merge_args *a)
{
	const char *in[2 * HDR_MAX_FRAMES];
	size_t n = 0;
	char msg[PATH_MAX + 128];
	int err;

	for (int i = 0; i < a->nf; i++)
		in[n++] = a->frames[i];
	for (int i = 0; i < a->ndark; i++)
		in[n++] = a->darks[i];
	err = ogm_outdir_check_file(a->out, in, n, msg, sizeof msg);
	return err ? ogm_errmsg_status("merge", err, msg) : -1;
}

static int parse_args(int argc, char **argv, struct merge_args *a)
{
	static const struct option opts[] = {
	        {"output", required_argument, NULL, 'o'},
	        {"exposures", required_argument, NULL, 'e'},
	        {"dark", required_argument, NULL, 'd'},
	        {"dark-count", required_argument, NULL, 'D'},
	        {"sensor", required_argument, NULL, 's'},
	        {"margin", required_argument, NULL, 'm'},
	        {"min-snr", required_argument, NULL, 'n'},
	        {"response", required_argument, NULL, 'r'},
	        {"profile", required_argument, NULL, 'p'},
	        {"flat-field", no_argument, NULL, 'F'},
	        {"baseline", no_argument, NULL, 'b'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0}};
	int opt, n;

	memset(a, 0, sizeof(*a));
	a->sensor[0] = a->sensor[1] = 1;
	a->sensor[3] = 65535;
	a->dark_count = 1;
	a->margin = 0.02;
	optind = 1;
	while ((opt = getopt_long(argc, argv, "o:e:d:s:p:h", opts, NULL)) !=
	       -1) {
		switch (opt) {
		case 'o':
			a->out = optarg;
			break;
		case 'e':
			a->nexp =
			        cmd_args_list(optarg, a->exps, HDR_MAX_FRAMES);
			if (a->nexp <= 0) {
				fprintf(stderr, "ogm merge: bad --exposures\n");
				return 2;
			}
			break;
		case 'd':
			if (a->ndark == HDR_MAX_FRAMES) {
				fprintf(stderr,
				        "ogm merge: more than %d --dark "
				        "frames\n",
				        HDR_MAX_FRAMES);
				return 2;
			}
			a->darks[a->ndark++] = optarg;
			break;
		case 'D':
			if (cmd_args_int("merge", "--dark-count", optarg, 1,
			                 1000000, &n))
				return 2;
			a->dark_count = (unsigned)n;
			break;
		case 's':
			if (cmd_args_list(optarg, a->sensor, 4) != 4) {
				fprintf(stderr,
				        "ogm merge: --sensor needs "
				        "gain,read_noise,black,white\n");
				return 2;
			}
			a->have_sensor = 1;
			break;
		case 'p':
			a->profile = optarg;
			break;
		case 'F':
			a->flat_field = 1;
			break;
		case 'm':
			if (cmd_args_number("merge", "--margin", optarg, 0,
			                    0.99, &a->margin))
				return 2;
			break;
		case 'n':
			if (cmd_args_number("merge", "--min-snr", optarg, 0,
			                    1e9, &a->min_snr))
				return 2;
			break;
		case 'r':
			a->response = optarg;
			break;
		case 'b':
			a->baseline = 1;
			break;
		case 'h':
			merge_usage(stdout);
			return 0;
		default:
			merge_usage(stderr);
			return 2;
		}
	}
	a->frames = argv + optind;
	a->nf = argc - optind;
	if (!a->out || a->nf < 1 || a->nf > HDR_MAX_FRAMES ||
	    (a->nexp && a->nexp != a->nf) || (a->ndark && a->ndark != a->nf)) {
		fprintf(stderr,
		        "ogm merge: need -o OUT and 1..%d frames (as "
		        "many --exposures and --dark as frames)\n",
		        HDR_MAX_FRAMES);
		merge_usage(stderr);
		return 2;
	}
	if (a->flat_field && !a->profile) {
		fprintf(stderr, "ogm merge: --flat-field needs --profile (the "
		                "maps are the profile's)\n");
		return 2;
	}
	if (a->profile && (a->have_sensor || a->response)) {
		fprintf(stderr, "ogm merge: --profile replaces --sensor and "
		                "--response: give one\n");
		return 2;
	}
	return check_output(a);
}

/* Read the frames (and darks) into raw[] and dk[]; 0, or 1 after saying
 * why they cannot be merged. */
static int read_bracket(const struct merge_args *a, struct rawfile *raw,
                        struct rawfile *dk)
{
	char msg[512];

	for (int i = 0; i < a->nf; i++) {
		if (rawfile_read(a->frames[i], 0, &raw[i], msg, sizeof msg)) {
			if (msg[0])
				cmd_args_error("ogm merge: %s", msg);
			return 1;
		}
		if (a->nexp)
			raw[i].exposure_s = a->exps[i];
		if (!(raw[i].exposure_s > 0)) {
			cmd_args_error("ogm merge: %s: no exposure (attribute "
			               "ogm:exposure or --exposures)",
			               a->frames[i]);
			return 1;
		}
		if (raw[i].width != raw[0].width ||
		    raw[i].height != raw[0].height ||
		    raw[i].channels != raw[0].channels) {
			cmd_args_error("ogm merge: %s is %dx%dx%u, %s is "
			               "%dx%dx%u",
			               a->frames[i], raw[i].width,
			               raw[i].height, raw[i].channels,
			               a->frames[0], raw[0].width,
			               raw[0].height, raw[0].channels);
			return 1;
		}
		if (!a->ndark)
			continue;
		if (rawfile_read(a->darks[i], 1, &dk[i], msg, sizeof msg)) {
			if (msg[0])
				cmd_args_error("ogm merge: %s", msg);
			return 1;
		}
		if (dk[i].width != raw[0].width ||
		    dk[i].height != raw[0].height ||
		    dk[i].channels != raw[0].channels) {
			cmd_args_error("ogm merge: dark %s does not "
			               "match the frames",
			               a->darks[i]);
			return 1;
		}
	}
	return 0;
}

/* The merge's model: the profile's sensor (or its response curve), the
 * response file, or -s's numbers; 0, or 1 after saying why not. */
static int set_model(const struct merge_args *a, struct rawfile_merge_opts *mo,
                     struct response *r, struct profile *prof,
                     struct fpnmap *maps)
{
	struct camera_sensor cs;
	char msg[PATH_MAX + 512];

	if (a->response || a->profile) {
		int err = a->response ? response_load(a->response, r, msg,
		                                      sizeof msg)
		                      : profile_load(a->profile, prof, msg,
		                                     sizeof msg);
		if (err)
			return ogm_errmsg_status("merge", err, msg), 1;
	}
	if (a->response || (a->profile && prof->has_response)) {
		if (a->flat_field) {
			cmd_args_error("ogm merge: --flat-field: %s is an "
			               "8-bit camera's response curve (no "
			               "linear maps)",
			               a->profile);
			return 1;
		}
		if (!a->response)
			*r = prof->response;
		mo->response = r;
		return 0;
	}
	camera_sensor_default(&cs, 16);
	if (a->profile) {
		profile_sensor(prof, &cs);
	} else {
		cs.gain_e_per_dn = a->sensor[0];
		cs.read_noise_dn = a->sensor[1];
		cs.black_level_dn = a->sensor[2];
		cs.white_level_dn = a->sensor[3];
	}
	hdr_params_default(&mo->hdr, &cs);
	mo->hdr.saturation_margin = a->margin;
	mo->hdr.min_snr = a->min_snr;
	mo->dark_frames = a->dark_count;
	mo->observed = a->baseline;
	if (a->flat_field) {
		int err = profile_maps_load(prof, a->profile, maps, msg,
		                            sizeof msg);
		if (err)
			return ogm_errmsg_status("merge", err, msg), 1;
		mo->maps = maps;
	}
	return 0;
}

/* Merge the bracket read into raw/dk and write the result; 0 or 1. */
static int merge_and_write(const struct merge_args *a,
                           const struct rawfile *raw, const struct rawfile *dk)
{
	size_t npix = (size_t)raw[0].width * raw[0].height;
	float *rad = malloc(npix * raw[0].channels * sizeof(float));
	uint8_t *mask = malloc(npix);
	struct rawfile_merge_opts mo = {0};
	struct response r;
	struct profile prof;
	struct fpnmap maps = {0};
	struct ogm_exr *first = NULL;
	float fexp[HDR_MAX_FRAMES];
	char msg[512];
	int rc = 1, err;

	if (!rad || !mask)
		goto out;
	if (set_model(a, &mo, &r, &prof, &maps))
		goto out;
	err = rawfile_merge(&mo, raw, a->ndark ? dk : NULL, (size_t)a->nf, rad,
	                    mask, msg, sizeof msg);
	if (err) {
		if (msg[0])
			log_error("%s", msg);
		cmd_args_error("ogm merge: %s", ogm_strerror(err));
		goto out;
	}
	for (int i = 0; i < a->nf; i++)
		fexp[i] = (float)raw[i].exposure_s;
	ogm_exr_read_header(a->frames[0], &first, NULL, 0);
	if (hdrfile_write(a->out, rad, mask, raw[0].width, raw[0].height,
	                  raw[0].channels,
	                  mo.response ? "relative radiance" : "DN/s", fexp,
	                  a->nf, first, msg, sizeof msg)) {
		if (msg[0])
			cmd_args_error("ogm merge: %s", msg);
		goto out;
	}
	rc = 0;
out:
	fpnmap_clear(&maps);
	ogm_exr_free(first);
	free(rad);
	free(mask);
	return rc;
}

int cmd_merge(int argc, char **argv)
{
	struct rawfile raw[HDR_MAX_FRAMES], dk[HDR_MAX_FRAMES];
	struct merge_args a;
	int rc = parse_args(argc, argv, &a);

	if (rc >= 0)
		return rc;
	memset(raw, 0, sizeof(raw));
	memset(dk, 0, sizeof(dk));
	rc = read_bracket(&a, raw, dk);
	if (!rc)
		rc = merge_and_write(&a, raw, dk);
	for (int i = 0; i < HDR_MAX_FRAMES; i++) {
		rawfile_clear(&raw[i]);
		rawfile_clear(&dk[i]);
	}
	return rc;
}
