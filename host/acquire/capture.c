/* capture.c - `ogm capture`'s session: plan -> dataset, resumable, fault-tolerant
 *
 * The top of acquire/ (internal.h): it orders the work (home, darks, the
 * light passes with their manual steps, normalization), walks each pass's
 * directions with the next move overlapping the merge of the last one,
 * and stops the rig safely when anything fails. The lower files do the
 * work and never call back here.
 */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "acquire/claim.h"
#include "acquire/devcheck.h" // devcheck_trigger
#include "acquire/internal.h"
#include "link/rigmove.h" // rigmove_home_all
#include "common/text.h"  // ogm_text_utf8, ogm_text_terminal
#include "link/clock.h"
#include "link/ctrl.h"
#include "link/session.h"
#include "link/simlink.h"
#include "ogm_err.h"

static volatile sig_atomic_t interrupted;

static void on_sigint(int sig)
{
	(void)sig;
	interrupted = 1;
}

/* ---- progress ---------------------------------------------------------- */

static double wall_s(void)
{
	struct timespec t;

	clock_gettime(CLOCK_MONOTONIC, &t);
	return (double)t.tv_sec + t.tv_nsec / 1e9;
}

static void hms(char *buf, size_t len, double s)
{
	snprintf(buf, len, "%u:%02u:%02u", (unsigned)(s / 3600),
	         (unsigned)fmod(s / 60, 60), (unsigned)fmod(s, 60));
}

/* What is left, from the rate since the first direction: rig time, and
 * wall time through the wall/rig ratio seen so far (1 on a real rig, far
 * less with the simulator's virtual time); < 0 before a direction is
 * done. */
static void remaining(struct cap *c, double *rig_s, double *wall_left_s)
{
	uint64_t now = clock_now_us(c->s->clk);
	double wall = wall_s();
	unsigned n = c->finished;

	if (!c->rate_started) {
		c->rate_started = 1;
		c->rate_rig0_us = now;
		c->rate_wall0_s = wall;
		c->rate_n0 = n;
	}
	*rig_s = *wall_left_s = -1;
	if (n <= c->rate_n0 || now <= c->rate_rig0_us)
		return;
	double rig_done = (now - c->rate_rig0_us) / 1e6;
	*rig_s = rig_done / (n - c->rate_n0) * (c->total - n);
	*wall_left_s = *rig_s * ((wall - c->rate_wall0_s) / rig_done);
}

static void progress(struct cap *c, const char *what)
{
	unsigned n = c->finished, total = c->total;
	double rig, wall, now = wall_s();
	char eta[160] = "ETA --", r[32], w[32], end[32];

	remaining(c, &rig, &wall);
	if (rig >= 0) {
		time_t t = time(NULL) + (time_t)wall;
		struct tm tm;
		localtime_r(&t, &tm);
		strftime(end, sizeof end, "%a %H:%M", &tm);
		hms(r, sizeof r, rig);
		hms(w, sizeof w, wall);
		snprintf(eta, sizeof eta, "ETA %s, done %s (%s of rig time)", w,
		         end, r);
	}
	if (c->bar) {
		int width = 30,
		    k = total ? (int)((double)n * width / total) : width;
		char line[256];
		snprintf(line, sizeof line, "[%.*s%*s] %u/%u %-24s %s", k,
		         "##############################", width - k, "", n,
		         total, what, eta);
		log_status(line);
		return;
	}
	/* without a terminal: a line now and then, not one per direction */
	double every = c->o->progress_every_s > 0 ? c->o->progress_every_s : 60;
	if (c->last_line_s > 0 && now - c->last_line_s < every && n + 1 < total)
		return;
	c->last_line_s = now;
	log_info("%u/%u %s, %s", n, total, what, eta);
}

static void progress_end(struct cap *c)
{
	if (c->bar)
		log_status(NULL);
}

/* ---- rig state --------------------------------------------------------- */

/* Wait for the operator's Enter with the link alive: the dead-man timer
 * must not fire while the operator works. */
