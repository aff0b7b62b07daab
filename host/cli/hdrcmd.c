/* hdrcmd.c - `ogm merge`, `ogm normalize`, `ogm calibrate`: the HDR,
 * normalization and response code (hdr.h, normalize.h, response.h) on
 * files, for re-processing and for labs with their own capture.
 *
 * Raw frames on disk are float32 EXRs whose R, G, B (or Y) hold the
 * camera's integer DN, with the exposure in seconds in the float attribute
 * "ogm:exposure" (or given with --exposures).
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h" // camera_open, camera_capture (calibrate --camera)
#include "common/exr.h"
#include "radiometry/hdr.h"
#include "cli/hdrcmd.h"
#include "util/log.h"
#include "radiometry/normalize.h"
#include "ogm_err.h"
#include "radiometry/response.h"

static const char *const rgb_names[] = {"R", "G", "B"};
static const char *const y_names[] = {"Y"};

/* A raw frame file decoded to the camera_frame layout. */
struct rawfile {
	uint16_t *data;
	float *dark; /* set for dark files: the same values as floats */
	int width, height;
	unsigned channels;
	double exposure_s;
};

static void rawfile_clear(struct rawfile *r)
{
	free(r->data);
	free(r->dark);
	memset(r, 0, sizeof(*r));
}

/* Read PATH as a raw frame. as_dark keeps float values (averaged darks
 * are not integers). */
static int rawfile_read(const char *path, int as_dark, struct rawfile *r)
{
	struct ogm_exr *img = NULL;
	const float *pl[3];
	size_t npix;
	float e;
	int err;

	memset(r, 0, sizeof(*r));
	err = ogm_exr_read(path, &img);
	if (err) {
		fprintf(stderr, "ogm: %s\n", ogm_exr_errmsg());
		return err;
	}
	r->width = ogm_exr_width(img);
	r->height = ogm_exr_height(img);
	if (!ogm_exr_check_layout(img, path, 0, 0, rgb_names, 3))
		r->channels = 3;
	else if (!ogm_exr_check_layout(img, path, 0, 0, y_names, 1))
		r->channels = 1;
	else {
		fprintf(stderr, "ogm: %s: needs channels R, G, B or Y\n", path);
		ogm_exr_free(img);
		return OGM_ERR_FORMAT;
	}
	for (unsigned c = 0; c < r->channels; c++)
		pl[c] = ogm_exr_plane_const(img, r->channels == 3 ? rgb_names[c]
		                                                  : y_names[0]);
	if (!ogm_exr_get_float(img, "ogm:exposure", &e))
		r->exposure_s = e;
	npix = (size_t)r->width * r->height;
	if (as_dark)
		r->dark = malloc(npix * r->channels * sizeof(float));
	else
		r->data = malloc(npix * r->channels * sizeof(uint16_t));
	if (!r->dark && !r->data) {
		ogm_exr_free(img);
		return OGM_ERR_NOMEM;
	}
	for (size_t i = 0; i < npix; i++)
		for (unsigned c = 0; c < r->channels; c++) {
			float v = pl[c][i];
			size_t k = i * r->channels + c;
			if (!(v >= 0 && v <= 65535) ||
			    (!as_dark && v != floorf(v))) {
				fprintf(stderr,
				        "ogm: %s: pixel %zu = %g is not raw DN "
				        "(an integer 0..65535)\n",
				        path, i, v);
				ogm_exr_free(img);
				rawfile_clear(r);
				return OGM_ERR_FORMAT;
			}
			if (as_dark)
				r->dark[k] = v;
			else
				r->data[k] = (uint16_t)v;
		}
	ogm_exr_free(img);
	return OGM_OK;
}

/* "a,b,c" -> up to max doubles; returns the count or -1. */
static int parse_list(const char *s, double *v, int max)
{
	int n = 0;
	char *end;

	while (*s && n < max) {
		errno = 0;
		v[n] = strtod(s, &end);
		if (end == s || errno)
			return -1;
		n++;
		if (*end == ',')
			end++;
		else if (*end)
			return -1;
		s = end;
	}
	return *s ? -1 : n;
}

