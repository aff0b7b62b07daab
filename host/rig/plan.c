/* plan.c - plan files (libyaml), checks and travel ordering */
#include "rig/plan.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "util/log.h"
#include "ogm_err.h"
#include "rig/rig.h"
#include "rig/yamldoc.h"

#define PARK_LINE 0xffffffffu /* marks the park position in orderings */

static const char *const pass_names[PLAN_PASS_COUNT] = {
        "dark",           "sample",        "crossed", "parallel",
        "white_parallel", "white_crossed", "white"};

const char *plan_pass_name(int pass)
{
	return pass >= 0 && pass < PLAN_PASS_COUNT ? pass_names[pass] : NULL;
}

unsigned plan_passes_effective(unsigned passes)
{
	if (passes & (1u << PLAN_PASS_SAMPLE))
		passes |= 1u << PLAN_PASS_WHITE;
	if (passes & (1u << PLAN_PASS_CROSSED))
		passes |= 1u << PLAN_PASS_WHITE_CROSSED;
	if (passes & (1u << PLAN_PASS_PARALLEL))
		passes |= 1u << PLAN_PASS_WHITE_PARALLEL;
	return passes;
}

/* theta-major grid: the order a person writes the loops in. */
static int set_grid(struct plan *p, double t0, double t1, double ts, double p0,
                    double p1, double ps, unsigned line)
{
	size_t nt = (size_t)floor((t1 - t0) / ts + 1e-9) + 1;
	size_t np = (size_t)floor((p1 - p0) / ps + 1e-9) + 1;

	if (nt * np > PLAN_MAX_DIRECTIONS)
		return OGM_ERR_RANGE;
	free(p->dirs);
	p->dirs = calloc(nt * np, sizeof *p->dirs);
	if (!p->dirs)
		return OGM_ERR_NOMEM;
	p->ndirs = 0;
	for (size_t i = 0; i < nt; i++)
		for (size_t j = 0; j < np; j++)
			p->dirs[p->ndirs++] = (struct plan_dir){
			        t0 + (double)i * ts, p0 + (double)j * ps, line};
	return OGM_OK;
}

int plan_defaults(struct plan *p)
{
	static const uint32_t paper[] = {2500,   20000,   125000,
	                                 800000, 5000000, 15000000};

	memset(p, 0, sizeof *p);
	snprintf(p->sample, sizeof p->sample, "silk-red");
	snprintf(p->white, sizeof p->white, "white");
	p->plate_reflectance[0] = p->plate_reflectance[1] =
	        p->plate_reflectance[2] = 0.99;
	snprintf(p->camera, sizeof p->camera, "sim");
	p->roi_w = p->roi_h = 512;
	p->gain = 1;
	p->trigger_level = 1;
	memcpy(p->exposure_us, paper, sizeof paper);
	p->nexposures = 6;
	p->target_snr = 100;
	p->adaptive_floor = 1;
	p->metering_us = 20000;
	p->passes = 1u << PLAN_PASS_DARK | 1u << PLAN_PASS_WHITE |
	            1u << PLAN_PASS_SAMPLE;
	p->dark_frames = 1;
	p->settle_ms = -1;
	p->crossed_deg = 90;
	p->parallel_deg = 0;
	return set_grid(p, 0, 80, 1, 0, 315, 45, 0);
}

void plan_clear(struct plan *p)
{
	free(p->dirs);
	p->dirs = NULL;
	p->ndirs = 0;
}

double plan_bracket_s(const struct plan *p)
{
	double s = 0;

	for (unsigned i = 0; i < p->nexposures; i++)
		s += p->exposure_us[i] / 1e6;
	return s;
}

/* {from, to, step} */
static int load_range(struct yamldoc *d, yaml_node_t *n, const char *what,
                      double lo, double hi, double v[3])
{
	static const char *const keys[] = {"from", "to", "step", NULL};
	yaml_node_t *f, *t, *s;
	int err;

	if (!yamldoc_is_map(d, n, what))
		return OGM_ERR_PARSE;
	err = yamldoc_check_keys(d, n, what, keys);
	if (err)
		return err;
	f = yamldoc_get(d, n, "from");
	t = yamldoc_get(d, n, "to");
	s = yamldoc_get(d, n, "step");
	if (!f || !t) {
		yamldoc_error(d, n, "%s needs from and to", what);
		return OGM_ERR_PARSE;
	}
	v[2] = 1;
	err = yamldoc_double(d, f, "from", lo, hi, &v[0]);
	if (!err)
		err = yamldoc_double(d, t, "to", lo, hi, &v[1]);
	if (!err && s)
		err = yamldoc_double(d, s, "step", 1e-3, 360, &v[2]);
	if (!err && v[1] < v[0]) {
		yamldoc_error(d, n, "%s: to %g is below from %g", what, v[1],
		              v[0]);
		err = OGM_ERR_RANGE;
	}
	return err;
}