static int wait_enter(struct cap *c)
{
	char line[256];
	int err;

	for (;;) {
		err = ctrl_wait_fd(c->s->ctrl, STDIN_FILENO,
		                   clock_now_us(c->s->clk) + 1000000);
		if (err == 1)
			break;
		if (err < 0 && err != OGM_ERR_INTERRUPTED)
			return err;
		if (interrupted)
			return OGM_ERR_INTERRUPTED;
	}
	if (!fgets(line, sizeof line, stdin))
		return OGM_ERR_INTERRUPTED;
	return OGM_OK;
}

/* The simulated operator does the step. */
static int sim_step(struct cap *c, enum plate plate, int analyzer,
                    const char *name)
{
	char text[256] = "";
	int err;

	if (plate != c->plate) {
		err = simlink_set_sample(c->s->sim, name, text, sizeof text);
		if (err)
			return cap_fail(
			        c, err, "simulator refused sample '%s': %s",
			        name, text[0] ? text : ogm_strerror(err));
	}
	if (analyzer != c->analyzer) {
		err = simlink_set_analyzer(
		        c->s->sim, analyzer,
		        (int32_t)lround(c->p->analyzer_deg * 1000));
		if (err)
			return err;
	}
	return OGM_OK;
}

/* Bring the physical configuration the pass needs: sample or white plate,
 * analyzer in or out. A person does it on a real rig (we wait for Enter
 * unless --yes); with ogm-sim the endpoint does it. */
static int manual_step(struct cap *c, enum plate plate, int analyzer)
{
	const char *name = plate == PLATE_WHITE ? c->p->white : c->p->sample;
	char text[256] = "";
	int err;

	if (plate == c->plate && analyzer == c->analyzer)
		return OGM_OK;
	if (plate != c->plate)
		snprintf(text, sizeof text, "put the %s '%s' on the stage",
		         plate == PLATE_WHITE ? "white plate" : "sample", name);
	if (analyzer != c->analyzer)
		snprintf(text + strlen(text), sizeof text - strlen(text),
		         "%s%s the camera polarizer (analyzer)",
		         text[0] ? ", " : "", analyzer ? "insert" : "remove");
	progress_end(c); /* the bar stays above the step */
	log_info("manual step: %s", text);
	if (!c->o->yes) {
		if (!isatty(STDIN_FILENO))
			return cap_fail(
			        c, OGM_ERR_STATE,
			        "manual step needed (%s) but stdin is not "
			        "a terminal: run with --yes for "
			        "unattended runs",
			        text);
		if (c->o->prompt)
			c->o->prompt(text);
		err = wait_enter(c);
		if (err)
			return err;
	}
	if (c->s->sim) {
		err = sim_step(c, plate, analyzer, name);
		if (err)
			return err;
	}
	c->plate = plate;
	c->analyzer = analyzer;
	return OGM_OK;
}

/* Move to a direction after the host's checks (no wait). */
static int start_move(struct cap *c, const struct plan_dir *d)
{
	const struct rig *r = &c->s->rig;
	int32_t pos[OGM_NAXES] = {0};
	struct ogm_msg_result res = {0};
	int err;

	pos[OGM_AXIS_CAMERA] =
	        rig_deg_to_steps(r, OGM_AXIS_CAMERA, r->camera_theta_deg);
	pos[OGM_AXIS_STAGE] =
	        rig_deg_to_steps(r, OGM_AXIS_STAGE, c->p->stage_deg);
	pos[OGM_AXIS_LIGHT_EL] =
	        rig_deg_to_steps(r, OGM_AXIS_LIGHT_EL, d->theta_deg);
	pos[OGM_AXIS_LIGHT_AZ] =
	        rig_deg_to_steps(r, OGM_AXIS_LIGHT_AZ, d->phi_deg);
	err = ctrl_move(c->s->ctrl, 0x0f, pos, &res);
	if (err && err != OGM_ERR_DISCONNECTED && err != OGM_ERR_TIMEOUT)
		cap_fail(c, err,
		         "controller refused the move to theta %g phi %g: %s "
		         "(axis %d, detail %d)",
		         d->theta_deg, d->phi_deg, ogm_strerror(err),
		         res.axis == 0xff ? -1 : res.axis, (int)res.detail);
	return err;
}

