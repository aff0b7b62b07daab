/* bracketfile.c - one bracket's raw frames in one EXR (bracketfile.h) */
#include "radiometry/bracketfile.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "common/exr.h"
#include "radiometry/hdrfile.h" // hdrfile_tag
#include "ogm_err.h"

/* Frame k's channel c: "f03.G". */
static void channel(char *buf, size_t n, unsigned k, unsigned channels,
                    unsigned c)
{
	/* c < channels <= 3; the modulo tells GCC's -O3 format check so */
	snprintf(buf, n, "f%02u.%c", k, channels == 1 ? 'Y' : "RGB"[c % 3]);
}

static void frame_attr(char *buf, size_t n, unsigned k)
{
	snprintf(buf, n, "%s%02u", OGM_EXR_ATTR_FRAME_PREFIX, k);
}

static struct ogm_exr *new_image(const struct bracketfile *b, char *msg,
                                 size_t len)
{
	char names[HDR_MAX_FRAMES * 3][16];
	const char *np[HDR_MAX_FRAMES * 3];
	unsigned m = 0;

	for (unsigned k = 0; k < b->n; k++)
		for (unsigned c = 0; c < b->channels; c++, m++) {
			channel(names[m], sizeof names[m], k, b->channels, c);
			np[m] = names[m];
		}
	return ogm_exr_new(b->width, b->height, np, (int)m, msg, len);
}

static int set_model(struct ogm_exr *img, const struct bracketfile *b,
                     char *msg, size_t len)
{
	const struct camera_sensor *s = &b->hp.sensor;
	int err = ogm_exr_set_double(img, OGM_EXR_ATTR_GAIN_E, s->gain_e_per_dn,
	                             msg, len);

	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_READ_NOISE,
		                         s->read_noise_dn, msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_BLACK,
		                         s->black_level_dn, msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_WHITE,
		                         s->white_level_dn, msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_FULL_WELL,
		                         s->full_well_e, msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_DARK_CURRENT,
		                         s->dark_current_e_s, msg, len);
	if (!err)
		err = ogm_exr_set_int(img, OGM_EXR_ATTR_BIT_DEPTH,
		                      (int)s->bit_depth, msg, len);
	if (!err)
		err = ogm_exr_set_int(img, OGM_EXR_ATTR_MEASURED, s->measured,
		                      msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_SAT_MARGIN,
		                         b->hp.saturation_margin, msg, len);
	if (!err)
		err = ogm_exr_set_int(img, OGM_EXR_ATTR_ITERATIONS,
		                      (int)b->hp.iterations, msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_MIN_SNR,
		                         b->hp.min_snr, msg, len);
	if (!err)
		err = ogm_exr_set_int(img, OGM_EXR_ATTR_DARK_FRAMES,
		                      (int)b->dark_frames, msg, len);
	if (!err)
		err = ogm_exr_set_double(img, OGM_EXR_ATTR_CAMERA_GAIN,
		                         b->camera_gain, msg, len);
	if (!err)
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_MERGE,
		                         b->nonlinear ? "response" : "linear",
		                         msg, len);
	return err;
}

/* The frames' exposures and metadata. */
static int set_frames(struct ogm_exr *img, const struct bracketfile *b,
                      char *msg, size_t len)
{
	float ex[HDR_MAX_FRAMES];
	char name[32], text[256];
	int err =
	        ogm_exr_set_int(img, OGM_EXR_ATTR_FRAMES, (int)b->n, msg, len);

	for (unsigned k = 0; !err && k < b->n; k++) {
		const struct bracketfile_frame *f = &b->fr[k];
		ex[k] = (float)(f->exposure_us / 1e6);
		frame_attr(name, sizeof name, k);
		snprintf(text, sizeof text,
		         "exposure_us=%" PRIu32 " reported=%d seq=%" PRIu32
		         " driver_seq=%" PRIu32 " timestamp_us=%" PRId64
		         " trigger_start_us=%" PRId64
		         " trigger_end_us=%" PRId64,
		         f->exposure_us, f->exposure_reported, f->seq,
		         f->driver_seq, f->timestamp_us, f->trigger_start_us,
		         f->trigger_end_us);
		err = ogm_exr_set_string(img, name, text, msg, len);
	}
	if (!err)
		err = ogm_exr_set_floatvec(img, OGM_EXR_ATTR_EXPOSURES, ex,
		                           (int)b->n, msg, len);
	if (!err)
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_PASS, b->pass, msg,
		                         len);
	if (!err)
		err = ogm_exr_set_float(img, OGM_EXR_ATTR_POLARIZER,
		                        (float)b->polarizer_deg, msg, len);
	if (!err)
		err = ogm_exr_set_int(img, OGM_EXR_ATTR_ANALYZER,
		                      b->analyzer_in, msg, len);
	return err;
}