static int load_directions(struct plan *p, struct yamldoc *d, yaml_node_t *n)
{
	static const char *const keys[] = {"theta", "phi", "skip_colliding",
	                                   NULL};
	double t[3] = {0, 80, 1}, ph[3] = {0, 315, 45};
	yaml_node_t *v;
	int err;

	p->directions_line = yamldoc_line(n);
	if (n->type == YAML_SEQUENCE_NODE) {
		size_t cnt = yamldoc_seq_len(n);
		if (!cnt || cnt > PLAN_MAX_DIRECTIONS) {
			yamldoc_error(d, n, "directions: 1..%d entries",
			              PLAN_MAX_DIRECTIONS);
			return OGM_ERR_RANGE;
		}
		free(p->dirs);
		p->dirs = calloc(cnt, sizeof *p->dirs);
		if (!p->dirs)
			return OGM_ERR_NOMEM;
		p->ndirs = 0;
		for (size_t i = 0; i < cnt; i++) {
			yaml_node_t *it = yamldoc_seq_item(d, n, i);
			struct plan_dir *pd = &p->dirs[p->ndirs];
			if (yamldoc_seq_len(it) != 2) {
				yamldoc_error(d, it,
				              "a direction is [theta, phi] in "
				              "degrees");
				return OGM_ERR_PARSE;
			}
			err = yamldoc_double(d, yamldoc_seq_item(d, it, 0),
			                     "theta", 0, 90, &pd->theta_deg);
			if (!err)
				err = yamldoc_double(
				        d, yamldoc_seq_item(d, it, 1), "phi",
				        -360, 360, &pd->phi_deg);
			if (err)
				return err;
			pd->line = yamldoc_line(it);
			for (size_t j = 0; j < p->ndirs; j++)
				if (fabs(p->dirs[j].theta_deg - pd->theta_deg) <
				            1e-9 &&
				    fabs(p->dirs[j].phi_deg - pd->phi_deg) <
				            1e-9) {
					yamldoc_error(d, it,
					              "direction [%g, %g] is "
					              "already on line %u",
					              pd->theta_deg,
					              pd->phi_deg,
					              p->dirs[j].line);
					return OGM_ERR_PARSE;
				}
			p->ndirs++;
		}
		return OGM_OK;
	}
	if (!yamldoc_is_map(d, n, "directions"))
		return OGM_ERR_PARSE;
	err = yamldoc_check_keys(d, n, "directions", keys);
	if (!err && (v = yamldoc_get(d, n, "theta")))
		err = load_range(d, v, "theta", 0, 90, t);
	if (!err && (v = yamldoc_get(d, n, "phi")))
		err = load_range(d, v, "phi", -360, 360, ph);
	if (!err && (v = yamldoc_get(d, n, "skip_colliding")))
		err = yamldoc_bool(d, v, "skip_colliding", &p->skip_colliding);
	if (!err) {
		err = set_grid(p, t[0], t[1], t[2], ph[0], ph[1], ph[2],
		               yamldoc_line(n));
		if (err == OGM_ERR_RANGE)
			yamldoc_error(d, n, "more than %d directions",
			              PLAN_MAX_DIRECTIONS);
	}
	return err;
}

static int load_exposures(struct plan *p, struct yamldoc *d, yaml_node_t *n)
{
	size_t cnt = yamldoc_seq_len(n);

	if (n->type != YAML_SEQUENCE_NODE || !cnt || cnt > PLAN_MAX_EXPOSURES) {
		yamldoc_error(d, n,
		              "exposures must be a list of 1..%d times in "
		              "seconds (e.g. [1/400, 0.8, 15])",
		              PLAN_MAX_EXPOSURES);
		return OGM_ERR_PARSE;
	}
	for (size_t i = 0; i < cnt; i++) {
		yaml_node_t *it = yamldoc_seq_item(d, n, i);
		double s;
		int err = yamldoc_seconds(d, it, "exposure", &s);
		if (err)
			return err;
		p->exposure_us[i] = (uint32_t)llround(s * 1e6);
		if (p->exposure_us[i] == 0) {
			yamldoc_error(d, it, "exposure below 1 us");
			return OGM_ERR_RANGE;
		}
		for (size_t j = 0; j < i; j++)
			if (p->exposure_us[j] == p->exposure_us[i]) {
				yamldoc_error(d, it, "exposure %g s twice", s);
				return OGM_ERR_PARSE;
			}
	}
	p->nexposures = (unsigned)cnt;
	return OGM_OK;
}

