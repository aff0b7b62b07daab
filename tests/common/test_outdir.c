/* test_outdir.c - output directories never touch their inputs or foreign data
 *
 * Against the real filesystem in a scratch directory: overlap of OUT with
 * an input in every shape (equal, inside, containing, through a symlink,
 * through `..`, a trailing slash, a name that only shares a prefix),
 * --force only over an earlier output of the same command (its marker),
 * the leftovers of a killed run (its temporary directory, the old OUT
 * it had moved aside) cleaned up or put back by the next run, OUT given
 * with trailing slashes (written next to it, not inside), and OUT a
 * symbolic link (refused before any work: the final rename would fail or
 * replace the link). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/outdir.h"
#include "ogm_err.h"
#include "../check.h"

static char root[] = "/tmp/test_outdir_XXXXXX";
static char msg[1024];

static const char *at(const char *rel)
{
	static char buf[8][PATH_MAX];
	static int k;
	char *b = buf[k++ % 8];
	snprintf(b, PATH_MAX, "%s/%s", root, rel);
	return b;
}

static void put(const char *rel, const char *text)
{
	FILE *f = fopen(at(rel), "w");
	CHECK(f != NULL);
	if (f) {
		fputs(text, f);
		fclose(f);
	}
}

static int exists(const char *rel)
{
	return access(at(rel), F_OK) == 0;
}

/* check OUT against the one input IN; returns the error code */
static int check1(const char *cmd, const char *out, const char *in, int replace)
{
	struct ogm_outdir d;
	msg[0] = 0;
	return ogm_outdir_check(&d, cmd, out, &in, 1, replace, msg, sizeof msg);
}

/* A whole run of cmd writing OUT with one file. */
static int write_out(const char *cmd, const char *out, int replace)
{
	struct ogm_outdir d;
	char f[PATH_MAX + 16];
	int err = ogm_outdir_check(&d, cmd, out, NULL, 0, replace, msg,
	                           sizeof msg);
	if (!err)
		err = ogm_outdir_create(&d, NULL, msg, sizeof msg);
	if (!err) {
		snprintf(f, sizeof f, "%s/result", d.tmp);
		FILE *fp = fopen(f, "w");
		if (fp) {
			fputs(cmd, fp);
			fclose(fp);
		}
		err = ogm_outdir_commit(&d, msg, sizeof msg);
	}
	ogm_outdir_abort(&d);
	return err;
}

static long dead_pid(void)
{
	pid_t p = fork();
	if (p == 0)
		_exit(0);
	waitpid(p, NULL, 0);
	return p;
}

static void test_overlap(void)
{
	mkdir(at("in"), 0755);
	mkdir(at("in/sub"), 0755);
	put("in/data.exr", "precious");
	mkdir(at("in2"), 0755);
	symlink(at("in"), at("link"));
	const struct {
		const char *out, *in;
		int overlap;
	} cases[] = {
	        {"in", "in", 1},         {"in/", "in", 1},
	        {"in/sub", "in", 1},     {"in/new", "in", 1},
	        {"in/sub/new", "in", 1}, {"in/../in", "in", 1},
	        {"link", "in", 1},       {"link/new", "in", 1},
	        {"in", "link", 1},       {"in/sub", "link/sub", 1},
	        {"", "in/sub", 1}, /* root itself contains the input */
	        {"in2", "in", 0},        {"in2/new", "in", 0},
	        {"other", "in", 0},      {"in/sub", "in2", 0},
	};
	for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
		char out[PATH_MAX], in[PATH_MAX];
		snprintf(out, sizeof out, "%s%s%s", root,
		         cases[i].out[0] ? "/" : "", cases[i].out);
		snprintf(in, sizeof in, "%s/%s", root, cases[i].in);
		for (int replace = 0; replace < 2; replace++) {
			int err = check1("separate", out, in, replace);
			if (cases[i].overlap) {
				CHECK(err == OGM_ERR_INVAL, "%s vs %s: %s",
				      cases[i].out, cases[i].in,
				      ogm_errname(err));
				CHECK(strstr(msg, "overlap") != NULL, "%s",
				      msg);
			} else {
				CHECK(err != OGM_ERR_INVAL, "%s vs %s: %s",
				      cases[i].out, cases[i].in, msg);
			}
			CHECK(ogm_outdir_overlaps(in, out) == cases[i].overlap,
			      "%s vs %s", cases[i].out, cases[i].in);
		}
	}
	/* relative paths resolve against the working directory */
	char cwd[PATH_MAX];
	CHECK(getcwd(cwd, sizeof cwd) != NULL);
	CHECK_EQ(chdir(root), 0);
	CHECK_EQ(check1("separate", "in/sub/..", "in", 1), OGM_ERR_INVAL);
	CHECK_EQ(check1("separate", "./in", at("in"), 1), OGM_ERR_INVAL);
	CHECK_EQ(check1("separate", ".", "in", 1), OGM_ERR_INVAL);
	CHECK_EQ(chdir(cwd), 0);
	/* the input is untouched by all of it */
	FILE *f = fopen(at("in/data.exr"), "r");
	char b[16] = {0};
	CHECK(f && fgets(b, sizeof b, f) && !strcmp(b, "precious"));
	if (f)
		fclose(f);
}

