/* claim.c - a capture's dataset directory: checked, created, locked
 *
 * See claim.h. This is the one place that decides what in a directory is
 * ogm's own: an entry counts as ours only when it has a name a capture
 * writes, in the place a capture writes it (a lock file, plan.yaml, the
 * journal, dark/e<us>.exr, hdr/<pass>/..., raw/<pass>/..., temporary
 * names of those), so a user's file is never taken for a leftover and
 * removed.
 */
#include "acquire/claim.h"

#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "common/errmsg.h"
#include "common/outdir.h" // ogm_outdir_overlaps
#include "files/lock.h"
#include "ogm_err.h"
#include "rig/plan.h" // plan_pass_name
#include "util/log.h"

#define JOURNAL_MAGIC "ogm-capture-journal 1"

struct claim {
	char dir[PATH_MAX]; /* without trailing slashes */
	char top[PATH_MAX]; /* the highest directory the claim created */
	struct lock *lock;
	int created; /* the claim made dir itself */
	int fresh;   /* a new dataset: removed on release unless kept */
	int kept;
};

/* What a directory is to a capture. */
enum kind {
	ABSENT,    /* does not exist */
	NOT_DIR,   /* exists and is no directory */
	EMPTY,     /* no entries but a lock file */
	UNSTARTED, /* only ogm's files and nothing recorded: a killed start */
	DATASET,   /* a capture journal with records */
	FOREIGN,   /* anything else: the user's */
};

/* The state of dir's journal. */
enum journal {
	J_NONE,    /* no journal */
	J_EMPTY,   /* ours, nothing recorded */
	J_RECORDS, /* ours, with records */
	J_OTHER,   /* unreadable or not a capture journal */
};

/* Where in a dataset an entry is. */
enum level { TOP, DARK, PASSES, PASS };

static enum journal journal_state(const char *dir)
{
	char path[PATH_MAX + 16], *line = NULL;
	size_t cap = 0;
	enum journal st = J_EMPTY;
	FILE *f;

	snprintf(path, sizeof path, "%s/journal", dir);
	f = fopen(path, "r");
	if (!f)
		return errno == ENOENT ? J_NONE : J_OTHER;
	if (getline(&line, &cap, f) < 0 ||
	    strncmp(line, JOURNAL_MAGIC, strlen(JOURNAL_MAGIC)))
		st = J_OTHER;
	/* The start writes only "created"; "torn" marks a cut line. Any
	 * other line (even one we do not know) is a record. */
	while (st == J_EMPTY && getline(&line, &cap, f) >= 0)
		if (strncmp(line, "created ", 8) && strcmp(line, "torn\n") &&
		    strcmp(line, "\n"))
			st = J_RECORDS;
	free(line);
	fclose(f);
	return st;
}

/* name is BASE.tmp.XXXXXX (the atomic writers' temporary name, mkstemp's
 * letters and digits) or plan.yaml.tmp (plan_save's): BASE into base. */
static int tmp_base(const char *name, char *base, size_t cap)
{
	size_t n = strlen(name);

	if (!strcmp(name, "plan.yaml.tmp")) {
		snprintf(base, cap, "plan.yaml");
		return 1;
	}
	if (n < 12 || strncmp(name + n - 11, ".tmp.", 5) || n - 11 >= cap)
		return 0;
	for (size_t i = n - 6; i < n; i++)
		if (!((name[i] >= '0' && name[i] <= '9') ||
		      (name[i] >= 'a' && name[i] <= 'z') ||
		      (name[i] >= 'A' && name[i] <= 'Z')))
			return 0;
	memcpy(base, name, n - 11);
	base[n - 11] = 0;
	return 1;
}

static int digits(const char *s, size_t n)
{
	for (size_t i = 0; i < n; i++)
		if (s[i] < '0' || s[i] > '9')
			return 0;
	return n > 0;
}