static int load_passes(struct plan *p, struct yamldoc *d, yaml_node_t *n)
{
	size_t cnt = yamldoc_seq_len(n);

	if (n->type != YAML_SEQUENCE_NODE || !cnt) {
		yamldoc_error(d, n,
		              "passes must be a list of dark, white, sample, "
		              "crossed, parallel");
		return OGM_ERR_PARSE;
	}
	p->passes = 0;
	for (size_t i = 0; i < cnt; i++) {
		yaml_node_t *it = yamldoc_seq_item(d, n, i);
		char name[32];
		int k = -1;
		if (yamldoc_string(d, it, "pass", name, sizeof name))
			return OGM_ERR_PARSE;
		for (int j = 0; j < PLAN_PASS_COUNT; j++)
			if (!strcmp(name, pass_names[j]))
				k = j;
		if (k < 0 || k == PLAN_PASS_WHITE_CROSSED ||
		    k == PLAN_PASS_WHITE_PARALLEL) {
			yamldoc_error(d, it,
			              "unknown pass '%s' (dark, white, sample, "
			              "crossed, parallel; the white plate "
			              "passes of the polarized ones follow "
			              "from them)",
			              name);
			return OGM_ERR_PARSE;
		}
		if (p->passes & (1u << k)) {
			yamldoc_error(d, it, "pass '%s' twice", name);
			return OGM_ERR_PARSE;
		}
		p->passes |= 1u << k;
	}
	if ((p->passes & ~(1u << PLAN_PASS_DARK) & ~(1u << PLAN_PASS_WHITE)) &&
	    !(p->passes & (1u << PLAN_PASS_DARK))) {
		yamldoc_error(d, n,
		              "passes: dark is required (dark frames per "
		              "exposure are subtracted from every image)");
		return OGM_ERR_PARSE;
	}
	return OGM_OK;
}

/* camera.profile: a relative path is taken from the plan file's folder
 * (a plan and its camera's profile travel together). */
static int load_profile_path(struct plan *p, struct yamldoc *d, yaml_node_t *v)
{
	char rel[PATH_MAX];
	const char *slash = strrchr(p->source, '/');
	int err = yamldoc_string(d, v, "camera profile", rel, sizeof rel);

	if (err)
		return err;
	if (!rel[0]) {
		yamldoc_error(d, v, "camera profile: empty path");
		return OGM_ERR_PARSE;
	}
	if (rel[0] == '/' || !slash)
		err = snprintf(p->profile, sizeof p->profile, "%s", rel) >=
		      (int)sizeof p->profile;
	else
		err = snprintf(p->profile, sizeof p->profile, "%.*s/%s",
		               (int)(slash - p->source), p->source,
		               rel) >= (int)sizeof p->profile;
	if (err) {
		yamldoc_error(d, v, "camera profile: path too long");
		return OGM_ERR_PARSE;
	}
	return OGM_OK;
}

/* camera.controls: a mapping of control names to scalar values (numbers
 * are taken as written: the backend parses them). */
static int load_controls(struct plan *p, struct yamldoc *d, yaml_node_t *m)
{
	size_t n = yamldoc_map_len(m);

	if (!yamldoc_is_map(d, m, "camera controls"))
		return OGM_ERR_PARSE;
	if (n > PLAN_CONTROLS_MAX) {
		yamldoc_error(d, m, "camera controls: %zu, at most %d", n,
		              PLAN_CONTROLS_MAX);
		return OGM_ERR_RANGE;
	}
	for (size_t i = 0; i < n; i++) {
		struct plan_control *c = &p->controls[i];
		yaml_node_t *k, *v;
		int err;

		yamldoc_map_pair(d, m, i, &k, &v);
		err = yamldoc_string(d, k, "camera control name", c->name,
		                     sizeof c->name);
		if (!err && !c->name[0]) {
			yamldoc_error(d, k, "camera control: empty name");
			err = OGM_ERR_PARSE;
		}
		if (!err)
			err = yamldoc_string(d, v, "camera control value",
			                     c->value, sizeof c->value);
		if (err)
			return err;
	}
	p->ncontrols = (unsigned)n;
	return OGM_OK;
}

