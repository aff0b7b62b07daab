/* cmd_remerge.c - `ogm remerge DATASET -o OUT`: a capture's kept brackets
 * merged again with other settings (process/remerge.h) */
#include <limits.h>
#include <getopt.h>
#include <stdio.h>
#include <string.h>

#include "cli/cmd_args.h" // cmd_args_common
#include "cli/commands.h"
#include "common/errmsg.h" // ogm_errmsg_status
#include "common/text.h"   // ogm_text_terminal
#include "process/remerge.h"
#include "util/log.h"

static void usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm remerge [OPTIONS] DATASET -o OUT\n"
	        "Merge the exposure brackets a capture kept (plan key "
	        "keep_brackets: true;\n"
	        "DATASET/raw/PASS/) again into HDR images, with other "
	        "settings.\n\n"
	        "OUT (must not exist, or be empty) receives "
	        "hdr/PASS/tTTT_pPPP.exr, laid out\n"
	        "like the dataset's hdr/. Without options the merge is the "
	        "capture's: the\n"
	        "model and settings recorded in each bracket, the dataset's "
	        "dark frames, so\n"
	        "the result equals DATASET/hdr/ bit for bit. Every file read "
	        "is checked\n"
	        "against the dataset's manifest.json first.\n\n"
	        "  -o, --output OUT         the directory to write\n"
	        "      --pass NAME          only this pass (sample, white, "
	        "crossed, ...)\n"
	        "  -p, --profile FILE       a camera profile (`ogm "
	        "characterize`): its sensor\n"
	        "                           model, or its response curve, "
	        "instead of the capture's\n"
	        "  -s, --sensor G,R,B,W     gain e-/DN, read noise DN, black "
	        "and white level DN\n"
	        "      --margin F           saturation margin below white, "
	        "fraction 0..0.5\n"
	        "      --min-snr X          flag samples below this SNR (0 = "
	        "off)\n"
	        "      --no-progress        no progress line\n"
	        "  -h, --help               this help\n\n"
	        "Exit status: 0 done, 1 bad input or failure (nothing "
	        "written), 2 usage.\n");
}

/* CMD_ARGS_NEXT to go on, else the exit status. */
static int parse(int argc, char **argv, struct remerge_opts *o,
                 const char **dataset, struct cmd_args_common *com)
{
	static const struct option opts[] = {
	        {"output", required_argument, NULL, 'o'},
	        {"pass", required_argument, NULL, 'P'},
	        {"profile", required_argument, NULL, 'p'},
	        {"sensor", required_argument, NULL, 's'},
	        {"margin", required_argument, NULL, 'm'},
	        {"min-snr", required_argument, NULL, 'n'},
	        {"no-progress", no_argument, NULL, 'q'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0}};
	int c, rc;

	optind = 0; /* glibc: full reinit */
	while ((c = getopt_long(argc, argv, "o:p:s:h", opts, NULL)) != -1) {
		switch (c) {
		case 'P':
			o->pass = optarg;
			break;
		case 'p':
			o->profile = optarg;
			break;
		case 's':
			if (cmd_args_list(optarg, o->sensor, 4) != 4 ||
			    !(o->sensor[0] > 0) || o->sensor[1] < 0 ||
			    !(o->sensor[3] > o->sensor[2])) {
				cmd_args_error(
				        "ogm remerge: --sensor '%s': need "
				        "gain>0,read_noise>=0,black,white>"
				        "black",
				        optarg);
				return 2;
			}
			o->have_sensor = 1;
			break;
		case 'm':
			if (cmd_args_number("remerge", "--margin", optarg, 0,
			                    0.5, &o->margin))
				return 2;
			break;
		case 'n':
			if (cmd_args_number("remerge", "--min-snr", optarg, 0,
			                    1e9, &o->min_snr))
				return 2;
			break;
		default:
			rc = cmd_args_common("remerge", c, optarg, com, usage);
			if (rc != CMD_ARGS_NEXT)
				return rc;
		}
	}
	if (optind != argc - 1 || !com->out) {
		fprintf(stderr, "ogm remerge: need DATASET and -o OUT\n");
		usage(stderr);
		return 2;
	}
	*dataset = argv[optind];
	return CMD_ARGS_NEXT;
}

int cmd_remerge(int argc, char **argv)
{
	struct remerge_opts o;
	struct remerge_stats st;
	struct log_progress pr;
	struct cmd_args_common com = {0};
	const char *dataset = NULL, *out;
	char msg[PATH_MAX + 512];
	int rc, err;

	remerge_opts_default(&o);
	rc = parse(argc, argv, &o, &dataset, &com);
	if (rc != CMD_ARGS_NEXT)
		return rc;
	out = com.out;
	log_progress_start(&pr, "brackets", com.quiet ? 0 : -1, 0);
	o.progress = log_progress_step;
	o.progress_ctx = &pr;
	err = remerge_run(dataset, out, &o, &st, msg, sizeof msg);
	log_progress_end(&pr);
	if (err)
		return ogm_errmsg_status("remerge", err, msg);
	char a[PATH_MAX * 4], b[PATH_MAX * 4];
	printf("remerged %u brackets of %s into %s\n", st.brackets,
	       ogm_text_terminal(a, sizeof a, dataset),
	       ogm_text_terminal(b, sizeof b, out));
	return 0;
}
