/* analyze.h - `ogm analyze`: the paper's tables and figures as data + PNG
 *
 * From the input dataset and its separation (docs/separation.md
 * "Analysis"):
 *   Table 2  shares of light- and body-colour specular (and diffuse) in the
 *            total reflectance at one direction over a region, each the
 *            ratio of region sums of channel sums (a grey component counts
 *            3 times): table2.csv
 *   Fig. 6   light- and body-colour specular over theta_i at a fixed phi_i,
 *            averaged over a region (default 15 x 15 at the centre), as
 *            per-channel reflectance factors (body: (R+G+B)/3): fig6.csv,
 *            fig6.png
 *   Fig. 7   the same per pixel of the region: fig7.csv, fig7.png
 *   Fig. 3   one pixel's N values of each colour part's channel sum, as a
 *            histogram with the centre (mu) and the threshold (mu + k sd)
 *            of the separation that was run: fig3.csv, fig3_body.png,
 *            fig3_light.png
 * and analysis.json with all numbers. With --truth the truth's values
 * are added (Table 2 row, dashed curves in Fig. 6).
 */
#ifndef OGM_ANALYZE_H
#define OGM_ANALYZE_H

#include <stddef.h>

struct analyze_region {
	int x, y, w, h; /* w == 0: default */
};

struct analyze_opts {
	const char *input;     /* what was separated (import dir or dataset) */
	const char *pass;      /* capture dataset pass (NULL: sample) */
	const char *separated; /* `ogm separate` OUT */
	const char *truth;     /* `ogm-sim truth` OUT or NULL */
	double theta_deg, phi_deg;        /* Table 2 direction (15, 180) */
	struct analyze_region region;     /* Table 2 (default: all) */
	double fig_phi_deg;               /* Fig. 6/7 azimuth (180) */
	struct analyze_region fig_region; /* Fig. 6/7 (15 x 15 centre) */
	int pixel_x, pixel_y;             /* Fig. 3 (-1: region centre) */
	int bins;                         /* Fig. 3 histogram bins (40) */
	int threads;
	int overwrite;
	int no_verify; /* skip checking IN against its manifest */
};

void analyze_opts_default(struct analyze_opts *o);
int analyze_run(const struct analyze_opts *o, const char *out, char *msg,
                size_t len);

#endif /* OGM_ANALYZE_H */
