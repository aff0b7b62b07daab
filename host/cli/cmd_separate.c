/* cmd_separate.c - `ogm separate IN OUT`: options and usage of the
 * separation engine (process/separate.h) */
#include <getopt.h>
#include <stdio.h>
#include <string.h>

#include "cli/cmd_args.h" // cmd_args_common
#include "cli/commands.h"
#include "util/log.h"      // log_progress
#include "common/errmsg.h" // ogm_errmsg_status
#include "common/exr.h"    // ogm_exr_compression_parse, ogm_exr_errmsg
#include "process/separate.h"

static void usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm separate [OPTIONS] IN -o OUT\n"
	        "Split white-normalized reflectance images into the four "
	        "components of the\n"
	        "generalized dichromatic model (light/body colour x "
	        "diffuse/specular).\n\n"
	        "IN is an import directory (directions.csv + one RGB float "
	        "EXR per light\n"
	        "direction) or a dataset written by `ogm capture` (its "
	        "reflectance/PASS/).\n"
	        "OUT (must not exist, or be empty) receives body_diffuse.exr, "
	        "light_diffuse.exr,\n"
	        "body_specular/, light_specular/ (one EXR per direction) and "
	        "summary.json.\n\n"
	        "  -o, --output OUT     the directory to write (OUT as a last "
	        "argument:\n"
	        "                       deprecated, still accepted)\n\n"
	        "The default is the paper's method exactly (docs/separation.md "
	        "has the math):\n"
	        "  --method NAME        paper (default), median-mad, "
	        "dichromatic,\n"
	        "                       dichromatic-median-mad: the paper's "
	        "rule with those\n"
	        "                       options; envelope: noise-aware lower "
	        "envelope of the\n"
	        "                       diffuse, body colour from the specular "
	        "(most accurate on\n"
	        "                       the models of docs/separation.md; "
	        "k default 2.5)\n"
	        "  --list-methods       print the method names, one per line\n"
	        "The rule's options (--color-split and --threshold name a "
	        "method too):\n"
	        "  --color-split min-rgb|dichromatic  colour split (default "
	        "min-rgb; dichromatic\n"
	        "                       estimates each pixel's body colour and "
	        "works for any hue)\n"
	        "  --threshold mean-sd|median-mad     per-pixel specular "
	        "threshold (default mean-sd)\n"
	        "  --k K                multiplier: mean + K sd (default 1) or "
	        "median + K 1.4826 MAD\n"
	        "                       (default 3); envelope: floor + K noise "
	        "(default 2.5)\n"
	        "  --grey-tol X         dichromatic: body colours closer to "
	        "grey than sin^2 X\n"
	        "                       count as grey (default 1e-4)\n"
	        "  --chroma-k K         dichromatic: body colour = mean of the "
	        "samples below\n"
	        "                       centre + K spread of R+G+B (default "
	        "0)\n"
	        "  --pass NAME          pass of a capture dataset (default "
	        "sample)\n"
	        "  --threads N          decoder/writer threads (default: one "
	        "per CPU, max 8)\n"
	        "  --mem-mb MB          memory bound: bands of rows in flight, "
	        "open files\n"
	        "                       (default 300; the band height follows "
	        "from it and the\n"
	        "                       number of directions)\n"
	        "  --compression C      lossless codec of the output EXRs: "
	        "none, rle (default:\n"
	        "                       fast, and the specular images are "
	        "mostly zero), zips,\n"
	        "                       zip (smallest, ~4x slower to encode) "
	        "or piz\n"
	        "  --force              replace an existing, non-empty OUT\n"
	        "  --no-verify          do not check a capture dataset's files "
	        "against its\n"
	        "                       manifest.json (size, SHA-256) as they "
	        "are read\n"
	        "  --no-progress        no progress line (shown after 2 s: a "
	        "status line on a\n"
	        "                       terminal, else a log line a minute)\n"
	        "  -h, --help           this help\n\n"
	        "Exit status: 0 done, 1 bad input or failure (nothing "
	        "written), 2 usage.\n");
}

/* A number option's value, or 2 after saying which option was bad. */
static int number(const char *name, const char *arg, double lo, double hi,
                  double *v)
{
	return cmd_args_number("separate", name, arg, lo, hi, v) ? 2 : 0;
}

/* The value of one option with an argument into o: 0, or 2 after the
 * message (usage error). */
