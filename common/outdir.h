/* outdir.h - an output directory that appears complete or not at all
 *
 * Commands that write a directory of results (`ogm separate`, `evaluate`,
 * `analyze`, `report`) write into OUT.tmp-XXXXXX next to OUT and rename it
 * to OUT at the end; on any failure the temporary directory is removed, so
 * OUT is never half-written. OUT must not exist or be an empty directory,
 * unless `replace` is set (then the old OUT is moved aside and deleted
 * only after the new one is in place).
 */
#ifndef OGM_OUTDIR_H
#define OGM_OUTDIR_H

#include <limits.h>
#include <stddef.h>

struct ogm_outdir {
	char out[PATH_MAX]; /* the final path */
	char tmp[PATH_MAX]; /* the temporary directory ("" until created) */
	int replace;        /* OUT exists and will be replaced */
};

/* Checks that OUT may be written (nothing is created yet): OGM_ERR_EXISTS
 * if it exists and is not an empty directory and !replace. */
int ogm_outdir_check(struct ogm_outdir *d, const char *out, int replace,
                     char *msg, size_t len);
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
