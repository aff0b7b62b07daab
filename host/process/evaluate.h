/* evaluate.h - `ogm evaluate`: the separation against polarization (and
 * against ground truth when the data came from ogm-sim)
 *
 * Polarized reference (docs/separation.md "Evaluation"), from passes each
 * normalized by the white plate of the same polarizer configuration:
 *   diffuse_pol  D = R_crossed
 *   specular_pol S = (R_parallel - R_crossed) / 2, or R_sample - R_crossed
 * compared per pixel and direction with
 *   diffuse_ours  = body_diffuse + light_diffuse (grey added to R, G, B)
 *   specular_ours = body_specular + light_specular.
 * Table 3 is the mean over all pixels (and directions) of the channel mean
 * (R+G+B)/3 of each. Also: RMSE, bias, Pearson correlation over all
 * (pixel, direction, channel) samples, and per-pixel error maps.
 *
 * OUT (written to a temporary directory renamed at the end):
 *   evaluation.json, table3.csv, maps/diffuse_error.exr (RGB, mean over
 *   directions of ours - pol), maps/specular_error.exr (RGB, mean of ours -
 *   pol), maps/specular_rmse.exr (RGB, per-pixel RMSE over directions),
 *   and with --truth maps/truth_diffuse_error_{ours,pol}.exr.
 */
#ifndef OGM_EVALUATE_H
#define OGM_EVALUATE_H

#include <stddef.h>

struct evaluate_opts {
	const char *separated; /* `ogm separate` OUT of the sample pass */
	const char *dataset;   /* capture dataset (reflectance/<pass>/) or
	                          NULL when the three below are given */
	const char *crossed;   /* import dir of the crossed pass */
	const char *parallel;  /* import dir of the parallel pass, or NULL */
	const char *sample;    /* import dir of the unpolarized pass (used
	                          when there is no parallel pass) */
	const char *truth;     /* `ogm-sim truth` OUT, or NULL */
	double theta_deg, phi_deg; /* Table 3 also at this direction */
	int threads;
	int overwrite;
	int no_verify; /* skip checking the dataset passes against the
	                  manifest */
	/* called after each direction read (may be NULL; the engine never
	 * prints: util/log.h's log_progress_step fits) */
	void (*progress)(void *ctx, unsigned done, unsigned total);
	void *progress_ctx;
};

void evaluate_opts_default(struct evaluate_opts *o);
/* OGM_OK or an enum ogm_err with a one-line reason in msg. */
int evaluate_run(const struct evaluate_opts *o, const char *out, char *msg,
                 size_t len);

#endif /* OGM_EVALUATE_H */
