/* outdir.c - temporary output directory + rename (see outdir.h) */
#include <dirent.h>
#include <errno.h>
#include <signal.h>
#include <fcntl.h>
#include <ftw.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "common/outdir.h"
#include "common/text.h" // ogm_text_utf8, ogm_text_terminal
#include "ogm_err.h"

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

/* The resolved form of path (symlinks and `..` resolved): realpath() of
 * the path, or of its parent + its last component when it does not exist
 * yet. 0 when nothing of it can be resolved. */
static int resolve(const char *path, char *out)
{
	char parent[PATH_MAX], rp[PATH_MAX];
	const char *base;

	if (realpath(path, out))
		return 1;
	if (errno != ENOENT ||
	    snprintf(parent, sizeof parent, "%s", path) >= (int)sizeof parent)
		return 0;
	for (size_t n = strlen(parent); n > 1 && parent[n - 1] == '/'; n--)
		parent[n - 1] = 0; /* "out/" names "out" */
	char *slash = strrchr(parent, '/');
	if (!slash) {
		base = parent;
		if (!realpath(".", rp))
			return 0;
	} else {
		*slash = 0;
		base = slash + 1;
		if (!realpath(slash == parent ? "/" : parent, rp))
			return 0;
	}
	if (!strcmp(base, ".") || !strcmp(base, ".."))
		return 0; /* resolvable only if it exists, and it did not */
	return snprintf(out, PATH_MAX, "%s/%s", strcmp(rp, "/") ? rp : "",
	                base) < PATH_MAX;
}

/* 1 when b is a or lies inside a (both resolved). */
static int inside(const char *a, const char *b)
{
	size_t n = strlen(a);
	if (n == 1 && a[0] == '/')
		return 1;
	return !strncmp(a, b, n) && (b[n] == 0 || b[n] == '/');
}

int ogm_outdir_overlaps(const char *a, const char *b)
{
	char ra[PATH_MAX], rb[PATH_MAX];

	if (!resolve(a, ra) || !resolve(b, rb))
		return 0;
	return inside(ra, rb) || inside(rb, ra);
}

/* The command and pid in dir's marker: 1 if it names `ogm command`. */
static int marker_is(const char *dir, const char *command, long *pid)
{
	char path[PATH_MAX + 32], line[96], want[64];
	FILE *f;
	int ok = 0;

	snprintf(path, sizeof path, "%s/" OGM_OUTDIR_MARKER, dir);
	snprintf(want, sizeof want, "ogm %s\n", command);
	*pid = 0;
	if (!(f = fopen(path, "r")))
		return 0;
	if (fgets(line, sizeof line, f) && !strcmp(line, want))
		ok = 1;
	if (ok &&
	    (!fgets(line, sizeof line, f) || sscanf(line, "pid %ld", pid) != 1))
		*pid = 0;
	fclose(f);
	return ok;
}

static int write_marker(const char *dir, const char *command)
{
	char path[PATH_MAX + 32];
	FILE *f;

	snprintf(path, sizeof path, "%s/" OGM_OUTDIR_MARKER, dir);
	if (!(f = fopen(path, "wx")))
		return OGM_ERR_IO;
	fprintf(f, "ogm %s\npid %ld\n", command, (long)getpid());
	return fclose(f) ? OGM_ERR_IO : OGM_OK;
}

static int pid_dead(long pid)
{
	return pid > 0 && kill((pid_t)pid, 0) != 0 && errno == ESRCH;
}

/* A run killed between creating its temporary directory and completing
 * its marker left the directory empty, or holding only an empty marker:
 * nothing of anyone's to keep. Removes it and returns 1 if so. */
static int unstarted(const char *dir)
{
	char marker[PATH_MAX * 2 + 32];
	struct dirent *e;
	struct stat st;
	int n = 0, only_marker = 1;
	DIR *d = opendir(dir);

	if (!d)
		return 0;
	while ((e = readdir(d)))
		if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
			n++;
			only_marker &= !strcmp(e->d_name, OGM_OUTDIR_MARKER);
		}
	closedir(d);
	snprintf(marker, sizeof marker, "%s/" OGM_OUTDIR_MARKER, dir);
	if (n == 1 && only_marker && lstat(marker, &st) == 0 &&
	    S_ISREG(st.st_mode) && st.st_size == 0)
		unlink(marker);
	else if (n != 0)
		return 0;
	return rmdir(dir) == 0;
}

/* A killed run of the same command on OUT may have left OUT.tmp-XXXXXX
 * (its unfinished output) and OUT.old-PID (the previous OUT, moved aside
 * for a replace). Remove the first; remove the second if OUT is in place,
 * else put it back: it is the last complete output. Only directories
 * carrying this command's marker of a process that is gone are touched. */
