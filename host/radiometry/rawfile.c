/* rawfile.c - raw frame files and merging a bracket of them (rawfile.h) */
#include "radiometry/rawfile.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "common/exr.h"
#include "radiometry/fpnmap.h"   // fpnmap_dark, fpnmap_flatten
#include "radiometry/response.h" // response_merge
#include "ogm_err.h"

static const char *const rgb_names[] = {"R", "G", "B"};
static const char *const y_names[] = {"Y"};

void rawfile_clear(struct rawfile *r)
{
	free(r->data);
	free(r->dark);
	memset(r, 0, sizeof(*r));
}

/* Copy the planes into r, checking that they are raw DN. */
static int take_values(const struct ogm_exr *img, const char *path, int as_dark,
                       struct rawfile *r, char *msg, size_t len)
{
	size_t npix = (size_t)r->width * r->height;
	const float *pl[3];

	for (unsigned c = 0; c < r->channels; c++)
		pl[c] = ogm_exr_plane_const(img, r->channels == 3 ? rgb_names[c]
		                                                  : y_names[0]);
	if (as_dark)
		r->dark = malloc(npix * r->channels * sizeof(float));
	else
		r->data = malloc(npix * r->channels * sizeof(uint16_t));
	if (!r->dark && !r->data)
		return OGM_ERR_NOMEM;
	for (size_t i = 0; i < npix; i++)
		for (unsigned c = 0; c < r->channels; c++) {
			float v = pl[c][i];
			size_t k = i * r->channels + c;
			if (!(v >= 0 && v <= 65535) ||
			    (!as_dark && v != floorf(v)))
				return ogm_errmsg_set(
				        msg, len, OGM_ERR_FORMAT,
				        "%s: pixel %zu = %g is not "
				        "raw DN (an integer "
				        "0..65535)",
				        path, i, v);
			if (as_dark)
				r->dark[k] = v;
			else
				r->data[k] = (uint16_t)v;
		}
	return OGM_OK;
}

int rawfile_read(const char *path, int as_dark, struct rawfile *r, char *msg,
                 size_t len)
{
	struct ogm_exr *img = NULL;
	float e;
	int err;

	memset(r, 0, sizeof(*r));
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	err = ogm_exr_read(path, &img, msg, len);
	if (err)
		return err;
	r->width = ogm_exr_width(img);
	r->height = ogm_exr_height(img);
	if (!ogm_exr_check_layout(img, path, 0, 0, rgb_names, 3, NULL, 0))
		r->channels = 3;
	else if (!ogm_exr_check_layout(img, path, 0, 0, y_names, 1, NULL, 0))
		r->channels = 1;
	else {
		ogm_exr_free(img);
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: needs channels R, G, B or Y", path);
	}
	if (!ogm_exr_get_float(img, "ogm:exposure", &e, NULL, 0))
		r->exposure_s = e;
	err = take_values(img, path, as_dark, r, msg, len);
	ogm_exr_free(img);
	if (err)
		rawfile_clear(r);
	return err;
}

/* The maps' dark frames for the frames without a measured dark (into
 * *own, which the caller frees) and the merge's hdr_frames. */
static int map_darks(const struct rawfile_merge_opts *o,
                     const struct rawfile *frames, size_t n,
                     struct hdr_frame *hf, float **own, char *msg, size_t len)
{
	const struct fpnmap *m = o->maps;
	size_t count = (size_t)m->width * m->height * m->channels;
	if (m->width != (uint32_t)frames[0].width ||
	    m->height != (uint32_t)frames[0].height ||
	    m->channels != frames[0].channels)
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "hdr: the per-pixel maps are %ux%u x %u, "
		                      "the frames %dx%d x %u (the profile's "
		                      "ROI must be the frames')",
		                      m->width, m->height, m->channels,
		                      frames[0].width, frames[0].height,
		                      frames[0].channels);
	*own = NULL;
	if (hf[0].dark) /* measured darks: better than the map's model */
		return OGM_OK;
	*own = malloc(n * count * sizeof(float));
	if (!*own)
		return OGM_ERR_NOMEM;
	for (size_t i = 0; i < n; i++) {
		fpnmap_dark(m, frames[i].exposure_s, *own + i * count);
		hf[i].dark = *own + i * count;
		hf[i].dark_frames = m->frames;
	}
	return OGM_OK;
}

int rawfile_merge(const struct rawfile_merge_opts *o,
                  const struct rawfile *frames, const struct rawfile *darks,
                  size_t n, float *radiance, uint8_t *mask, char *msg,
                  size_t len)
{
	struct hdr_frame hf[HDR_MAX_FRAMES];
	struct response_frame rf[HDR_MAX_FRAMES];
	uint32_t w, h, ch;
	float *own = NULL;

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!o || !frames || !n)
		return OGM_ERR_INVAL;
	if (n > HDR_MAX_FRAMES)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_RANGE,
		        "hdr: %zu frames in a bracket, at most %d", n,
		        HDR_MAX_FRAMES);
	w = (uint32_t)frames[0].width;
	h = (uint32_t)frames[0].height;
	ch = frames[0].channels;
	for (size_t i = 0; i < n; i++) {
		hf[i] = (struct hdr_frame){
		        frames[i].data, darks ? darks[i].dark : NULL,
		        o->dark_frames, frames[i].exposure_s};
		rf[i] = (struct response_frame){frames[i].data,
		                                frames[i].exposure_s};
	}
	if (o->response && o->maps)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "hdr: no flat-field correction through "
		                      "a response curve (a linear camera's "
		                      "maps)");
	if (o->response)
		return response_merge(o->response, rf, n, w, h, ch, radiance,
		                      mask, msg, len);
	int err =
	        o->maps ? map_darks(o, frames, n, hf, &own, msg, len) : OGM_OK;
	if (!err)
		err = (o->observed ? hdr_merge_observed
		                   : hdr_merge)(&o->hdr, hf, n, w, h, ch,
		                                radiance, mask, NULL, msg, len);
	if (!err && o->maps)
		fpnmap_flatten(o->maps, radiance);
	free(own);
	return err;
}
