/* devcheck.c - the plan against the camera it names (see devcheck.h) */
#include "acquire/devcheck.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "camera/camera.h"
#include "common/errmsg.h" // ogm_errmsg_set
#include "common/number.h" // ogm_number_parse
#include "link/session.h"
#include "ogm_err.h"
#include "rig/plan.h"

/* Each of the plan's exposure times within the camera's range. */
static int check_exposures(const struct plan *p, const struct camera_info *ci,
                           char *msg, size_t len)
{
	if (!ci->has_exposure_control)
		return p->allow_no_exposure_control
		               ? OGM_OK
		               : ogm_errmsg_set(msg, len, OGM_ERR_NOT_SUPPORTED,
		                                "camera %s: no manual exposure "
		                                "control",
		                                ci->uri);
	for (unsigned i = 0; i < p->nexposures; i++) {
		uint32_t us = p->exposure_us[i];
		if ((ci->min_exposure_us && us < ci->min_exposure_us) ||
		    (ci->max_exposure_us && us > ci->max_exposure_us))
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_RANGE,
			        "camera %s: exposure %u us outside "
			        "its %u..%u us",
			        ci->uri, us, ci->min_exposure_us,
			        ci->max_exposure_us);
	}
	return OGM_OK;
}

int devcheck_trigger(const struct plan *p, const struct camera_info *ci,
                     char *msg, size_t len)
{
	if (ci->has_hw_trigger && ci->pulse_only && p->trigger_level &&
	    !p->trigger_software)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_NOT_SUPPORTED,
		        "camera %s: its release has no level "
		        "(bulb) mode: the plan needs trigger: "
		        "pulse (the camera times the exposure) or "
		        "software (no cable)",
		        ci->uri);
	return OGM_OK;
}

/* value one of c's '\n'-separated choices? */
static int is_choice(const struct camera_control *c, const char *value)
{
	size_t n = strlen(value);

	for (const char *s = c->choices; *s;) {
		const char *e = strchr(s, '\n');
		size_t l = e ? (size_t)(e - s) : strlen(s);
		if (l == n && !strncmp(s, value, n))
			return 1;
		s += l + (e != NULL);
	}
	return 0;
}

/* A numeric or boolean control's value within what the camera reports:
 * NULL, or what it wants instead (so a typo fails at --check, not when
 * the camera is opened for the capture). */
static const char *bad_value(const struct camera_control *c, const char *v)
{
	double x, lim;

	if (c->type == CAMERA_CTRL_BOOL)
		return strcmp(v, "0") && strcmp(v, "1") && strcmp(v, "true") &&
		                       strcmp(v, "false")
		               ? "0, 1, true or false"
		               : NULL;
	if (c->type != CAMERA_CTRL_INT && c->type != CAMERA_CTRL_FLOAT)
		return NULL;
	if (ogm_number_parse(v, &x) ||
	    (c->type == CAMERA_CTRL_INT && x != floor(x)))
		return c->type == CAMERA_CTRL_INT ? "a whole number"
		                                  : "a number";
	if ((*c->min && !ogm_number_parse(c->min, &lim) && x < lim) ||
	    (*c->max && !ogm_number_parse(c->max, &lim) && x > lim))
		return "in its range";
	return NULL;
}

/* Each of the plan's camera controls is one the camera has, settable, and
 * (for a menu) one of its choices, (for a number) in its range; nothing is
 * set. */
static int check_controls(const struct plan *p, struct camera *cam, char *msg,
                          size_t len)
{
	for (unsigned i = 0; i < p->ncontrols; i++) {
		const struct plan_control *pc = &p->controls[i];
		struct camera_control c;
		if (camera_get_control(cam, pc->name, &c))
			return ogm_errmsg_set(msg, len, OGM_ERR_NOT_SUPPORTED,
			                      "camera %s: control %s: %s "
			                      "(`ogm camera %s` lists them)",
			                      p->camera, pc->name,
			                      camera_errmsg(cam), p->camera);
		if (!c.writable)
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_NOT_SUPPORTED,
			        "camera %s: control %s is read-only", p->camera,
			        pc->name);
		const char *want = bad_value(&c, pc->value);
		if (want)
			return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
			                      "camera %s: control %s: '%s' is "
			                      "not %s (%s..%s)",
			                      p->camera, pc->name, pc->value,
			                      want, *c.min ? c.min : "?",
			                      *c.max ? c.max : "?");
		if (c.type == CAMERA_CTRL_ENUM && !is_choice(&c, pc->value)) {
			for (char *s = c.choices; (s = strchr(s, '\n'));)
				*s = '|';
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_RANGE,
			        "camera %s: control %s: '%s' is not "
			        "one of its choices (%s)",
			        p->camera, pc->name, pc->value, c.choices);
		}
	}
	return OGM_OK;
}

