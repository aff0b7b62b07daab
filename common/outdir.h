/* outdir.h - an output directory that appears complete or not at all
 *
 * Commands that write a directory of results (`ogm separate`, `evaluate`,
 * `analyze`, `report`) write into OUT.tmp-XXXXXX next to OUT and rename it
 * to OUT at the end; on any failure the temporary directory is removed, so
 * OUT is never half-written.
 *
 * Data is never lost to an output path (docs/formats.md "Guarantees"):
 * - OUT that equals, contains or lies inside any input is refused before
 *   anything is read, with or without `replace`; paths are compared after
 *   resolving symlinks and `..`.
 * - OUT must not exist or be an empty directory, unless `replace` is set;
 *   then it must be a directory the same command wrote (its marker file
 *   OGM_OUTDIR_MARKER names the command), and the old OUT is moved aside
 *   and deleted only after the new one is in place.
 * - What a killed run left next to OUT (a temporary directory of the same
 *   command, or the old OUT moved aside) is cleaned up, or put back, by the
 *   next run on that OUT.
 */
#ifndef OGM_OUTDIR_H
#define OGM_OUTDIR_H

#include <limits.h>
#include <stddef.h>

/* In every directory an outdir writes: "ogm COMMAND\npid PID\n". */
#define OGM_OUTDIR_MARKER ".ogm-output"

struct ogm_outdir {
	char out[PATH_MAX]; /* the final path, as given */
	char tmp[PATH_MAX]; /* the temporary directory ("" until created) */
	char command[32];   /* the command writing it, for the marker */
	int replace;        /* OUT exists and will be replaced */
};

/* Checks that `ogm COMMAND` may write OUT (nothing is created yet):
 * OGM_ERR_INVAL when OUT or an input is not valid UTF-8 (results record
 * their paths in JSON) or OUT overlaps one of the ninputs inputs (NULL entries,
 * and inputs that do not exist, are skipped: their reader reports them),
 * OGM_ERR_EXISTS when OUT exists and is not an empty directory, unless replace is set and
 * OUT carries this command's marker. Cleans up leftovers of killed runs on
 * OUT first. */
int ogm_outdir_check(struct ogm_outdir *d, const char *command, const char *out,
                     const char *const *inputs, size_t ninputs, int replace,
                     char *msg, size_t len);
/* The same rules for a command that writes one file (`ogm merge -o OUT`,
 * `normalize ... OUT`, `calibrate -o OUT`): OGM_ERR_INVAL when OUT or an
 * input is not UTF-8 or OUT is one of the inputs (resolved), OGM_ERR_EXISTS
 * when OUT exists: such commands never replace a file, so a user's file
 * of that name is never lost. */
int ogm_outdir_check_file(const char *out, const char *const *inputs,
                          size_t ninputs, char *msg, size_t len);
/* 1 when a and b, resolved (symlinks, `..`; b may not exist yet), are the
 * same path or one lies inside the other. */
int ogm_outdir_overlaps(const char *a, const char *b);
/* Creates the temporary directory and the NULL-terminated list of
 * subdirectories in it. */
int ogm_outdir_create(struct ogm_outdir *d, const char *const *subdirs,
                      char *msg, size_t len);
/* Syncs the filesystem holding the temporary directory (syncfs: files in
 * it may have been written unsynced), moves it to OUT, fsyncs OUT's
 * parent. */
int ogm_outdir_commit(struct ogm_outdir *d, char *msg, size_t len);
/* Removes the temporary directory if it still exists; safe to call after
 * commit and more than once. */
void ogm_outdir_abort(struct ogm_outdir *d);

/* 1 unless the environment has OGM_NO_FSYNC set (not "0"): then writes
 * stay atomic (rename) but skip fsync, which the test suite sets because
 * thousands of fsyncs dominate its run time. Never set it for data. */
int ogm_outdir_durable(void);

#endif /* OGM_OUTDIR_H */
