/* cmd_evaluate.c - `ogm evaluate SEPARATED OUT`: options and usage of the
 * evaluation engine (process/evaluate.h) */
#include <getopt.h>
#include <stdio.h>

#include "cli/cmd_args.h" // cmd_args_common
#include "cli/commands.h"
#include "util/log.h"      // log_progress
#include "common/errmsg.h" // ogm_errmsg_status
#include "process/evaluate.h"

static void usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm evaluate [OPTIONS] SEPARATED -o OUT\n"
	        "Compare a separation (the OUT of `ogm separate`) with the "
	        "polarization method,\n"
	        "and with ground truth for data from ogm-sim.\n\n"
	        "  -o, --output OUT the directory to write (OUT as a last "
	        "argument: deprecated,\n"
	        "                   still accepted)\n"
	        "  --dataset DIR    capture dataset with reflectance/crossed "
	        "and reflectance/parallel\n"
	        "                   (or reflectance/sample when there is no "
	        "parallel pass)\n"
	        "  --crossed DIR    import dir of the crossed pass (instead of "
	        "--dataset)\n"
	        "  --parallel DIR   import dir of the parallel pass: S = "
	        "(parallel - crossed) / 2\n"
	        "  --sample DIR     import dir of the unpolarized pass: S = "
	        "sample - crossed\n"
	        "  --truth DIR      `ogm-sim truth` output: score both methods "
	        "against it\n"
	        "  --theta T --phi P  Table 3 also at this light direction "
	        "(default 15, 180)\n"
	        "  --threads N      decoder threads\n"
	        "  --force          replace an existing OUT\n"
	        "  --no-verify      do not check the dataset's files against "
	        "its manifest.json\n"
	        "  --no-progress    no progress line (shown after 2 s: a "
	        "status line on a\n"
	        "                   terminal, else a log line a minute)\n\n"
	        "OUT receives evaluation.json, table3.csv and maps/ (error "
	        "images).\n");
}

int cmd_evaluate(int argc, char **argv)
{
	static const struct option opts[] = {
	        {"dataset", required_argument, NULL, 'd'},
	        {"output", required_argument, NULL, 'o'},
	        {"crossed", required_argument, NULL, 'c'},
	        {"parallel", required_argument, NULL, 'p'},
	        {"sample", required_argument, NULL, 's'},
	        {"truth", required_argument, NULL, 't'},
	        {"theta", required_argument, NULL, 'T'},
	        {"phi", required_argument, NULL, 'P'},
	        {"threads", required_argument, NULL, 'j'},
	        {"force", no_argument, NULL, 'f'},
	        {"no-verify", no_argument, NULL, 'V'},
	        {"no-progress", no_argument, NULL, 'q'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0},
	};
	struct evaluate_opts o;
	struct cmd_args_common com = {0};
	struct log_progress pr;
	char msg[1024];
	const char *out;
	int ch, err, rc;

	evaluate_opts_default(&o);
	optind = 0; /* glibc: full reinit, a command may run more than once */
	while ((ch = getopt_long(argc, argv, "hj:o:", opts, NULL)) != -1) {
		switch (ch) {
		case 'd':
			o.dataset = optarg;
			break;
		case 'c':
			o.crossed = optarg;
			break;
		case 'p':
			o.parallel = optarg;
			break;
		case 's':
			o.sample = optarg;
			break;
		case 't':
			o.truth = optarg;
			break;
		case 'T':
		case 'P':
			if (cmd_args_number(
			            "evaluate", ch == 'T' ? "--theta" : "--phi",
			            optarg, -360, 360,
			            ch == 'T' ? &o.theta_deg : &o.phi_deg))
				return 2;
			break;
		default:
			rc = cmd_args_common("evaluate", ch, optarg, &com,
			                     usage);
			if (rc != CMD_ARGS_NEXT)
				return rc;
		}
	}
	out = cmd_args_output("evaluate", com.out, argv + optind, argc - optind,
	                      1);
	if (!out || (!o.dataset && !o.crossed) || (o.dataset && o.crossed)) {
		usage(stderr);
		return 2;
	}
	o.threads = com.threads ? com.threads : o.threads;
	o.overwrite = com.overwrite;
	o.no_verify = com.no_verify;
	o.separated = argv[optind];
	log_progress_start(&pr, "directions", com.quiet ? 0 : -1, 0);
	o.progress = log_progress_step;
	o.progress_ctx = &pr;
	err = evaluate_run(&o, out, msg, sizeof(msg));
	log_progress_end(&pr);
	return ogm_errmsg_status("evaluate", err, msg);
}
