/* rig.c - rig configuration: defaults, YAML file, geometry checks */
#include "rig/rig.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/log.h"
#include "ogm_err.h"
#include "rig/yamldoc.h"

/* NULL-terminated: also the key list of the rig file's axes mapping. */
static const char *const axis_names[OGM_NAXES + 1] = {
        "camera", "stage", "light_el", "light_az", "polarizer", NULL};
/* The paper's symbols, accepted as synonyms on the command line. */
static const char *const axis_alias[OGM_NAXES] = {"theta_c", "rotation",
                                                  "theta_i", "phi_i", "pol"};

void rig_defaults(struct rig *r)
{
	memset(r, 0, sizeof *r);
	for (int i = 0; i < OGM_NAXES; i++) {
		struct rig_axis *a = &r->axis[i];
		a->name = axis_names[i];
		a->enabled = 1;
		a->steps_per_rev = 16000;
		a->max_speed = 4000; /* 90 deg/s */
		a->max_accel = 8000;
		a->home_dir = -1;
		a->home_fast = 2000;
		a->home_slow = 200;
		a->home_backoff_deg = 1;
	}
	/* Arms: switch 2 deg below 0, soft limit 1 deg below 0. */
	r->axis[OGM_AXIS_CAMERA].min_deg = -1;
	r->axis[OGM_AXIS_CAMERA].max_deg = 90;
	r->axis[OGM_AXIS_CAMERA].home_offset_deg = -2;
	r->axis[OGM_AXIS_CAMERA].home_travel_deg = 100;
	r->axis[OGM_AXIS_CAMERA].home_deg = 15;
	r->axis[OGM_AXIS_LIGHT_EL].min_deg = -1;
	r->axis[OGM_AXIS_LIGHT_EL].max_deg = 85;
	r->axis[OGM_AXIS_LIGHT_EL].home_offset_deg = -2;
	r->axis[OGM_AXIS_LIGHT_EL].home_travel_deg = 100;
	/* Light azimuth: cables limit it to less than a turn. */
	r->axis[OGM_AXIS_LIGHT_AZ].min_deg = -1;
	r->axis[OGM_AXIS_LIGHT_AZ].max_deg = 350;
	r->axis[OGM_AXIS_LIGHT_AZ].home_offset_deg = -2;
	r->axis[OGM_AXIS_LIGHT_AZ].home_travel_deg = 370;
	/* Stage and polarizer turn freely; an index switch at 0. */
	r->axis[OGM_AXIS_STAGE].continuous = 1;
	r->axis[OGM_AXIS_STAGE].min_deg = -360;
	r->axis[OGM_AXIS_STAGE].max_deg = 360;
	r->axis[OGM_AXIS_STAGE].home_travel_deg = 370;
	r->axis[OGM_AXIS_POLARIZER].continuous = 1;
	r->axis[OGM_AXIS_POLARIZER].steps_per_rev = 3200;
	r->axis[OGM_AXIS_POLARIZER].max_speed = 3200;
	r->axis[OGM_AXIS_POLARIZER].max_accel = 6400;
	r->axis[OGM_AXIS_POLARIZER].min_deg = -360;
	r->axis[OGM_AXIS_POLARIZER].max_deg = 360;
	r->axis[OGM_AXIS_POLARIZER].home_travel_deg = 370;
	r->camera_theta_deg = 15;
	r->camera_phi_deg = 0;
	r->collision_deg = 0;
	r->settle_ms = 200;
	r->deadman_ms = 5000;
	r->heartbeat_ms = 1000;
	r->shutter_timeout_ms = 500;
	r->command_timeout_ms = 2000;
}

int rig_axis_index(const char *name)
{
	for (int i = 0; i < OGM_NAXES; i++)
		if (!strcmp(name, axis_names[i]) ||
		    !strcmp(name, axis_alias[i]))
			return i;
	if (name[0] >= '0' && name[0] < '0' + OGM_NAXES && !name[1])
		return name[0] - '0';
	return -1;
}

int32_t rig_deg_to_steps(const struct rig *r, int axis, double deg)
{
	return (int32_t)lround(deg * r->axis[axis].steps_per_rev / 360.0);
}

double rig_steps_to_deg(const struct rig *r, int axis, int32_t steps)
{
	return steps * 360.0 / r->axis[axis].steps_per_rev;
}

int rig_check_limit(const struct rig *r, int axis, double deg)
{
	const struct rig_axis *a = &r->axis[axis];
	/* Half a step of slack: the value is rounded to steps anyway. */
	double eps = 180.0 / a->steps_per_rev;

	if (!a->enabled)
		return OGM_ERR_AXIS;
	if (deg < a->min_deg - eps || deg > a->max_deg + eps)
		return OGM_ERR_SOFT_LIMIT;
	return OGM_OK;
}

