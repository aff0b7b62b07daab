/* rawfile.h - raw frames on disk, and merging a bracket of them
 *
 * A raw frame file is a float32 EXR whose R, G, B (or Y) hold the camera's
 * integer DN, with the exposure in seconds in the float attribute
 * "ogm:exposure": what `ogm merge` and `ogm calibrate` read, for
 * re-processing and for labs with their own capture. Decoded, it has the
 * struct camera_frame layout, so the merges of hdr.h and response.h take
 * it as it is.
 *
 * Functions return OGM_OK or an enum ogm_err and, on error, leave the
 * reason in msg (len bytes, may be NULL) where there is more to say than
 * the code ("" otherwise, e.g. OGM_ERR_NOMEM).
 */
#ifndef OGM_RAWFILE_H
#define OGM_RAWFILE_H

#include <stddef.h>
#include <stdint.h>

#include "radiometry/hdr.h" // struct hdr_params

struct fpnmap;
struct response;

/* One decoded raw frame file; rawfile_clear() releases it. */
struct rawfile {
	uint16_t *data; /* width*height*channels DN, channels interleaved */
	float *dark;    /* instead of data for a dark file: the same values
	                   as floats (averaged darks are not integers) */
	int width, height;
	unsigned channels; /* 3 (R, G, B) or 1 (Y) */
	double exposure_s; /* "ogm:exposure", 0 when the file has none */
};

/* Read path into *r. as_dark keeps float values in r->dark; otherwise
 * every value must be an integer 0..65535 (raw DN) and goes to r->data.
 * OGM_ERR_FORMAT for other channels or values, the EXR reader's errors
 * (msg is then its message). *r is empty on error. */
int rawfile_read(const char *path, int as_dark, struct rawfile *r, char *msg,
                 size_t len);
void rawfile_clear(struct rawfile *r);

/* How rawfile_merge() merges. */
struct rawfile_merge_opts {
	struct hdr_params hdr;           /* linear frames: noise model, margin,
	                                    min_snr (hdr.h) */
	unsigned dark_frames;            /* frames averaged into each dark */
	int observed;                    /* weights from the observed values
	                                    (hdr_merge_observed, comparison) */
	const struct response *response; /* non-NULL: 8-bit non-linear frames
	                                    through this curve instead
	                                    (relative radiance) */
	const struct fpnmap *maps;       /* non-NULL: flat-field corrected
	                                    (fpnmap.h): frames without a dark
	                                    get the map's, the result is
	                                    divided by the gain map; linear
	                                    merges only */
};

/* Merge n frames of the same size (darks NULL, or one dark per frame, for
 * linear merges only) into radiance (width*height*channels floats) and
 * mask (width*height bytes): hdr_merge() or response_merge() with the
 * frames' own exposures. Their errors; OGM_ERR_RANGE for maps of another
 * size, OGM_ERR_INVAL for maps with a response. */
int rawfile_merge(const struct rawfile_merge_opts *o,
                  const struct rawfile *frames, const struct rawfile *darks,
                  size_t n, float *radiance, uint8_t *mask, char *msg,
                  size_t len);

#endif /* OGM_RAWFILE_H */