/* A file name a capture gives a file at this level. */
static int our_file(const char *name, enum level lv)
{
	size_t n = strlen(name);

	switch (lv) {
	case TOP:
		return !strcmp(name, LOCK_FILE) || !strcmp(name, "plan.yaml") ||
		       !strcmp(name, "journal") ||
		       !strcmp(name, "manifest.json");
	case DARK: /* e<us>.exr */
		return n > 5 && name[0] == 'e' && digits(name + 1, n - 5) &&
		       !strcmp(name + n - 4, ".exr");
	case PASS: /* tTTT_pPPP.exr (dataset_filename), directions.csv */
		return !strcmp(name, "directions.csv") ||
		       (n == 13 && name[0] == 't' && digits(name + 1, 3) &&
		        !strncmp(name + 4, "_p", 2) && digits(name + 6, 3) &&
		        !strcmp(name + 9, ".exr"));
	case PASSES:
		return 0;
	}
	return 0;
}

/* 1 if the entry is ours; for a directory *sub is its level. */
static int ours(const char *name, enum level lv, int is_dir, enum level *sub)
{
	char base[NAME_MAX + 1];

	if (!is_dir)
		return our_file(name, lv) ||
		       (tmp_base(name, base, sizeof base) &&
		        strcmp(base, LOCK_FILE) && our_file(base, lv));
	if (lv == TOP && !strcmp(name, "dark")) {
		*sub = DARK;
		return 1;
	}
	if (lv == TOP &&
	    (!strcmp(name, "hdr") || !strcmp(name, "reflectance") ||
	     !strcmp(name, "raw"))) {
		*sub = PASSES;
		return 1;
	}
	if (lv == PASSES)
		for (int i = 0; i < PLAN_PASS_COUNT; i++)
			if (i != PLAN_PASS_DARK &&
			    !strcmp(name, plan_pass_name(i))) {
				*sub = PASS;
				return 1;
			}
	return 0;
}

/* 1 if everything in the directory path (at level lv) is ours. With rm
 * what is ours is removed (but the lock file: see claim_release); with
 * tmp_only only temporary files are, and *count counts them. Symbolic
 * links and other special files are never ours. */
static int sweep(const char *path, enum level lv, int rm, int tmp_only,
                 int *count)
{
	DIR *d = opendir(path);
	struct dirent *e;
	int all = 1;

	if (!d)
		return 0;
	while ((e = readdir(d))) {
		char sub[PATH_MAX], base[NAME_MAX + 1];
		struct stat st;
		enum level next = TOP;
		if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
			continue;
		if (snprintf(sub, sizeof sub, "%s/%s", path, e->d_name) >=
		            (int)sizeof sub ||
		    lstat(sub, &st) ||
		    (!S_ISDIR(st.st_mode) && !S_ISREG(st.st_mode)) ||
		    !ours(e->d_name, lv, S_ISDIR(st.st_mode), &next)) {
			all = 0;
			continue;
		}
		if (S_ISDIR(st.st_mode)) {
			if (!sweep(sub, next, rm, tmp_only, count))
				all = 0;
			else if (rm && !tmp_only && rmdir(sub))
				all = 0;
		} else if (tmp_only) {
			if (tmp_base(e->d_name, base, sizeof base) &&
			    !unlink(sub))
				++*count;
		} else if (rm && strcmp(e->d_name, LOCK_FILE) && unlink(sub)) {
			all = 0;
		}
	}
	closedir(d);
	return all;
}

/* 1 if dir has no entry but (perhaps) a lock file. */
static int only_lock(const char *dir, int *has_lock)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	int only = 1;

	*has_lock = 0;
	if (!d)
		return 0;
	while ((e = readdir(d)))
		if (!strcmp(e->d_name, LOCK_FILE))
			*has_lock = 1;
		else if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
			only = 0;
	closedir(d);
	return only;
}

static enum kind classify(const char *dir, enum journal *js)
{
	struct stat st;
	int has_lock;

	*js = J_NONE;
	if (stat(dir, &st)) /* ENOTDIR: mkdir says which part is a file */
		return errno == ENOENT || errno == ENOTDIR ? ABSENT : FOREIGN;
	if (!S_ISDIR(st.st_mode))
		return NOT_DIR;
	*js = journal_state(dir);
	if (*js == J_RECORDS)
		return DATASET;
	if (*js == J_OTHER)
		return FOREIGN;
	if (only_lock(dir, &has_lock))
		return EMPTY;
	if (!sweep(dir, TOP, 0, 0, NULL))
		return FOREIGN;
	/* Without a journal only a lock file says a capture was here. */
	return *js == J_EMPTY || has_lock ? UNSTARTED : FOREIGN;
}