static int write_result(const char *path, const float *rad, const uint8_t *mask,
                        int w, int h, unsigned ch, const char *units,
                        const float *exposures, int nexp,
                        const struct ogm_exr *from)
{
	const char *names4[] = {"R", "G", "B", "mask"};
	const char *names2[] = {"Y", "mask"};
	struct ogm_exr *img = ch == 3 ? ogm_exr_new(w, h, names4, 4)
	                              : ogm_exr_new(w, h, names2, 2);
	size_t npix = (size_t)w * h;
	float tx = 0, ty = 0;
	int err;

	if (!img)
		return OGM_ERR_NOMEM;
	for (unsigned c = 0; c < ch; c++) {
		float *pl = ogm_exr_plane(img, ch == 3 ? names4[c] : "Y");
		for (size_t i = 0; i < npix; i++)
			pl[i] = rad[i * ch + c];
	}
	{
		float *pm = ogm_exr_plane(img, "mask");
		for (size_t i = 0; i < npix; i++)
			pm[i] = mask[i];
	}
	/* keep the light direction of the input where there is one */
	if (from)
		ogm_exr_get_v2f(from, OGM_EXR_ATTR_LIGHT_DIR, &tx, &ty);
	err = ogm_exr_set_standard(img, tx, ty, units);
	if (!err && exposures && nexp)
		err = ogm_exr_set_floatvec(img, OGM_EXR_ATTR_EXPOSURES,
		                           exposures, nexp);
	if (!err)
		err = ogm_exr_write(img, path);
	if (err)
		fprintf(stderr, "ogm: %s\n", ogm_exr_errmsg());
	ogm_exr_free(img);
	return err;
}

/* ---- ogm merge ----------------------------------------------------------- */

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

int cmd_merge(int argc, char **argv)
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
	        {"baseline", no_argument, NULL, 'b'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0}};
	const char *out = NULL, *resp_path = NULL, *darks[HDR_MAX_FRAMES];
	double exps[HDR_MAX_FRAMES], sensor[4] = {1, 1, 0, 65535};
	int nexp = 0, ndark = 0, baseline = 0, opt, rc = 1, nf;
	unsigned dark_count = 1;
	struct hdr_params p;
	struct camera_sensor cs;
	struct rawfile raw[HDR_MAX_FRAMES], dk[HDR_MAX_FRAMES];
	struct hdr_frame hf[HDR_MAX_FRAMES];
	struct response_frame rf[HDR_MAX_FRAMES];
	struct ogm_exr *first = NULL;
	float *rad = NULL, fexp[HDR_MAX_FRAMES];
	uint8_t *mask = NULL;
	double margin = 0.02, min_snr = 0;
	char msg[512];
	int err;

	memset(raw, 0, sizeof(raw));
	memset(dk, 0, sizeof(dk));
	optind = 1;
	while ((opt = getopt_long(argc, argv, "o:e:d:s:h", opts, NULL)) != -1) {
		switch (opt) {
		case 'o':
			out = optarg;
			break;
		case 'e':
			nexp = parse_list(optarg, exps, HDR_MAX_FRAMES);
			if (nexp <= 0) {
				fprintf(stderr, "ogm merge: bad --exposures\n");
				return 2;
			}
			break;
		case 'd':
			if (ndark == HDR_MAX_FRAMES)
				return 2;
			darks[ndark++] = optarg;
			break;
		case 'D':
			dark_count = (unsigned)atoi(optarg);
			break;
		case 's':
			if (parse_list(optarg, sensor, 4) != 4) {
				fprintf(stderr,
				        "ogm merge: --sensor needs "
				        "gain,read_noise,black,white\n");
				return 2;
			}
			break;
		case 'm':
			margin = atof(optarg);
			break;
		case 'n':
			min_snr = atof(optarg);
			break;
		case 'r':
			resp_path = optarg;
			break;
		case 'b':
			baseline = 1;
			break;
		case 'h':
			merge_usage(stdout);
			return 0;
		default:
			merge_usage(stderr);
			return 2;
		}
	}
	nf = argc - optind;
	if (!out || nf < 1 || nf > HDR_MAX_FRAMES || (nexp && nexp != nf) ||
	    (ndark && ndark != nf)) {
		fprintf(stderr,
		        "ogm merge: need -o OUT and 1..%d frames (as "
		        "many --exposures and --dark as frames)\n",
		        HDR_MAX_FRAMES);
		merge_usage(stderr);
		return 2;
	}
	for (int i = 0; i < nf; i++) {
		if (rawfile_read(argv[optind + i], 0, &raw[i]))
			goto out;
		if (nexp)
			raw[i].exposure_s = exps[i];
		if (!(raw[i].exposure_s > 0)) {
			fprintf(stderr,
			        "ogm merge: %s: no exposure (attribute "
			        "ogm:exposure or --exposures)\n",
			        argv[optind + i]);
			goto out;
		}
		if (raw[i].width != raw[0].width ||
		    raw[i].height != raw[0].height ||
		    raw[i].channels != raw[0].channels) {
			fprintf(stderr,
			        "ogm merge: %s is %dx%dx%u, %s is "
			        "%dx%dx%u\n",
			        argv[optind + i], raw[i].width, raw[i].height,
			        raw[i].channels, argv[optind], raw[0].width,
			        raw[0].height, raw[0].channels);
			goto out;
		}
		if (ndark) {
			if (rawfile_read(darks[i], 1, &dk[i]))
				goto out;
			if (dk[i].width != raw[0].width ||
			    dk[i].height != raw[0].height ||
			    dk[i].channels != raw[0].channels) {
				fprintf(stderr,
				        "ogm merge: dark %s does not "
				        "match the frames\n",
				        darks[i]);
				goto out;
			}
		}
		hf[i] = (struct hdr_frame){raw[i].data,
		                           ndark ? dk[i].dark : NULL,
		                           dark_count, raw[i].exposure_s};
		rf[i] = (struct response_frame){raw[i].data, raw[i].exposure_s};
		fexp[i] = (float)raw[i].exposure_s;
	}
	{
		size_t npix = (size_t)raw[0].width * raw[0].height;
		rad = malloc(npix * raw[0].channels * sizeof(float));
		mask = malloc(npix);
		if (!rad || !mask)
			goto out;
	}
	if (resp_path) {
		struct response r;
		if (response_load(resp_path, &r, msg, sizeof msg)) {
			if (msg[0])
				log_error("%s", msg);
			goto out;
		}
		err = response_merge(&r, rf, (size_t)nf, (uint32_t)raw[0].width,
		                     (uint32_t)raw[0].height, raw[0].channels,
		                     rad, mask, msg, sizeof msg);
	} else {
		camera_sensor_default(&cs, 16);
		cs.gain_e_per_dn = sensor[0];
		cs.read_noise_dn = sensor[1];
		cs.black_level_dn = sensor[2];
		cs.white_level_dn = sensor[3];
		hdr_params_default(&p, &cs);
		p.saturation_margin = margin;
		p.min_snr = min_snr;
		err = (baseline ? hdr_merge_observed : hdr_merge)(
		        &p, hf, (size_t)nf, (uint32_t)raw[0].width,
		        (uint32_t)raw[0].height, raw[0].channels, rad, mask,
		        NULL, msg, sizeof msg);
	}
	if (err) {
		if (msg[0])
			log_error("%s", msg);
		fprintf(stderr, "ogm merge: %s\n", ogm_strerror(err));
		goto out;
	}
	ogm_exr_read_header(argv[optind], &first);
	if (write_result(out, rad, mask, raw[0].width, raw[0].height,
	                 raw[0].channels,
	                 resp_path ? "relative radiance" : "DN/s", fexp, nf,
	                 first))
		goto out;
	rc = 0;
