/* fpnmap.c - per-pixel dark and PRNU maps: files and their use (fpnmap.h) */
#include <stdlib.h>
#include <string.h>

#include "common/digest.h" // ogm_digest_new (the recorded SHA-256)
#include "common/errmsg.h" // ogm_errmsg_set
#include "common/exr.h"
#include "ogm_err.h"
#include "radiometry/fpnmap.h"

#define ATTR_MAP "ogm:map"          /* "dark" or "prnu" */
#define ATTR_FRAMES "ogm:mapFrames" /* frames averaged */

int fpnmap_alloc(struct fpnmap *m, uint32_t width, uint32_t height,
                 unsigned channels)
{
	memset(m, 0, sizeof(*m));
	if (!width || !height || (channels != 1 && channels != 3))
		return OGM_ERR_INVAL;
	size_t n = (size_t)width * height * channels;
	m->dark = calloc(n, sizeof(float));
	m->gain = malloc(n * sizeof(float));
	if (!m->dark || !m->gain) {
		fpnmap_clear(m);
		return OGM_ERR_NOMEM;
	}
	for (size_t i = 0; i < n; i++)
		m->gain[i] = 1;
	m->width = width;
	m->height = height;
	m->channels = channels;
	return OGM_OK;
}

void fpnmap_clear(struct fpnmap *m)
{
	if (!m)
		return;
	free(m->dark);
	free(m->gain);
	memset(m, 0, sizeof(*m));
}

void fpnmap_dark(const struct fpnmap *m, double t, float *out)
{
	size_t npix = (size_t)m->width * m->height;
	for (size_t i = 0; i < npix; i++)
		for (unsigned c = 0; c < m->channels; c++) {
			size_t k = i * m->channels + c;
			out[k] = (float)(m->dark[k] +
			                 m->dark_current_dn_s[c] * t);
		}
}

void fpnmap_flatten(const struct fpnmap *m, float *radiance)
{
	size_t n = (size_t)m->width * m->height * m->channels;
	for (size_t k = 0; k < n; k++)
		if (m->gain[k] > 0)
			radiance[k] /= m->gain[k];
}

static const char *const rgb[3] = {"R", "G", "B"};
static const char *const y[1] = {"Y"};

static int save_one(const struct fpnmap *m, const float *v, const char *kind,
                    const char *path, char *msg, size_t len)
{
	int err;
	size_t npix = (size_t)m->width * m->height;
	struct ogm_exr *img = ogm_exr_new((int)m->width, (int)m->height,
	                                  m->channels == 3 ? rgb : y,
	                                  (int)m->channels, msg, len);
	if (!img)
		return OGM_ERR_NOMEM;
	for (unsigned c = 0; c < m->channels; c++) {
		float *p = ogm_exr_plane(img, m->channels == 3 ? rgb[c] : y[0]);
		for (size_t i = 0; i < npix; i++)
			p[i] = v[i * m->channels + c];
	}
	err = ogm_exr_set_string(img, ATTR_MAP, kind, msg, len);
	if (!err)
		err = ogm_exr_set_int(img, ATTR_FRAMES, (int)m->frames, msg,
		                      len);
	if (!err)
		err = ogm_exr_write(img, path, msg, len);
	ogm_exr_free(img);
	return err;
}

int fpnmap_save(const struct fpnmap *m, const char *dark_path,
                const char *gain_path, char *msg, size_t len)
{
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!m || !m->dark || !m->gain || !dark_path || !gain_path)
		return OGM_ERR_INVAL;
	int err = save_one(m, m->dark, "dark", dark_path, msg, len);
	return err ? err : save_one(m, m->gain, "prnu", gain_path, msg, len);
}

/* One map file into v, checked against sha256 (NULL: not checked). */
static int load_one(const char *path, const char *sha256, const char *kind,
                    struct fpnmap *m, float *v, char *msg, size_t len)
{
	struct ogm_digest *d = NULL;
	struct ogm_exr *img = NULL;
	const char *what = NULL;
	int n = 0, err = OGM_OK;
	if (sha256 && (err = ogm_digest_new(-1, sha256, &d, msg, len)))
		return err;
	err = ogm_exr_read_checked(path, 0, -1, d, &img, msg, len);
	ogm_digest_free(d);
	if (err)
		return err;
	if (ogm_exr_width(img) != (int)m->width ||
	    ogm_exr_height(img) != (int)m->height ||
	    ogm_exr_get_string(img, ATTR_MAP, &what, NULL, 0) ||
	    strcmp(what, kind) ||
	    ogm_exr_get_int(img, ATTR_FRAMES, &n, NULL, 0) || n < 1) {
		ogm_exr_free(img);
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: not a %s map of %ux%u pixels "
		                      "(attributes %s, %s)",
		                      path, kind, m->width, m->height, ATTR_MAP,
		                      ATTR_FRAMES);
	}
	size_t npix = (size_t)m->width * m->height;
	for (unsigned c = 0; c < m->channels && !err; c++) {
		const float *p = ogm_exr_plane_const(
		        img, m->channels == 3 ? rgb[c] : y[0]);
		if (!p) {
			err = ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                     "%s: no channel %s", path,
			                     m->channels == 3 ? rgb[c] : y[0]);
			break;
		}
		for (size_t i = 0; i < npix; i++)
			v[i * m->channels + c] = p[i];
	}
	m->frames = (unsigned)n;
	ogm_exr_free(img);
	return err;
}

int fpnmap_load(const char *dark_path, const char *dark_sha256,
                const char *gain_path, const char *gain_sha256, uint32_t width,
                uint32_t height, unsigned channels, struct fpnmap *m, char *msg,
                size_t len)
{
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!dark_path || !gain_path || !m)
		return OGM_ERR_INVAL;
	int err = fpnmap_alloc(m, width, height, channels);
	if (!err)
		err = load_one(dark_path, dark_sha256, "dark", m, m->dark, msg,
		               len);
	if (!err)
		err = load_one(gain_path, gain_sha256, "prnu", m, m->gain, msg,
		               len);
	if (err)
		fpnmap_clear(m);
	return err;
}
