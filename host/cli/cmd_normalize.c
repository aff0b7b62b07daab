/* cmd_normalize.c - `ogm normalize`: an HDR image of the sample divided by
 * the white plate's, for one light direction
 *
 * Reading and writing the images is hdrfile.h's, the division
 * normalize.h's; this file parses the options and prints what went wrong.
 */
#include "cli/commands.h"
#include "common/errmsg.h" // ogm_errmsg_status
#include "common/outdir.h" // ogm_outdir_check_file

#include <getopt.h>
#include <stdio.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cmd_args.h"  // cmd_args_list
#include "common/digest.h" // ogm_digest_free
#include "common/exr.h"
#include "files/manifest.h" // manifest_check_new
#include "radiometry/hdrfile.h"
#include "radiometry/normalize.h"
#include "radiometry/profile.h"
#include "util/log.h"
#include "ogm_err.h"

static void normalize_usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm normalize [OPTIONS] SAMPLE.exr WHITE.exr -o "
	        "OUT.exr\n"
	        "Reflectance factor = sample / white x the plate's known "
	        "reflectance, per\nchannel and pixel, for HDR images of one "
	        "light direction (dark already\nsubtracted, as `ogm merge` "
	        "writes them). An optional 'mask' channel in either\ninput "
	        "is carried into the output's mask (bit 0 input masked, "
	        "bit 1 white too dark).\n\n"
	        "  -o, --output OUT.exr the file to write (OUT.exr as a last "
	        "argument:\n"
	        "                       deprecated, still accepted)\n"
	        "  -p, --plate R,G,B    the plate's reflectance (0.99 each)\n"
	        "  -w, --min-white X    white values at or below X are too "
	        "dark (default 0)\n"
	        "      --max-dark F     refuse when more than this fraction "
	        "is too dark (0.5)\n"
	        "      --no-verify      do not check inputs that lie in a "
	        "capture dataset\n"
	        "                       against its manifest.json (size, "
	        "SHA-256)\n"
	        "      --profile FILE   camera profile with a colour matrix "
	        "(ogm characterize\n"
	        "                       --chart): the reflectance is "
	        "converted to linear Rec.709\n"
	        "  -h, --help           this help\n");
}

/* --profile: its colour matrix into np; -1, or the exit status. */
static int use_profile(const char *path, struct normalize_params *np)
{
	struct profile pr;
	char msg[PATH_MAX + 256];
	int err = profile_load(path, &pr, msg, sizeof msg);
	if (err)
		return ogm_errmsg_status("normalize", err, msg);
	if (!pr.has_colour) {
		fprintf(stderr, "ogm normalize: profile has no colour matrix "
		                "(ogm characterize --chart makes one)\n");
		return 1;
	}
	np->has_colour = 1;
	memcpy(np->colour, pr.colour, sizeof np->colour);
	return -1;
}

/* Fill np and *out from the options; -1 to go on (the two inputs at
 * argv[optind]), else the exit status. */
static int parse_args(int argc, char **argv, struct normalize_params *np,
                      int *no_verify, const char **out)
{
	static const struct option opts[] = {
	        {"plate", required_argument, NULL, 'p'},
	        {"output", required_argument, NULL, 'o'},
	        {"min-white", required_argument, NULL, 'w'},
	        {"max-dark", required_argument, NULL, 'x'},
	        {"no-verify", no_argument, NULL, 'V'},
	        {"profile", required_argument, NULL, 'P'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0}};
	double plate[3];
	int opt;

	normalize_params_default(np);
	optind = 1;
	*out = NULL;
	while ((opt = getopt_long(argc, argv, "o:p:w:h", opts, NULL)) != -1) {
		switch (opt) {
		case 'o':
			*out = optarg;
			break;
		case 'p': {
			int n = cmd_args_list(optarg, plate, 3);
			if (n != 1 && n != 3) {
				fprintf(stderr, "ogm normalize: bad --plate\n");
				return 2;
			}
			for (int c = 0; c < 3; c++)
				np->plate_reflectance[c] =
				        plate[n == 1 ? 0 : c];
			break;
		}
		case 'w':
			if (cmd_args_number("normalize", "--min-white", optarg,
			                    0, 1e12, &np->min_white))
				return 2;
			break;
		case 'x':
			if (cmd_args_number("normalize", "--max-dark", optarg,
			                    0, 1, &np->max_dark_fraction))
				return 2;
			break;
		case 'V':
			*no_verify = 1;
			break;
		case 'P': {
			int rc = use_profile(optarg, np);
			if (rc >= 0)
				return rc;
			break;
		}
		case 'h':
			normalize_usage(stdout);
			return 0;
		default:
			normalize_usage(stderr);
			return 2;
		}
	}
	*out = cmd_args_output("normalize", *out, argv + optind, argc - optind,
	                       2);
	if (!*out) {
		normalize_usage(stderr);
		return 2;
	}
	return -1;
}

