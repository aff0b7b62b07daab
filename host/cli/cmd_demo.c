/* cmd_demo.c - `ogm demo`: capture on ogm-sim, separate, analyze,
 * evaluate, report
 *
 * The capture runs on a simulated rig (demo.h); the processing stages are
 * the engines with the options a user would give the commands
 * (`ogm separate --force`, `ogm analyze`, `ogm evaluate --dataset`,
 * `ogm report --force`), and a failing stage is reported as that command
 * reports it.
 */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>

#include "acquire/capture.h" // struct capture_stats
#include "cli/cmd_args.h"    // cmd_args_size
#include "cli/commands.h"
#include "common/text.h"   // ogm_text_fprintf
#include "cli/demo.h"      // demo_capture, demo_find_sim, demo_truth
#include "common/errmsg.h" // ogm_errmsg_status
#include "ogm_err.h"
#include "process/analyze.h"  // analyze_run
#include "process/evaluate.h" // evaluate_run
#include "process/report.h"   // report_run
#include "process/separate.h" // separate_run
#include "util/log.h"

static const char usage[] =
        "Usage: ogm demo [OPTIONS]\n"
        "Run the whole pipeline with no hardware: start ogm-sim, "
        "capture the default plan\n(648 directions x 6 exposures, "
        "dark + white + sample) of a simulated sample in\nvirtual "
        "time, separate it into the four components, write the "
        "simulator's exact\ncomponents of the sample (OUT/truth, "
        "`ogm-sim truth`) and the report, which\nshows the separation "
        "against them.\n"
        "  -o, --output DIR   where to put everything (default "
        "ogm-demo-DATE)\n"
        "  --sample NAME      simulated sample (default silk-red): "
        "silk-red, silk-blue,\n"
        "                     silk-orange, cotton-red, cotton-blue, "
        "cotton-orange,\n"
        "                     plastic-red, plastic-blue, plastic-orange, "
        "white,\n"
        "                     colorchecker\n"
        "  --roi N | WxH      image size N x N or W x H (default 64; "
        "the paper's is 512)\n"
        "  --full             same as --roi 512\n"
        "  --polarized        add the crossed and parallel passes "
        "and the\n"
        "                     polarization comparison (Table 3)\n"
        "  --camera KIND      sim (default): the simulator's camera "
        "endpoint;\n"
        "                     genicam: ogm-sim serves its camera as a GigE "
        "Vision\n"
        "                     camera on 127.0.0.1 and the capture goes "
        "through Aravis\n"
        "                     (GVCP/GVSP over loopback, software "
        "trigger);\n"
        "                     gphoto2: ogm-sim's PTP/IP camera through "
        "libgphoto2 and\n"
        "                     LibRaw (a DSLR on a remote-release "
        "cable)\n"
        "  --plan FILE        capture this plan (YAML, docs/capture.md) "
        "instead of the\n"
        "                     default one; its sample and ROI are "
        "--sample's and --roi's\n"
        "  --sim PATH         ogm-sim binary (default: next to ogm)\n";

/* The command line of `ogm demo`. */
struct args {
	char simbin[PATH_MAX]; /* "": next to ogm */
	char out[1024];        /* "": ogm-demo-DATE */
	const char *sample;
	const char *camera;  /* "sim", "genicam" or "gphoto2" */
	const char *plan;    /* --plan FILE, or NULL */
	unsigned roi, roi_h; /* image width and height */
	int polarized;
};

