/* internal.h - what the files of acquire/ share: the session state
 *
 * Never included from outside host/acquire/. Calls go one way, from the
 * session down, never back up (so no file needs another's internals and
 * each can be read on its own):
 *
 *   capture.c      the session: run, passes, manual steps, safe stop
 *     claim.c      the dataset directory: checked, created, locked
 *     dark.c       dark frames per exposure (taken or loaded)
 *     bracket.c    a direction's bracket (adaptive choice), its merge
 *     reflectance.c  white normalization into reflectance/
 *     calib.c      the camera profile: into the dataset, the merge's model
 *       expose.c   one frame (hardware or software trigger), retakes,
 *                  recovery from controller faults
 *       journal.c  journal, manifest.json, resuming from them
 *         store.c  directories and EXR images of the dataset
 *
 * A lower file gets what it needs in struct cap or as arguments. The
 * reason of a failure goes into cap.why (cap_fail) and capture_run makes
 * the caller's message of it; a failure that is survived (a recovered
 * fault, a move that is retried) is logged as a warning instead
 * (cap_warn_why), so its text is neither lost nor mistaken for the
 * reason of a later stop.
 */
#ifndef OGM_ACQUIRE_INTERNAL_H
#define OGM_ACQUIRE_INTERNAL_H

#include <limits.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>

#include "acquire/capture.h"
#include "camera/camera.h"
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_msg.h"       // struct ogm_msg_move_done
#include "radiometry/hdr.h"
#include "radiometry/fpnmap.h" // struct fpnmap
#include "radiometry/response.h"
#include "rig/plan.h"
#include "util/log.h"

struct ogm_exr;
struct manifest;
struct manifest_entry;
struct manifest_file;

#define ATTEMPTS_MAX 4 /* per direction, for link and controller faults */
/* Room a dataset path leaves for the longest name inside it
 * ("/reflectance/white_parallel/directions.csv.tmp.XXXXXX" and more). */
#define CAP_REL_MAX 96
/* A buffer for c->dir and a name in it (snprintf is told its size: the
 * room above PATH_MAX keeps it from ever cutting a path). */
#define CAP_PATH (PATH_MAX + 512)

struct claim;

/* The journal's last reflectance record of a (pass, direction): the
 * file's checksum and those of the two HDR images it was made from. */
struct refl_rec {
	char sha[65]; /* "" none */
	char from[65], white[65];
};

/* What every image of the dataset carries besides its pixels. */
struct store_tags {
	int win[4]; /* the ROI on the sensor: x, y, sensor w, h (w 0: none) */
	const char *owner, *comments; /* the plan's ("" none) */
};

/* Physical configuration the operator sets by hand. */
enum plate { PLATE_UNKNOWN, PLATE_SAMPLE, PLATE_WHITE };

/* One capture run. */
struct cap {
	struct session *s;
	struct plan *p;
	const struct capture_opts *o;
	struct capture_stats *st;
	const volatile sig_atomic_t *stop; /* set by Ctrl-C / SIGTERM */
	char why[PATH_MAX + 512];          /* reason of the pending failure */
	struct camera *cam;
	struct camera_info ci;
	struct hdr_params hp;
	int has_response;     /* a non-linear camera: merged through resp */
	struct response resp; /* from the profile (calib.c) */
	int has_colour;       /* the profile's chart matrix, applied at */
	double colour[3][3];  /* white normalization (reflectance.c) */
	struct fpnmap maps;   /* camera.flat_field: the profile's (calib.c);
	                         its PRNU map divides every HDR image */
	char dir[PATH_MAX];
	char lib[512];       /* a library call's reason, for cap_fail to wrap */
	struct claim *claim; /* the directory, held for the run */
	struct manifest *man;
	FILE *journal;
	int recorded; /* the journal holds a measured step */
	int bad_text; /* a manifest string was not UTF-8 (journal.c) */
	/* journal contents (what is done) */
	char created[32];    /* the dataset's start, UTC ("" unknown) */
	unsigned char *done; /* [pass * ndirs + i] */
	int dark_done[PLAN_MAX_EXPOSURES];
	char dark_sha[PLAN_MAX_EXPOSURES][65]; /* "" recorded without one */
	struct refl_rec *refl;                 /* [pass * ndirs + i] */
	int normalized;
	float *dark[PLAN_MAX_EXPOSURES]; /* mean dark frame, DN */
	enum plate plate;
	int analyzer;           /* -1 unknown, 0 out, 1 in */
	size_t dir_now;         /* index into plan dirs being measured */
	size_t npix;            /* roi_w * roi_h */
	struct store_tags tags; /* of every image (capture.c fills it) */
	/* progress */
	unsigned total, finished;
	uint64_t t0_us;
	int bar;
	/* the rate is measured from the first direction on (homing and dark
	 * frames would inflate it): rig and wall time then, and finished */
	int rate_started;
	uint64_t rate_rig0_us;
	double rate_wall0_s, last_line_s;
	unsigned rate_n0;
	int pass_now;
	unsigned since_manifest; /* directions since manifest.json */
};

