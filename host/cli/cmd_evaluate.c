/* cmd_evaluate.c - `ogm evaluate SEPARATED OUT`: options and usage of the
 * evaluation engine (process/evaluate.h) */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>

#include "cli/cmd_args.h" // cmd_args_output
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
	struct log_progress pr;
	char msg[1024], *end;
	const char *out = NULL;
	int ch, err, quiet = 0;

	evaluate_opts_default(&o);
	optind = 0; /* glibc: full reinit, a command may run more than once */
	while ((ch = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
		switch (ch) {
		case 'o':
			out = optarg;
			break;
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
			errno = 0;
			(ch == 'T' ? &o.theta_deg : &o.phi_deg)[0] =
			        strtod(optarg, &end);
			if (*end || errno || !*optarg) {
				cmd_args_error("ogm evaluate: bad angle '%s'",
				               optarg);
				return 2;
			}
			break;
		case 'j':
			o.threads = atoi(optarg);
			if (o.threads < 1 || o.threads > 64) {
				cmd_args_error(
				        "ogm evaluate: bad --threads '%s'",
				        optarg);
				return 2;
			}
			break;
		case 'f':
			o.overwrite = 1;
			break;
		case 'V':
			o.no_verify = 1;
			break;
		case 'q':
			quiet = 1;
			break;
		case 'h':
			usage(stdout);
			return 0;
		default:
			usage(stderr);
			return 2;
		}
	}
	out = cmd_args_output("evaluate", out, argv + optind, argc - optind, 1);
	if (!out || (!o.dataset && !o.crossed) || (o.dataset && o.crossed)) {
		usage(stderr);
		return 2;
	}
	o.separated = argv[optind];
	log_progress_start(&pr, "directions", quiet ? 0 : -1, 0);
	o.progress = log_progress_step;
	o.progress_ctx = &pr;
	err = evaluate_run(&o, out, msg, sizeof(msg));
	log_progress_end(&pr);
	return ogm_errmsg_status("evaluate", err, msg);
}