static void test_names(void)
{
	/* not UTF-8: refused up front, the name shown escaped */
	CHECK_EQ(check1("separate", at("caf\xe9"), at("in"), 0), OGM_ERR_INVAL);
	CHECK(strstr(msg, "caf\\xe9: the name is not valid UTF-8") != NULL,
	      "%s", msg);
	CHECK_EQ(check1("separate", at("out"), at("in\xff"), 0), OGM_ERR_INVAL);
	CHECK(strstr(msg, "in\\xff: the name is not valid UTF-8") != NULL, "%s",
	      msg);
	/* UTF-8 names are names like any other */
	CHECK_EQ(check1("separate", at("caf\xc3\xa9"), at("in"), 0), OGM_OK);
	CHECK(!exists("caf\xc3\xa9"));
}

static void test_force(void)
{
	/* a foreign non-empty directory: refused, with and without force */
	mkdir(at("mine"), 0755);
	put("mine/notes.txt", "user's");
	CHECK_EQ(write_out("separate", at("mine"), 0), OGM_ERR_EXISTS);
	CHECK_EQ(write_out("separate", at("mine"), 1), OGM_ERR_EXISTS);
	CHECK(strstr(msg, "was not written by `ogm separate`") != NULL, "%s",
	      msg);
	CHECK(exists("mine/notes.txt"));
	/* an earlier output of the same command: force replaces it */
	CHECK_EQ(write_out("separate", at("res"), 0), OGM_OK);
	CHECK(exists("res/" OGM_OUTDIR_MARKER));
	CHECK_EQ(write_out("separate", at("res"), 0), OGM_ERR_EXISTS);
	CHECK_EQ(write_out("separate", at("res"), 1), OGM_OK);
	/* ... but not another command's */
	CHECK_EQ(write_out("report", at("res"), 1), OGM_ERR_EXISTS);
	CHECK(exists("res/result"));
	/* a file where the directory would go */
	put("afile", "x");
	CHECK_EQ(write_out("separate", at("afile"), 1), OGM_ERR_EXISTS);
}