/* ---- passes ------------------------------------------------------------ */

/* Move to d (unless the move is under way) and take its bracket, redoing
 * it after a recovered fault; at most ATTEMPTS_MAX tries. */
static int measure(struct cap *c, int pass, const struct plan_dir *d,
                   const char *what, int moving, struct bracket *b)
{
	int err = OGM_OK;

	for (int attempt = 0;; attempt++) {
		if (interrupted)
			return OGM_ERR_INTERRUPTED;
		if (!moving)
			err = start_move(c, d);
		moving = 0;
		if (!err && (err = ctrl_wait_move(c->s->ctrl, &b->pos)))
			cap_fail(c, err, "%s", ctrl_errmsg(c->s->ctrl));
		if (!err)
			err = bracket_take(c, b);
		if (!err)
			return OGM_OK;
		bracket_clear(b);
		if (attempt + 1 >= ATTEMPTS_MAX) {
			char cause[sizeof c->why];
			snprintf(cause, sizeof cause, "%s",
			         c->why[0] ? c->why : ogm_strerror(err));
			return cap_fail(c, err,
			                "giving up on %s after %d attempts: %s",
			                what, ATTEMPTS_MAX, cause);
		}
		err = expose_recover(c, err, pass);
		/* A recovery that itself hit the noise is another attempt; a
		 * fault that needs the operator stops. */
		while (err && attempt + 1 < ATTEMPTS_MAX &&
		       (err == OGM_ERR_TIMEOUT || err == OGM_ERR_DROPPED ||
		        err == OGM_ERR_BUSY || err == OGM_ERR_DISCONNECTED)) {
			attempt++;
			err = expose_recover(c, err, pass);
		}
		if (err)
			return err;
	}
}

/* The first index from k on in order that the journal has not done. */
static size_t next_todo(const struct cap *c, int pass, const size_t *order,
                        size_t k)
{
	const size_t n = c->p->ndirs;

	while (k < n && c->done[(size_t)pass * n + order[k]])
		k++;
	return k;
}

/* One pass over the ordered directions. */
static int run_pass(struct cap *c, int pass, const size_t *order)
{
	const struct plan *p = c->p;
	struct bracket b = {0};
	size_t k = next_todo(c, pass, order, 0);
	int moving = 0; /* a move to order[k] is under way */
	int err;

	while (k < p->ndirs) {
		const struct plan_dir *d = &p->dirs[order[k]];
		char what[64];
		c->dir_now = order[k];
		snprintf(what, sizeof what, "%s t%03.0f p%03.0f",
		         plan_pass_name(pass), d->theta_deg, d->phi_deg);
		progress(c, what);
		err = measure(c, pass, d, what, moving, &b);
		if (err)
			return err;
		/* Overlap: the rig travels while we merge and write. A
		 * refusal of this move or a link loss shows again in the
		 * next round, which then starts it itself. */
		size_t next = next_todo(c, pass, order, k + 1);
		moving = next < p->ndirs && !interrupted &&
		         start_move(c, &p->dirs[order[next]]) == OGM_OK;
		cap_warn_why(c);
		err = bracket_store(c, pass, d, &b);
		bracket_clear(&b);
		if (err)
			return err;
		c->done[(size_t)pass * p->ndirs + order[k]] = 1;
		c->finished++;
		c->st->directions_done++;
		k = next;
	}
	return journal_write_manifest(c);
}

/* The light passes in the order of fewest manual steps: sample, crossed,
 * parallel (the analyzer goes in once), then the white plate. */