static int load_camera(struct plan *p, struct yamldoc *d, yaml_node_t *n)
{
	static const char *const keys[] = {"uri",
	                                   "roi",
	                                   "gain",
	                                   "trigger",
	                                   "allow_no_exposure_control",
	                                   "profile",
	                                   "controls",
	                                   "flat_field",
	                                   NULL};
	yaml_node_t *v;
	int err;

	if (!yamldoc_is_map(d, n, "camera"))
		return OGM_ERR_PARSE;
	err = yamldoc_check_keys(d, n, "camera", keys);
	if (!err && (v = yamldoc_get(d, n, "uri")))
		err = yamldoc_string(d, v, "camera uri", p->camera,
		                     sizeof p->camera);
	if (!err && (v = yamldoc_get(d, n, "roi"))) {
		long w, h;
		if (yamldoc_seq_len(v) != 2) {
			yamldoc_error(d, v, "roi is [width, height]");
			return OGM_ERR_PARSE;
		}
		err = yamldoc_long(d, yamldoc_seq_item(d, v, 0), "roi width", 1,
		                   8192, &w);
		if (!err)
			err = yamldoc_long(d, yamldoc_seq_item(d, v, 1),
			                   "roi height", 1, 8192, &h);
		if (!err) {
			p->roi_w = (uint32_t)w;
			p->roi_h = (uint32_t)h;
		}
	}
	if (!err && (v = yamldoc_get(d, n, "gain")))
		err = yamldoc_double(d, v, "gain", 0.01, 1000, &p->gain);
	if (!err && (v = yamldoc_get(d, n, "trigger"))) {
		char t[16];
		err = yamldoc_string(d, v, "trigger", t, sizeof t);
		p->trigger_software = !err && !strcmp(t, "software");
		if (!err && !strcmp(t, "level"))
			p->trigger_level = 1;
		else if (!err && (!strcmp(t, "pulse") || p->trigger_software))
			p->trigger_level = 0;
		else if (!err) {
			yamldoc_error(
			        d, v,
			        "trigger must be level, pulse or software");
			err = OGM_ERR_PARSE;
		}
	}
	if (!err && (v = yamldoc_get(d, n, "controls")))
		err = load_controls(p, d, v);
	if (!err && (v = yamldoc_get(d, n, "allow_no_exposure_control")))
		err = yamldoc_bool(d, v, "allow_no_exposure_control",
		                   &p->allow_no_exposure_control);
	if (!err && (v = yamldoc_get(d, n, "profile")))
		err = load_profile_path(p, d, v);
	if (!err && (v = yamldoc_get(d, n, "flat_field")))
		err = yamldoc_bool(d, v, "flat_field", &p->flat_field);
	if (!err && p->flat_field && !p->profile[0]) {
		yamldoc_error(d, v,
		              "flat_field needs camera.profile (its maps)");
		err = OGM_ERR_PARSE;
	}
	return err;
}

