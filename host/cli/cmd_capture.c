/* cmd_capture.c - `ogm capture`: options, --check, and the run's report
 *
 * The command line of acquire/capture.h: it loads and checks the plan,
 * opens the session, runs capture_run() and prints its statistics or its
 * message. The only part of the capture that prints to the terminal
 * (besides the log and the progress bar of util/log.h).
 */
#include <getopt.h>
#include <jansson.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "acquire/capture.h"
#include "acquire/claim.h"
#include "acquire/devcheck.h"
#include "cli/cmd_args.h"  // cmd_args_size
#include "common/errmsg.h" // ogm_errmsg_status
#include "common/text.h"   // ogm_text_utf8, ogm_text_terminal
#include "link/ctrl.h"     // ctrl_describe, ctrl_get_info
#include "link/session.h"
#include "ogm_err.h"
#include "rig/plan.h"

static const char usage[] =
        "Usage: ogm capture [OPTIONS] [PLAN]\n"
        "       ogm capture --resume DIR [OPTIONS]\n"
        "Run a measurement plan (YAML, see docs/capture.md; without "
        "PLAN the paper's default plan)\ninto a dataset directory.\n"
        "  -o, --output DIR   dataset directory (default: the plan's "
        "output, else SAMPLE-DATE)\n"
        "  --check            validate plan, rig and output, open the "
        "controller and\n"
        "                     the camera and check the plan against "
        "them; move nothing\n"
        "  --offline          with --check: the files only, no "
        "devices\n"
        "  --json             with --check: the result as JSON on stdout "
        "(every check\n"
        "                     with ok and its error, the bracket mapped to "
        "the camera's\n"
        "                     exposures, the devices' identities)\n"
        "  --resume DIR       continue an interrupted capture\n"
        "  -y, --yes          unattended: do not wait for Enter at "
        "manual steps\n"
        "  --roi N | WxH      override the plan's region of interest "
        "(centred)\n"
        "  --sample NAME      override the plan's sample\n"
        "  --no-progress      log lines instead of a progress bar (also "
        "when stdout\n"
        "                     is not a terminal)\n"
        "  --progress-every S  log lines at most every S seconds (default "
        "60)\n"
        "  --sim-fault LINE   inject a fault (ogm-sim script line; "
        "repeatable)\n";

/* What the command line asks for. */
struct args {
	struct session_opts so;
	struct capture_opts co;
	const char *out;    /* -o or --resume DIR; NULL: the default */
	const char *plan;   /* the PLAN file; NULL: the default plan */
	const char *sample; /* --sample */
	int offline;        /* --check --offline: no devices */
	int json;           /* --check --json */
	unsigned roi_w, roi_h;
	char dirbuf[1100]; /* the default output's name */
};

