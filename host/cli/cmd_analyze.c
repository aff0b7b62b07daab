/* cmd_analyze.c - `ogm analyze IN SEPARATED OUT`: options and usage of the
 * analysis engine (process/analyze.h) */
#include <getopt.h>
#include <stdio.h>

#include "cli/cmd_args.h" // cmd_args_common
#include "cli/commands.h"
#include "common/errmsg.h" // ogm_errmsg_status
#include "process/analyze.h"

static int parse_region(const char *s, struct analyze_region *r)
{
	char tail;
	return sscanf(s, "%d,%d,%d,%d%c", &r->x, &r->y, &r->w, &r->h, &tail) ==
	                               4 &&
	                       r->w > 0 && r->h > 0
	               ? 0
	               : -1;
}

static void usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm analyze [OPTIONS] IN SEPARATED -o OUT\n"
	        "The paper's Table 2 and Fig. 3, 6, 7 as CSV/JSON and PNG, "
	        "from the input IN\n"
	        "(import dir or capture dataset) and its separation "
	        "SEPARATED.\n\n"
	        "  -o, --output OUT      the directory to write (OUT as a "
	        "last argument:\n"
	        "                        deprecated, still accepted)\n"
	        "  --theta T --phi P     Table 2 direction (default 15, "
	        "180)\n"
	        "  --roi X,Y,W,H         Table 2 region (default: the whole "
	        "image;\n"
	        "                        --region: deprecated, still "
	        "accepted)\n"
	        "  --fig-phi P           Fig. 6/7 light azimuth (default "
	        "180)\n"
	        "  --fig-roi X,Y,W,H     Fig. 6/7 region (default 15x15 at "
	        "the centre;\n"
	        "                        --fig-region: deprecated)\n"
	        "  --pixel X,Y           Fig. 3 pixel (default: the region's "
	        "centre)\n"
	        "  --bins N              Fig. 3 histogram bins (default 40)\n"
	        "  --truth DIR           add the ground truth (ogm-sim "
	        "truth)\n"
	        "  --pass NAME           capture dataset pass (default "
	        "sample)\n"
	        "  --no-verify           do not check IN's files against its "
	        "manifest.json\n"
	        "  --threads N, --force\n");
}

int cmd_analyze(int argc, char **argv)
{
	static const struct option opts[] = {
	        {"theta", required_argument, NULL, 'T'},
	        {"phi", required_argument, NULL, 'P'},
	        {"roi", required_argument, NULL, 'r'},
	        {"region", required_argument, NULL, 'G'},
	        {"output", required_argument, NULL, 'o'},
	        {"fig-phi", required_argument, NULL, 'F'},
	        {"fig-roi", required_argument, NULL, 'R'},
	        {"fig-region", required_argument, NULL, 'H'},
	        {"pixel", required_argument, NULL, 'x'},
	        {"bins", required_argument, NULL, 'b'},
	        {"truth", required_argument, NULL, 't'},
	        {"pass", required_argument, NULL, 'p'},
	        {"threads", required_argument, NULL, 'j'},
	        {"force", no_argument, NULL, 'f'},
	        {"no-verify", no_argument, NULL, 'V'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0},
	};
	struct analyze_opts o;
	struct cmd_args_common com = {0};
	char msg[1024], tail;
	const char *out, *name;
	int ch, err, rc;

	analyze_opts_default(&o);
	optind = 0; /* glibc: full reinit, a command may run more than once */
	while ((ch = getopt_long(argc, argv, "hj:o:", opts, NULL)) != -1) {
		if (ch == 'G' || ch == 'H') { /* the old spellings */
			cmd_args_deprecated("analyze",
			                    ch == 'G' ? "--region"
			                              : "--fig-region",
			                    ch == 'G' ? "--roi" : "--fig-roi");
			ch = ch == 'G' ? 'r' : 'R';
		}
		switch (ch) {
		case 'T':
		case 'P':
		case 'F':
			name = ch == 'T'   ? "--theta"
			       : ch == 'P' ? "--phi"
			                   : "--fig-phi";
			if (cmd_args_number("analyze", name, optarg, -360, 360,
			                    ch == 'T'   ? &o.theta_deg
			                    : ch == 'P' ? &o.phi_deg
			                                : &o.fig_phi_deg))
				return 2;
			break;
		case 'r':
		case 'R':
			if (parse_region(optarg, ch == 'r' ? &o.region
			                                   : &o.fig_region)) {
				cmd_args_error("ogm analyze: bad %s '%s' "
				               "(X,Y,W,H)",
				               ch == 'r' ? "--roi"
				                         : "--fig-roi",
				               optarg);
				return 2;
			}
			break;
		case 'x':
			if (sscanf(optarg, "%d,%d%c", &o.pixel_x, &o.pixel_y,
			           &tail) != 2 ||
			    o.pixel_x < 0 || o.pixel_y < 0) {
				cmd_args_error("ogm analyze: bad --pixel '%s' "
				               "(X,Y)",
				               optarg);
				return 2;
			}
			break;
		case 'b':
			if (cmd_args_int("analyze", "--bins", optarg, 2, 1000,
			                 &o.bins))
				return 2;
			break;
		case 't':
			o.truth = optarg;
			break;
		case 'p':
			o.pass = optarg;
			break;
		default:
			rc = cmd_args_common("analyze", ch, optarg, &com,
			                     usage);
			if (rc != CMD_ARGS_NEXT)
				return rc;
		}
	}
	out = cmd_args_output("analyze", com.out, argv + optind, argc - optind,
	                      2);
	if (!out) {
		usage(stderr);
		return 2;
	}
	o.threads = com.threads ? com.threads : o.threads;
	o.overwrite = com.overwrite;
	o.no_verify = com.no_verify;
	o.input = argv[optind];
	o.separated = argv[optind + 1];
	err = analyze_run(&o, out, msg, sizeof(msg));
	return ogm_errmsg_status("analyze", err, msg);
}