static int set_option(struct separate_opts *o, int ch, const char *arg)
{
	double x;
	char why[256];

	switch (ch) {
	case 'c':
		if (!strcmp(arg, "min-rgb"))
			o->split = SEPARATE_MINRGB;
		else if (!strcmp(arg, "dichromatic"))
			o->split = SEPARATE_DICHROMATIC;
		else {
			fprintf(stderr, "ogm separate: --color-split must be "
			                "min-rgb or dichromatic\n");
			return 2;
		}
		return 0;
	case 't':
		if (!strcmp(arg, "mean-sd"))
			o->threshold = SEPARATE_MEAN_SD;
		else if (!strcmp(arg, "median-mad"))
			o->threshold = SEPARATE_MEDIAN_MAD;
		else {
			fprintf(stderr, "ogm separate: --threshold must be "
			                "mean-sd or median-mad\n");
			return 2;
		}
		return 0;
	case 'M':
		if (separate_method_set(o, arg)) {
			cmd_args_error(
			        "ogm separate: unknown --method '%s' (ogm "
			        "separate --list-methods)",
			        arg);
			return 2;
		}
		return 0;
	case 'k':
		return number("--k", arg, -10, 100, &o->k);
	case 'g':
		return number("--grey-tol", arg, 0, 1, &o->grey_tol);
	case 'C':
		return number("--chroma-k", arg, -10, 100, &o->chroma_k);
	case 'm':
		if (number("--mem-mb", arg, 1, 1e6, &x))
			return 2;
		o->mem_budget = (size_t)(x * 1048576.0);
		return 0;
	case 'z':
		if (ogm_exr_compression_parse(arg, &o->compression, why,
		                              sizeof why)) {
			cmd_args_error("ogm separate: --compression: %s", why);
			return 2;
		}
		return 0;
	}
	return 2;
}

int cmd_separate(int argc, char **argv)
{
	static const struct option opts[] = {
	        {"method", required_argument, NULL, 'M'},
	        {"list-methods", no_argument, NULL, 'L'},
	        {"color-split", required_argument, NULL, 'c'},
	        {"threshold", required_argument, NULL, 't'},
	        {"k", required_argument, NULL, 'k'},
	        {"grey-tol", required_argument, NULL, 'g'},
	        {"chroma-k", required_argument, NULL, 'C'},
	        {"pass", required_argument, NULL, 'p'},
	        {"output", required_argument, NULL, 'o'},
	        {"threads", required_argument, NULL, 'j'},
	        {"mem-mb", required_argument, NULL, 'm'},
	        {"compression", required_argument, NULL, 'z'},
	        {"force", no_argument, NULL, 'f'},
	        {"no-verify", no_argument, NULL, 'V'},
	        {"no-progress", no_argument, NULL, 'q'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0},
	};
	struct separate_opts o;
	struct cmd_args_common com = {0};
	struct log_progress pr;
	char msg[1024];
	const char *out;
	int ch, have_k = 0, have_method = 0, have_rule = 0, err, rc;

	separate_opts_default(&o);
	optind = 0; /* glibc: full reinit, a command may run more than once */
	while ((ch = getopt_long(argc, argv, "hj:o:", opts, NULL)) != -1) {
		switch (ch) {
		case 'p':
			o.pass = optarg;
			break;
		case 'L':
			for (int i = 0; separate_method_names[i]; i++)
				printf("%s\n", separate_method_names[i]);
			return 0;
		case 'M':
		case 'c':
		case 't':
		case 'k':
		case 'g':
		case 'C':
		case 'm':
		case 'z':
			if (set_option(&o, ch, optarg))
				return 2;
			have_k |= ch == 'k';
			have_method |= ch == 'M';
			have_rule |= ch == 'c' || ch == 't';
			break;
		default:
			rc = cmd_args_common("separate", ch, optarg, &com,
			                     usage);
			if (rc != CMD_ARGS_NEXT)
				return rc;
		}
	}
	out = cmd_args_output("separate", com.out, argv + optind, argc - optind,
	                      1);
	if (!out) {
		usage(stderr);
		return 2;
	}
	o.threads = com.threads ? com.threads : o.threads;
	o.overwrite = com.overwrite;
	o.no_verify = com.no_verify;
	if (have_method && have_rule) {
		fprintf(stderr, "ogm separate: give --method or --color-split/"
		                "--threshold, not both (each combination of "
		                "the two is a method: --list-methods)\n");
		return 2;
	}
	if (!have_k)
		o.k = separate_default_k(&o);
	log_progress_start(&pr, "rows", com.quiet ? 0 : -1, 0);
	o.progress = log_progress_step;
	o.progress_ctx = &pr;
	err = separate_run(argv[optind], out, &o, msg, sizeof(msg));
	log_progress_end(&pr);
	return ogm_errmsg_status("separate", err, msg);
}
