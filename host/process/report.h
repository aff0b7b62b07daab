/* report.h - `ogm report`: a self-contained HTML report directory
 *
 * OUT/index.html plus PNG images in OUT/img/, nothing referenced outside OUT (no
 * network, no absolute paths), so it can be opened from disk, zipped or
 * attached to a lab notebook. Contents: tone-mapped images of every
 * component at one light direction (the paper's Fig. 5 panels; sRGB,
 * each panel's white point = its 99.5th percentile, stated under it), the
 * figures of `ogm analyze` (Fig. 3, 6, 7), Table 2, Table 3 and the error
 * statistics of `ogm evaluate` when given, and the run's metadata
 * (parameters, software version, sizes, timings).
 *
 * The page's script lists every image's naturalWidth in an element with
 * id "imgcheck" once the page has loaded (used by the report test, and a
 * quick way to see a broken image).
 */
#ifndef OGM_REPORT_H
#define OGM_REPORT_H

#include <stddef.h>

struct report_opts {
	const char *separated;     /* `ogm separate` OUT (required) */
	const char *analysis;      /* `ogm analyze` OUT (required) */
	const char *evaluation;    /* `ogm evaluate` OUT or NULL */
	const char *input;         /* the separated input (for its panel) */
	const char *pass;          /* capture dataset pass */
	double theta_deg, phi_deg; /* Fig. 5 direction (default: Table 2's) */
	int have_direction;
	int overwrite;
	int no_verify;   /* skip checking --input against its manifest */
	int relight_max; /* long side of the relighting images (0: 64) */
};

void report_opts_default(struct report_opts *o);
int report_run(const struct report_opts *o, const char *out, char *msg,
               size_t len);

#endif /* OGM_REPORT_H */