static int run_passes(struct cap *c, const size_t *order)
{
	static const int order_of_passes[] = {
	        PLAN_PASS_SAMPLE,        PLAN_PASS_CROSSED,
	        PLAN_PASS_PARALLEL,      PLAN_PASS_WHITE_PARALLEL,
	        PLAN_PASS_WHITE_CROSSED, PLAN_PASS_WHITE};
	const struct plan *p = c->p;
	unsigned passes = plan_passes_effective(p->passes);
	int err = OGM_OK;

	for (size_t i = 0;
	     !err && i < sizeof order_of_passes / sizeof order_of_passes[0];
	     i++) {
		int pass = order_of_passes[i];
		size_t left = 0;
		if (!(passes & (1u << pass)))
			continue;
		for (size_t k = 0; k < p->ndirs; k++)
			left += !c->done[(size_t)pass * p->ndirs + k];
		if (!left)
			continue;
		c->pass_now = pass;
		err = manual_step(c,
		                  pass >= PLAN_PASS_WHITE_PARALLEL
		                          ? PLATE_WHITE
		                          : PLATE_SAMPLE,
		                  pass == PLAN_PASS_CROSSED ||
		                          pass == PLAN_PASS_PARALLEL ||
		                          pass == PLAN_PASS_WHITE_CROSSED ||
		                          pass == PLAN_PASS_WHITE_PARALLEL);
		if (!err)
			err = expose_prepare(c, pass);
		if (!err) {
			log_info("pass %s: %zu directions",
			         plan_pass_name(pass), left);
			err = run_pass(c, pass, order);
		}
	}
	return err;
}

/* ---- the run ------------------------------------------------------------- */

/* The camera's keepalive: the link serviced and the dead-man fed while a
 * frame is awaited (a 15 s exposure outlasts the dead-man). */
static int keep_rig_alive(void *ctx, char *msg, size_t len)
{
	struct ctrl *ctrl = ctx;
	int err = ctrl_service(ctrl);

	if (err)
		snprintf(msg, len, "controller: %s", ctrl_errmsg(ctrl));
	return err;
}

static int open_camera(struct cap *c)
{
	struct camera_open_opts co = {0};
	char why[sizeof c->why];
	int err;

	co.clock = c->s->clk;
	co.sim = c->s->sim;
	co.allow_no_exposure_control = c->p->allow_no_exposure_control;
	co.keepalive = keep_rig_alive;
	co.keepalive_ctx = c->s->ctrl;
	if (!strcmp(c->p->camera, "sim") && !c->s->sim)
		return cap_fail(c, OGM_ERR_NODEV,
		                "the plan's camera is 'sim' but no simulator "
		                "endpoint is given (--sim PATH or $OGM_SIM)");
	err = camera_open(c->p->camera, &co, &c->cam, why, sizeof why);
	if (err)
		return cap_fail(c, err, "cannot open camera %s: %s",
		                c->p->camera, why);
	for (unsigned i = 0; i < c->p->ncontrols; i++) {
		const struct plan_control *pc = &c->p->controls[i];
		err = camera_set_control(c->cam, pc->name, pc->value);
		if (err)
			return cap_fail(c, err,
			                "camera %s: control %s = %s: %s",
			                c->p->camera, pc->name, pc->value,
			                camera_errmsg(c->cam));
	}
	err = camera_set_roi(c->cam, UINT32_MAX, UINT32_MAX, c->p->roi_w,
	                     c->p->roi_h);
	if (err)
		return cap_fail(c, err, "camera %s: ROI %ux%u: %s",
		                c->p->camera, c->p->roi_w, c->p->roi_h,
		                camera_errmsg(c->cam));
	err = camera_get_info(c->cam, &c->ci);
	if (err)
		return err;
	/* where the centred ROI sits (camera_set_roi's rule), for the
	 * images' data window */
	c->tags.win[0] = (int)(c->ci.max_width - c->p->roi_w) / 2;
	c->tags.win[1] = (int)(c->ci.max_height - c->p->roi_h) / 2;
	c->tags.win[2] = (int)c->ci.max_width;
	c->tags.win[3] = (int)c->ci.max_height;
	c->tags.owner = c->p->owner;
	c->tags.comments = c->p->comments;
	if (c->p->gain != 1) {
		err = camera_set_gain(c->cam, c->p->gain);
		if (err)
			return cap_fail(c, err, "camera %s: gain %g: %s",
			                c->p->camera, c->p->gain,
			                camera_errmsg(c->cam));
	}
	err = camera_get_info(c->cam, &c->ci);
	if (err)
		return err;
	if ((err = devcheck_trigger(c->p, &c->ci, why, sizeof why)))
		return cap_fail(c, err, "%s", why);
	hdr_params_default(&c->hp, &c->ci.sensor);
	return OGM_OK;
}

