/* normalize.h - white normalization: HDR radiance -> reflectance factor
 *
 * reflectance = (sample - dark) / (white - dark) * plate reflectance, per
 * channel and pixel, for one light direction (method.md step 2). The white
 * image is the plate imaged in the SAME polarizer configuration and
 * direction, which also corrects the polarizers' attenuation. With a
 * camera colour matrix (params.has_colour), the reflectance is then
 * converted from camera RGB to linear Rec.709, so the images' Rec.709
 * chromaticities are true. With HDR
 * images from hdr_merge() the dark is already subtracted: pass dark NULL.
 */
#ifndef OGM_NORMALIZE_H
#define OGM_NORMALIZE_H

#include <stddef.h>
#include <stdint.h>

struct normalize_params {
	double plate_reflectance[3]; /* the plate's known reflectance factor
	                                per channel (1 channel: [0] only);
	                                default 0.99 (Spectralon-like) */
	double min_white; /* a white pixel/channel at or below this (same
	                      units as the images, after the dark) is "too
	                      dark": its reflectance is 0 and it is masked */
	double max_dark_fraction; /* more than this fraction of pixels too
	                             dark = the white pass is unusable:
	                             OGM_ERR_RANGE; default 0.5 */
	int has_colour;           /* 3 channels: apply colour to the result */
	double colour[3][3];      /* camera RGB -> linear Rec.709 (colour.h, the
	                        camera profile's chart fit; white-preserving,
	                        so the plate stays the plate); default off */
};

/* Per-pixel output mask bits (0 = valid). */
enum normalize_mask_bits {
	NORMALIZE_MASK_INPUT = 1u << 0,      /* sample or white mask nonzero */
	NORMALIZE_MASK_WHITE_DARK = 1u << 1, /* white too dark in a channel */
};

struct normalize_stats {
	size_t pixels;
	size_t white_dark; /* pixels with NORMALIZE_MASK_WHITE_DARK */
	size_t masked;     /* pixels with any mask bit */
};

/* Defaults: plate 0.99, min_white 0 (must be > 0), max fraction 0.5. */
void normalize_params_default(struct normalize_params *p);

/* Normalize pixels * channels floats. dark, sample_mask, white_mask,
 * out_mask and stats may be NULL. Errors: OGM_ERR_INVAL (NULL sample or
 * white: "white pass missing"; channels not 1..3; plate <= 0),
 * OGM_ERR_RANGE (white too dark over more than max_dark_fraction of the
 * image; out is still written). msg (len bytes, may be NULL) names the
 * reason ("" where the code says it all: NULL output, bad sizes). */
int normalize_reflectance(const struct normalize_params *p, const float *sample,
                          const float *white, const float *dark,
                          const uint8_t *sample_mask, const uint8_t *white_mask,
                          size_t pixels, unsigned channels, float *out,
                          uint8_t *out_mask, struct normalize_stats *stats,
                          char *msg, size_t len);

#endif /* OGM_NORMALIZE_H */
