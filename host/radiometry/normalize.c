/* normalize.c - white normalization (see normalize.h) */
#include <math.h>
#include <string.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "radiometry/normalize.h"
#include "radiometry/colour.h" // colour_apply
#include "ogm_err.h"

void normalize_params_default(struct normalize_params *p)
{
	memset(p, 0, sizeof(*p));
	for (int c = 0; c < 3; c++)
		p->plate_reflectance[c] = 0.99;
	p->min_white = 0;
	p->max_dark_fraction = 0.5;
}

int normalize_reflectance(const struct normalize_params *p, const float *sample,
                          const float *white, const float *dark,
                          const uint8_t *sample_mask, const uint8_t *white_mask,
                          size_t pixels, unsigned channels, float *out,
                          uint8_t *out_mask, struct normalize_stats *stats,
                          char *msg, size_t len)
{
	size_t n_dark = 0, n_masked = 0;
	float plate[3];

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!p || !out || channels < 1 || channels > 3 || !pixels)
		return OGM_ERR_INVAL;
	if (!sample)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "normalize: the sample image is missing");
	if (!white)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "normalize: the white reference pass is "
		                      "missing (capture the white plate in the "
		                      "same polarizer configuration)");
	for (unsigned c = 0; c < channels; c++) {
		if (!(p->plate_reflectance[c] > 0) ||
		    !isfinite(p->plate_reflectance[c])) {
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_INVAL,
			        "normalize: plate reflectance %g in "
			        "channel %u must be > 0",
			        p->plate_reflectance[c], c);
		}
		plate[c] = (float)p->plate_reflectance[c];
	}
	if (!(p->min_white >= 0) || !(p->max_dark_fraction >= 0))
		return OGM_ERR_INVAL;

	for (size_t px = 0; px < pixels; px++) {
		uint8_t m = 0;

		if ((sample_mask && sample_mask[px]) ||
		    (white_mask && white_mask[px]))
			m |= NORMALIZE_MASK_INPUT;
		for (unsigned c = 0; c < channels; c++) {
			size_t k = px * channels + c;
			float d = dark ? dark[k] : 0.f;
			float wv = white[k] - d;

			/* Not dividing by a (near-)zero white: that pixel
			 * has no reference, its reflectance is unknown. */
			if (!(wv > p->min_white) || !isfinite(wv)) {
				m |= NORMALIZE_MASK_WHITE_DARK;
				out[k] = 0.f;
				continue;
			}
			out[k] = (sample[k] - d) / wv * plate[c];
		}
		/* a pixel whose white is dark in a channel has no colour to
		 * convert */
		if (p->has_colour && channels == 3 &&
		    !(m & NORMALIZE_MASK_WHITE_DARK))
			colour_apply(p->colour, out + px * 3, 1);
		if (out_mask)
			out_mask[px] = m;
		n_dark += (m & NORMALIZE_MASK_WHITE_DARK) != 0;
		n_masked += m != 0;
	}
	if (stats) {
		stats->pixels = pixels;
		stats->white_dark = n_dark;
		stats->masked = n_masked;
	}
	if ((double)n_dark > p->max_dark_fraction * (double)pixels) {
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "normalize: the white reference is too "
		                      "dark in %zu of %zu pixels (at or below "
		                      "%g): plate missing, shutter closed or "
		                      "light off?",
		                      n_dark, pixels, p->min_white);
	}
	return OGM_OK;
}
