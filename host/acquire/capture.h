/* capture.h - `ogm capture`: run a measurement plan into a dataset
 *
 * The dataset layout is docs/formats.md's: manifest.json, journal,
 * plan.yaml (the effective plan, so --resume needs nothing else),
 * dark/e<us>.exr (mean dark frame per exposure, DN), hdr/<pass>/ and
 * reflectance/<pass>/ (directions.csv + t..._p....exr).
 *
 * Order of work: home; dark frames per exposure with the shutter closed;
 * then the light passes in the order that needs the fewest manual steps
 * (sample, crossed, parallel with the camera analyzer inserted once, then
 * the white plate in each configuration); finally white normalization into
 * reflectance/. Directions are visited in the travel-minimising order of
 * plan_order(); the move to the next direction overlaps merging and
 * writing the previous one.
 *
 * Never loses a capture: every file is written to a temporary name,
 * fsync'ed and renamed; the journal records each finished step (fsync'ed)
 * only after its files are in place, so after kill -9 `--resume` redoes
 * at most the direction that was in progress.
 */
#ifndef OGM_CAPTURE_H
#define OGM_CAPTURE_H

#include <stddef.h>
#include <stdint.h>

#include "rig/plan.h"

struct session;

/* Options of one capture run (command line or `ogm demo`). */
struct capture_opts {
	const char *dir;       /* dataset directory */
	int resume;            /* continue the dataset in dir */
	int yes;               /* unattended: manual steps need no Enter */
	int check_only;        /* validate, move nothing */
	int progress;          /* -1 auto (a tty), 0 log lines, 1 bar */
	const char *faults[8]; /* sim fault-script lines to inject (tests) */
	unsigned nfaults;
	/* Shows the operator a manual step (text: what to do) before the
	 * run waits for Enter (without --yes); NULL: only the log's
	 * "manual step:" line tells. */
	void (*prompt)(const char *text);
};

/* Counters of one run, for the report and tests. */
struct capture_stats {
	unsigned directions_done;    /* (pass, direction) pairs measured now */
	unsigned directions_skipped; /* already done before a resume */
	unsigned frames;
	unsigned retakes;    /* dropped or wrong frames taken again */
	unsigned reconnects; /* link drops survived */
	unsigned rehomes;    /* controller resets/faults survived */
	double travel_s, travel_naive_s; /* planned move time, both orders */
	double exposure_s;               /* total exposure time taken */
	double exposure_fixed_s;         /* what the fixed bracket would take */
	uint64_t rig_us;                 /* rig (clock) time of the run */
	double wall_s;
};

/* Run plan (already loaded; for resume it is re-read from dir) on the
 * session's rig. Returns OGM_OK, OGM_ERR_INTERRUPTED (Ctrl-C: stopped
 * safely, resumable), or the error that stopped it; for both the message
 * (msg, len bytes; "" on OGM_OK) says why and how the rig was left and
 * how to resume. Progress and survived faults go to the log. */
int capture_run(struct session *s, struct plan *plan,
                const struct capture_opts *o, struct capture_stats *st,
                char *msg, size_t len);

#endif /* OGM_CAPTURE_H */