/* The refusal for a directory of kind k, or OGM_OK. */
static int refuse(const char *dir, enum kind k, enum journal js, int resume,
                  char *msg, size_t len)
{
	if (resume && (k == DATASET || (k == UNSTARTED && js == J_EMPTY)))
		return OGM_OK;
	if (resume && js == J_OTHER)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s/journal: not a capture journal", dir);
	if (resume)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_NOT_FOUND,
		        "%s/journal: %s (not a capture dataset?)%s%s", dir,
		        strerror(ENOENT),
		        k == UNSTARTED ? ": a capture stopped before it began; "
		                         "start it again with ogm capture -o "
		                       : "",
		        k == UNSTARTED ? dir : "");
	switch (k) {
	case ABSENT:
	case EMPTY:
	case UNSTARTED:
		return OGM_OK;
	case NOT_DIR:
		return ogm_errmsg_set(msg, len, OGM_ERR_EXISTS,
		                      "output %s exists and is not a directory "
		                      "(it was not changed)",
		                      dir);
	case DATASET:
		return ogm_errmsg_set(msg, len, OGM_ERR_EXISTS,
		                      "%s is already a capture dataset: use "
		                      "--resume %s, or another directory",
		                      dir, dir);
	case FOREIGN:
		break;
	}
	return ogm_errmsg_set(
	        msg, len, OGM_ERR_EXISTS,
	        "output %s is not empty and not a capture dataset "
	        "of ogm: a capture writes only into a new or "
	        "empty directory (nothing in it was changed)",
	        dir);
}

static int check_inputs(const char *dir, const char *const *in, size_t n,
                        char *msg, size_t len)
{
	for (size_t i = 0; i < n; i++)
		if (in[i] && in[i][0] && ogm_outdir_overlaps(dir, in[i]))
			return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
			                      "output %s is or contains %s, "
			                      "which the capture "
			                      "reads: choose a directory apart "
			                      "from its inputs",
			                      dir, in[i]);
	return OGM_OK;
}

int claim_check(const char *dir, int resume, const char *const *inputs,
                size_t ninputs, char *msg, size_t len)
{
	enum journal js;
	enum kind k;
	int err = check_inputs(dir, inputs, ninputs, msg, len);

	if (err)
		return err;
	k = classify(dir, &js);
	return refuse(dir, k, js, resume, msg, len);
}

/* mkdir -p of cl->dir; cl->top is the highest directory made.
 * OGM_ERR_EXISTS when cl->dir itself appeared meanwhile: another process
 * made it, and won. */
static int make_dir(struct claim *cl, char *msg, size_t len)
{
	char p[PATH_MAX];
	size_t n = strlen(cl->dir);

	memcpy(p, cl->dir, n + 1);
	for (size_t i = 1; i <= n; i++) {
		if (p[i] != '/' && p[i] != 0)
			continue;
		p[i] = 0;
		if (mkdir(p, 0777) == 0) {
			if (!cl->top[0])
				memcpy(cl->top, p, i + 1);
		} else if (errno != EEXIST || i == n) {
			int e = errno;
			if (e == EEXIST)
				return OGM_ERR_EXISTS;
			return ogm_errmsg_set(msg, len, OGM_ERR_IO,
			                      "cannot create %s: %s", p,
			                      strerror(e));
		}
		p[i] = i == n ? 0 : '/';
	}
	cl->created = 1;
	return OGM_OK;
}

/* rmdir of what make_dir made, from cl->dir up to cl->top; a directory
 * that is not empty (someone else's now) stays. */
static void remove_created(const struct claim *cl)
{
	char p[PATH_MAX];

	snprintf(p, sizeof p, "%s", cl->dir);
	while (cl->created && rmdir(p) == 0 && strcmp(p, cl->top)) {
		char *slash = strrchr(p, '/');
		if (!slash || slash == p)
			break;
		*slash = 0;
	}
}

/* 1 if a writer holds dir's lock now; only looks (nothing is written). */
static int held(const char *dir)
{
	char path[PATH_MAX + 16];
	int fd, busy = 0;

	snprintf(path, sizeof path, "%s/" LOCK_FILE, dir);
	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
	if (fd < 0)
		return 0;
	if (flock(fd, LOCK_SH | LOCK_NB) != 0)
		busy = errno == EWOULDBLOCK;
	close(fd); /* drops the probe's lock */
	return busy;
}

