/* cmd_capture.c - `ogm capture`: options, --check, and the run's report
 *
 * The command line of acquire/capture.h: it loads and checks the plan,
 * opens the session, runs capture_run() and prints its statistics or its
 * message. The only part of the capture that prints to the terminal
 * (besides the log and the progress bar of util/log.h).
 */
#include <getopt.h>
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
		O_OFFLINE
	};
	static struct option opts[] = {
	        SESSION_LONGOPTS,
	        {"output", required_argument, 0, 'o'},
	        {"check", no_argument, 0, O_CHECK},
	        {"offline", no_argument, 0, O_OFFLINE},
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
		case O_EVERY: {
			char *end;
			co->progress_every_s = strtod(optarg, &end);
			if (*end || !(co->progress_every_s > 0)) {
				fprintf(stderr, "ogm capture: --progress-every "
				                "wants seconds > 0\n");
				return 2;
			}
			break;
		}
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
	if (a->offline && !co->check_only) {
		fprintf(stderr, "ogm capture: --offline goes with --check\n");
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
		err = devcheck_run(s, plan, msg, sizeof msg);
	session_close(s); /* also what a failed open left */
	if (err)
		return ogm_errmsg_status("capture --check", err, msg);
	printf("controller ok\n%s\n", msg);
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
	fprintf(stderr, "ogm: %s, then press Enter (Ctrl-C stops) ", text);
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
		printf("dataset: %s\n", a.out);
	}
	return err == OGM_ERR_INTERRUPTED ? 130 : err ? 1 : 0;
}