/* Options into a: -1 to go on, else the exit status (--help, usage). */
static int parse_args(int argc, char **argv, struct args *a)
{
	enum {
		O_SAMPLE = 256,
		O_ROI,
		O_FULL,
		O_SIMBIN,
		O_POL,
		O_CAMERA,
		O_PLAN
	};
	static struct option opts[] = {
	        {"output", required_argument, 0, 'o'},
	        {"sample", required_argument, 0, O_SAMPLE},
	        {"roi", required_argument, 0, O_ROI},
	        {"full", no_argument, 0, O_FULL},
	        {"polarized", no_argument, 0, O_POL},
	        {"sim", required_argument, 0, O_SIMBIN},
	        {"camera", required_argument, 0, O_CAMERA},
	        {"plan", required_argument, 0, O_PLAN},
	        {"help", no_argument, 0, 'h'},
	        {0, 0, 0, 0}};
	int c;

	memset(a, 0, sizeof *a);
	a->sample = "silk-red";
	a->roi = a->roi_h = 64;
	a->camera = "sim";
	optind = 0;
	while ((c = getopt_long(argc, argv, "o:h", opts, NULL)) != -1) {
		switch (c) {
		case 'o':
			snprintf(a->out, sizeof a->out, "%s", optarg);
			break;
		case O_SAMPLE:
			a->sample = optarg;
			break;
		case O_ROI:
			if (cmd_args_size(optarg, 8, 4096, &a->roi,
			                  &a->roi_h)) {
				fprintf(stderr,
				        "ogm demo: --roi N or WxH, each "
				        "8..4096\n");
				return 2;
			}
			break;
		case O_FULL:
			a->roi = a->roi_h = 512;
			break;
		case O_POL:
			a->polarized = 1;
			break;
		case O_CAMERA:
			if (strcmp(optarg, "sim") &&
			    strcmp(optarg, "genicam") &&
			    strcmp(optarg, "gphoto2")) {
				fprintf(stderr, "ogm demo: --camera is sim, "
				                "genicam or gphoto2\n");
				return 2;
			}
			a->camera = optarg;
			break;
		case O_PLAN:
			a->plan = optarg;
			break;
		case O_SIMBIN:
			snprintf(a->simbin, sizeof a->simbin, "%s", optarg);
			break;
		case 'h':
			printf("%s", usage);
			return 0;
		default:
			fprintf(stderr, "%s", usage);
			return 2;
		}
	}
	if (optind != argc) {
		fprintf(stderr, "%s", usage);
		return 2;
	}
	return -1;
}

/* OUT/truth: the simulator's exact components of the captured sample, at
 * the manifest's camera angles and stage; NULL when they cannot be had. */
static const char *truth(const struct args *a, const char *out,
                         const char *dataset, char *buf, size_t cap)
{
	char p[1200], csv[1200];
	json_t *m;
	struct demo_truth_opts t = {.simbin = a->simbin,
	                            .sample = a->sample,
	                            .width = a->roi,
	                            .height = a->roi_h,
	                            .directions = csv,
	                            .out = buf};

	snprintf(p, sizeof p, "%s/manifest.json", dataset);
	snprintf(csv, sizeof csv, "%s/reflectance/sample/directions.csv",
	         dataset);
	snprintf(buf, cap, "%s/truth", out);
	m = json_load_file(p, 0, NULL);
	t.camera_theta_deg = json_number_value(
	        json_object_get(json_object_get(m, "rig"), "camera_theta_deg"));
	t.camera_phi_deg = json_number_value(
	        json_object_get(json_object_get(m, "rig"), "camera_phi_deg"));
	t.stage_deg = json_number_value(
	        json_object_get(json_object_get(m, "plan"), "stage_deg"));
	json_decref(m);
	log_info("ogm-sim truth ... -o %s", buf);
	return demo_truth(&t) ? NULL : buf;
}

/* The processing of the captured dataset, each stage's output in OUT;
 * without the polarized passes there is no Table 3, so no evaluation.
 * The simulator's truth goes to analyze (Table 2's truth row), evaluate
 * and the report. */
