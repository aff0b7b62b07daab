/* colour.h - camera RGB -> linear Rec.709: the 3x3 matrix from a chart,
 * applying it, and CIEDE2000 colour differences
 *
 * The matrix is fitted to white-normalized camera values of the
 * ColorChecker's 24 patches (common/colorchecker.h) by least squares in
 * linear RGB, each row constrained to sum to 1: camera white (1, 1, 1),
 * which white normalization makes of the white plate, stays white, so the
 * plate's reflectance and every neutral stay exactly where normalization
 * put them.
 */
#ifndef OGM_COLOUR_H
#define OGM_COLOUR_H

#include <stddef.h>
#include <stdint.h>

/* Fit m (rows: Rec.709 R, G, B) from n >= 4 pairs cam[i] -> ref[i].
 * OGM_ERR_RANGE when the patches do not span colour (singular). */
int colour_fit_matrix(const double (*cam)[3], const double (*ref)[3], size_t n,
                      double m[3][3], char *msg, size_t len);

#define COLOUR_PATCHES 24

/* The ColorChecker filling a w x h image (6 x 4 patches, the middle half
 * of each patch used): chart and white are the dark-subtracted images of
 * the chart and of the white plate (plate reflectance `plate`) at the same
 * exposure and light, interleaved RGB. Fits m to the patches' white-
 * normalized means and gives CIEDE2000 to the references per patch before
 * (camera RGB taken as Rec.709) and after m. OGM_ERR_RANGE when the white
 * is dark in a patch or the fit is singular. */
int colour_chart_fit(const float *chart, const float *white, uint32_t w,
                     uint32_t h, double plate, double m[3][3],
                     double de_before[COLOUR_PATCHES],
                     double de_after[COLOUR_PATCHES], char *msg, size_t len);

/* v <- m v for npix interleaved RGB floats. */
void colour_apply(const double m[3][3], float *rgb, size_t npix);
void colour_apply3(const double m[3][3], const double in[3], double out[3]);

/* CIEDE2000 (Sharma, Wu and Dalal 2005; kL = kC = kH = 1). */
double colour_delta_e2000(const double lab1[3], const double lab2[3]);

#endif /* OGM_COLOUR_H */
