/* lock.c - one writer per dataset (see lock.h) */
#include "files/lock.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
#include "util/log.h"

struct lock {
	int fd;        /* -1: nothing held (read-only dataset) */
	int exclusive; /* wrote its name into the file */
};

/* "pid 123 (ogm capture) since 2026-12-17T19:40:00Z", from the file. */
static void holder(int fd, char *buf, size_t cap)
{
	char text[256] = "";
	ssize_t n = pread(fd, text, sizeof text - 1, 0);
	long pid = 0;
	char cmd[64] = "?", since[64] = "?";

	text[n > 0 ? n : 0] = 0;
	if (sscanf(text, "pid %ld\ncommand %63[^\n]\nsince %63[^\n]", &pid, cmd,
	           since) >= 1)
		snprintf(buf, cap, "PID %ld (ogm %s, started %s)", pid, cmd,
		         since);
	else /* shared holders do not write their names */
		snprintf(buf, cap, "another process reading it");
}

/* Our own line in the file: who holds it, for the message of the next. */
static void write_holder(int fd, const char *command)
{
	char text[256], since[32];
	time_t now = time(NULL);
	struct tm tm;

	strftime(since, sizeof since, "%Y-%m-%dT%H:%M:%SZ",
	         gmtime_r(&now, &tm));
	int n = snprintf(text, sizeof text, "pid %ld\ncommand %s\nsince %s\n",
	                 (long)getpid(), command, since);
	if (ftruncate(fd, 0) == 0 && n > 0)
		(void)!pwrite(fd, text, (size_t)n, 0);
}

int lock_take(const char *dir, const char *command, int exclusive,
              struct lock **out, char *msg, size_t len)
{
	char path[PATH_MAX], who[160];
	struct stat st;
	struct lock *l;
	int fd;

	*out = NULL;
	if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode))
		return ogm_errmsg_set(msg, len, OGM_ERR_NOT_FOUND,
		                      "%s: not a directory", dir);
	if (snprintf(path, sizeof path, "%s/" LOCK_FILE, dir) >=
	    (int)sizeof path)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: path too long", dir);
	if (!(l = calloc(1, sizeof *l)))
		return OGM_ERR_NOMEM;
	/* A reader never creates the file (it writes nothing into what it
	 * reads): without one, no writer is at work, since a writer creates
	 * it before it writes anything. */
	fd = exclusive ? open(path, O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW,
	                      0644)
	               : open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
	if (fd < 0 && !exclusive &&
	    (errno == ENOENT || errno == EACCES || errno == EROFS)) {
		l->fd = -1; /* nothing to share, or a read-only dataset */
		*out = l;
		return OGM_OK;
	}
	if (fd < 0) {
		free(l);
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", path,
		                      strerror(errno));
	}
	if (flock(fd, (exclusive ? LOCK_EX : LOCK_SH) | LOCK_NB) != 0) {
		int e = errno;
		holder(fd, who, sizeof who);
		close(fd);
		free(l);
		if (e == EWOULDBLOCK)
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_BUSY,
			        "%s is in use by %s; wait for it to finish (or "
			        "stop it) and try again",
			        dir, who);
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: lock: %s",
		                      path, strerror(e));
	}
	if (exclusive) {
		struct stat fs;
		if (fstat(fd, &fs) == 0 && fs.st_size > 0) {
			holder(fd, who, sizeof who);
			log_info("%s: the lock of %s is stale (that process is "
			         "gone); taking it over",
			         dir, who);
		}
		write_holder(fd, command);
	}
	l->fd = fd;
	l->exclusive = exclusive;
	*out = l;
	return OGM_OK;
}

void lock_release(struct lock *l)
{
	if (!l)
		return;
	if (l->fd >= 0) {
		/* a writer leaves the file empty: a name left in it is
		 * then always one of a process that died holding it */
		if (l->exclusive)
			(void)!ftruncate(l->fd, 0);
		close(l->fd);
	}
	free(l);
}