static int process(const struct args *a, const char *dataset, const char *sep)
{
	const char *out = a->out, *tr;
	int polarized = a->polarized;
	char ana[1100], rep[1100], eva[1100], msg[1024], tbuf[1100];
	struct separate_opts so;
	struct analyze_opts ao;
	struct evaluate_opts eo;
	struct report_opts ro;
	int err;

	snprintf(ana, sizeof ana, "%s/analysis", out);
	snprintf(rep, sizeof rep, "%s/report", out);
	snprintf(eva, sizeof eva, "%s/evaluation", out);

	log_info("ogm separate %s -o %s", dataset, sep);
	separate_opts_default(&so);
	so.overwrite = 1;
	err = separate_run(dataset, sep, &so, msg, sizeof msg);
	if (err)
		return ogm_errmsg_status("separate", err, msg);

	if (!(tr = truth(a, out, dataset, tbuf, sizeof tbuf)))
		return 1;
	log_info("ogm analyze %s %s -o %s", dataset, sep, ana);
	analyze_opts_default(&ao);
	ao.input = dataset;
	ao.separated = sep;
	ao.truth = tr;
	err = analyze_run(&ao, ana, msg, sizeof msg);
	if (err)
		return ogm_errmsg_status("analyze", err, msg);

	if (polarized) {
		log_info("ogm evaluate --dataset %s %s -o %s", dataset, sep,
		         eva);
		evaluate_opts_default(&eo);
		eo.dataset = dataset;
		eo.separated = sep;
		eo.truth = tr;
		err = evaluate_run(&eo, eva, msg, sizeof msg);
		if (err)
			return ogm_errmsg_status("evaluate", err, msg);
	}

	log_info("ogm report ... -o %s", rep);
	report_opts_default(&ro);
	ro.separated = sep;
	ro.analysis = ana;
	ro.input = dataset;
	ro.evaluation = polarized ? eva : NULL;
	ro.truth = tr;
	ro.overwrite = 1;
	err = report_run(&ro, rep, msg, sizeof msg);
	if (err)
		return ogm_errmsg_status("report", err, msg);

	ogm_text_fprintf(
	        stdout,
	        "dataset:   %s\nseparated: %s\ntruth:     %s\nanalysis:  %s\n"
	        "report:    %s/index.html\n",
	        dataset, sep, tr, ana, rep);
	return 0;
}

int cmd_demo(int argc, char **argv)
{
	struct args a;
	struct demo_capture_opts co;
	struct capture_stats st;
	char dataset[1100], sep[1100];
	int made = 0, err = parse_args(argc, argv, &a);

	if (err >= 0)
		return err;
	if (!a.simbin[0] && demo_find_sim(a.simbin, sizeof a.simbin)) {
		log_error("ogm-sim not found next to ogm (build the ogm-sim "
		          "target, or give --sim PATH)");
		return 1;
	}
	if (!a.out[0]) {
		time_t now = time(NULL);
		struct tm tm;
		char date[32];
		localtime_r(&now, &tm);
		strftime(date, sizeof date, "%Y%m%d-%H%M%S", &tm);
		snprintf(a.out, sizeof a.out, "ogm-demo-%s", date);
	}
	snprintf(dataset, sizeof dataset, "%s/dataset", a.out);
	snprintf(sep, sizeof sep, "%s/separated", a.out);
	if (mkdir(a.out, 0777) == 0) {
		made = 1;
	} else if (errno != EEXIST) {
		log_error("cannot create %s: %s", a.out, strerror(errno));
		return 1;
	}
	co = (struct demo_capture_opts){.simbin = a.simbin,
	                                .sample = a.sample,
	                                .roi = a.roi,
	                                .roi_h = a.roi_h,
	                                .polarized = a.polarized,
	                                .camera = a.camera,
	                                .plan = a.plan,
	                                .dataset = dataset};
	err = demo_capture(&co, &st);
	if (err) {
		/* a start that failed (a bad --sample) leaves nothing: the
		 * capture removed its dataset; OUT goes if it is empty and
		 * ours (rmdir never removes anything else) */
		if (made)
			rmdir(a.out);
		return err == OGM_ERR_INTERRUPTED ? 130 : 1;
	}
	printf("capture: %u directions, %u frames, %.2f h of rig time in "
	       "%.1f s\n",
	       st.directions_done, st.frames, st.rig_us / 3.6e9, st.wall_s);
	return process(&a, dataset, sep);
}