/* The options into a; -1 to go on, else the exit status. */
static int parse(int argc, char **argv, struct args *a)
{
	enum {
		O_CHECK = 256,
		O_RESUME,
		O_ROI,
		O_SAMPLE,
		O_NOPROG,
		O_EVERY,
		O_FAULT,
		O_OFFLINE,
		O_JSON
	};
	static struct option opts[] = {
	        SESSION_LONGOPTS,
	        {"output", required_argument, 0, 'o'},
	        {"check", no_argument, 0, O_CHECK},
	        {"offline", no_argument, 0, O_OFFLINE},
	        {"json", no_argument, 0, O_JSON},
	        {"resume", required_argument, 0, O_RESUME},
	        {"yes", no_argument, 0, 'y'},
	        {"roi", required_argument, 0, O_ROI},
	        {"sample", required_argument, 0, O_SAMPLE},
	        {"no-progress", no_argument, 0, O_NOPROG},
	        {"progress-every", required_argument, 0, O_EVERY},
	        {"sim-fault", required_argument, 0, O_FAULT},
	        {"help", no_argument, 0, 'h'},
	        {0, 0, 0, 0}};
	struct capture_opts *co = &a->co;
	int c;

	optind = 0;
	while ((c = getopt_long(argc, argv, "o:yh", opts, NULL)) != -1) {
		if (session_getopt(&a->so, c, optarg))
			continue;
		switch (c) {
		case 'o':
			a->out = optarg;
			break;
		case O_CHECK:
			co->check_only = 1;
			break;
		case O_OFFLINE:
			a->offline = 1;
			break;
		case O_JSON:
			a->json = 1;
			break;
		case O_RESUME:
			co->resume = 1;
			a->out = optarg;
			break;
		case 'y':
			co->yes = 1;
			break;
		case O_ROI:
			if (cmd_args_size(optarg, 1, 8192, &a->roi_w,
			                  &a->roi_h)) {
				fprintf(stderr, "ogm capture: --roi N or WxH, "
				                "e.g. 64 or 64x48\n");
				return 2;
			}
			break;
		case O_SAMPLE:
			a->sample = optarg;
			break;
		case O_NOPROG:
			co->progress = 0;
			break;
		case O_EVERY:
			if (cmd_args_number("capture", "--progress-every",
			                    optarg, 1e-6, 86400,
			                    &co->progress_every_s))
				return 2;
			break;
		case O_FAULT:
			if (co->nfaults == 8) {
				fprintf(stderr, "ogm capture: at most 8 "
				                "--sim-fault\n");
				return 2;
			}
			co->faults[co->nfaults++] = optarg;
			break;
		case 'h':
			printf("%s" SESSION_HELP, usage);
			return 0;
		default:
			fprintf(stderr, "%s", usage);
			return 2;
		}
	}
	if ((a->offline || a->json) && !co->check_only) {
		cmd_args_error("ogm capture: --%s goes with --check",
		               a->offline ? "offline" : "json");
		return 2;
	}
	if (optind < argc - 1 || (co->resume && optind < argc)) {
		fprintf(stderr, "%s", usage);
		return 2;
	}
	a->plan = optind < argc ? argv[optind] : NULL;
	return -1;
}

/* The plan (from --resume's dataset, the file, or the default, with the
 * overrides), checked against the rig; a->out decided. The loaders print
 * their own errors. */
static int load(struct args *a, struct plan *plan, struct session *s)
{
	char path[PATH_MAX + 16], msg[256];
	int err;

	if (a->co.resume) {
		snprintf(path, sizeof path, "%s/plan.yaml", a->out);
		err = plan_load(plan, path);
	} else if (a->plan) {
		err = plan_load(plan, a->plan);
	} else {
		err = plan_defaults(plan);
	}
	if (!err && !a->co.resume) {
		if (a->roi_w) {
			plan->roi_w = a->roi_w;
			plan->roi_h = a->roi_h;
		}
		if (a->sample && strlen(a->sample) >= sizeof plan->sample) {
			/* cut, it would be another name (or not UTF-8) */
			err = ogm_errmsg_set(msg, sizeof msg, OGM_ERR_RANGE,
			                     "--sample: the name is longer "
			                     "than %zu bytes",
			                     sizeof plan->sample - 1);
			ogm_errmsg_status("capture", err, msg);
			return err;
		}
		if (a->sample)
			snprintf(plan->sample, sizeof plan->sample, "%s",
			         a->sample);
	}
	memset(s, 0, sizeof *s);
	if (!err)
		err = rig_load_default(&s->rig, a->so.rig_path);
	if (!err)
		err = plan_check(plan, &s->rig, 0, 0);
	if (err)
		return err;
	if (!a->out && plan->output[0]) {
		a->out = plan->output;
	} else if (!a->out) {
		time_t now = time(NULL);
		struct tm tm;
		char date[32];
		localtime_r(&now, &tm);
		strftime(date, sizeof date, "%Y%m%d-%H%M%S", &tm);
		snprintf(a->dirbuf, sizeof a->dirbuf, "%s-%s", plan->sample,
		         date);
		a->out = a->dirbuf;
	}
	return OGM_OK;
}