double rig_light_camera_angle(const struct rig *r, double ti, double pi,
                              double tc)
{
	const double k = M_PI / 180;
	double pc = r->camera_phi_deg * k;
	double l[3] = {sin(ti * k) * cos(pi * k), sin(ti * k) * sin(pi * k),
	               cos(ti * k)};
	double c[3] = {sin(tc * k) * cos(pc), sin(tc * k) * sin(pc),
	               cos(tc * k)};
	double dot = l[0] * c[0] + l[1] * c[1] + l[2] * c[2];

	dot = dot > 1 ? 1 : dot < -1 ? -1 : dot;
	return acos(dot) / k;
}

int rig_check_path(const struct rig *r, double ti0, double pi0, double tc0,
                   double ti1, double pi1, double tc1, double *where_deg)
{
	/* The light-camera angle changes at most as fast as the arms move
	 * (in degrees along the path), so stepping by the margin left over
	 * the path's length never steps over a closer point: exact like a
	 * fine sampling, but a few samples for paths far from the camera. */
	double len = fabs(ti1 - ti0) + fabs(pi1 - pi0) + fabs(tc1 - tc0);
	double limit = r->collision_deg, best = 1e9, f = 0;
	int hit = 0;

	if (limit <= 0) {
		if (where_deg)
			*where_deg = 0;
		return OGM_OK;
	}
	for (;;) {
		double a = rig_light_camera_angle(r, ti0 + f * (ti1 - ti0),
		                                  pi0 + f * (pi1 - pi0),
		                                  tc0 + f * (tc1 - tc0));
		if (a < best)
			best = a;
		if (a + 1e-9 < limit) {
			if (!where_deg)
				return OGM_ERR_COLLISION;
			hit = 1; /* go on finely: report the closest approach */
		}
		if (f >= 1 || len <= 0)
			break;
		/* at least 1e-4 of the path, and 0.1 deg near the limit */
		double step =
		        hit ? 0.1 / len
		            : fmax((a - limit) / len, fmin(1e-4, 0.1 / len));
		f = f + step > 1 ? 1 : f + step;
	}
	if (where_deg)
		*where_deg = best;
	return hit ? OGM_ERR_COLLISION : OGM_OK;
}

double rig_move_time_s(const struct rig *r, int axis, double steps)
{
	const struct rig_axis *a = &r->axis[axis];
	double v = a->max_speed, acc = a->max_accel, d = fabs(steps);

	if (d == 0)
		return 0;
	/* Triangle when the top speed is never reached. */
	if (d < v * v / acc)
		return 2 * sqrt(d / acc);
	return d / v + v / acc;
}

static int load_axis(struct yamldoc *d, yaml_node_t *m, struct rig_axis *a)
{
	static const char *const keys[] = {
	        "enabled",          "continuous", "steps_per_rev",
	        "min_deg",          "max_deg",    "max_speed",
	        "max_accel",        "home_dir",   "home_offset_deg",
	        "home_travel_deg",  "home_fast",  "home_slow",
	        "home_backoff_deg", "home_deg",   NULL};
	yaml_node_t *v;
	long l;
	int err;

	if (!yamldoc_is_map(d, m, a->name))
		return OGM_ERR_PARSE;
	err = yamldoc_check_keys(d, m, a->name, keys);
#define BOOL_(key, field)                                                      \
	if (!err && (v = yamldoc_get(d, m, key)))                              \
		err = yamldoc_bool(d, v, key, &a->field);
#define DBL_(key, field, lo, hi)                                               \
	if (!err && (v = yamldoc_get(d, m, key)))                              \
		err = yamldoc_double(d, v, key, lo, hi, &a->field);
#define U32_(key, field, lo, hi)                                               \
	if (!err && (v = yamldoc_get(d, m, key)) &&                            \
	    !(err = yamldoc_long(d, v, key, lo, hi, &l)))                      \
		a->field = (uint32_t)l;
	BOOL_("enabled", enabled)
	BOOL_("continuous", continuous)
	U32_("steps_per_rev", steps_per_rev, 1, 100000000)
	DBL_("min_deg", min_deg, -3600, 3600)
	DBL_("max_deg", max_deg, -3600, 3600)
	U32_("max_speed", max_speed, 1, 1000000)
	U32_("max_accel", max_accel, 1, 100000000)
	if (!err && (v = yamldoc_get(d, m, "home_dir")) &&
	    !(err = yamldoc_long(d, v, "home_dir", -1, 1, &l)))
		a->home_dir = (int)l;
	DBL_("home_offset_deg", home_offset_deg, -3600, 3600)
	DBL_("home_travel_deg", home_travel_deg, 0, 3600)
	U32_("home_fast", home_fast, 1, 1000000)
	U32_("home_slow", home_slow, 1, 1000000)
	DBL_("home_backoff_deg", home_backoff_deg, 0, 360)
	DBL_("home_deg", home_deg, -3600, 3600)
#undef BOOL_
#undef DBL_
#undef U32_
	if (!err && a->min_deg > a->max_deg) {
		yamldoc_error(d, m, "%s: min_deg %g > max_deg %g", a->name,
		              a->min_deg, a->max_deg);
		err = OGM_ERR_RANGE;
	}
	return err;
}

