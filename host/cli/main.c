/* main.c - `ogm`, the OGM rig's host program: command dispatch
 *
 * Global options come before the command (ogm [-v]... COMMAND [ARGS]);
 * their long forms (--verbose, --quiet, --version) are taken anywhere
 * before a "--", so `ogm separate IN OUT --verbose` works too. Every
 * command answers --help itself; `ogm help CMD` asks it.
 */
#include <malloc.h>
#include <stdio.h>
#include <string.h>

#include "acquire/capture.h"
#include "cli/cmd_args.h"
#include "cli/commands.h" // every cmd_*
#include "util/log.h"
#include "common/text.h" // ogm_text_put_terminal
#include "common/version.h"

/* The only list of commands; see commands.h for the contract. */
static const struct ogm_command commands[] = {
        {"demo", cmd_demo, "the whole pipeline on the simulated rig"},
        {"list", cmd_rig_list, "list controllers and cameras"},
        {"camera", cmd_camera, "a camera's controls: show, --get, --set"},
        {"snap", cmd_camera_snap, "one frame with manual exposure to EXR"},
        {"status", cmd_rig_status, "show the controller's state and positions"},
        {"home", cmd_rig_home, "home every axis"},
        {"move", cmd_rig_move, "move axes to angles (degrees)"},
        {"shutter", cmd_rig_shutter, "open or close the light shutter"},
        {"stop", cmd_rig_stop, "emergency stop in software"},
        {"polarizer", cmd_rig_polarizer, "rotate the light's polarizer"},
        {"capture", cmd_capture, "run a measurement plan into a dataset"},
        {"verify", cmd_verify, "check a dataset against its manifest"},
        {"separate", cmd_separate,
         "split reflectance images into the four components"},
        {"evaluate", cmd_evaluate,
         "compare a separation with the polarization method and truth"},
        {"analyze", cmd_analyze,
         "the paper's Table 2 and Fig. 3, 6, 7 as data and PNG"},
        {"report", cmd_report, "write a self-contained HTML report"},
        {"merge", cmd_merge, "merge an exposure bracket into an HDR image"},
        {"remerge", cmd_remerge, "merge a dataset's kept brackets again"},
        {"normalize", cmd_normalize,
         "HDR sample / white plate -> reflectance factor"},
        {"calibrate", cmd_calibrate,
         "recover an 8-bit camera's response curve"},
        {"characterize", cmd_characterize,
         "EMVA 1288 sensor measurement into a camera profile"},
        {NULL, NULL, NULL},
};

static void usage(FILE *f)
{
	fprintf(f, "Usage: ogm [-v]... COMMAND [OPTIONS] [ARGS]\n"
	           "Operate the OGM goniometric reflectance rig and process "
	           "its measurements.\n\n"
	           "Commands:\n");
	for (const struct ogm_command *c = commands; c->name; c++)
		fprintf(f, "  %-11s %s\n", c->name, c->summary);
	fprintf(f, "  %-11s %s\n", "help",
	        "a command's options: ogm help COMMAND");
	fprintf(f,
	        "\nGlobal options (the long forms also after the command):\n"
	        "  -v, --verbose  more log output (repeat for more)\n"
	        "  -q, --quiet    errors only\n"
	        "  -V, --version  print the version and exit\n"
	        "  -h, --help     this help\n\n"
	        "Run `ogm COMMAND --help` or `ogm help COMMAND` for a "
	        "command's options.\n"
	        "Exit status: 0 success, 1 failure (the message says why), 2 "
	        "bad usage,\n130 interrupted (Ctrl-C; a capture can be "
	        "resumed).\n"
	        "One spelling everywhere: the output is -o OUT (--output; OUT "
	        "as the last\nargument still works, with a deprecation note), "
	        "a region --roi, long runs\nshow progress after 2 s "
	        "(--no-progress).\n"
	        "Without hardware, `ogm demo` runs everything against the "
	        "simulated rig.\n");
}

static void print_version(void)
{
	printf("ogm %s (protocol %d, build %s)\n", OGM_VERSION,
	       OGM_VERSION_PROTO, OGM_VERSION_BUILD);
}

static const struct ogm_command *find(const char *name)
{
	for (const struct ogm_command *c = commands; c->name; c++)
		if (!strcmp(name, c->name))
			return c;
	return NULL;
}

static void unknown(const char *name)
{
	fprintf(stderr, "ogm: unknown command '");
	ogm_text_put_terminal(stderr, name);
	fprintf(stderr, "'; the commands are:");
	for (const struct ogm_command *c = commands; c->name; c++)
		fprintf(stderr, " %s", c->name);
	fprintf(stderr, "\n");
}

/* Removes the long global options from a command's arguments argv[1..]
 * (up to a "--"), applying them to *level (-1: --version was asked);
 * returns the new argc. */
static int take_global(int argc, char **argv, int *level)
{
	int out = 1, i = 1;

	for (; i < argc && strcmp(argv[i], "--"); i++) {
		if (!strcmp(argv[i], "--verbose"))
			(*level)++;
		else if (!strcmp(argv[i], "--quiet"))
			*level = LOG_ERROR;
		else if (!strcmp(argv[i], "--version"))
			*level = -1000;
		else
			argv[out++] = argv[i];
	}
	for (; i < argc; i++)
		argv[out++] = argv[i];
	argv[out] = NULL;
	return out;
}

/* `ogm help [COMMAND]`: the command's own --help. */
static int help(int argc, char **argv)
{
	char *args[] = {argv[argc > 1], "--help", NULL};
	const struct ogm_command *c;

	if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
		usage(stdout);
		return 0;
	}
	if (argc > 2 || !(c = find(argv[1]))) {
		unknown(argv[1]);
		return 2;
	}
	return c->run(2, args);
}

int main(int argc, char **argv)
{
	const struct ogm_command *c;
	int i, level = LOG_INFO;

	/* Image planes of megabytes are allocated and freed for every input
	 * EXR. By default glibc returns each to the kernel (munmap/madvise)
	 * and faults it in again, zeroed, for the next image: about 40 % of
	 * `ogm separate`'s CPU time (docs/performance.md). Keep them in the
	 * heap for reuse instead; the footprint stays bounded by the live
	 * images, which is what the streaming design bounds. */
	mallopt(M_MMAP_THRESHOLD, 1 << 30);
	mallopt(M_TRIM_THRESHOLD, 1 << 30);

	for (i = 1; i < argc && argv[i][0] == '-'; i++) {
		const char *a = argv[i];
		if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
			usage(stdout);
			return 0;
		} else if (!strcmp(a, "-V") || !strcmp(a, "--version")) {
			print_version();
			return 0;
		} else if (!strcmp(a, "-q") || !strcmp(a, "--quiet")) {
			level = LOG_ERROR;
		} else if (a[1] == 'v' && strspn(a + 1, "v") == strlen(a + 1)) {
			level += (int)strlen(a + 1);
		} else if (!strcmp(a, "--verbose")) {
			level++;
		} else {
			cmd_args_error("ogm: unknown option '%s'", a);
			usage(stderr);
			return 2;
		}
	}
	if (i >= argc) {
		usage(stderr);
		return 2;
	}
	argc = i + take_global(argc - i, argv + i, &level);
	if (level < 0) {
		print_version();
		return 0;
	}
	log_set_level(level);
	if (!strcmp(argv[i], "help"))
		return help(argc - i, argv + i);
	if ((c = find(argv[i])))
		return c->run(argc - i, argv + i);
	unknown(argv[i]);
	return 2;
}
