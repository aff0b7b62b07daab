/* outdir.c - temporary output directory + rename (see outdir.h) */
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ogm_err.h"
#include "common/outdir.h"

int ogm_outdir_durable(void)
{
	static int cached = -1;
	if (cached < 0) {
		const char *e = getenv("OGM_NO_FSYNC");
		cached = !(e && *e && strcmp(e, "0"));
	}
	return cached;
}

static int rm_entry(const char *path, const struct stat *st, int flag,
                    struct FTW *ftw)
{
	(void)st;
	(void)flag;
	(void)ftw;
	return remove(path);
}

static void rm_tree(const char *path)
{
	nftw(path, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
}

int ogm_outdir_check(struct ogm_outdir *d, const char *out, int replace,
                     char *msg, size_t len)
{
	struct stat st;

	memset(d, 0, sizeof(*d));
	if (snprintf(d->out, sizeof(d->out), "%s", out) >=
	    (int)sizeof(d->out)) {
		snprintf(msg, len, "%s: path too long", out);
		return OGM_ERR_INVAL;
	}
	if (stat(out, &st) != 0) {
		if (errno == ENOENT)
			return OGM_OK;
		snprintf(msg, len, "%s: %s", out, strerror(errno));
		return OGM_ERR_IO;
	}
	if (!S_ISDIR(st.st_mode)) {
		snprintf(msg, len, "%s exists and is not a directory", out);
		return OGM_ERR_EXISTS;
	}
	if (rmdir(out) == 0)
		return OGM_OK; /* was empty */
	if (!replace) {
		snprintf(msg, len,
		         "%s exists and is not empty (use --force to replace "
		         "it)",
		         out);
		return OGM_ERR_EXISTS;
	}
	d->replace = 1;
	return OGM_OK;
}

int ogm_outdir_create(struct ogm_outdir *d, const char *const *subdirs,
                      char *msg, size_t len)
{
	char sub[PATH_MAX + 256];

	if (snprintf(d->tmp, sizeof(d->tmp), "%s.tmp-XXXXXX", d->out) >=
	    (int)sizeof(d->tmp)) {
		d->tmp[0] = 0;
		snprintf(msg, len, "%s: path too long", d->out);
		return OGM_ERR_INVAL;
	}
	if (!mkdtemp(d->tmp)) {
		int e = errno;
		d->tmp[0] = 0;
		snprintf(msg, len, "cannot create the output next to %s: %s",
		         d->out, strerror(e));
		return e == ENOENT ? OGM_ERR_NOT_FOUND : OGM_ERR_IO;
	}
	chmod(d->tmp, 0755);
	for (int i = 0; subdirs && subdirs[i]; i++) {
		snprintf(sub, sizeof(sub), "%s/%s", d->tmp, subdirs[i]);
		if (mkdir(sub, 0755) != 0) {
			snprintf(msg, len, "%s: %s", sub, strerror(errno));
			return OGM_ERR_IO;
		}
	}
	return OGM_OK;
}

/* Makes everything written under the temporary directory durable before
 * it becomes visible as OUT: one syncfs for the filesystem instead of an
 * fsync per file (files inside may be written unsynced). */
static int sync_tree(const char *dir, char *msg, size_t len)
{
	int fd;

	if (!ogm_outdir_durable())
		return OGM_OK;
	fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (fd < 0 || syncfs(fd) != 0) {
		snprintf(msg, len, "%s: sync: %s", dir, strerror(errno));
		if (fd >= 0)
			close(fd);
		return OGM_ERR_IO;
	}
	close(fd);
	return OGM_OK;
}

/* fsync of OUT's parent, so the rename itself is durable. */
static void sync_parent(const char *out)
{
	char dir[PATH_MAX];
	const char *slash = strrchr(out, '/');
	int fd;

	if (!ogm_outdir_durable())
		return;
	if (!slash)
		snprintf(dir, sizeof(dir), ".");
	else if (slash == out)
		snprintf(dir, sizeof(dir), "/");
	else
		snprintf(dir, sizeof(dir), "%.*s", (int)(slash - out), out);
	fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (fd >= 0) {
		fsync(fd);
		close(fd);
	}
}

int ogm_outdir_commit(struct ogm_outdir *d, char *msg, size_t len)
{
	int err = sync_tree(d->tmp, msg, len);

	if (err)
		return err;
	if (d->replace) {
		char old[PATH_MAX + 32];
		snprintf(old, sizeof(old), "%s.old-%ld", d->out,
		         (long)getpid());
		if (rename(d->out, old) != 0) {
			snprintf(msg, len, "%s: %s", d->out, strerror(errno));
			return OGM_ERR_IO;
		}
		if (rename(d->tmp, d->out) != 0) {
			snprintf(msg, len, "%s: %s", d->out, strerror(errno));
			rename(old, d->out);
			return OGM_ERR_IO;
		}
		rm_tree(old);
	} else if (rename(d->tmp, d->out) != 0) {
		int e = errno;
		snprintf(msg, len, "%s: %s", d->out, strerror(e));
		return (e == ENOTEMPTY || e == EEXIST) ? OGM_ERR_EXISTS
		                                       : OGM_ERR_IO;
	}
	d->tmp[0] = 0;
	sync_parent(d->out);
	return OGM_OK;
}

void ogm_outdir_abort(struct ogm_outdir *d)
{
	if (d->tmp[0])
		rm_tree(d->tmp);
	d->tmp[0] = 0;
}