/* --check without --offline: the controller and the camera, opened. */
static int check_devices(struct args *a, const struct plan *plan,
                         struct session *s)
{
	char msg[1024];
	int err;

	fflush(stdout); /* the file checks' lines before any error */
	err = session_open(s, &a->so, 1, msg, sizeof msg);
	if (!err)
		err = devcheck_run(s, plan, NULL, msg, sizeof msg);
	session_close(s); /* also what a failed open left */
	if (err)
		return ogm_errmsg_status("capture --check", err, msg);
	ogm_text_fprintf(stdout, "controller ok\n%s\n", msg);
	return 0;
}

/* --check: the directions' order and paths too; moves nothing. */
static int check_only(const struct plan *plan, const struct session *s,
                      const char *out)
{
	size_t *order = malloc(plan->ndirs * sizeof *order);
	double cost = 0, naive = 0;
	unsigned np = 0, passes = plan_passes_effective(plan->passes);
	int err;

	if (order)
		plan_order(plan, &s->rig, order, &cost, &naive);
	err = order ? plan_check_paths(plan, &s->rig, order) : OGM_ERR_NOMEM;
	free(order);
	if (err)
		return 1;
	for (int i = 1; i < PLAN_PASS_COUNT; i++)
		np += !!(passes & (1u << i));
	printf("plan ok: %zu directions x %u exposures (%.2f s per "
	       "bracket), %u light passes + dark\n"
	       "exposure time %.2f h per pass; travel %.0f s per pass "
	       "ordered (plan order: %.0f s)\n"
	       "output %s\n",
	       plan->ndirs, plan->nexposures, plan_bracket_s(plan), np,
	       plan_bracket_s(plan) * (double)plan->ndirs / 3600, cost, naive,
	       out);
	return 0;
}

/* ---- --check --json ---------------------------------------------------- */

/* A string for the JSON: jansson takes only UTF-8, so anything else
 * (a device's name, a path) goes in escaped as for a terminal. */
static json_t *jtext(const char *s)
{
	char buf[PATH_MAX * 4];
	size_t bad;

	if (ogm_text_utf8(s, strlen(s), &bad))
		return json_string(s);
	return json_string(ogm_text_terminal(buf, sizeof buf, s));
}

/* One check's result; returns err. */
static int add_check(json_t *checks, const char *name, int err,
                     const char *text)
{
	json_t *c = json_pack("{s:s, s:b}", "name", name, "ok", !err);

	if (err) {
		json_object_set_new(c, "error", json_string(ogm_errname(err)));
		json_object_set_new(c, "message", jtext(text));
	} else if (text && *text) {
		json_object_set_new(c, "detail", jtext(text));
	}
	json_array_append_new(checks, c);
	return err;
}

/* The plan's numbers (what the text check prints), with the order's
 * travel and the check of every move. */
static int plan_json(const struct plan *plan, const struct session *s,
                     const char *out, json_t *doc, json_t *checks)
{
	size_t *order = malloc(plan->ndirs * sizeof *order);
	double cost = 0, naive = 0;
	unsigned passes = plan_passes_effective(plan->passes);
	json_t *p = json_object(), *ex = json_array(), *pa = json_array();
	int err;

	if (order)
		plan_order(plan, &s->rig, order, &cost, &naive);
	err = order ? plan_check_paths(plan, &s->rig, order) : OGM_ERR_NOMEM;
	free(order);
	add_check(checks, "paths", err,
	          err ? "a move between directions would collide (the "
	                "directions are on stderr)"
	              : "every move between the ordered directions clears "
	                "the camera");
	for (unsigned i = 0; i < plan->nexposures; i++)
		json_array_append_new(ex,
		                      json_real(plan->exposure_us[i] / 1e6));
	for (int i = 0; i < PLAN_PASS_COUNT; i++)
		if (passes & (1u << i))
			json_array_append_new(pa,
			                      json_string(plan_pass_name(i)));
	json_object_set_new(p, "directions",
	                    json_integer((json_int_t)plan->ndirs));
	json_object_set_new(p, "exposures_s", ex);
	json_object_set_new(p, "bracket_s", json_real(plan_bracket_s(plan)));
	json_object_set_new(p, "passes", pa);
	json_object_set_new(p, "travel_s", json_real(cost));
	json_object_set_new(p, "travel_plan_order_s", json_real(naive));
	json_object_set_new(p, "keep_brackets",
	                    json_boolean(plan->keep_brackets));
	json_object_set_new(p, "output", jtext(out));
	json_object_set_new(doc, "plan", p);
	return err;
}

