/* devcheck.h - `ogm capture --check`: the plan against the devices
 *
 * Opens the plan's camera (the session's controller is already open) and
 * checks what the plan asks of it against what it reports: every
 * exposure time within its range, the ROI within its frame and accepted,
 * the gain within its range, a linear format, and which trigger the
 * capture will use. Nothing is moved, exposed or written.
 */
#ifndef OGM_ACQUIRE_DEVCHECK_H
#define OGM_ACQUIRE_DEVCHECK_H

#include <stddef.h>
#include <stdint.h>

#include "camera/camera.h" // struct camera_info
#include "rig/plan.h"      // PLAN_MAX_EXPOSURES

struct session;

/* What the check found, for `--check --json`. */
struct devcheck_result {
	int opened;            /* the camera opened; ci is valid */
	struct camera_info ci; /* identity, ranges, formats */
	/* the bracket mapped to the camera: each plan exposure and the one
	 * the device says it will use (0: refused or not asked) */
	unsigned nexp;
	uint32_t plan_us[PLAN_MAX_EXPOSURES], actual_us[PLAN_MAX_EXPOSURES];
	const char *trigger; /* "level", "pulse" or "software" */
};

/* OGM_OK with a summary of what was checked in msg (lines), or the first
 * mismatch (OGM_ERR_RANGE, OGM_ERR_NOT_SUPPORTED) or the camera's open
 * error (OGM_ERR_NODEV ...) with the reason in msg. r (may be NULL) gets
 * what was found, also on a mismatch. */
int devcheck_run(struct session *s, const struct plan *p,
                 struct devcheck_result *r, char *msg, size_t len);

struct camera_info;
/* The plan's trigger against what the camera can do (the capture checks
 * it too, before anything moves): OGM_OK, or OGM_ERR_NOT_SUPPORTED with
 * the reason in msg. */
int devcheck_trigger(const struct plan *p, const struct camera_info *ci,
                     char *msg, size_t len);

#endif /* OGM_ACQUIRE_DEVCHECK_H */
