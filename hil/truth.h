/* truth.h - `ogm-sim truth`: exact component images for a set of directions
 *
 * Writes, for one sample, the ground-truth components in the layout
 * `ogm separate` writes (docs/formats.md):
 *
 *   OUT/body_diffuse.exr         RGB  body-colour diffuse (direction-free)
 *   OUT/light_diffuse.exr        Y    light-colour diffuse (direction-free)
 *   OUT/body_specular/<file>     RGB  per direction of directions.csv
 *   OUT/light_specular/<file>    Y    per direction
 *   OUT/summary.json             mean of each component over all pixels
 *
 * The camera is at the rig default (15, 0), stage 0, unless set.
 */
#ifndef HIL_TRUTH_H
#define HIL_TRUTH_H

#include <stddef.h>
#include <stdint.h>

#include "sample.h" // struct sample_geometry

struct truth_opts {
	const char *sample;     /* sample name (sample.h) */
	int width, height;      /* image size */
	uint64_t seed;          /* texture seed */
	double theta_c_deg;     /* camera elevation (default 15) */
	double phi_c_deg;       /* camera azimuth (default 0) */
	double stage_deg;       /* stage rotation (default 0) */
	const char *directions; /* path of directions.csv */
	const char *out;        /* output directory (created if missing) */
};

/* Fill o with the defaults (512 x 512, seed 1, camera (15, 0), stage 0). */
void truth_opts_default(struct truth_opts *o);

/* Write the truth for o. OGM_OK or an enum ogm_err code; errmsg (may be
 * NULL) receives a one-line reason. */
int truth_write(const struct truth_opts *o, char *errmsg, size_t errlen);

/* `ogm-sim truth ...` (argv[0] = "truth"): see truth_usage text; prints
 * Table 2 shares with --shares. Returns a process exit status. */
int truth_main(int argc, char **argv);

#endif /* HIL_TRUTH_H */