/* The camera the check opened and the bracket mapped to its exposures. */
static void camera_json(const struct plan *plan,
                        const struct devcheck_result *r, json_t *devices,
                        json_t *doc)
{
	const struct camera_info *ci = &r->ci;
	json_t *b;

	if (!r->opened)
		return;
	b = json_array();
	json_object_set_new(
	        devices, "camera",
	        json_pack("{s:o, s:o, s:o, s:o, s:i, s:i, s:i, s:i, s:b, s:b, "
	                  "s:o, s:s}",
	                  "uri", jtext(ci->uri), "name", jtext(ci->name),
	                  "driver", jtext(ci->driver), "serial",
	                  jtext(ci->serial), "max_width", (int)ci->max_width,
	                  "max_height", (int)ci->max_height, "min_exposure_us",
	                  (int)ci->min_exposure_us, "max_exposure_us",
	                  (int)ci->max_exposure_us, "exposure_control",
	                  ci->has_exposure_control, "hw_trigger",
	                  ci->has_hw_trigger, "formats", jtext(ci->formats),
	                  "trigger", r->trigger));
	for (unsigned i = 0; i < plan->nexposures; i++) {
		uint32_t us = plan->exposure_us[i],
		         got = i < r->nexp ? r->actual_us[i] : 0;
		int within =
		        (!ci->min_exposure_us || us >= ci->min_exposure_us) &&
		        (!ci->max_exposure_us || us <= ci->max_exposure_us);
		json_t *e = json_pack("{s:i, s:b}", "plan_us", (int)us,
		                      "within_range", within);
		json_object_set_new(e, "camera_us",
		                    got ? json_integer(got) : json_null());
		json_array_append_new(b, e);
	}
	json_object_set_new(doc, "bracket", b);
}

/* --check --json: every check into one document on stdout; the exit
 * status is the text check's. load_err: what load() returned. */
static int check_json(struct args *a, const struct plan *plan,
                      struct session *s, int load_err)
{
	json_t *doc = json_object(), *checks = json_array(),
	       *devices = json_object();
	struct devcheck_result r = {0};
	char msg[PATH_MAX + 2048];
	int bad = 0, err;

	json_object_set_new(doc, "checks", checks);
	json_object_set_new(doc, "devices", devices);
	snprintf(msg, sizeof msg,
	         load_err ? "the plan or the rig file does not load or does "
	                    "not fit the rig (the reasons are on stderr)"
	                  : "every direction within the rig's limits and "
	                    "clear of the camera");
	bad |= add_check(checks, "plan", load_err, msg) != 0;
	if (load_err)
		goto out;
	err = capture_check(plan, &s->rig, a->out, a->co.resume, msg,
	                    sizeof msg);
	bad |= add_check(checks, "output", err, err ? msg : a->out) != 0;
	bad |= plan_json(plan, s, a->out, doc, checks) != 0;
	if (a->offline)
		goto out;
	err = session_open(s, &a->so, 1, msg, sizeof msg);
	if (!err) {
		json_object_set_new(
		        devices, "controller",
		        json_pack("{s:o, s:o}", "link",
		                  jtext(ctrl_describe(s->ctrl)), "firmware",
		                  jtext(ctrl_get_info(s->ctrl)->fw_version)));
		snprintf(msg, sizeof msg, "%s", ctrl_describe(s->ctrl));
	}
	bad |= add_check(checks, "controller", err, msg) != 0;
	if (!err) {
		err = devcheck_run(s, plan, &r, msg, sizeof msg);
		bad |= add_check(checks, "camera", err, msg) != 0;
		camera_json(plan, &r, devices, doc);
	}
	session_close(s);
out:
	json_object_set_new(doc, "offline", json_boolean(a->offline));
	json_object_set_new(doc, "ok", json_boolean(!bad));
	json_dumpf(doc, stdout,
	           JSON_INDENT(2) | JSON_ENSURE_ASCII |
	                   JSON_REAL_PRECISION(12));
	putchar('\n');
	json_decref(doc);
	return bad ? 1 : 0;
}