/* Stop safely: axes stopped, shutter closed (the controller accepts the
 * close even mid-exposure and aborts the trigger). Errors are not
 * reported: this runs when something already went wrong, and the stop
 * message says whether the shutter was confirmed closed (1). */
static int safe_stop(struct cap *c)
{
	int closed;

	if (!c->s->ctrl)
		return 0;
	ctrl_stop(c->s->ctrl, 0x1f);
	closed = ctrl_shutter(c->s->ctrl, 0) == OGM_OK;
	/* The sense input drops as the blade starts to move: give it the
	 * rest of its travel before we let go of the rig. */
	ctrl_idle(c->s->ctrl, clock_now_us(c->s->clk) +
	                              c->s->rig.shutter_timeout_ms * 1000ull);
	return closed;
}

/* Order, check and count the directions; c->total is what is left. */
static int plan_directions(struct cap *c, size_t *order)
{
	const struct plan *p = c->p;
	unsigned passes = plan_passes_effective(p->passes);
	int err = plan_order(p, &c->s->rig, order, &c->st->travel_s,
	                     &c->st->travel_naive_s);

	if (err)
		return err;
	log_info("direction order: %.0f s of travel per pass (the plan's "
	         "own order: %.0f s)",
	         c->st->travel_s, c->st->travel_naive_s);
	err = plan_check_paths(p, &c->s->rig, order);
	if (err)
		return err;
	c->total = 0;
	for (int i = 1; i < PLAN_PASS_COUNT; i++)
		if (passes & (1u << i))
			for (size_t k = 0; k < p->ndirs; k++) {
				if (c->done[(size_t)i * p->ndirs + k])
					c->st->directions_skipped++;
				else
					c->total++;
			}
	return OGM_OK;
}

static int run(struct cap *c)
{
	size_t *order = malloc(c->p->ndirs * sizeof *order);
	int err;

	if (!order)
		return OGM_ERR_NOMEM;
	err = plan_directions(c, order);
	if (err) {
		free(order);
		return err;
	}
	c->t0_us = clock_now_us(c->s->clk);
	err = ctrl_prepare(c->s->ctrl, NULL);
	if (err)
		cap_fail(c, err, "%s", ctrl_errmsg(c->s->ctrl));
	if (!err)
		err = rigmove_home_all(c->s, c->why, sizeof c->why);
	if (!err)
		err = dark_all(c);
	if (!err)
		err = run_passes(c, order);
	progress_end(c);
	if (!err && interrupted)
		err = OGM_ERR_INTERRUPTED;
	if (!err && c->s->ctrl) {
		/* Done with light: close it before the long computation. */
		err = ctrl_shutter(c->s->ctrl, 0);
		if (!err)
			err = ctrl_idle(c->s->ctrl,
			                clock_now_us(c->s->clk) +
			                        c->s->rig.shutter_timeout_ms *
			                                1000ull);
	}
	/* Also after a resume of a complete dataset: it checks what was
	 * normalized and makes again what was damaged or made from an HDR
	 * image that was measured again. */
	if (!err)
		err = reflectance_all(c);
	free(order);
	return err;
}

/* Dataset, journal, camera and manifest sections; then the faults the
 * tests inject, once everything is up. */