/* The reason of a failure into c->why; returns err. */
#define cap_fail(c, err, ...)                                                  \
	ogm_errmsg_set((c)->why, sizeof((c)->why), (err), __VA_ARGS__)

/* A failure that is survived: its reason, if any, becomes a warning. */
static inline void cap_warn_why(struct cap *c)
{
	if (c->why[0])
		log_warn("%s", c->why);
	c->why[0] = 0;
}

/* One direction's frames, from the move's end to the last exposure. */
struct bracket {
	struct camera_frame fr[PLAN_MAX_EXPOSURES];
	unsigned n;
	unsigned idx[PLAN_MAX_EXPOSURES]; /* exposure index of each frame */
	struct ogm_msg_move_done pos;
	uint64_t t_start, t_end;
	char utc[32];
};

/* ---- store.c: files of the dataset ---- */

/* mkdir -p. */
int store_mkdir(const char *path, char *msg, size_t len);
/* Interleaved nch-channel floats (nch 1 or 3) as an R, G, B (+ mask)
 * EXR with the standard attributes and the tags (the data window, owner,
 * comments). With keep the image is handed back unwritten (the caller
 * adds attributes, writes and frees it). */
int store_planes(const char *path, const float *inter, unsigned nch, uint32_t w,
                 uint32_t h, const struct store_tags *t, const uint8_t *mask,
                 double theta, double phi, const char *units,
                 struct ogm_exr **keep, char *msg, size_t len);

/* ---- journal.c: journal and manifest ---- */

/* Open the dataset of c->dir (claimed): create it (plan.yaml, journal),
 * or for a resume read what its journal says is done and still intact
 * (every file's checksum); its folders; then open the journal for
 * appending and c->man, rebuilt from the journal alone, for the
 * entries. */
int journal_open(struct cap *c);
/* Append one record and make it durable. */
int journal_record(struct cap *c, const char *fmt, ...)
        __attribute__((format(printf, 2, 3)));
/* A finished direction, with all its manifest entry holds. */
int journal_entry(struct cap *c, const struct manifest_entry *e);
/* The mean dark frame of exposure j, written with checksum sha. */
int journal_dark(struct cap *c, unsigned j, const char *sha);
/* The reflectance file f of pass at d, made from the HDR images with the
 * checksums from (the pass's) and white (its white pass's). */
int journal_reflectance(struct cap *c, int pass, const struct plan_dir *d,
                        const struct manifest_file *f, const char *from,
                        const char *white);
/* manifest.json from c->man. */
int journal_write_manifest(struct cap *c);
/* The manifest's rig, camera, plan and sample sections (camera open);
 * OGM_ERR_INVAL when a string for them is not UTF-8. */
int journal_manifest_sections(struct cap *c);
/* Close the journal, free the manifest. */
void journal_close(struct cap *c);

/* ---- expose.c: frames and rig faults ---- */

/* The camera sequence slot of an exposure (exp PLAN_MAX_EXPOSURES: the
 * metering shot). */
uint32_t expose_slot(int pass, size_t dir, unsigned exp);
/* One exposure of exp_us (dark: shutter stays closed) into fr. */
int expose_frame(struct cap *c, uint32_t exp_us, int dark, uint32_t slot,
                 struct camera_frame *fr);
/* The light polarizer's angle in a pass, millidegrees. */
int expose_polarizer_mdeg(const struct cap *c, int pass);
/* Polarizer and shutter for the pass. */
int expose_prepare(struct cap *c, int pass);
/* After error err in pass: the rig back in a known state (OGM_OK: redo
 * what failed), or the error that needs the operator. */
int expose_recover(struct cap *c, int err, int pass);

/* ---- dark.c ---- */

/* Shutter closed; each exposure's mean dark frame into c->dark, taken
 * (and written, journalled) or loaded when the journal has it. */
int dark_all(struct cap *c);

/* ---- bracket.c ---- */

void bracket_clear(struct bracket *b);
/* The exposures of direction c->dir_now in pass c->pass_now (after the
 * move; b->pos is the caller's). */
int bracket_take(struct cap *c, struct bracket *b);
/* Merge and write one direction's HDR image; journal and manifest it. */
int bracket_store(struct cap *c, int pass, const struct plan_dir *d,
                  struct bracket *b);

/* ---- calib.c ---- */

/* The plan's camera profile (camera.profile) into the dataset (a resume
 * keeps the copy there), its record into the manifest and its sensor
 * model into c->ci.sensor and c->hp; with camera.flat_field its two maps
 * too, into c->maps; without a profile, the warning that the merge
 * weights are uncalibrated (once per run). After open_camera. */
int calib_open(struct cap *c);

/* ---- reflectance.c ---- */

/* Each measured pass over its white pass into reflectance/; journals
 * "normalized". */
int reflectance_all(struct cap *c);

#endif /* OGM_ACQUIRE_INTERNAL_H */