/* hdrfile_read, with PATH checked against the manifest of the capture
 * dataset it lies in (unless NO_VERIFY). */
static int read_input(const char *path, int w, int h, int no_verify,
                      struct ogm_exr **img, float **values, uint8_t **mask,
                      unsigned *ch, char *msg, size_t len)
{
	struct ogm_digest *check = NULL;
	int err =
	        no_verify ? OGM_OK : manifest_check_new(path, &check, msg, len);

	if (!err)
		err = hdrfile_read(path, w, h, check, img, values, mask, ch,
		                   msg, len);
	ogm_digest_free(check);
	return err;
}

int cmd_normalize(int argc, char **argv)
{
	struct normalize_params np;
	struct normalize_stats st;
	struct ogm_exr *si = NULL, *wi = NULL;
	float *s = NULL, *w = NULL, *o = NULL;
	uint8_t *sm = NULL, *wm = NULL, *om = NULL;
	unsigned sch = 0, wch = 0;
	size_t npix;
	char msg[512];
	int no_verify = 0;
	const char *out = NULL;
	int rc = parse_args(argc, argv, &np, &no_verify, &out), err;
	char **files;

	if (rc >= 0)
		return rc;
	files = argv + optind; /* SAMPLE WHITE */
	rc = 1;
	if ((err = ogm_outdir_check_file(out, (const char *const *)files, 2,
	                                 msg, sizeof msg)))
		return ogm_errmsg_status("normalize", err, msg);
	if (read_input(files[0], 0, 0, no_verify, &si, &s, &sm, &sch, msg,
	               sizeof msg)) {
		if (msg[0])
			cmd_args_error("ogm normalize: %s", msg);
		goto out;
	}
	if (read_input(files[1], ogm_exr_width(si), ogm_exr_height(si),
	               no_verify, &wi, &w, &wm, &wch, msg, sizeof msg)) {
		if (msg[0])
			cmd_args_error("ogm normalize: %s", msg);
		cmd_args_error("ogm normalize: the white reference %s is "
		               "missing or does not match the sample",
		               files[1]);
		goto out;
	}
	if (sch != wch) {
		fprintf(stderr,
		        "ogm normalize: sample has %u channels, white "
		        "%u\n",
		        sch, wch);
		goto out;
	}
	npix = (size_t)ogm_exr_width(si) * ogm_exr_height(si);
	o = malloc(npix * sch * sizeof(float));
	om = malloc(npix);
	if (!o || !om)
		goto out;
	err = normalize_reflectance(&np, s, w, NULL, sm, wm, npix, sch, o, om,
	                            &st, msg, sizeof msg);
	if (err) {
		if (msg[0])
			log_error("%s", msg);
		cmd_args_error("ogm normalize: %s: nothing written",
		               ogm_strerror(err));
		goto out;
	}
	if (st.white_dark)
		log_warn("normalize: %zu of %zu pixels have a too dark white "
		         "(masked)",
		         st.white_dark, st.pixels);
	if (hdrfile_write(out, o, om, ogm_exr_width(si), ogm_exr_height(si),
	                  sch, "reflectance factor", NULL, 0, si, msg,
	                  sizeof msg)) {
		if (msg[0])
			cmd_args_error("ogm normalize: %s", msg);
		goto out;
	}
	rc = 0;
out:
	ogm_exr_free(si);
	ogm_exr_free(wi);
	free(s);
	free(w);
	free(o);
	free(sm);
	free(wm);
	free(om);
	return rc;
}
