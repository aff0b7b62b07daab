/* cmd_verify.c - `ogm verify DATASET`: every file the manifest lists, checked */
#include <getopt.h>
#include <limits.h>
#include <stdio.h>

#include "cli/cmd_args.h"
#include "cli/commands.h"
#include "common/errmsg.h" // ogm_errmsg_status
#include "common/text.h"   // ogm_text_put_terminal
#include "files/lock.h"    // lock_take: not while a capture writes it
#include "files/manifest.h"
#include "util/log.h" // log_get_level: the global --quiet
#include "ogm_err.h"

static const char usage[] =
        "Usage: ogm verify [OPTIONS] DATASET\n"
        "Check a capture dataset against its manifest.json: every file it "
        "lists (dark\nframes, the camera profile and its flat-field maps, "
        "HDR and reflectance\nimages) must exist with the recorded size "
        "and SHA-256.\nEvery problem is listed (a "
        "missing file, a size or checksum that differs),\none line each; "
        "the exit status is 0 when everything matches, 1 otherwise, 2\n"
        "for bad usage. A dataset being written by a capture is refused\n"
        "(it is not complete yet).\n\n"
        "  -q, --quiet   print only the problems\n"
        "  -h, --help    this help\n";

/* One file: 1 if it is a problem (printed), else 0. */
static int check_one(const char *dir, const struct manifest_file *f)
{
	char why[PATH_MAX + 128];

	if (manifest_verify_file(f, dir, why, sizeof why) == OGM_OK)
		return 0;
	fputs("ogm verify: ", stderr);
	ogm_text_put_terminal(stderr, why);
	fputc('\n', stderr);
	return 1;
}

/* Every dark frame and every file of every entry; the number of
 * problems. */
static int check_all(const char *dir, const struct manifest *m, int *files)
{
	int bad = 0;

	*files = 0;
	for (int j = 0; j < manifest_dark_count(m); j++, (*files)++)
		bad += check_one(dir, &manifest_dark_at(m, j)->file);
	if (manifest_profile(m)) {
		bad += check_one(dir, manifest_profile(m));
		(*files)++;
	}
	for (int i = 0; manifest_flat_field_map(m, i); i++, (*files)++)
		bad += check_one(dir, manifest_flat_field_map(m, i));
	for (int i = 0; i < manifest_count(m); i++) {
		const struct manifest_entry *e = manifest_at(m, i);
		for (int k = 0; k < e->nfiles; k++, (*files)++)
			bad += check_one(dir, &e->files[k]);
	}
	return bad;
}

int cmd_verify(int argc, char **argv)
{
	static const struct option opts[] = {{"quiet", no_argument, 0, 'q'},
	                                     {"help", no_argument, 0, 'h'},
	                                     {0, 0, 0, 0}};
	char path[PATH_MAX], msg[PATH_MAX + 256];
	struct manifest *m = NULL;
	struct lock *l = NULL;
	int c, quiet = 0, err, files, bad;

	optind = 1;
	while ((c = getopt_long(argc, argv, "qh", opts, NULL)) != -1) {
		if (c == 'q') {
			quiet = 1;
		} else if (c == 'h') {
			fputs(usage, stdout);
			return 0;
		} else {
			fputs(usage, stderr);
			return 2;
		}
	}
	if (argc - optind != 1) {
		fputs(usage, stderr);
		return 2;
	}
	const char *dir = argv[optind];
	if ((err = lock_take(dir, "verify", 0, &l, msg, sizeof msg)))
		return ogm_errmsg_status("verify", err, msg);
	if (snprintf(path, sizeof path, "%s/manifest.json", dir) >=
	    (int)sizeof path)
		err = ogm_errmsg_set(msg, sizeof msg, OGM_ERR_INVAL,
		                     "%s: path too long", dir);
	else
		err = manifest_read(path, &m, msg, sizeof msg);
	if (err) {
		lock_release(l);
		return ogm_errmsg_status("verify", err, msg);
	}
	bad = check_all(dir, m, &files);
	manifest_free(m);
	lock_release(l);
	if (bad)
		return ogm_errmsg_status(
		        "verify", OGM_ERR_CRC,
		        bad == 1 ? "1 file does not match the manifest"
		                 : "files do not match the manifest");
	/* `ogm --quiet verify` means the same as `ogm verify --quiet` */
	if (!quiet && log_get_level() > LOG_ERROR)
		ogm_text_fprintf(stdout, "%s: %d files match the manifest\n",
		                 dir, files);
	return 0;
}