static void clean_leftovers(const struct ogm_outdir *d)
{
	char parent[PATH_MAX], path[PATH_MAX * 2];
	const char *slash = strrchr(d->out, '/'), *base;
	struct dirent *e;
	DIR *dir;
	long pid;

	if (slash && slash[1] == 0)
		return; /* "x/": no name to derive leftovers from */
	base = slash ? slash + 1 : d->out;
	if (!slash)
		snprintf(parent, sizeof parent, ".");
	else
		snprintf(parent, sizeof parent, "%.*s",
		         slash == d->out ? 1 : (int)(slash - d->out), d->out);
	if (!(dir = opendir(parent)))
		return;
	size_t n = strlen(base);
	while ((e = readdir(dir))) {
		const char *rest = e->d_name + n;
		int tmp = !strncmp(rest, ".tmp-", 5),
		    old = !strncmp(rest, ".old-", 5);
		if (strncmp(e->d_name, base, n) || !(tmp || old))
			continue;
		snprintf(path, sizeof path, "%s/%s", parent, e->d_name);
		if (tmp && unstarted(path))
			continue; /* killed before its marker was complete */
		if (!marker_is(path, d->command, &pid))
			continue;
		if (old)
			pid = strtol(rest + 5, NULL,
			             10); /* the replacing run */
		if (!pid_dead(pid))
			continue;
		if (old && access(d->out, F_OK) != 0)
			rename(path, d->out);
		else
			rm_tree(path);
	}
	closedir(dir);
}

/* Every path UTF-8, else OGM_ERR_INVAL naming it (escaped). Paths end up
 * in JSON (summary.json and the others) and in EXR attributes, which hold
 * only UTF-8: refuse other names before any work rather than at the end. */
static int check_utf8(const char *out, const char *const *inputs, size_t n,
                      char *msg, size_t len)
{
	for (size_t i = 0; i <= n; i++) {
		const char *p = i < n ? inputs[i] : out;
		char shown[PATH_MAX];
		if (p && !ogm_text_utf8(p, strlen(p), NULL))
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_INVAL,
			        "%s: the name is not valid UTF-8 (results "
			        "record their paths as UTF-8 text); rename it",
			        ogm_text_terminal(shown, sizeof shown, p));
	}
	return OGM_OK;
}

int ogm_outdir_check_file(const char *out, const char *const *inputs,
                          size_t ninputs, char *msg, size_t len)
{
	struct stat st;
	int err = check_utf8(out, inputs, ninputs, msg, len);

	if (err)
		return err;
	for (size_t i = 0; i < ninputs; i++)
		if (inputs[i] && ogm_outdir_overlaps(inputs[i], out))
			return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
			                      "output %s is the input %s", out,
			                      inputs[i]);
	if (lstat(out, &st) == 0)
		return ogm_errmsg_set(msg, len, OGM_ERR_EXISTS,
		                      "%s exists: choose another output name "
		                      "(it is never replaced)",
		                      out);
	return OGM_OK;
}

static int empty_dir(const char *path)
{
	DIR *dir = opendir(path);
	struct dirent *e;
	int empty = 1;

	if (!dir)
		return 0;
	while (empty && (e = readdir(dir)))
		empty = !strcmp(e->d_name, ".") || !strcmp(e->d_name, "..");
	closedir(dir);
	return empty;
}

int ogm_outdir_check(struct ogm_outdir *d, const char *command, const char *out,
                     const char *const *inputs, size_t ninputs, int replace,
                     char *msg, size_t len)
{
	struct stat st;
	long pid;

	memset(d, 0, sizeof(*d));
	if (snprintf(d->out, sizeof(d->out), "%s", out) >=
	            (int)sizeof(d->out) ||
	    snprintf(d->command, sizeof d->command, "%s", command) >=
	            (int)sizeof d->command)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: path too long", out);
	/* "OUT/" (as shell completion writes it) names OUT: the temporary
	 * directory goes next to it and is renamed to it. */
	for (size_t n = strlen(d->out); n > 1 && d->out[n - 1] == '/';)
		d->out[--n] = 0;
	int err = check_utf8(out, inputs, ninputs, msg, len);
	if (err)
		return err;
	for (size_t i = 0; i < ninputs; i++)
		if (inputs[i] && ogm_outdir_overlaps(inputs[i], out))
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_INVAL,
			        "output %s and input %s overlap (the same "
			        "directory, or one inside the other): choose "
			        "an "
			        "output outside the input",
			        out, inputs[i]);
	clean_leftovers(d);
	/* The output is renamed into place at the end: a link there would
	 * fail only then (after the work), or with --force be replaced
	 * itself. */
	if (lstat(d->out, &st) == 0 && S_ISLNK(st.st_mode))
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_EXISTS,
		        "%s is a symbolic link: give the directory "
		        "it points to, or another name",
		        out);
	if (stat(d->out, &st) != 0) {
		if (errno == ENOENT)
			return OGM_OK;
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", out,
		                      strerror(errno));
	}
	if (!S_ISDIR(st.st_mode))
		return ogm_errmsg_set(msg, len, OGM_ERR_EXISTS,
		                      "%s exists and is not a directory", out);
	if (empty_dir(d->out))
		return OGM_OK; /* rename() replaces an empty directory */
	if (!replace)
		return ogm_errmsg_set(msg, len, OGM_ERR_EXISTS,
		                      "%s exists and is not empty (use --force "
		                      "to replace it)",
		                      out);
	if (!marker_is(d->out, command, &pid))
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_EXISTS,
		        "%s was not written by `ogm %s` (no " OGM_OUTDIR_MARKER
		        " of it): --force replaces only an earlier output of "
		        "the same command; remove it yourself or choose "
		        "another output",
		        out, command);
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
	if (write_marker(d->tmp, d->command[0] ? d->command : "?") != OGM_OK)
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", d->tmp,
		                      strerror(errno));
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