static void test_leftovers(void)
{
	char path[PATH_MAX + 64];
	/* a killed run's temporary directory: removed by the next run */
	pid_t p = fork();
	if (p == 0) {
		struct ogm_outdir d;
		char m[256];
		if (ogm_outdir_check(&d, "evaluate", at("ev"), NULL, 0, 0, m,
		                     sizeof m) ||
		    ogm_outdir_create(&d, NULL, m, sizeof m))
			_exit(1);
		_exit(0); /* "killed": no commit, no abort */
	}
	int st;
	waitpid(p, &st, 0);
	CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 0);
	snprintf(path, sizeof path, "ls -d %s/ev.tmp-* >/dev/null 2>&1", root);
	CHECK_EQ(system(path), 0);
	/* killed before its marker was written, or complete: empty */
	mkdir(at("ev.tmp-early"), 0755);
	mkdir(at("ev.tmp-early2"), 0755);
	put("ev.tmp-early2/" OGM_OUTDIR_MARKER, "");
	/* another command's and a live process's leftovers stay */
	mkdir(at("ev.tmp-other"), 0755);
	put("ev.tmp-other/" OGM_OUTDIR_MARKER, "ogm report\npid 1\n");
	mkdir(at("ev.tmp-live"), 0755);
	snprintf(path, sizeof path, "ogm evaluate\npid %ld\n", (long)getpid());
	put("ev.tmp-live/" OGM_OUTDIR_MARKER, path);
	CHECK_EQ(write_out("evaluate", at("ev"), 0), OGM_OK);
	snprintf(path, sizeof path,
	         "test $(ls -d %s/ev.tmp-* | wc -l) -eq 2 && "
	         "test -d %s/ev.tmp-other && test -d %s/ev.tmp-live",
	         root, root, root);
	CHECK_EQ(system(path), 0);
	CHECK(!exists("ev.tmp-early"));
	CHECK(!exists("ev.tmp-early2"));

	/* killed between moving the old OUT aside and renaming the new one
	 * in: the old OUT is the last complete output and comes back */
	CHECK_EQ(write_out("analyze", at("an"), 0), OGM_OK);
	snprintf(path, sizeof path, "%s/an.old-%ld", root, dead_pid());
	CHECK_EQ(rename(at("an"), path), 0);
	CHECK_EQ(check1("analyze", at("an"), NULL, 1), OGM_OK);
	CHECK(exists("an/result"));
	CHECK(access(path, F_OK) != 0);
	/* ... and when the new one made it, the old one is removed */
	CHECK_EQ(write_out("analyze", at("an2"), 0), OGM_OK);
	CHECK_EQ(write_out("analyze", at("an3"), 0), OGM_OK);
	snprintf(path, sizeof path, "%s/an2.old-%ld", root, dead_pid());
	CHECK_EQ(rename(at("an3"), path), 0);
	CHECK_EQ(write_out("analyze", at("an2"), 1), OGM_OK);
	CHECK(access(path, F_OK) != 0);
}

/* "OUT/" is OUT; a link as OUT is refused and left as it was. */
static void test_spelling(void)
{
	char f[PATH_MAX];
	struct stat st;

	CHECK(write_out("separate", at("slash/"), 0) == OGM_OK);
	CHECK(exists("slash/result"));
	mkdir(at("empty"), 0755);
	CHECK(write_out("separate", at("empty//"), 0) == OGM_OK);
	CHECK(exists("empty/result"));
	/* a second time: only with --force, over its own output */
	CHECK(write_out("separate", at("slash/"), 0) == OGM_ERR_EXISTS);
	CHECK(write_out("separate", at("slash/"), 1) == OGM_OK);
	CHECK(!exists("slash.old-0") && exists("slash/result"));

	mkdir(at("target"), 0755);
	symlink(at("target"), at("dirlink"));
	symlink(at("nowhere"), at("dangling"));
	symlink(at("slash"), at("outlink"));
	const char *links[] = {"dirlink", "dirlink/", "dangling", "outlink"};
	for (size_t i = 0; i < sizeof links / sizeof links[0]; i++) {
		CHECK(write_out("separate", at(links[i]), 1) == OGM_ERR_EXISTS);
		CHECK(strstr(msg, "symbolic link") != NULL);
	}
	CHECK(lstat(at("dirlink"), &st) == 0 && S_ISLNK(st.st_mode));
	CHECK(lstat(at("outlink"), &st) == 0 && S_ISLNK(st.st_mode));
	CHECK(!exists("target/result") && !exists("nowhere"));
	snprintf(f, sizeof f, "%s", at("slash/result"));
	CHECK(access(f, F_OK) == 0);
}

int main(void)
{
	CHECK(mkdtemp(root) != NULL);
	test_overlap();
	test_force();
	test_names();
	test_leftovers();
	test_spelling();
	char cmd[PATH_MAX + 16];
	snprintf(cmd, sizeof cmd, "rm -rf %s", root);
	if (system(cmd) != 0)
		fprintf(stderr, "cleanup of %s failed\n", root);
	return check_report();
}