static int lock_dir(struct claim *cl, char *msg, size_t len)
{
	int err = lock_take(cl->dir, "capture", 1, &cl->lock, msg, len);

	if (err == OGM_ERR_BUSY) {
		/* A holder writes its name just after it took the lock: give
		 * it that moment, so the message can name it. */
		struct timespec ts = {0, 20000000};
		nanosleep(&ts, NULL);
		err = lock_take(cl->dir, "capture", 1, &cl->lock, msg, len);
	}
	return err;
}

static int take_new(struct claim *cl, char *msg, size_t len)
{
	enum journal js;
	enum kind k = classify(cl->dir, &js);
	int err = OGM_OK;

	if (k == ABSENT) {
		err = make_dir(cl, msg, len);
		if (err && err != OGM_ERR_EXISTS)
			return err;
		k = classify(cl->dir, &js);
	}
	/* A dataset being written: say by whom (lock_take's message; it
	 * writes nothing when it fails). */
	if (k == DATASET && held(cl->dir) &&
	    lock_dir(cl, msg, len) == OGM_ERR_BUSY)
		return OGM_ERR_BUSY;
	lock_release(cl->lock); /* the holder was just gone */
	cl->lock = NULL;
	err = refuse(cl->dir, k, js, 0, msg, len);
	if (!err)
		err = lock_dir(cl, msg, len);
	if (!err) { /* under the lock: what we saw still holds */
		k = classify(cl->dir, &js);
		err = refuse(cl->dir, k, js, 0, msg, len);
	}
	if (err) {
		remove_created(cl); /* only if still empty */
		return err;
	}
	if (k == UNSTARTED) {
		sweep(cl->dir, TOP, 1, 0, NULL);
		log_info("%s: removed the files of a capture that stopped "
		         "before it recorded anything",
		         cl->dir);
	}
	cl->fresh = 1;
	return OGM_OK;
}

static int take_resume(struct claim *cl, char *msg, size_t len)
{
	int n = 0, err = lock_dir(cl, msg, len);

	if (err)
		return err;
	sweep(cl->dir, TOP, 1, 1, &n);
	if (n)
		log_info("%s: removed %d temporary file%s a stopped run left",
		         cl->dir, n, n == 1 ? "" : "s");
	return OGM_OK;
}

int claim_take(const char *dir, int resume, const char *const *inputs,
               size_t ninputs, struct claim **out, char *msg, size_t len)
{
	struct claim *cl;
	size_t n = strlen(dir);
	int err;

	*out = NULL;
	if (!n || n >= sizeof cl->dir)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "output path empty or too long");
	/* A new dataset's kind is looked at by take_new (a dataset being
	 * written is refused naming its writer). */
	err = resume ? claim_check(dir, resume, inputs, ninputs, msg, len)
	             : check_inputs(dir, inputs, ninputs, msg, len);
	if (err)
		return err;
	if (!(cl = calloc(1, sizeof *cl)))
		return OGM_ERR_NOMEM;
	while (n > 1 && dir[n - 1] == '/')
		n--; /* "out/" is "out" */
	memcpy(cl->dir, dir, n);
	err = resume ? take_resume(cl, msg, len) : take_new(cl, msg, len);
	if (err) {
		lock_release(cl->lock);
		free(cl);
		return err;
	}
	*out = cl;
	return OGM_OK;
}

void claim_keep(struct claim *cl)
{
	if (cl)
		cl->kept = 1;
}

int claim_discards(const struct claim *cl)
{
	return cl && cl->fresh && !cl->kept;
}

void claim_release(struct claim *cl)
{
	int has_lock;

	if (!cl)
		return;
	/* Still holding the lock: nobody else is writing here. */
	if (claim_discards(cl) && sweep(cl->dir, TOP, 1, 0, NULL) &&
	    only_lock(cl->dir, &has_lock)) {
		char path[PATH_MAX + 16];
		snprintf(path, sizeof path, "%s/" LOCK_FILE, cl->dir);
		unlink(path);
		remove_created(cl);
	}
	lock_release(cl->lock);
	free(cl);
}