out:
	for (int i = 0; i < HDR_MAX_FRAMES; i++) {
		rawfile_clear(&raw[i]);
		rawfile_clear(&dk[i]);
	}
	ogm_exr_free(first);
	free(rad);
	free(mask);
	return rc;
}

/* ---- ogm normalize ------------------------------------------------------- */

static void normalize_usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm normalize [OPTIONS] SAMPLE.exr WHITE.exr OUT.exr\n"
	        "Reflectance factor = sample / white x the plate's known "
	        "reflectance, per\nchannel and pixel, for HDR images of one "
	        "light direction (dark already\nsubtracted, as `ogm merge` "
	        "writes them). An optional 'mask' channel in either\ninput "
	        "is carried into the output's mask (bit 0 input masked, "
	        "bit 1 white too dark).\n\n"
	        "  -p, --plate R,G,B    the plate's reflectance (0.99 each)\n"
	        "  -w, --min-white X    white values at or below X are too "
	        "dark (default 0)\n"
	        "      --max-dark F     refuse when more than this fraction "
	        "is too dark (0.5)\n"
	        "  -h, --help           this help\n");
}

/* HDR image -> interleaved floats + mask. */
static int read_hdr(const char *path, struct ogm_exr **img, float **v,
                    uint8_t **m, unsigned *ch, int w, int h)
{
	size_t npix;
	const float *pl[3], *pm;
	int err = ogm_exr_read(path, img);

	if (err) {
		fprintf(stderr, "ogm normalize: %s\n", ogm_exr_errmsg());
		return err;
	}
	if (!ogm_exr_check_layout(*img, path, w, h, rgb_names, 3))
		*ch = 3;
	else if (!ogm_exr_check_layout(*img, path, w, h, y_names, 1))
		*ch = 1;
	else {
		fprintf(stderr, "ogm normalize: %s\n", ogm_exr_errmsg());
		return OGM_ERR_FORMAT;
	}
	if (ogm_exr_check_finite(*img, path)) {
		fprintf(stderr, "ogm normalize: %s\n", ogm_exr_errmsg());
		return OGM_ERR_RANGE;
	}
	npix = (size_t)ogm_exr_width(*img) * ogm_exr_height(*img);
	*v = malloc(npix * *ch * sizeof(float));
	*m = malloc(npix);
	if (!*v || !*m)
		return OGM_ERR_NOMEM;
	for (unsigned c = 0; c < *ch; c++)
		pl[c] = ogm_exr_plane_const(*img,
		                            *ch == 3 ? rgb_names[c] : "Y");
	pm = ogm_exr_plane_const(*img, "mask");
	for (size_t i = 0; i < npix; i++) {
		for (unsigned c = 0; c < *ch; c++)
			(*v)[i * *ch + c] = pl[c][i];
		(*m)[i] = pm && pm[i] != 0;
	}
	return OGM_OK;
}