static int start(struct cap *c)
{
	const struct capture_opts *o = c->o;
	int err = journal_open(c);

	if (!err)
		err = open_camera(c);
	if (!err)
		err = calib_open(c);
	if (!err)
		err = journal_manifest_sections(c);
	if (err)
		return err;
	for (unsigned i = 0; i < o->nfaults; i++) {
		char text[256];
		if (!c->s->sim)
			return cap_fail(c, OGM_ERR_NOT_SUPPORTED,
			                "fault '%s' refused: no simulator",
			                o->faults[i]);
		err = simlink_fault(c->s->sim, o->faults[i], text, sizeof text);
		if (err)
			return cap_fail(c, err, "fault '%s' refused: %s",
			                o->faults[i], text);
	}
	return OGM_OK;
}

/* The caller's message for a run that stopped with err. */
static void stop_message(const struct cap *c, int err, int closed, char *msg,
                         size_t len)
{
	const char *shutter = closed ? "shutter closed"
	                             : "shutter NOT confirmed closed (check "
	                               "the rig)";

	/* A new dataset with nothing recorded is removed (claim.h): there
	 * is nothing to resume. */
	if (claim_discards(c->claim) && err == OGM_ERR_INTERRUPTED)
		ogm_errmsg_set(
		        msg, len, err,
		        "stopped: axes stopped, %s; nothing was recorded, "
		        "so nothing is kept in %s",
		        shutter, c->dir);
	else if (claim_discards(c->claim))
		ogm_errmsg_set(msg, len, err,
		               "capture stopped: %s; %s. Nothing was recorded, "
		               "so nothing is kept in %s: start again with "
		               "ogm capture -o %s",
		               c->why[0] ? c->why : ogm_strerror(err), shutter,
		               c->dir, c->dir);
	else if (err == OGM_ERR_INTERRUPTED)
		ogm_errmsg_set(msg, len, err,
		               "stopped: axes stopped, %s, journal flushed; "
		               "continue with: ogm capture --resume %s",
		               shutter, c->dir);
	else
		ogm_errmsg_set(msg, len, err,
		               "capture stopped: %s; %s. What is done is kept: "
		               "ogm capture --resume %s",
		               c->why[0] ? c->why : ogm_strerror(err), shutter,
		               c->dir);
}

/* ---- what a capture stores, and where -------------------------------- */

/* A string the capture stores: UTF-8 (manifest.json, via jansson, holds
 * nothing else), and for one that goes into plan.yaml's quoted strings
 * no quote, backslash or control character (plan_save does not escape). */
static int check_text(const char *what, const char *s, int yaml, char *msg,
                      size_t len)
{
	char shown[512];
	size_t bad = 0;

	if (!ogm_text_utf8(s, strlen(s), &bad))
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_INVAL,
		        "%s '%s' is not valid UTF-8 (byte %zu): a capture "
		        "stores it as text, which must be UTF-8; rename it",
		        what, ogm_text_terminal(shown, sizeof shown, s),
		        bad + 1);
	for (const unsigned char *u = (const unsigned char *)s; yaml && *u; u++)
		if (*u == '"' || *u == '\\' || *u < 0x20 || *u == 0x7f)
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_INVAL,
			        "%s '%s' holds a character plan.yaml cannot "
			        "store (a quote, a backslash or a control "
			        "character): rename it",
			        what,
			        ogm_text_terminal(shown, sizeof shown, s));
	return OGM_OK;
}

/* The text checks of capture_check; the files the capture reads into in
 * (*n of them; a resume's plan is the dataset's own). */
static int check_strings(const struct plan *p, const struct rig *r,
                         const char *dir, int resume, const char **in,
                         size_t *n, char *msg, size_t len)
{
	int err;

	if (strlen(dir) > PATH_MAX - CAP_REL_MAX)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "output path too long (%zu bytes; at "
		                      "most %d)",
		                      strlen(dir), PATH_MAX - CAP_REL_MAX);
	if ((err = check_text("output path", dir, 0, msg, len)) ||
	    (err = check_text("sample name", p->sample, 1, msg, len)) ||
	    (err = check_text("white plate name", p->white, 1, msg, len)) ||
	    (err = check_text("camera URI", p->camera, 1, msg, len)) ||
	    (err = check_text("the plan's output", p->output, 1, msg, len)) ||
	    (err = check_text("plan file", p->source, 0, msg, len)) ||
	    (err = check_text("camera profile", p->profile, 1, msg, len)) ||
	    (err = check_text("rig file", r->source, 0, msg, len)))
		return err;
	*n = 0;
	if (!resume)
		in[(*n)++] = p->source;
	if (!resume && p->profile[0])
		in[(*n)++] = p->profile;
	in[(*n)++] = r->source;
	return OGM_OK;
}