static int load_root(struct plan *p, struct yamldoc *d, yaml_node_t *root)
{
	static const char *const keys[] = {"sample",
	                                   "white",
	                                   "plate_reflectance",
	                                   "output",
	                                   "camera",
	                                   "directions",
	                                   "exposures",
	                                   "adaptive",
	                                   "passes",
	                                   "dark_frames",
	                                   "stage_deg",
	                                   "settle_ms",
	                                   "polarizer",
	                                   "keep_brackets",
	                                   "owner",
	                                   "comments",
	                                   NULL};
	static const char *const adaptive_keys[] = {"enabled", "target_snr",
	                                            "metering", "floor", NULL};
	static const char *const pol_keys[] = {"crossed_deg", "parallel_deg",
	                                       "analyzer_deg", NULL};
	yaml_node_t *v;
	long l;
	int err;

	if (!yamldoc_is_map(d, root, "a plan"))
		return OGM_ERR_PARSE;
	err = yamldoc_check_keys(d, root, "the plan", keys);
	if (!err && (v = yamldoc_get(d, root, "sample")))
		err = yamldoc_string(d, v, "sample", p->sample,
		                     sizeof p->sample);
	if (!err && (v = yamldoc_get(d, root, "white")))
		err = yamldoc_string(d, v, "white", p->white, sizeof p->white);
	if (!err && (v = yamldoc_get(d, root, "plate_reflectance"))) {
		if (v->type == YAML_SEQUENCE_NODE) {
			if (yamldoc_seq_len(v) != 3) {
				yamldoc_error(d, v,
				              "plate_reflectance is one number "
				              "or [r, g, b]");
				return OGM_ERR_PARSE;
			}
			for (int i = 0; !err && i < 3; i++)
				err = yamldoc_double(
				        d, yamldoc_seq_item(d, v, (size_t)i),
				        "plate_reflectance", 0.01, 1.5,
				        &p->plate_reflectance[i]);
		} else {
			err = yamldoc_double(d, v, "plate_reflectance", 0.01,
			                     1.5, &p->plate_reflectance[0]);
			p->plate_reflectance[1] = p->plate_reflectance[2] =
			        p->plate_reflectance[0];
		}
	}
	if (!err && (v = yamldoc_get(d, root, "output")))
		err = yamldoc_string(d, v, "output", p->output,
		                     sizeof p->output);
	if (!err && (v = yamldoc_get(d, root, "camera")))
		err = load_camera(p, d, v);
	if (!err && (v = yamldoc_get(d, root, "directions")))
		err = load_directions(p, d, v);
	if (!err && (v = yamldoc_get(d, root, "exposures")))
		err = load_exposures(p, d, v);
	if (!err && (v = yamldoc_get(d, root, "adaptive"))) {
		yaml_node_t *w;
		if (!yamldoc_is_map(d, v, "adaptive"))
			return OGM_ERR_PARSE;
		err = yamldoc_check_keys(d, v, "adaptive", adaptive_keys);
		if (!err && (w = yamldoc_get(d, v, "enabled")))
			err = yamldoc_bool(d, w, "enabled", &p->adaptive);
		if (!err && (w = yamldoc_get(d, v, "target_snr")))
			err = yamldoc_double(d, w, "target_snr", 1, 1e6,
			                     &p->target_snr);
		if (!err && (w = yamldoc_get(d, v, "metering"))) {
			double s;
			err = yamldoc_seconds(d, w, "metering", &s);
			p->metering_us = (uint32_t)llround(s * 1e6);
		}
		if (!err && (w = yamldoc_get(d, v, "floor")))
			err = yamldoc_double(d, w, "floor", 0, 1,
			                     &p->adaptive_floor);
	}
	if (!err && (v = yamldoc_get(d, root, "passes")))
		err = load_passes(p, d, v);
	if (!err && (v = yamldoc_get(d, root, "dark_frames")) &&
	    !(err = yamldoc_long(d, v, "dark_frames", 1, 64, &l)))
		p->dark_frames = (unsigned)l;
	if (!err && (v = yamldoc_get(d, root, "stage_deg")))
		err = yamldoc_double(d, v, "stage_deg", -360, 360,
		                     &p->stage_deg);
	if (!err && (v = yamldoc_get(d, root, "owner")))
		err = yamldoc_string(d, v, "owner", p->owner, sizeof p->owner);
	if (!err && (v = yamldoc_get(d, root, "comments")))
		err = yamldoc_string(d, v, "comments", p->comments,
		                     sizeof p->comments);
	if (!err && (v = yamldoc_get(d, root, "keep_brackets")))
		err = yamldoc_bool(d, v, "keep_brackets", &p->keep_brackets);
	if (!err && (v = yamldoc_get(d, root, "settle_ms")) &&
	    !(err = yamldoc_long(d, v, "settle_ms", 0, 600000, &l)))
		p->settle_ms = (int)l;
	if (!err && (v = yamldoc_get(d, root, "polarizer"))) {
		yaml_node_t *w;
		if (!yamldoc_is_map(d, v, "polarizer"))
			return OGM_ERR_PARSE;
		err = yamldoc_check_keys(d, v, "polarizer", pol_keys);
		if (!err && (w = yamldoc_get(d, v, "crossed_deg")))
			err = yamldoc_double(d, w, "crossed_deg", -360, 360,
			                     &p->crossed_deg);
		if (!err && (w = yamldoc_get(d, v, "parallel_deg")))
			err = yamldoc_double(d, w, "parallel_deg", -360, 360,
			                     &p->parallel_deg);
		if (!err && (w = yamldoc_get(d, v, "analyzer_deg")))
			err = yamldoc_double(d, w, "analyzer_deg", -360, 360,
			                     &p->analyzer_deg);
	}
	return err;
}

int plan_load(struct plan *p, const char *path)
{
	struct yamldoc *d;
	yaml_node_t *root;
	int err = plan_defaults(p);

	if (err)
		return err;
	snprintf(p->source, sizeof p->source, "%s", path);
	err = yamldoc_load(path, &d);
	if (err)
		return err;
	root = yamldoc_root(d);
	if (root)
		err = load_root(p, d, root);
	yamldoc_free(d);
	return err;
}

/* "FILE:LINE: direction ...: <why>" */
static void dir_error(const struct plan *p, const struct plan_dir *d,
                      const char *fmt, ...)
        __attribute__((format(printf, 3, 4)));
static void dir_error(const struct plan *p, const struct plan_dir *d,
                      const char *fmt, ...)
{
	char why[256];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(why, sizeof why, fmt, ap);
	va_end(ap);
	log_error("%s:%u: direction theta %g phi %g: %s",
	          p->source[0] ? p->source : "(default plan)", d->line,
	          d->theta_deg, d->phi_deg, why);
}