static int check_info(const struct plan *p, const struct camera_info *ci,
                      char *msg, size_t len)
{
	int err = check_exposures(p, ci, msg, len);

	if (!err)
		err = devcheck_trigger(p, ci, msg, len);
	if (err)
		return err;
	if (p->roi_w > ci->max_width || p->roi_h > ci->max_height)
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "camera %s: ROI %ux%u larger than its "
		                      "%ux%u frame",
		                      ci->uri, p->roi_w, p->roi_h,
		                      ci->max_width, ci->max_height);
	if (p->gain != 1 && ci->max_gain > 0 &&
	    (p->gain < ci->min_gain * 0.999 || p->gain > ci->max_gain * 1.001))
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "camera %s: gain %g outside its %g..%g",
		                      ci->uri, p->gain, ci->min_gain,
		                      ci->max_gain);
	if (!ci->has_raw)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_NOT_SUPPORTED,
		        "camera %s: no linear raw format (%s)", ci->uri,
		        ci->formats[0] ? ci->formats : "none listed");
	return OGM_OK;
}

/* Each exposure of the bracket as the device will use it. */
static void map_bracket(struct camera *cam, const struct plan *p,
                        struct devcheck_result *r)
{
	r->nexp = p->nexposures;
	for (unsigned i = 0; i < p->nexposures; i++) {
		uint32_t actual = 0;
		r->plan_us[i] = p->exposure_us[i];
		if (camera_set_exposure(cam, p->exposure_us[i], &actual))
			actual = 0;
		r->actual_us[i] = actual;
	}
}

int devcheck_run(struct session *s, const struct plan *p,
                 struct devcheck_result *r, char *msg, size_t len)
{
	struct camera_open_opts co = {0};
	struct camera *cam = NULL;
	struct camera_info ci;
	struct devcheck_result none;
	char why[512];
	int err, hw;

	if (!r)
		r = &none;
	memset(r, 0, sizeof *r);
	co.clock = s->clk;
	co.sim = s->sim;
	co.allow_no_exposure_control = p->allow_no_exposure_control;
	if (!strcmp(p->camera, "sim") && !s->sim)
		return ogm_errmsg_set(msg, len, OGM_ERR_NODEV,
		                      "the plan's camera is 'sim' but no "
		                      "simulator endpoint is given (--sim PATH "
		                      "or $OGM_SIM)");
	err = camera_open(p->camera, &co, &cam, why, sizeof why);
	if (err)
		return ogm_errmsg_set(msg, len, err,
		                      "cannot open camera %s: %s", p->camera,
		                      why);
	err = camera_get_info(cam, &ci);
	hw = !err && ci.has_hw_trigger && !p->trigger_software;
	if (!err) {
		r->opened = 1;
		r->ci = ci;
		r->trigger = ci.has_hw_trigger && !p->trigger_software
		                     ? (p->trigger_level ? "level" : "pulse")
		                     : "software";
		if (ci.has_exposure_control)
			map_bracket(cam, p, r);
		err = check_info(p, &ci, msg, len);
	} else
		ogm_errmsg_set(msg, len, err, "camera %s: %s", p->camera,
		               camera_errmsg(cam));
	if (!err)
		err = check_controls(p, cam, msg, len);
	if (!err &&
	    camera_set_roi(cam, UINT32_MAX, UINT32_MAX, p->roi_w, p->roi_h))
		err = ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                     "camera %s: ROI %ux%u refused: %s",
		                     p->camera, p->roi_w, p->roi_h,
		                     camera_errmsg(cam));
	if (!err)
		ogm_errmsg_set(msg, len, OGM_OK,
		               "camera %s (%s): %u exposures within %u..%u us, "
		               "ROI %ux%u of %ux%u, gain %g, %s trigger (%s)",
		               ci.uri, ci.name, p->nexposures,
		               ci.min_exposure_us, ci.max_exposure_us, p->roi_w,
		               p->roi_h, ci.max_width, ci.max_height, p->gain,
		               r->trigger,
		               hw ? "the controller's trigger output"
		               : ci.has_hw_trigger
		                       ? "trigger: software; the rig holds for "
		                         "the exposure"
		                       : "no line wired; the rig holds for the "
		                         "exposure");
	camera_free(cam);
	return err;
}
