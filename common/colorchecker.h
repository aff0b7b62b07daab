/* colorchecker.h - the ColorChecker Classic's 24 reference colours and the
 * colour-space conversions both programs need for them
 *
 * Reference: X-Rite's published CIE L*a*b* values of the ColorChecker
 * Classic for charts made after November 2014 (new formulation), D50,
 * 2 degree observer, as X-Rite lists them for the chart and as BabelColor's
 * ColorChecker pages reproduce them. Patch order is X-Rite's: row by row
 * from "dark skin" (top left, brown patch next to the chart's label) to
 * "black" (bottom right); patch i is at column i % 6, row i / 6.
 *
 * The simulator renders a chart with these colours (hil/sample.c), the
 * host fits its colour matrix against them (host/radiometry/colour.c):
 * one table, so the two cannot drift apart. Linear Rec.709 values are
 * reflectance factors with D65 white (1, 1, 1); the chromatic adaptation
 * between D50 and D65 is Bradford's (the ICC's choice).
 */
#ifndef OGM_COLORCHECKER_H
#define OGM_COLORCHECKER_H

#define OGM_COLORCHECKER_PATCHES 24
#define OGM_COLORCHECKER_COLS 6
#define OGM_COLORCHECKER_ROWS 4

/* Name of patch i (0..23), e.g. "dark skin"; static storage. */
const char *ogm_colorchecker_name(int i);
/* Reference L*a*b* (D50) of patch i into lab. */
void ogm_colorchecker_lab(int i, double lab[3]);
/* The reference as linear Rec.709 reflectance factors (may be slightly
 * negative for patches outside the Rec.709 gamut: cyan's red). */
void ogm_colorchecker_rec709(int i, double rgb[3]);

/* L*a*b* (D50) -> linear Rec.709 (D65 white = 1,1,1) and back. */
void ogm_colorchecker_lab_to_rec709(const double lab[3], double rgb[3]);
void ogm_colorchecker_rec709_to_lab(const double rgb[3], double lab[3]);

#endif /* OGM_COLORCHECKER_H */