int plan_check(struct plan *p, const struct rig *r, uint32_t min_exposure_us,
               uint32_t max_exposure_us)
{
	const struct rig_axis *el = &r->axis[OGM_AXIS_LIGHT_EL];
	const struct rig_axis *az = &r->axis[OGM_AXIS_LIGHT_AZ];
	int err = OGM_OK;
	size_t kept = 0, skipped = 0;

	for (size_t i = 0; i < p->ndirs; i++) {
		struct plan_dir *d = &p->dirs[i];
		double a;
		if (rig_check_limit(r, OGM_AXIS_LIGHT_EL, d->theta_deg)) {
			dir_error(p, d,
			          "unreachable: the light arm's elevation "
			          "range is %g..%g deg",
			          el->min_deg, el->max_deg);
			err = err ? err : OGM_ERR_SOFT_LIMIT;
			continue;
		}
		if (rig_check_limit(r, OGM_AXIS_LIGHT_AZ, d->phi_deg)) {
			dir_error(p, d,
			          "unreachable: the light arm's azimuth "
			          "range is %g..%g deg",
			          az->min_deg, az->max_deg);
			err = err ? err : OGM_ERR_SOFT_LIMIT;
			continue;
		}
		a = rig_light_camera_angle(r, d->theta_deg, d->phi_deg,
		                           r->camera_theta_deg);
		if (r->collision_deg > 0 && a + 1e-9 < r->collision_deg) {
			if (p->skip_colliding) {
				skipped++;
				continue;
			}
			dir_error(p, d,
			          "collides with the camera: the light is "
			          "%.2f deg from it, the rig's minimum is %g "
			          "deg (directions.skip_colliding leaves such "
			          "directions out)",
			          a, r->collision_deg);
			err = err ? err : OGM_ERR_COLLISION;
			continue;
		}
		p->dirs[kept++] = *d;
	}
	if (err)
		return err;
	if (skipped)
		log_warn("%zu directions left out: closer than %g deg to the "
		         "camera",
		         skipped, r->collision_deg);
	p->ndirs = kept;
	if (!kept) {
		log_error("%s: no direction left to measure",
		          p->source[0] ? p->source : "plan");
		return OGM_ERR_RANGE;
	}
	for (unsigned i = 0; i < p->nexposures; i++) {
		uint32_t e = p->exposure_us[i];
		if ((min_exposure_us && e < min_exposure_us) ||
		    (max_exposure_us && e > max_exposure_us)) {
			log_error("%s: exposure %g s outside the camera's "
			          "range %g..%g s",
			          p->source[0] ? p->source : "plan", e / 1e6,
			          min_exposure_us / 1e6, max_exposure_us / 1e6);
			return OGM_ERR_RANGE;
		}
	}
	if ((p->passes &
	     ((1u << PLAN_PASS_CROSSED) | (1u << PLAN_PASS_PARALLEL))) &&
	    !r->axis[OGM_AXIS_POLARIZER].enabled) {
		log_error("polarized passes need the polarizer axis, which "
		          "the rig configuration disables");
		return OGM_ERR_AXIS;
	}
	return OGM_OK;
}

double plan_travel_s(const struct rig *r, const struct plan_dir *a,
                     const struct plan_dir *b)
{
	double dt = rig_deg_to_steps(r, OGM_AXIS_LIGHT_EL, b->theta_deg) -
	            rig_deg_to_steps(r, OGM_AXIS_LIGHT_EL, a->theta_deg);
	double dp = rig_deg_to_steps(r, OGM_AXIS_LIGHT_AZ, b->phi_deg) -
	            rig_deg_to_steps(r, OGM_AXIS_LIGHT_AZ, a->phi_deg);

	return fmax(rig_move_time_s(r, OGM_AXIS_LIGHT_EL, dt),
	            rig_move_time_s(r, OGM_AXIS_LIGHT_AZ, dp));
}

#define COLLISION_PENALTY_S 1e5 /* makes the optimiser route around */

/* Travel time, with a prohibitive cost for a move that would pass the
 * camera (collision checking on; the first move from park is exempt). */
static double edge_cost(const struct rig *r, const struct plan_dir *a,
                        const struct plan_dir *b)
{
	double t = plan_travel_s(r, a, b);

	if (r->collision_deg > 0 && a->line != PARK_LINE &&
	    rig_check_path(r, a->theta_deg, a->phi_deg, r->camera_theta_deg,
	                   b->theta_deg, b->phi_deg, r->camera_theta_deg,
	                   NULL) != OGM_OK)
		t += COLLISION_PENALTY_S;
	return t;
}

static double path_cost(const struct plan *p, const struct rig *r,
                        const size_t *order, int penalised)
{
	struct plan_dir at = {0, 0, PARK_LINE};
	double s = 0;

	for (size_t i = 0; i < p->ndirs; i++) {
		s += penalised ? edge_cost(r, &at, &p->dirs[order[i]])
		               : plan_travel_s(r, &at, &p->dirs[order[i]]);
		at = p->dirs[order[i]];
	}
	return s;
}

static const struct plan *sort_plan;
/* phi groups, theta alternating within them (serpentine). */
static int by_phi_theta(const void *a, const void *b)
{
	const struct plan_dir *x = &sort_plan->dirs[*(const size_t *)a];
	const struct plan_dir *y = &sort_plan->dirs[*(const size_t *)b];

	if (x->phi_deg != y->phi_deg)
		return x->phi_deg < y->phi_deg ? -1 : 1;
	return (x->theta_deg > y->theta_deg) - (x->theta_deg < y->theta_deg);
}

