/* report.h - `ogm report`: a self-contained HTML report directory
 *
 * OUT/index.html with its script, style sheet, Chart.js (copied from
 * Debian's libjs-chart.js with its licence) and data files (data/, see
 * report_data.h and report_images.h), nothing referenced outside OUT (no
 * network, no absolute paths), so it can be opened from disk, zipped or
 * attached to a lab notebook. The page (docs/separation.md section 6):
 * header with sample, capture, plan, rig, camera, software, method and
 * links to copies of the data files; component images with shared scales,
 * colour bars, zoom/pan; hemisphere maps of region means over all
 * directions with a region selector; a relighting viewer; Fig. 3, 6, 7
 * (Chart.js), Table 2, Table 3 and the error maps of `ogm evaluate` when
 * given; with the simulator's truth each component next to it, the error
 * maps and the scores.
 *
 * Every name in index.html is HTML-escaped; the page's script puts data
 * text in only as textContent; the Content-Security-Policy allows the
 * report's own script and style files and nothing else.
 */
#ifndef OGM_REPORT_H
#define OGM_REPORT_H

#include <stddef.h>

#define REPORT_RELIGHT_FULL (-1)
/* The default budget of the relighting files: the demo's 648 x 64^2 at
 * full resolution (49.6 MB) fits, 648 x 512^2 gets 64 x 64 (docs/formats.md,
 * "Report"). */
#define REPORT_RELIGHT_BUDGET_MB 64

struct report_opts {
	const char *separated;     /* `ogm separate` OUT (required) */
	const char *analysis;      /* `ogm analyze` OUT (required) */
	const char *evaluation;    /* `ogm evaluate` OUT or NULL */
	const char *input;         /* the separated input (for its panel) */
	const char *truth;         /* `ogm-sim truth` OUT or NULL */
	const char *pass;          /* capture dataset pass */
	double theta_deg, phi_deg; /* Fig. 5 direction (default: Table 2's) */
	int have_direction;
	int overwrite;
	int no_verify; /* skip checking --input against its manifest */
	/* long side of the relighting images: N pixels, REPORT_RELIGHT_FULL,
	 * or 0 (default): full resolution if the relighting files fit
	 * relight_budget_mb, else the largest size that does */
	int relight_max;
	int relight_budget_mb; /* 0: REPORT_RELIGHT_BUDGET_MB */
	/* called after each stage of the report (may be NULL; the engine
	 * never prints: util/log.h's log_progress_step fits) */
	void (*progress)(void *ctx, unsigned done, unsigned total);
	void *progress_ctx;
};

void report_opts_default(struct report_opts *o);
int report_run(const struct report_opts *o, const char *out, char *msg,
               size_t len);

#endif /* OGM_REPORT_H */
