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
 * at most the direction that was in progress, and anything damaged since
 * with what was made from it. The directory is claimed first (claim.h):
 * never a user's folder or one holding the capture's inputs, one writer
 * at a time, nothing left behind by a start that fails.
 */
#ifndef OGM_CAPTURE_H
#define OGM_CAPTURE_H

#include <stddef.h>
#include <stdint.h>

#include "rig/plan.h"

struct claim;
struct rig;
struct session;

/* Options of one capture run (command line or `ogm demo`). */
struct capture_opts {
	const char *dir;         /* dataset directory */
	int resume;              /* continue the dataset in dir */
	int yes;                 /* unattended: manual steps need no Enter */
	int check_only;          /* validate, move nothing */
	int progress;            /* -1 auto (a tty), 0 log lines, 1 bar */
	double progress_every_s; /* log lines: at most one per this many
	                            seconds of wall time (0: 60) */
	const char *faults[8];   /* sim fault-script lines to inject (tests) */
	unsigned nfaults;
	/* Shows the operator a manual step (text: what to do) before the
	 * run waits for Enter (without --yes); NULL: only the log's
	 * "manual step:" line tells. */
	void (*prompt)(const char *text);
	/* dir, claimed by the caller (capture_claim) so that it is refused
	 * before the rig is touched; NULL: capture_run claims it itself. */
	struct claim *claim;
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

/* Whether a capture of plan (on rig r) may write dir, or resume the
 * dataset in it, with nothing created: the text it would store (names,
 * paths: UTF-8, and for plan.yaml no quote, backslash or control
 * character; dir short enough) and claim_check() with the plan and rig
 * files as the inputs. The message says why not. */
int capture_check(const struct plan *plan, const struct rig *r, const char *dir,
                  int resume, char *msg, size_t len);
/* capture_check, then claim_take(): dir created if new and locked; the
 * caller hands *out to capture_run in capture_opts and releases it with
 * claim_release() after the run. */
int capture_claim(const struct plan *plan, const struct rig *r, const char *dir,
                  int resume, struct claim **out, char *msg, size_t len);

/* Run plan (already loaded; for resume it is re-read from dir) on the
 * session's rig. Returns OGM_OK, OGM_ERR_INTERRUPTED (Ctrl-C: stopped
 * safely, resumable), or the error that stopped it; for both the message
 * (msg, len bytes; "" on OGM_OK) says why and how the rig was left and
 * how to resume. Progress and survived faults go to the log. */
int capture_run(struct session *s, struct plan *plan,
                const struct capture_opts *o, struct capture_stats *st,
                char *msg, size_t len);

#endif /* OGM_CAPTURE_H */
