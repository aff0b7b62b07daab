/* hdrfile.c - HDR and reflectance image files (hdrfile.h) */
#include "radiometry/hdrfile.h"

#include <stdlib.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "common/exr.h"
#include "ogm_err.h"

static const char *const rgb_names[] = {"R", "G", "B"};
static const char *const y_names[] = {"Y"};

int hdrfile_read(const char *path, int width, int height,
                 struct ogm_digest *check, struct ogm_exr **img, float **values,
                 uint8_t **mask, unsigned *channels, char *msg, size_t len)
{
	const float *pl[3], *pm;
	unsigned ch;
	size_t npix;
	int err;

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	err = ogm_exr_read_checked(path, 0, -1, check, img, msg, len);
	if (err)
		return err;
	/* not RGB leaves no message: the Y check's is the one to report */
	if (!ogm_exr_check_layout(*img, path, width, height, rgb_names, 3, NULL,
	                          0))
		ch = 3;
	else if (!ogm_exr_check_layout(*img, path, width, height, y_names, 1,
	                               msg, len))
		ch = 1;
	else
		return OGM_ERR_FORMAT;
	*channels = ch;
	if (ogm_exr_check_finite(*img, path, msg, len))
		return OGM_ERR_RANGE;
	npix = (size_t)ogm_exr_width(*img) * ogm_exr_height(*img);
	*values = malloc(npix * ch * sizeof(float));
	*mask = malloc(npix);
	if (!*values || !*mask)
		return OGM_ERR_NOMEM;
	for (unsigned c = 0; c < ch; c++)
		pl[c] = ogm_exr_plane_const(*img, ch == 3 ? rgb_names[c] : "Y");
	pm = ogm_exr_plane_const(*img, "mask");
	for (size_t i = 0; i < npix; i++) {
		for (unsigned c = 0; c < ch; c++)
			(*values)[i * ch + c] = pl[c][i];
		(*mask)[i] = pm && pm[i] != 0;
	}
	return OGM_OK;
}

int hdrfile_write(const char *path, const float *values, const uint8_t *mask,
                  int w, int h, unsigned ch, const char *units,
                  const float *exposures, int nexp, const struct ogm_exr *from,
                  char *msg, size_t len)
{
	const char *names4[] = {"R", "G", "B", "mask"};
	const char *names2[] = {"Y", "mask"};
	struct ogm_exr *img = ch == 3 ? ogm_exr_new(w, h, names4, 4, NULL, 0)
	                              : ogm_exr_new(w, h, names2, 2, NULL, 0);
	size_t npix = (size_t)w * h;
	float tx = 0, ty = 0, *pm;
	int err;

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!img)
		return OGM_ERR_NOMEM;
	for (unsigned c = 0; c < ch; c++) {
		float *pl = ogm_exr_plane(img, ch == 3 ? names4[c] : "Y");
		for (size_t i = 0; i < npix; i++)
			pl[i] = values[i * ch + c];
	}
	pm = ogm_exr_plane(img, "mask");
	for (size_t i = 0; i < npix; i++)
		pm[i] = mask[i];
	/* keep the light direction of the input where there is one */
	if (from)
		ogm_exr_get_v2f(from, OGM_EXR_ATTR_LIGHT_DIR, &tx, &ty, NULL,
		                0);
	err = ogm_exr_set_standard(img, tx, ty, units, msg, len);
	/* and where it sits on the sensor, and who measured it */
	if (!err && from) {
		const char *owner = NULL, *comments = NULL;
		int win[4];
		ogm_exr_window(from, &win[0], &win[1], &win[2], &win[3]);
		if (!(win[0] || win[1] || win[2] != w || win[3] != h) ||
		    win[2] < w || win[3] < h)
			win[2] = 0; /* none, or not this image's */
		ogm_exr_get_string(from, OGM_EXR_ATTR_OWNER, &owner, NULL, 0);
		ogm_exr_get_string(from, OGM_EXR_ATTR_COMMENTS, &comments, NULL,
		                   0);
		err = hdrfile_tag(img, win, owner, comments, msg, len);
	}
	if (!err && exposures && nexp)
		err = ogm_exr_set_floatvec(img, OGM_EXR_ATTR_EXPOSURES,
		                           exposures, nexp, msg, len);
	if (!err)
		err = ogm_exr_write(img, path, msg, len);
	ogm_exr_free(img);
	return err;
}

int hdrfile_tag(struct ogm_exr *img, const int *win, const char *owner,
                const char *comments, char *msg, size_t len)
{
	int err = OGM_OK;

	if (win && win[2])
		err = ogm_exr_set_window(img, win[0], win[1], win[2], win[3],
		                         msg, len);
	if (!err && owner && owner[0])
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_OWNER, owner, msg,
		                         len);
	if (!err && comments && comments[0])
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_COMMENTS, comments,
		                         msg, len);
	return err;
}