static void print_stats(const struct capture_stats *st)
{
	printf("directions measured: %u (already done before: %u)\n"
	       "frames: %u, retaken: %u, link reconnects: %u, re-homings: "
	       "%u\n"
	       "travel per pass: %.0f s ordered vs %.0f s in the plan's "
	       "order\n"
	       "exposure: %.1f s",
	       st->directions_done, st->directions_skipped, st->frames,
	       st->retakes, st->reconnects, st->rehomes, st->travel_s,
	       st->travel_naive_s, st->exposure_s);
	if (st->exposure_fixed_s > st->exposure_s + 1e-9)
		printf(" (fixed bracket: %.1f s, adaptive saved %.1f %%)",
		       st->exposure_fixed_s,
		       100 * (1 - st->exposure_s / st->exposure_fixed_s));
	printf("\nrig time %.1f s, wall time %.1f s\n", st->rig_us / 1e6,
	       st->wall_s);
}

/* A manual step: the operator does it, then presses Enter. */
static void prompt(const char *text)
{
	fputs("ogm: ", stderr);
	ogm_text_put_terminal(stderr, text); /* may name the plan's sample */
	fputs(", then press Enter (Ctrl-C stops) ", stderr);
}

int cmd_capture(int argc, char **argv)
{
	struct args a = {.co = {.progress = -1, .prompt = prompt}};
	struct capture_stats st;
	struct claim *claim = NULL;
	struct session s;
	struct plan plan;
	char msg[PATH_MAX + 2048];
	int rc = parse(argc, argv, &a), err;

	if (rc >= 0)
		return rc;
	err = load(&a, &plan, &s);
	if (a.co.check_only && a.json) {
		rc = check_json(&a, &plan, &s, err);
		plan_clear(&plan);
		return rc;
	}
	if (err) {
		plan_clear(&plan);
		return 1;
	}
	/* The output before anything else: refused, it is left as it was
	 * and the rig is not touched. */
	if (a.co.check_only)
		err = capture_check(&plan, &s.rig, a.out, a.co.resume, msg,
		                    sizeof msg);
	else
		err = capture_claim(&plan, &s.rig, a.out, a.co.resume, &claim,
		                    msg, sizeof msg);
	if (err || a.co.check_only) {
		rc = err ? ogm_errmsg_status("capture", err, msg)
		         : check_only(&plan, &s, a.out);
		if (!rc && a.co.check_only && !a.offline)
			rc = check_devices(&a, &plan, &s);
		plan_clear(&plan);
		return rc;
	}
	a.co.dir = a.out;
	a.co.claim = claim;
	err = session_open(&s, &a.so, 1, msg, sizeof msg);
	if (!err)
		err = capture_run(&s, &plan, &a.co, &st, msg, sizeof msg);
	ogm_errmsg_status("capture", err, msg);
	session_close(&s);
	claim_release(claim); /* a start that failed leaves nothing */
	plan_clear(&plan);
	if (!err) {
		print_stats(&st);
		ogm_text_fprintf(stdout, "dataset: %s\n", a.out);
	}
	return err == OGM_ERR_INTERRUPTED ? 130 : err ? 1 : 0;
}