int cmd_normalize(int argc, char **argv)
{
	static const struct option opts[] = {
	        {"plate", required_argument, NULL, 'p'},
	        {"min-white", required_argument, NULL, 'w'},
	        {"max-dark", required_argument, NULL, 'x'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0}};
	struct normalize_params np;
	struct normalize_stats st;
	struct ogm_exr *si = NULL, *wi = NULL;
	float *s = NULL, *w = NULL, *o = NULL;
	uint8_t *sm = NULL, *wm = NULL, *om = NULL;
	unsigned sch = 0, wch = 0;
	char msg[512];
	int opt, rc = 1, err;
	double plate[3];

	normalize_params_default(&np);
	optind = 1;
	while ((opt = getopt_long(argc, argv, "p:w:h", opts, NULL)) != -1) {
		switch (opt) {
		case 'p': {
			int n = parse_list(optarg, plate, 3);
			if (n != 1 && n != 3) {
				fprintf(stderr, "ogm normalize: bad --plate\n");
				return 2;
			}
			for (int c = 0; c < 3; c++)
				np.plate_reflectance[c] = plate[n == 1 ? 0 : c];
			break;
		}
		case 'w':
			np.min_white = atof(optarg);
			break;
		case 'x':
			np.max_dark_fraction = atof(optarg);
			break;
		case 'h':
			normalize_usage(stdout);
			return 0;
		default:
			normalize_usage(stderr);
			return 2;
		}
	}
	if (argc - optind != 3) {
		normalize_usage(stderr);
		return 2;
	}
	if (read_hdr(argv[optind], &si, &s, &sm, &sch, 0, 0))
		goto out;
	if (read_hdr(argv[optind + 1], &wi, &w, &wm, &wch, ogm_exr_width(si),
	             ogm_exr_height(si))) {
		fprintf(stderr,
		        "ogm normalize: the white reference %s is "
		        "missing or does not match the sample\n",
		        argv[optind + 1]);
		goto out;
	}
	if (sch != wch) {
		fprintf(stderr,
		        "ogm normalize: sample has %u channels, white "
		        "%u\n",
		        sch, wch);
		goto out;
	}
	{
		size_t npix = (size_t)ogm_exr_width(si) * ogm_exr_height(si);
		o = malloc(npix * sch * sizeof(float));
		om = malloc(npix);
		if (!o || !om)
			goto out;
		err = normalize_reflectance(&np, s, w, NULL, sm, wm, npix, sch,
		                            o, om, &st, msg, sizeof msg);
	}
	if (err) {
		if (msg[0])
			log_error("%s", msg);
		fprintf(stderr, "ogm normalize: %s: nothing written\n",
		        ogm_strerror(err));
		goto out;
	}
	if (st.white_dark)
		log_warn("normalize: %zu of %zu pixels have a too dark white "
		         "(masked)",
		         st.white_dark, st.pixels);
	if (write_result(argv[optind + 2], o, om, ogm_exr_width(si),
	                 ogm_exr_height(si), sch, "reflectance factor", NULL, 0,
	                 si))
		goto out;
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

/* ---- ogm calibrate ------------------------------------------------------- */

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
	        "  -l, --lambda L         smoothness weight (50)\n"
	        "  -n, --samples N        pixels sampled (150)\n"
	        "  -h, --help             this help\n");
}

