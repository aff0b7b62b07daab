/* rig.h - the rig's configuration: axes, geometry, safety, timing
 *
 * Built-in defaults describe the OGM rig (below); an optional YAML file
 * (`ogm --rig FILE`, or $OGM_RIG) overrides any of them, with file:line
 * errors. The same numbers configure the controller at connect (ctrl.c
 * sends config_axis and config_safety), so the host's own checks (limits,
 * collision) and the firmware's agree.
 *
 * Defaults (B/D1 use the same in tests): every arm and the stage 16000
 * steps/rev (200-step motor, 16 microsteps, 5:1 gear: 44.44 steps/deg),
 * the polarizer 3200 steps/rev; camera at theta_c = 15 deg, phi_c = 0;
 * collision angle 0 = off (the paper's plan has the light at the camera's
 * direction; the arms are on different radii); settle 200 ms; dead-man
 * 5 s with a heartbeat every 1 s.
 *
 * Example file (every key optional):
 *   controller: usb               # or serial:/dev/ttyACM0, sim:PATH
 *   camera_theta_deg: 15
 *   collision_deg: 5
 *   settle_ms: 200
 *   axes:
 *     light_el: {min_deg: -1, max_deg: 85, max_speed: 4000}
 */
#ifndef OGM_RIG_H
#define OGM_RIG_H

#include <limits.h>
#include <stdint.h>

#include "ogm_msg.h" // OGM_NAXES, axis indices

struct rig_axis {
	const char *name;              /* "camera", "stage", "light_el", ... */
	int enabled;                   /* fitted */
	int continuous;                /* rotation without end stops */
	uint32_t steps_per_rev;        /* motor steps per 360 deg of the axis */
	double min_deg, max_deg;       /* soft limits */
	uint32_t max_speed;            /* steps/s */
	uint32_t max_accel;            /* steps/s^2 */
	int home_dir;                  /* -1/+1 towards the switch, 0 none */
	double home_offset_deg;        /* position of the switch edge */
	double home_travel_deg;        /* max search travel */
	uint32_t home_fast, home_slow; /* steps/s */
	double home_backoff_deg;
	double home_deg; /* where `ogm home` parks the axis afterwards */
};

struct rig {
	struct rig_axis axis[OGM_NAXES];
	double camera_theta_deg, camera_phi_deg;
	double collision_deg;  /* min light-camera angle; 0 off */
	uint32_t settle_ms;    /* after the last step, before exposing */
	uint32_t deadman_ms;   /* controller stops if the host is silent */
	uint32_t heartbeat_ms; /* host heartbeat period (< deadman) */
	uint32_t shutter_timeout_ms; /* max shutter travel time */
	uint32_t command_timeout_ms; /* wait for a command's result */
	char controller[256];        /* transport spec; "" = auto (usb) */
	char camera[160];            /* camera URI; "" = from the plan/sim */
	char source[PATH_MAX];       /* file it came from, "" = defaults */
};

/* The built-in OGM rig. */
void rig_defaults(struct rig *r);
/* Defaults, then the YAML file at path over them. OGM_OK, OGM_ERR_PARSE,
 * OGM_ERR_RANGE, OGM_ERR_NOT_FOUND (each logged with file:line). */
int rig_load(struct rig *r, const char *path);
/* Which file commands use: --rig, else $OGM_RIG, else the defaults. */
int rig_load_default(struct rig *r, const char *path_or_null);

/* Axis index for a name ("light_el", "theta_i", "2"...), -1 unknown. */
int rig_axis_index(const char *name);
/* Degrees <-> steps, rounded to the nearest step. */
int32_t rig_deg_to_steps(const struct rig *r, int axis, double deg);
double rig_steps_to_deg(const struct rig *r, int axis, int32_t steps);
/* OGM_OK, or OGM_ERR_SOFT_LIMIT / OGM_ERR_AXIS (not enabled). */
int rig_check_limit(const struct rig *r, int axis, double deg);

/* Angle between the light direction (theta_i, phi_i) and the camera's
 * (theta_c, phi_c), degrees. */
double rig_light_camera_angle(const struct rig *r, double theta_i, double phi_i,
                              double theta_c);
/* Collision check along the straight (in steps, axes arriving together)
 * path from (ti0, pi0, tc0) to (ti1, pi1, tc1): OGM_OK, or
 * OGM_ERR_COLLISION with *where_deg (may be NULL) = the closest approach.
 * Always OGM_OK when collision_deg is 0. */
int rig_check_path(const struct rig *r, double ti0, double pi0, double tc0,
                   double ti1, double pi1, double tc1, double *where_deg);
/* Time a move of `steps` takes on axis with its trapezoidal profile, s. */
double rig_move_time_s(const struct rig *r, int axis, double steps);

#endif /* OGM_RIG_H */