int rig_load(struct rig *r, const char *path)
{
	static const char *const keys[] = {
	        "controller",         "camera",        "camera_theta_deg",
	        "camera_phi_deg",     "collision_deg", "settle_ms",
	        "deadman_ms",         "heartbeat_ms",  "shutter_timeout_ms",
	        "command_timeout_ms", "axes",          NULL};
	struct yamldoc *d;
	yaml_node_t *root, *v;
	long l;
	int err;

	rig_defaults(r);
	err = yamldoc_load(path, &d);
	if (err)
		return err;
	snprintf(r->source, sizeof r->source, "%s", path);
	root = yamldoc_root(d);
	if (!root) {
		yamldoc_free(d);
		return OGM_OK; /* empty file: the defaults */
	}
	if (!yamldoc_is_map(d, root, "the rig file")) {
		yamldoc_free(d);
		return OGM_ERR_PARSE;
	}
	err = yamldoc_check_keys(d, root, "the rig file", keys);
	if (!err && (v = yamldoc_get(d, root, "controller")))
		err = yamldoc_string(d, v, "controller", r->controller,
		                     sizeof r->controller);
	if (!err && (v = yamldoc_get(d, root, "camera")))
		err = yamldoc_string(d, v, "camera", r->camera,
		                     sizeof r->camera);
	if (!err && (v = yamldoc_get(d, root, "camera_theta_deg")))
		err = yamldoc_double(d, v, "camera_theta_deg", -90, 90,
		                     &r->camera_theta_deg);
	if (!err && (v = yamldoc_get(d, root, "camera_phi_deg")))
		err = yamldoc_double(d, v, "camera_phi_deg", -360, 360,
		                     &r->camera_phi_deg);
	if (!err && (v = yamldoc_get(d, root, "collision_deg")))
		err = yamldoc_double(d, v, "collision_deg", 0, 90,
		                     &r->collision_deg);
#define MS_(key, field, lo, hi)                                                \
	if (!err && (v = yamldoc_get(d, root, key)) &&                         \
	    !(err = yamldoc_long(d, v, key, lo, hi, &l)))                      \
		r->field = (uint32_t)l;
	MS_("settle_ms", settle_ms, 0, 600000)
	MS_("deadman_ms", deadman_ms, 0, 600000)
	MS_("heartbeat_ms", heartbeat_ms, 10, 600000)
	MS_("shutter_timeout_ms", shutter_timeout_ms, 1, 600000)
	MS_("command_timeout_ms", command_timeout_ms, 10, 600000)
#undef MS_
	if (!err && (v = yamldoc_get(d, root, "axes"))) {
		if (!yamldoc_is_map(d, v, "axes"))
			err = OGM_ERR_PARSE;
		if (!err)
			err = yamldoc_check_keys(d, v, "axes", axis_names);
		for (int i = 0; !err && i < OGM_NAXES; i++) {
			yaml_node_t *m = yamldoc_get(d, v, axis_names[i]);
			if (m)
				err = load_axis(d, m, &r->axis[i]);
		}
	}
	if (!err && r->deadman_ms && r->heartbeat_ms * 2 > r->deadman_ms) {
		yamldoc_error(d, root,
		              "heartbeat_ms %u must be at most half of "
		              "deadman_ms %u",
		              r->heartbeat_ms, r->deadman_ms);
		err = OGM_ERR_RANGE;
	}
	yamldoc_free(d);
	return err;
}

int rig_load_default(struct rig *r, const char *path)
{
	if (!path || !*path)
		path = getenv("OGM_RIG");
	if (path && *path)
		return rig_load(r, path);
	rig_defaults(r);
	return OGM_OK;
}
