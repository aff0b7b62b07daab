/* plan.h - measurement plans: what `ogm capture` measures, and in what order
 *
 * A plan is a YAML file (docs/capture.md documents every key) read with
 * libyaml, so every error carries its file:line: malformed YAML, unknown
 * keys, wrong types, values out of range, and directions the rig cannot
 * reach or where the light would collide with the camera. Every key is
 * optional; the defaults are the paper's measurement: 648 directions
 * (theta_i 0..80 step 1 x phi_i 0..315 step 45) x 6 exposures (1/400, 1/50,
 * 1/8, 0.8, 5, 15 s), ROI 512 x 512, passes dark + white + sample.
 *
 *   sample: silk-red          # name; with ogm-sim also the simulated sample
 *   white: white              # the white plate's name
 *   plate_reflectance: 0.99   # or [r, g, b]
 *   output: silk-red.ogm      # dataset directory (-o overrides)
 *   camera: {uri: sim, roi: [512, 512], gain: 1,
 *            trigger: level,     # or pulse, or software (no line wired)
 *            controls: {f-number: f/8},  # as `ogm camera` names them
 *            allow_no_exposure_control: false,
 *            profile: cam.json,   # `ogm characterize`'s profile; a
 *                                 # relative path is the plan file's
 *                                 # folder's
 *            flat_field: false}   # true: HDR images divided by the
 *                                 # profile's PRNU map (fpnmap.h)
 *   directions: {theta: {from: 0, to: 80, step: 1},
 *                phi: {from: 0, to: 315, step: 45},
 *                skip_colliding: false}
 *   # or directions: [[15, 180], [30, 0]]   (theta, phi in degrees)
 *   exposures: [1/400, 1/50, 1/8, 0.8, 5, 15]
 *   adaptive: {enabled: false, target_snr: 100, metering: 1/50, floor: 1}
 *   passes: [dark, white, sample, crossed, parallel]
 *   dark_frames: 1            # dark frames averaged per exposure time
 *   stage_deg: 0
 *   settle_ms: 200            # default: the rig's
 *   polarizer: {crossed_deg: 90, parallel_deg: 0, analyzer_deg: 0}
 *   owner: "A. Lab"           # into every image's EXR owner attribute
 *   comments: "..."           # and comments
 *   keep_brackets: false      # also store each bracket's raw frames
 *                             # (raw/<pass>/), for `ogm remerge`
 */
#ifndef OGM_PLAN_H
#define OGM_PLAN_H

#include <limits.h>
#include <stddef.h>
#include <stdint.h>

struct rig;

#define PLAN_MAX_EXPOSURES 16
#define PLAN_MAX_DIRECTIONS 20000
#define PLAN_CONTROLS_MAX 16

/* Passes, in the order capture runs them (one analyzer insertion, one
 * plate swap). */
enum plan_pass {
	PLAN_PASS_DARK = 0,
	PLAN_PASS_SAMPLE,
	PLAN_PASS_CROSSED,
	PLAN_PASS_PARALLEL,
	PLAN_PASS_WHITE_PARALLEL,
	PLAN_PASS_WHITE_CROSSED,
	PLAN_PASS_WHITE,
	PLAN_PASS_COUNT
};

struct plan_dir {
	double theta_deg, phi_deg;
	unsigned line; /* plan file line it came from (0: defaults) */
};

struct plan {
	char sample[64];
	char white[64];
	double plate_reflectance[3];
	char output[1024];
	char camera[160];
	uint32_t roi_w, roi_h;
	double gain;
	int trigger_level;    /* 1 level (bulb, controller-timed), 0 pulse */
	int trigger_software; /* trigger: software: the host releases the
	                         camera (PTP InitiateCapture, GenICam
	                         TriggerSoftware) even if it has a trigger
	                         input; no line is wired */
	int allow_no_exposure_control;
	/* camera.controls: the camera's own settings by the names `ogm
	 * camera` shows (aperture, capture target, ...), set in this order
	 * when the capture opens the camera, before its exposure and gain */
	struct plan_control {
		char name[64];
		char value[128];
	} controls[PLAN_CONTROLS_MAX];
	unsigned ncontrols;
	char profile[PATH_MAX]; /* camera profile file ("" none), resolved
	                           against the plan file's folder */
	int flat_field;         /* camera.flat_field: the profile's maps */
	struct plan_dir *dirs;  /* heap, ndirs */
	size_t ndirs;
	int skip_colliding;
	uint32_t exposure_us[PLAN_MAX_EXPOSURES];
	unsigned nexposures;
	int adaptive;
	double target_snr;
	/* adaptive: a channel's noise may be up to
	 * max(own signal, floor x the pixel's brightest channel) / target_snr
	 * (docs/capture.md, "Adaptive bracketing"); 0 = every channel on its
	 * own signal */
	double adaptive_floor;
	uint32_t metering_us;
	unsigned passes; /* bit per enum plan_pass */
	unsigned dark_frames;
	double stage_deg;
	int settle_ms; /* -1: the rig's */
	double crossed_deg, parallel_deg, analyzer_deg;
	int keep_brackets; /* raw frames of every bracket into raw/<pass>/ */
	char owner[128];   /* EXR owner and comments of the images ("" none) */
	char comments[512];
	char source[PATH_MAX];    /* plan file, "" = defaults */
	unsigned directions_line; /* for messages about ranges */
};

/* The paper's plan (directions allocated: plan_clear()). */
int plan_defaults(struct plan *p);
/* Defaults, then the file over them. OGM_ERR_PARSE/RANGE/NOT_FOUND, each
 * logged with file:line. */
int plan_load(struct plan *p, const char *path);
void plan_clear(struct plan *p);

/* Everything that can be known before moving: each direction within the
 * light arm's limits and clear of the camera (or dropped, with a warning,
 * when skip_colliding), exposures within the camera's range if given
 * (0 = unknown). Logs file:line per problem; OGM_OK or the first error. */
int plan_check(struct plan *p, const struct rig *r, uint32_t min_exposure_us,
               uint32_t max_exposure_us);

/* Pass names ("sample", "white_crossed"...), NULL for a bad index. */
const char *plan_pass_name(int pass);
/* Passes the white-plate passes follow from: sample->white,
 * crossed->white_crossed, parallel->white_parallel. */
unsigned plan_passes_effective(unsigned passes);

/* Order of the directions minimising travel time from the park position
 * (theta 0, phi 0): order[i] = index into p->dirs. *cost_s and
 * *naive_s (may be NULL) receive the travel time of the order found and
 * of the plan's own order. OGM_ERR_NOMEM. */
int plan_order(const struct plan *p, const struct rig *r, size_t *order,
               double *cost_s, double *naive_s);
/* With collision checking on, every move of the order (straight in
 * steps, camera holding) must stay clear of the camera; each one that
 * does not is logged with file:line. OGM_OK or OGM_ERR_COLLISION. The
 * first move, from the park position after homing, is exempt (the
 * controller's escape rule lets a pose inside the zone move out). */
int plan_check_paths(const struct plan *p, const struct rig *r,
                     const size_t *order);
/* Travel time between two directions (coordinated move: the slowest axis;
 * phi in the light azimuth axis's range as given). */
double plan_travel_s(const struct rig *r, const struct plan_dir *a,
                     const struct plan_dir *b);

/* Write the plan as YAML that plan_load() reads back to the same plan
 * (directions as an explicit list). Atomic (temp + fsync + rename). */
int plan_save(const struct plan *p, const char *path);

/* Total exposure time of one direction's bracket, seconds. */
double plan_bracket_s(const struct plan *p);

#endif /* OGM_PLAN_H */