static int by_theta_phi(const void *a, const void *b)
{
	const struct plan_dir *x = &sort_plan->dirs[*(const size_t *)a];
	const struct plan_dir *y = &sort_plan->dirs[*(const size_t *)b];

	if (x->theta_deg != y->theta_deg)
		return x->theta_deg < y->theta_deg ? -1 : 1;
	return (x->phi_deg > y->phi_deg) - (x->phi_deg < y->phi_deg);
}

/* Sort into groups, reversing every other group: a boustrophedon. */
static void serpentine(const struct plan *p, size_t *o, int phi_major)
{
	size_t start = 0;
	int flip = 0;

	for (size_t i = 0; i < p->ndirs; i++)
		o[i] = i;
	sort_plan = p;
	qsort(o, p->ndirs, sizeof *o, phi_major ? by_phi_theta : by_theta_phi);
	for (size_t i = 1; i <= p->ndirs; i++) {
		const struct plan_dir *a = &p->dirs[o[i - 1]];
		const struct plan_dir *b = i < p->ndirs ? &p->dirs[o[i]] : NULL;
		int same = b && (phi_major ? a->phi_deg == b->phi_deg
		                           : a->theta_deg == b->theta_deg);
		if (same)
			continue;
		if (flip)
			for (size_t x = start, y = i - 1; x < y; x++, y--) {
				size_t t = o[x];
				o[x] = o[y];
				o[y] = t;
			}
		flip = !flip;
		start = i;
	}
}

/* 2-opt on the open path from the park position: reverse o[i..j] while
 * that shortens it; bounded work for big plans. */
static void two_opt(const struct plan *p, const struct rig *r, size_t *o)
{
	const struct plan_dir park = {0, 0, PARK_LINE};
	size_t n = p->ndirs;
	long budget = 4000000; /* cost evaluations */

	for (int improved = 1; improved && budget > 0;) {
		improved = 0;
		for (size_t i = 0; i + 1 < n && budget > 0; i++) {
			const struct plan_dir *a =
			        i ? &p->dirs[o[i - 1]] : &park;
			const struct plan_dir *b = &p->dirs[o[i]];
			double ab = edge_cost(r, a, b);
			for (size_t j = i + 1; j < n; j++, budget -= 4) {
				const struct plan_dir *c = &p->dirs[o[j]];
				const struct plan_dir *dd =
				        j + 1 < n ? &p->dirs[o[j + 1]] : NULL;
				double before =
				        ab + (dd ? edge_cost(r, c, dd) : 0);
				double after = edge_cost(r, a, c) +
				               (dd ? edge_cost(r, b, dd) : 0);
				if (after + 1e-9 < before) {
					for (size_t x = i, y = j; x < y;
					     x++, y--) {
						size_t t = o[x];
						o[x] = o[y];
						o[y] = t;
					}
					improved = 1;
					b = &p->dirs[o[i]];
					ab = edge_cost(r, a, b);
				}
			}
		}
	}
}

int plan_order(const struct plan *p, const struct rig *r, size_t *order,
               double *cost_s, double *naive_s)
{
	size_t *tmp = malloc(p->ndirs * sizeof *tmp);
	double best, c;

	if (!tmp)
		return OGM_ERR_NOMEM;
	for (size_t i = 0; i < p->ndirs; i++)
		tmp[i] = i;
	if (naive_s)
		*naive_s = path_cost(p, r, tmp, 0);
	serpentine(p, order, 1);
	best = path_cost(p, r, order, 1);
	serpentine(p, tmp, 0);
	c = path_cost(p, r, tmp, 1);
	if (c < best) {
		memcpy(order, tmp, p->ndirs * sizeof *tmp);
		best = c;
	}
	two_opt(p, r, order);
	best = path_cost(p, r, order, 0);
	if (cost_s)
		*cost_s = best;
	free(tmp);
	return OGM_OK;
}

/* s as a YAML double-quoted scalar: names like "on" or "1" stay strings,
 * and a quote, backslash or control character in a user's text cannot
 * break the file --resume reads. */
static void put_quoted(FILE *f, const char *s)
{
	fputc('"', f);
	for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
		if (*c == '"' || *c == '\\')
			fprintf(f, "\\%c", *c);
		else if (*c < 0x20 || *c == 0x7f)
			fprintf(f, "\\x%02x", *c);
		else
			fputc(*c, f);
	}
	fputc('"', f);
}

/* KEY: "TEXT" on a line of its own; nothing for "". */
static void put_text(FILE *f, const char *key, const char *text)
{
	if (!text[0])
		return;
	fprintf(f, "%s: ", key);
	put_quoted(f, text);
	fputc('\n', f);
}

