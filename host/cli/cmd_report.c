/* cmd_report.c - `ogm report OUT`: options and usage of the HTML report
 * (process/report.h) */
#include <getopt.h>
#include <stdio.h>
#include <string.h>

#include "cli/cmd_args.h" // cmd_args_common
#include "cli/commands.h"
#include "util/log.h"      // log_progress
#include "common/errmsg.h" // ogm_errmsg_status
#include "process/report.h"

static void usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm report --separated DIR --analysis DIR [OPTIONS] "
	        "-o OUT\n"
	        "Write a self-contained HTML report: OUT/index.html with its "
	        "script, Chart.js\n(from libjs-chart.js) and data files; "
	        "open it from disk, nothing is fetched.\n\n"
	        "  -o, --output OUT  the directory to write (OUT as a last "
	        "argument: deprecated,\n"
	        "                    still accepted)\n"
	        "  --separated DIR   output of `ogm separate`\n"
	        "  --analysis DIR    output of `ogm analyze`\n"
	        "  --evaluation DIR  output of `ogm evaluate` (Table 3)\n"
	        "  --input DIR       the separated input: measured images, "
	        "residuals\n"
	        "  --pass NAME       its pass, for a capture dataset\n"
	        "  --truth DIR       `ogm-sim truth` output for these "
	        "directions (data from the\n"
	        "                    simulator): each component against "
	        "it, error maps, scores\n"
	        "  --theta T --phi P direction of the component panels "
	        "(default: Table 2's)\n"
	        "  --relight-size N|full|auto\n"
	        "                    long side of the relighting viewer's "
	        "images (block means);\n"
	        "                    auto (default): full resolution if its "
	        "files fit the budget,\n"
	        "                    else the largest size that does. They "
	        "take directions x 7\n"
	        "                    x pixels x 2.7 bytes (4 planes without "
	        "--input): 648 x 64^2\n"
	        "                    50 MB, 648 x 512^2 3.2 GB at full, 50 MB "
	        "at 64\n"
	        "  --relight-budget MB  the budget of auto (default 64 MB); "
	        "each direction's file\n"
	        "                    is loaded only when shown\n"
	        "  --force           replace an existing OUT\n"
	        "  --no-verify       do not check --input's files against "
	        "its manifest.json\n"
	        "  --no-progress     no progress line (shown after 2 s: a "
	        "status line on a\n"
	        "                    terminal, else a log line a minute)\n");
}

/* --relight-size N|full|auto and --relight-budget MB into o; 0 or -1
 * (said on stderr). */
static int relight_option(int ch, const char *arg, struct report_opts *o)
{
	if (ch == 'R' && (!strcmp(arg, "full") || !strcmp(arg, "auto"))) {
		o->relight_max = arg[0] == 'f' ? REPORT_RELIGHT_FULL : 0;
		return 0;
	}
	if (ch == 'R')
		return cmd_args_int("report", "--relight-size", arg, 1, 4096,
		                    &o->relight_max);
	return cmd_args_int("report", "--relight-budget", arg, 1, 100000,
	                    &o->relight_budget_mb);
}

int cmd_report(int argc, char **argv)
{
	static const struct option opts[] = {
	        {"separated", required_argument, NULL, 's'},
	        {"output", required_argument, NULL, 'o'},
	        {"analysis", required_argument, NULL, 'a'},
	        {"evaluation", required_argument, NULL, 'e'},
	        {"input", required_argument, NULL, 'i'},
	        {"pass", required_argument, NULL, 'p'},
	        {"truth", required_argument, NULL, 't'},
	        {"theta", required_argument, NULL, 'T'},
	        {"phi", required_argument, NULL, 'P'},
	        {"force", no_argument, NULL, 'f'},
	        {"no-verify", no_argument, NULL, 'V'},
	        {"no-progress", no_argument, NULL, 'q'},
	        {"relight-size", required_argument, NULL, 'R'},
	        {"relight-budget", required_argument, NULL, 'B'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0},
	};
	struct report_opts o;
	struct cmd_args_common com = {0};
	struct log_progress pr;
	char msg[1024];
	const char *out;
	int ch, err, rc, have_t = 0, have_p = 0;

	report_opts_default(&o);
	optind = 0; /* glibc: full reinit, a command may run more than once */
	while ((ch = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
		switch (ch) {
		case 's':
			o.separated = optarg;
			break;
		case 'a':
			o.analysis = optarg;
			break;
		case 'e':
			o.evaluation = optarg;
			break;
		case 'i':
			o.input = optarg;
			break;
		case 'p':
			o.pass = optarg;
			break;
		case 't':
			o.truth = optarg;
			break;
		case 'T':
		case 'P':
			if (cmd_args_number(
			            "report", ch == 'T' ? "--theta" : "--phi",
			            optarg, -360, 360,
			            ch == 'T' ? &o.theta_deg : &o.phi_deg))
				return 2;
			*(ch == 'T' ? &have_t : &have_p) = 1;
			break;
		case 'R':
		case 'B':
			if (relight_option(ch, optarg, &o))
				return 2;
			break;
		default:
			rc = cmd_args_common("report", ch, optarg, &com, usage);
			if (rc != CMD_ARGS_NEXT)
				return rc;
		}
	}
	out = cmd_args_output("report", com.out, argv + optind, argc - optind,
	                      0);
	if (!out || !o.separated || !o.analysis || have_t != have_p) {
		usage(stderr);
		return 2;
	}
	o.overwrite = com.overwrite;
	o.no_verify = com.no_verify;
	o.have_direction = have_t;
	log_progress_start(&pr, "stages", com.quiet ? 0 : -1, 0);
	o.progress = log_progress_step;
	o.progress_ctx = &pr;
	err = report_run(&o, out, msg, sizeof(msg));
	log_progress_end(&pr);
	return ogm_errmsg_status("report", err, msg);
}