int bracketfile_write(const char *path, const struct bracketfile *b, char *msg,
                      size_t len)
{
	size_t npix = (size_t)b->width * (size_t)b->height;
	struct ogm_exr *img;
	char name[16];
	int err;

	if (b->n < 1 || b->n > HDR_MAX_FRAMES ||
	    (b->channels != 1 && b->channels != 3))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: bad bracket (%u frames, %u "
		                      "channels)",
		                      path, b->n, b->channels);
	img = new_image(b, msg, len);
	if (!img)
		return OGM_ERR_NOMEM;
	for (unsigned k = 0; k < b->n; k++)
		for (unsigned c = 0; c < b->channels; c++) {
			channel(name, sizeof name, k, b->channels, c);
			float *pl = ogm_exr_plane(img, name);
			for (size_t i = 0; i < npix; i++)
				pl[i] = b->fr[k].data[i * b->channels + c];
		}
	err = ogm_exr_set_standard(img, b->theta_deg, b->phi_deg, "DN", msg,
	                           len);
	if (!err)
		err = hdrfile_tag(img, b->win, b->owner, b->comments, msg, len);
	if (!err)
		err = set_model(img, b, msg, len);
	if (!err)
		err = set_frames(img, b, msg, len);
	if (!err)
		err = ogm_exr_write(img, path, msg, len);
	ogm_exr_free(img);
	return err;
}

void bracketfile_clear(struct bracketfile *b)
{
	if (b->owned)
		for (unsigned k = 0; k < b->n; k++)
			free(b->fr[k].data);
	memset(b, 0, sizeof *b);
}

/* A double attribute the file must have. */
static int need_double(const struct ogm_exr *img, const char *path,
                       const char *name, double *v, char *msg, size_t len)
{
	if (ogm_exr_get_double(img, name, v, NULL, 0))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: no double attribute %s (not a kept "
		                      "bracket of ogm capture)",
		                      path, name);
	return OGM_OK;
}

static int need_int(const struct ogm_exr *img, const char *path,
                    const char *name, int lo, int hi, int *v, char *msg,
                    size_t len)
{
	if (ogm_exr_get_int(img, name, v, NULL, 0) || *v < lo || *v > hi)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: attribute %s missing or not in "
		                      "%d..%d (not a kept bracket of ogm "
		                      "capture?)",
		                      path, name, lo, hi);
	return OGM_OK;
}

static int get_model(const struct ogm_exr *img, const char *path,
                     struct bracketfile *b, char *msg, size_t len)
{
	struct camera_sensor *s = &b->hp.sensor;
	const char *merge = NULL;
	int v, err;

	hdr_params_default(&b->hp, NULL);
	err = need_double(img, path, OGM_EXR_ATTR_GAIN_E, &s->gain_e_per_dn,
	                  msg, len);
	if (!err)
		err = need_double(img, path, OGM_EXR_ATTR_READ_NOISE,
		                  &s->read_noise_dn, msg, len);
	if (!err)
		err = need_double(img, path, OGM_EXR_ATTR_BLACK,
		                  &s->black_level_dn, msg, len);
	if (!err)
		err = need_double(img, path, OGM_EXR_ATTR_WHITE,
		                  &s->white_level_dn, msg, len);
	if (!err)
		err = need_double(img, path, OGM_EXR_ATTR_SAT_MARGIN,
		                  &b->hp.saturation_margin, msg, len);
	if (!err)
		err = need_double(img, path, OGM_EXR_ATTR_MIN_SNR,
		                  &b->hp.min_snr, msg, len);
	if (!err && !(err = need_int(img, path, OGM_EXR_ATTR_ITERATIONS, 0, 100,
	                             &v, msg, len)))
		b->hp.iterations = (unsigned)v;
	if (!err && !(err = need_int(img, path, OGM_EXR_ATTR_DARK_FRAMES, 1,
	                             1 << 16, &v, msg, len)))
		b->dark_frames = (unsigned)v;
	if (!err && !(err = need_int(img, path, OGM_EXR_ATTR_BIT_DEPTH, 1, 16,
	                             &v, msg, len)))
		s->bit_depth = (unsigned)v;
	if (err)
		return err;
	/* informative: a file without them still merges */
	ogm_exr_get_double(img, OGM_EXR_ATTR_FULL_WELL, &s->full_well_e, NULL,
	                   0);
	ogm_exr_get_double(img, OGM_EXR_ATTR_DARK_CURRENT, &s->dark_current_e_s,
	                   NULL, 0);
	ogm_exr_get_int(img, OGM_EXR_ATTR_MEASURED, &s->measured, NULL, 0);
	ogm_exr_get_double(img, OGM_EXR_ATTR_CAMERA_GAIN, &b->camera_gain, NULL,
	                   0);
	ogm_exr_get_string(img, OGM_EXR_ATTR_MERGE, &merge, NULL, 0);
	b->nonlinear = merge && !strcmp(merge, "response");
	return OGM_OK;
}