int plan_save(const struct plan *p, const char *path)
{
	char tmp[PATH_MAX], abs[PATH_MAX];
	FILE *f;
	int ok;

	if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp)
		return OGM_ERR_INVAL;
	f = fopen(tmp, "w");
	if (!f)
		return OGM_ERR_IO;
	fprintf(f, "# the effective plan of this capture (written by ogm; "
	           "--resume reads it)\nsample: ");
	put_quoted(f, p->sample);
	fprintf(f, "\nwhite: ");
	put_quoted(f, p->white);
	fprintf(f, "\nplate_reflectance: [%.17g, %.17g, %.17g]\n",
	        p->plate_reflectance[0], p->plate_reflectance[1],
	        p->plate_reflectance[2]);
	if (p->output[0]) {
		fprintf(f, "output: ");
		put_quoted(f, p->output);
		fprintf(f, "\n");
	}
	fprintf(f, "camera: {uri: ");
	put_quoted(f, p->camera);
	fprintf(f,
	        ", roi: [%u, %u], gain: %.17g, trigger: %s, "
	        "allow_no_exposure_control: %s",
	        p->roi_w, p->roi_h, p->gain,
	        p->trigger_software ? "software"
	        : p->trigger_level  ? "level"
	                            : "pulse",
	        p->allow_no_exposure_control ? "true" : "false");
	/* absolute: the saved plan lives in another folder than the
	 * plan it was read from */
	if (p->profile[0]) {
		fprintf(f, ", profile: ");
		put_quoted(f, realpath(p->profile, abs) ? abs : p->profile);
		if (p->flat_field)
			fprintf(f, ", flat_field: true");
	}
	if (p->ncontrols) {
		fprintf(f, ", controls: {");
		for (unsigned i = 0; i < p->ncontrols; i++) {
			fputs(i ? ", " : "", f);
			put_quoted(f, p->controls[i].name);
			fprintf(f, ": ");
			put_quoted(f, p->controls[i].value);
		}
		fprintf(f, "}");
	}
	fprintf(f, "}\n");
	fprintf(f, "exposures: [");
	for (unsigned i = 0; i < p->nexposures; i++)
		fprintf(f, "%s%.6f", i ? ", " : "", p->exposure_us[i] / 1e6);
	fprintf(f,
	        "]\nadaptive: {enabled: %s, target_snr: %.17g, "
	        "metering: %.6f, floor: %.17g}\n",
	        p->adaptive ? "true" : "false", p->target_snr,
	        p->metering_us / 1e6, p->adaptive_floor);
	fprintf(f, "passes: [");
	for (int i = 0, n = 0; i < PLAN_PASS_COUNT; i++)
		if (p->passes & (1u << i))
			fprintf(f, "%s%s", n++ ? ", " : "", pass_names[i]);
	fprintf(f, "]\ndark_frames: %u\nstage_deg: %.17g\n", p->dark_frames,
	        p->stage_deg);
	if (p->settle_ms >= 0)
		fprintf(f, "settle_ms: %d\n", p->settle_ms);
	if (p->keep_brackets)
		fprintf(f, "keep_brackets: true\n");
	put_text(f, "owner", p->owner);
	put_text(f, "comments", p->comments);
	fprintf(f,
	        "polarizer: {crossed_deg: %.17g, parallel_deg: %.17g, "
	        "analyzer_deg: %.17g}\ndirections:\n",
	        p->crossed_deg, p->parallel_deg, p->analyzer_deg);
	for (size_t i = 0; i < p->ndirs; i++)
		fprintf(f, "  - [%.17g, %.17g]\n", p->dirs[i].theta_deg,
		        p->dirs[i].phi_deg);
	ok = fflush(f) == 0 && fsync(fileno(f)) == 0;
	ok &= fclose(f) == 0;
	if (!ok || rename(tmp, path) != 0) {
		unlink(tmp);
		return OGM_ERR_IO;
	}
	return OGM_OK;
}

int plan_check_paths(const struct plan *p, const struct rig *r,
                     const size_t *order)
{
	const struct plan_dir park = {0, 0, 0};
	const struct plan_dir *at = &park;
	double tc = r->camera_theta_deg, closest;
	int err = OGM_OK;

	if (r->collision_deg <= 0)
		return OGM_OK;
	for (size_t i = 0; i < p->ndirs; i++) {
		const struct plan_dir *d = &p->dirs[order[i]];
		if (rig_check_path(r, at->theta_deg, at->phi_deg, tc,
		                   d->theta_deg, d->phi_deg, tc,
		                   &closest) != OGM_OK &&
		    at != &park) {
			log_error("%s:%u: the move from theta %g phi %g to "
			          "theta %g phi %g passes %.2f deg from the "
			          "camera (minimum %g deg)",
			          p->source[0] ? p->source : "(default plan)",
			          d->line, at->theta_deg, at->phi_deg,
			          d->theta_deg, d->phi_deg, closest,
			          r->collision_deg);
			err = err ? err : OGM_ERR_COLLISION;
		}
		at = d;
	}
	return err;
}
