/* test_lock.c - one writer per dataset, across real processes
 *
 * A forked child holds the lock the way a running capture does; the
 * parent's attempts must fail at once with the child's PID and command in
 * the message, readers must wait out a writer and vice versa, and once the
 * child is killed (SIGKILL: no cleanup) the lock is taken over. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "files/lock.h"
#include "ogm_err.h"
#include "../check.h"

static char dir[] = "/tmp/test_lock_XXXXXX";

/* A child that takes the lock, reports through the pipe, then sleeps. */
static pid_t holder(int exclusive)
{
	int p[2];
	char c = 0;
	CHECK_EQ(pipe(p), 0);
	pid_t pid = fork();
	if (pid == 0) {
		struct lock *l;
		char m[256];
		close(p[0]);
		c = lock_take(dir, "capture", exclusive, &l, m, sizeof m) ==
		                    OGM_OK
		            ? 'y'
		            : 'n';
		if (write(p[1], &c, 1) != 1)
			_exit(1);
		pause();
		_exit(0);
	}
	close(p[1]);
	CHECK_EQ(read(p[0], &c, 1), 1);
	CHECK_EQ(c, 'y');
	close(p[0]);
	return pid;
}

static void kill_child(pid_t pid)
{
	kill(pid, SIGKILL);
	waitpid(pid, NULL, 0);
}

int main(void)
{
	struct lock *l = NULL;
	char msg[512], want[64];
	CHECK(mkdtemp(dir) != NULL);

	/* a writer excludes writers and readers, naming itself */
	pid_t w = holder(1);
	snprintf(want, sizeof want, "in use by PID %ld (ogm capture, started ",
	         (long)w);
	CHECK_EQ(lock_take(dir, "capture", 1, &l, msg, sizeof msg),
	         OGM_ERR_BUSY);
	CHECK(strstr(msg, want) != NULL, "%s", msg);
	CHECK(l == NULL);
	CHECK_EQ(lock_take(dir, "separate", 0, &l, msg, sizeof msg),
	         OGM_ERR_BUSY);
	CHECK(strstr(msg, want) != NULL, "%s", msg);
	/* killed without cleanup: the lock is free and taken over */
	kill_child(w);
	CHECK_EQ(lock_take(dir, "capture", 1, &l, msg, sizeof msg), OGM_OK);
	lock_release(l);

	/* readers share; a writer waits for all of them */
	pid_t r = holder(0);
	CHECK_EQ(lock_take(dir, "evaluate", 0, &l, msg, sizeof msg), OGM_OK);
	lock_release(l);
	CHECK_EQ(lock_take(dir, "capture", 1, &l, msg, sizeof msg),
	         OGM_ERR_BUSY);
	CHECK(strstr(msg, "another process reading it") != NULL, "%s", msg);
	kill_child(r);
	CHECK_EQ(lock_take(dir, "capture", 1, &l, msg, sizeof msg), OGM_OK);
	/* within one process the same lock is not taken twice either: a
	 * second open file description conflicts like another process */
	struct lock *l2 = NULL;
	CHECK_EQ(lock_take(dir, "capture", 1, &l2, msg, sizeof msg),
	         OGM_ERR_BUSY);
	lock_release(l);

	/* not a directory, a symlinked lock file */
	CHECK_EQ(lock_take("/nonexistent/x", "capture", 1, &l, msg, sizeof msg),
	         OGM_ERR_NOT_FOUND);
	char lf[128], target[128];
	snprintf(lf, sizeof lf, "%s/" LOCK_FILE, dir);
	snprintf(target, sizeof target, "%s/elsewhere", dir);
	unlink(lf);
	CHECK_EQ(symlink(target, lf), 0);
	CHECK_EQ(lock_take(dir, "capture", 1, &l, msg, sizeof msg), OGM_ERR_IO);
	CHECK(access(target, F_OK) != 0); /* nothing created through it */
	unlink(lf);
	rmdir(dir);
	return check_report();
}
