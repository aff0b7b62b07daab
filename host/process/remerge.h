/* remerge.h - a dataset's kept brackets merged again, with other settings
 *
 * `ogm capture` with the plan key keep_brackets stores each direction's
 * raw frames (radiometry/bracketfile.h) next to its HDR image and records
 * them in manifest.json. remerge_run() merges every kept bracket of a
 * dataset again into OUT/hdr/<pass>/tTTT_pPPP.exr (the dataset's own
 * layout), with the model and settings the capture used unless the
 * options replace them: a camera profile, a sensor model, the saturation
 * margin, the SNR limit. With none replaced the result is the dataset's
 * HDR image bit for bit (the same integers, the same float dark frames,
 * the same doubles in the same code). OUT appears complete or not at all
 * (common/outdir.h); the dataset is only read, every file checked against
 * its manifest checksum first.
 *
 * Errors: OGM_OK or an enum ogm_err with the reason in msg (len bytes).
 */
#ifndef OGM_REMERGE_H
#define OGM_REMERGE_H

#include <stddef.h>

struct remerge_opts {
	const char *pass;    /* only this pass ("sample", ...); NULL all */
	const char *profile; /* camera profile file: its sensor model or
	                        response curve instead of the capture's */
	int have_sensor;     /* sensor[] replaces the model's numbers */
	double sensor[4];    /* gain e-/DN, read noise DN, black, white DN */
	double margin;       /* saturation margin; < 0: the capture's */
	double min_snr;      /* SNR limit of the mask; < 0: the capture's */
	/* called after each bracket (may be NULL; the engine never prints) */
	void (*progress)(void *ctx, unsigned done, unsigned total);
	void *progress_ctx;
};

/* margin and min_snr "the capture's", everything else unset. */
void remerge_opts_default(struct remerge_opts *o);

struct remerge_stats {
	unsigned brackets; /* merged and written */
};

/* The kept brackets of DATASET merged into the new directory OUT.
 * OGM_ERR_NOT_FOUND when the dataset kept none (of the pass), the
 * manifest's and the files' errors (OGM_ERR_CRC for a changed file), the
 * merge's, outdir's (OGM_ERR_EXISTS for an OUT that is not new). */
int remerge_run(const char *dataset, const char *out,
                const struct remerge_opts *o, struct remerge_stats *st,
                char *msg, size_t len);

#endif /* OGM_REMERGE_H */