/* Frame k's metadata string back. */
static int get_frame(const struct ogm_exr *img, const char *path, unsigned k,
                     struct bracketfile_frame *f, char *msg, size_t len)
{
	char name[32];
	const char *t = NULL;

	frame_attr(name, sizeof name, k);
	if (ogm_exr_get_string(img, name, &t, NULL, 0) ||
	    sscanf(t,
	           "exposure_us=%" SCNu32 " reported=%d seq=%" SCNu32
	           " driver_seq=%" SCNu32 " timestamp_us=%" SCNd64
	           " trigger_start_us=%" SCNd64 " trigger_end_us=%" SCNd64,
	           &f->exposure_us, &f->exposure_reported, &f->seq,
	           &f->driver_seq, &f->timestamp_us, &f->trigger_start_us,
	           &f->trigger_end_us) != 7 ||
	    f->exposure_us == 0)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: attribute %s missing or malformed",
		                      path, name);
	return OGM_OK;
}

/* Frame k's pixels, which must be raw DN. */
static int get_pixels(const struct ogm_exr *img, const char *path, unsigned k,
                      struct bracketfile *b, char *msg, size_t len)
{
	size_t npix = (size_t)b->width * (size_t)b->height;
	uint16_t *d = malloc(npix * b->channels * sizeof *d);
	char name[16];

	if (!d)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM, "out of memory");
	b->fr[k].data = d;
	for (unsigned c = 0; c < b->channels; c++) {
		channel(name, sizeof name, k, b->channels, c);
		const float *pl = ogm_exr_plane_const(img, name);
		if (!pl)
			return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                      "%s: no channel %s", path, name);
		for (size_t i = 0; i < npix; i++) {
			float v = pl[i];
			if (!(v >= 0 && v <= 65535) || v != floorf(v))
				return ogm_errmsg_set(
				        msg, len, OGM_ERR_FORMAT,
				        "%s: %s pixel %zu = %g is not raw "
				        "DN (an integer 0..65535)",
				        path, name, i, v);
			d[i * b->channels + c] = (uint16_t)v;
		}
	}
	return OGM_OK;
}

int bracketfile_read(const char *path, struct bracketfile *b, char *msg,
                     size_t len)
{
	struct ogm_exr *img = NULL;
	const char *pass = NULL;
	int n = 0, err;
	float x, y;

	memset(b, 0, sizeof *b);
	b->owned = 1;
	err = ogm_exr_read(path, &img, msg, len);
	if (err)
		return err;
	b->width = ogm_exr_width(img);
	b->height = ogm_exr_height(img);
	ogm_exr_window(img, &b->win[0], &b->win[1], &b->win[2], &b->win[3]);
	b->channels = ogm_exr_plane_const(img, "f00.Y") ? 1 : 3;
	b->theta_deg = b->phi_deg = NAN;
	if (!ogm_exr_get_v2f(img, OGM_EXR_ATTR_LIGHT_DIR, &x, &y, NULL, 0)) {
		b->theta_deg = x;
		b->phi_deg = y;
	}
	if (!ogm_exr_get_string(img, OGM_EXR_ATTR_PASS, &pass, NULL, 0))
		snprintf(b->pass, sizeof b->pass, "%s", pass);
	err = need_int(img, path, OGM_EXR_ATTR_FRAMES, 1, HDR_MAX_FRAMES, &n,
	               msg, len);
	if (!err)
		err = get_model(img, path, b, msg, len);
	for (unsigned k = 0; !err && k < (unsigned)n; k++) {
		b->n = k + 1; /* so that clear frees what was allocated */
		err = get_frame(img, path, k, &b->fr[k], msg, len);
		if (!err)
			err = get_pixels(img, path, k, b, msg, len);
	}
	ogm_exr_free(img);
	return err;
}