int cmd_calibrate(int argc, char **argv)
{
	static const struct option opts[] = {
	        {"output", required_argument, NULL, 'o'},
	        {"camera", required_argument, NULL, 'c'},
	        {"exposures", required_argument, NULL, 'e'},
	        {"lambda", required_argument, NULL, 'l'},
	        {"samples", required_argument, NULL, 'n'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0}};
	struct response_params rp;
	struct response resp;
	struct response_frame rf[HDR_MAX_FRAMES];
	struct rawfile raw[HDR_MAX_FRAMES];
	struct camera_frame cf[HDR_MAX_FRAMES];
	struct camera *cam = NULL;
	const char *out = NULL, *uri = NULL;
	double exps[HDR_MAX_FRAMES];
	int nexp = 0, nf = 0, opt, rc = 1, err;
	uint32_t w = 0, h = 0, ch = 0;
	char msg[512];

	memset(raw, 0, sizeof(raw));
	memset(cf, 0, sizeof(cf));
	response_params_default(&rp);
	optind = 1;
	while ((opt = getopt_long(argc, argv, "o:c:e:l:n:h", opts, NULL)) !=
	       -1) {
		switch (opt) {
		case 'o':
			out = optarg;
			break;
		case 'c':
			uri = optarg;
			break;
		case 'e':
			nexp = parse_list(optarg, exps, HDR_MAX_FRAMES);
			if (nexp <= 0) {
				fprintf(stderr, "ogm calibrate: bad "
				                "--exposures\n");
				return 2;
			}
			break;
		case 'l':
			rp.lambda = atof(optarg);
			break;
		case 'n':
			rp.samples = (unsigned)atoi(optarg);
			break;
		case 'h':
			calibrate_usage(stdout);
			return 0;
		default:
			calibrate_usage(stderr);
			return 2;
		}
	}
	if (!out || (uri && (!nexp || optind != argc)) ||
	    (!uri && (argc - optind < 2 || (nexp && nexp != argc - optind)))) {
		calibrate_usage(stderr);
		return 2;
	}
	if (uri) {
		struct camera_open_opts co = {0};
		err = camera_open(uri, &co, &cam);
		if (err) {
			fprintf(stderr, "ogm calibrate: cannot open %s: %s\n",
			        uri, ogm_strerror(err));
			goto out;
		}
		for (nf = 0; nf < nexp; nf++) {
			uint32_t us = (uint32_t)(exps[nf] * 1e6 + 0.5), got;
			err = camera_set_exposure(cam, us, &got);
			if (!err)
				err = camera_capture(cam, &cf[nf]);
			if (err) {
				fprintf(stderr,
				        "ogm calibrate: capture at %g "
				        "s: %s\n",
				        exps[nf], ogm_strerror(err));
				goto out;
			}
			if (cf[nf].bit_depth != 8) {
				fprintf(stderr,
				        "ogm calibrate: %s delivers %u-bit "
				        "data; a linear raw camera needs no "
				        "response curve\n",
				        uri, cf[nf].bit_depth);
				goto out;
			}
			rf[nf] = (struct response_frame){
			        cf[nf].data, cf[nf].exposure_us / 1e6};
		}
		w = cf[0].width;
		h = cf[0].height;
		ch = cf[0].channels;
	} else {
		nf = argc - optind;
		if (nf > HDR_MAX_FRAMES)
			goto out;
		for (int i = 0; i < nf; i++) {
			if (rawfile_read(argv[optind + i], 0, &raw[i]))
				goto out;
			if (nexp)
				raw[i].exposure_s = exps[i];
			if (!(raw[i].exposure_s > 0) ||
			    raw[i].width != raw[0].width ||
			    raw[i].height != raw[0].height ||
			    raw[i].channels != raw[0].channels) {
				fprintf(stderr,
				        "ogm calibrate: %s: no "
				        "exposure, or size differs\n",
				        argv[optind + i]);
				goto out;
			}
			rf[i] = (struct response_frame){raw[i].data,
			                                raw[i].exposure_s};
		}
		w = (uint32_t)raw[0].width;
		h = (uint32_t)raw[0].height;
		ch = raw[0].channels;
	}
	err = response_recover(&rp, rf, (size_t)nf, w, h, ch, &resp, msg,
	                       sizeof msg);
	if (err) {
		if (msg[0])
			log_error("%s", msg);
		fprintf(stderr, "ogm calibrate: %s\n", ogm_strerror(err));
		goto out;
	}
	if (response_save(&resp, out, msg, sizeof msg)) {
		if (msg[0])
			log_error("%s", msg);
		goto out;
	}
	log_info("calibrate: response of %d frames written to %s", nf, out);
	rc = 0;
out:
	for (int i = 0; i < HDR_MAX_FRAMES; i++) {
		rawfile_clear(&raw[i]);
		camera_frame_clear(&cf[i]);
	}
	camera_free(cam);
	return rc;
}