int capture_check(const struct plan *plan, const struct rig *r, const char *dir,
                  int resume, char *msg, size_t len)
{
	const char *in[3];
	size_t n = 0;
	int err = check_strings(plan, r, dir, resume, in, &n, msg, len);

	return err ? err : claim_check(dir, resume, in, n, msg, len);
}

int capture_claim(const struct plan *plan, const struct rig *r, const char *dir,
                  int resume, struct claim **out, char *msg, size_t len)
{
	const char *in[3];
	size_t n = 0;
	int err = check_strings(plan, r, dir, resume, in, &n, msg, len);

	*out = NULL;
	return err ? err : claim_take(dir, resume, in, n, out, msg, len);
}

/* ---- capture_run --------------------------------------------------------- */

/* The run from its start to its end or failure; *closed: the shutter was
 * confirmed closed after a failure. */
static int whole_run(struct cap *c, int *closed)
{
	int err = start(c);

	if (!err)
		err = run(c);
	if (err)
		*closed = safe_stop(c);
	return err;
}

int capture_run(struct session *s, struct plan *plan,
                const struct capture_opts *o, struct capture_stats *st,
                char *msg, size_t len)
{
	struct cap c = {.s = s,
	                .p = plan,
	                .o = o,
	                .st = st,
	                .stop = &interrupted,
	                .analyzer = -1};
	struct sigaction sa = {.sa_handler = on_sigint}, old_int, old_term;
	struct claim *own = NULL;
	struct timespec w0, w1;
	size_t cells = (size_t)PLAN_PASS_COUNT * plan->ndirs;
	int err, closed = 0;

	memset(st, 0, sizeof *st);
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	clock_gettime(CLOCK_MONOTONIC, &w0);
	c.t0_us = clock_now_us(s->clk);
	if (!o->claim) {
		err = capture_claim(plan, &s->rig, o->dir, o->resume, &own, msg,
		                    len);
		if (err)
			return err;
	}
	c.claim = o->claim ? o->claim : own;
	snprintf(c.dir, sizeof c.dir, "%s", o->dir);
	c.npix = (size_t)plan->roi_w * plan->roi_h;
	c.done = calloc(cells, 1);
	c.refl = calloc(cells, sizeof *c.refl);
	c.bar = o->progress < 0 ? isatty(STDERR_FILENO) : o->progress;
	if (!c.done || !c.refl) {
		free(c.done);
		free(c.refl);
		claim_release(own);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "capture: out of memory");
	}
	interrupted = 0;
	/* No SA_RESTART: a blocking wait returns EINTR at once. */
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, &old_int);
	sigaction(SIGTERM, &sa, &old_term);
	err = whole_run(&c, &closed);
	st->rig_us = clock_now_us(s->clk) - c.t0_us;
	clock_gettime(CLOCK_MONOTONIC, &w1);
	st->wall_s = (double)(w1.tv_sec - w0.tv_sec) +
	             (w1.tv_nsec - w0.tv_nsec) / 1e9;
	if (!err && journal_record(&c, "complete"))
		cap_warn_why(&c); /* done all the same: resume finds nothing */
	if (c.recorded)
		claim_keep(c.claim);
	if (err)
		stop_message(&c, err, closed, msg, len);
	journal_close(&c);
	camera_free(c.cam);
	fpnmap_clear(&c.maps);
	for (unsigned j = 0; j < PLAN_MAX_EXPOSURES; j++)
		free(c.dark[j]);
	free(c.done);
	free(c.refl);
	claim_release(own);
	sigaction(SIGINT, &old_int, NULL);
	sigaction(SIGTERM, &old_term, NULL);
	return err;
}
