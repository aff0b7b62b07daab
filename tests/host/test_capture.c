/* test_capture.c - `ogm capture` end to end against ogm-sim
 *
 *   test_capture MODE OGM_SIM OGM
 *
 * MODE default: the paper's default plan (648 directions x 6 exposures,
 *               dark + white + sample) at a 16 x 16 ROI, in virtual time.
 * MODE resume:  kill -9 at random moments, --resume until done; the
 *               dataset must equal an uninterrupted run's bit for bit
 *               (unless a frame was retaken).
 * MODE faults:  each injected HIL fault ends as promised (recovered, or
 *               stopped with the shutter closed and a clear message).
 * MODE bad:     bad plans, existing output, missing camera, Ctrl-C: a
 *               clear message, a non-zero exit, nothing moved/overwritten;
 *               and capture_run() itself: its error codes and the message
 *               it leaves in the caller's buffer.
 *
 * A measurement is never lost or silently wrong (docs/formats.md
 * "Guarantees"; each case prints "case NAME ok|FAILED"):
 * MODE outdir:    the output directory: a user's folder, one holding an
 *                 input (plan, rig file; through symlinks and ..) is
 *                 refused and left byte-identical.
 * MODE lock:      one writer per dataset, with real processes: a resume
 *                 or second capture while one runs fails at once naming
 *                 its PID, two at once into a new folder: one wins.
 * MODE repair:    a damaged dataset (HDR, white, reflectance, dark,
 *                 manifest: cut, flipped, deleted) is resumed into the
 *                 one an uninterrupted run writes.
 * MODE leftovers: temporary files and failed starts leave nothing a
 *                 later run trips on.
 * MODE text:      names and paths: UTF-8 or refused; no buffer cuts a
 *                 path; every manifest file has its size.
 */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "acquire/capture.h"
#include "cli/demo.h"
#include "common/exr.h"
#include "util/log.h"
#include "common/digest.h" // ogm_digest_file
#include "files/manifest.h"
#include "ogm_err.h"
#include "link/session.h"
#include "link/simlink.h"
#include "rig/plan.h"
#include "../check.h"

#define CAP_TEST_PATH 8192 /* paths the long-path cases build */

static const char *simbin, *ogmbin;
static char tmp[] = "/tmp/test_capture_XXXXXX";
static char out_text[65536]; /* stdout + stderr of the last run */

#define CHECK_HAS(text)                                                        \
	do {                                                                   \
		if (!strstr(out_text, text)) {                                 \
			printf("%s:%d: output lacks '%s':\n%s\n", __FILE__,    \
			       __LINE__, text, out_text);                      \
			check_failures++;                                      \
		}                                                              \
	} while (0)

/* ---- running ogm ----------------------------------------------------- */

/* Start ogm with args (NULL-terminated after the fixed ones), output to
 * the file outp. */
static pid_t spawn_to(const struct demo_sim *d, const char *const *args,
                      const char *outp)
{
	char spec[400];
	const char *argv[64];
	int n = 0;
	pid_t pid;

	snprintf(spec, sizeof spec, "sim:%s", d ? d->link : "/nonexistent");
	argv[n++] = ogmbin;
	argv[n++] = args[0];
	if (d) {
		argv[n++] = "--controller";
		argv[n++] = spec;
		argv[n++] = "--sim";
		argv[n++] = d->socket;
	}
	for (int i = 1; args[i] && n < 63; i++)
		argv[n++] = args[i];
	argv[n] = NULL;
	fflush(stdout);
	pid = fork();
	if (pid == 0) {
		int fd = open(outp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
		int nul = open("/dev/null", O_RDONLY);
		dup2(fd, 1);
		dup2(fd, 2);
		dup2(nul, 0); /* never a terminal: no prompts */
		execv(ogmbin, (char *const *)argv);
		_exit(127);
	}
	return pid;
}

/* ... to tmp/out (read_out() reads it). */
static pid_t spawn(const struct demo_sim *d, const char *const *args)
{
	char outp[600];

	snprintf(outp, sizeof outp, "%s/out", tmp);
	return spawn_to(d, args, outp);
}

static void read_out(void)
{
	char outp[600];
	FILE *f;
	size_t n = 0;

	snprintf(outp, sizeof outp, "%s/out", tmp);
	f = fopen(outp, "r");
	if (f) {
		/* The end matters (the summary): keep the last part. */
		fseek(f, 0, SEEK_END);
		long size = ftell(f);
		if (size > (long)sizeof out_text - 1)
			fseek(f, size - (long)sizeof out_text + 1, SEEK_SET);
		else
			rewind(f);
		n = fread(out_text, 1, sizeof out_text - 1, f);
		fclose(f);
	}
	out_text[n] = 0;
}

/* Run to the end; the exit status (or 128 + signal). */
static int run(const struct demo_sim *d, const char *const *args)
{
	int st;
	pid_t pid = spawn(d, args);

	waitpid(pid, &st, 0);
	read_out();
	return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

static unsigned stat_value(const char *key)
{
	const char *p = strstr(out_text, key);
	return p ? (unsigned)strtoul(p + strlen(key), NULL, 10) : 0;
}

static int start_sim(struct demo_sim *d)
{
	const char *extra[] = {"-W", "32", "-H", "32", NULL};
	int err = demo_sim_start(d, simbin, extra);

	CHECK_EQ(err, OGM_OK);
	return err;
}

/* The simulated rig's true state, once ogm has let go of the endpoint. */
static int plant(const struct demo_sim *d, struct sim_endpoint_plant *p)
{
	struct simlink *sl;
	int err = simlink_open(d->socket, &sl, NULL, 0);

	if (err)
		return err;
	err = simlink_plant(sl, p);
	simlink_free(sl);
	return err;
}

/* Write tmp/name; the returned path stays valid for 32 more calls. */
static const char *write_file(const char *name, const char *text)
{
	static char paths[32][600];
	static int k;
	char *path = paths[k++ % 32];
	FILE *f;

	snprintf(path, 600, "%s/%s", tmp, name);
	f = fopen(path, "w");
	fputs(text, f);
	fclose(f);
	return path;
}

/* ---- datasets ----------------------------------------------------------- */

static int count_lines(const char *path)
{
	FILE *f = fopen(path, "r");
	int n = 0, c;

	if (!f)
		return -1;
	while ((c = fgetc(f)) != EOF)
		n += c == '\n';
	fclose(f);
	return n;
}

/* Frames the last run retook (its log's "retaking" lines). */
static int count_retakes(void)
{
	int n = 0;

	for (const char *p = out_text; (p = strstr(p, ": retaking")); p++)
		n++;
	return n;
}

/* Mean of channel R of an EXR; NAN if unreadable or non-finite. */
static double exr_mean(const char *path, int *w)
{
	struct ogm_exr *img;
	double s = 0;
	int n;

	if (ogm_exr_read(path, &img, NULL, 0))
		return NAN;
	n = ogm_exr_width(img) * ogm_exr_height(img);
	*w = ogm_exr_width(img);
	const float *r = ogm_exr_plane_const(img, "R");
	for (int i = 0; i < n; i++)
		s += r[i];
	if (ogm_exr_check_finite(img, path, NULL, 0))
		s = NAN;
	ogm_exr_free(img);
	return s / n;
}

/* Two EXRs' float data bit for bit: same size, same channels in the same
 * order, every value's bits equal (memcmp: a NaN equals itself, -0 is not
 * +0). Returns the number of differing values, -1 if unreadable or the
 * layouts differ. */
static long exr_diff_bits(const char *pa, const char *pb)
{
	struct ogm_exr *x = NULL, *y = NULL;
	long diff = -1;

	if (ogm_exr_read(pa, &x, NULL, 0) || ogm_exr_read(pb, &y, NULL, 0))
		goto out;
	int n = ogm_exr_width(x) * ogm_exr_height(x);
	int nc = ogm_exr_channel_count(x);
	if (ogm_exr_width(x) != ogm_exr_width(y) ||
	    ogm_exr_height(x) != ogm_exr_height(y) ||
	    nc != ogm_exr_channel_count(y))
		goto out;
	diff = 0;
	for (int c = 0; c < nc; c++) {
		const char *name = ogm_exr_channel_name(x, c);
		if (strcmp(name, ogm_exr_channel_name(y, c))) {
			diff = -1;
			goto out;
		}
		const float *px = ogm_exr_plane_const(x, name);
		const float *py = ogm_exr_plane_const(y, name);
		for (int i = 0; i < n; i++)
			diff += memcmp(&px[i], &py[i], sizeof px[i]) != 0;
	}
out:
	ogm_exr_free(x);
	ogm_exr_free(y);
	return diff;
}

/* Two runs' datasets: same entries, same reached positions and
 * exposures, files present and matching their checksums. With exact,
 * every image file (HDR and reflectance) has the same checksum and the
 * same float data bit for bit; *differing counts the files that do not.
 * Returns the largest relative difference of the per-file means. */
static double compare_datasets(const char *a, const char *b, int exact,
                               int *differing)
{
	char pa[700], pb[700];
	struct manifest *ma = NULL, *mb = NULL;
	double worst = 0;

	snprintf(pa, sizeof pa, "%s/manifest.json", a);
	snprintf(pb, sizeof pb, "%s/manifest.json", b);
	CHECK_EQ(manifest_read(pa, &ma, NULL, 0), OGM_OK);
	CHECK_EQ(manifest_read(pb, &mb, NULL, 0), OGM_OK);
	if (!ma || !mb) {
		manifest_free(ma);
		manifest_free(mb);
		return 1e9;
	}
	CHECK_EQ(manifest_verify(ma, a, NULL, 0), OGM_OK);
	CHECK_EQ(manifest_verify(mb, b, NULL, 0), OGM_OK);
	CHECK_EQ(manifest_count(ma), manifest_count(mb));
	for (int i = 0; i < manifest_count(ma); i++) {
		const struct manifest_entry *ea = manifest_at(ma, i);
		const struct manifest_entry *eb =
		        manifest_find(mb, ea->pass, ea->theta_deg, ea->phi_deg);
		CHECK(eb != NULL);
		if (!eb)
			continue;
		CHECK_EQ(ea->nexposures, eb->nexposures);
		CHECK_EQ(ea->nfiles, eb->nfiles);
		CHECK(!memcmp(ea->position_steps, eb->position_steps,
		              sizeof ea->position_steps));
		for (int k = 0; k < ea->nexposures; k++)
			CHECK(ea->exposure_s[k] == eb->exposure_s[k]);
		for (int k = 0; k < ea->nfiles && k < eb->nfiles; k++) {
			int w1 = 0, w2 = 0;
			CHECK(!strcmp(ea->files[k].path, eb->files[k].path));
			snprintf(pa, sizeof pa, "%s/%s", a, ea->files[k].path);
			snprintf(pb, sizeof pb, "%s/%s", b, eb->files[k].path);
			double x = exr_mean(pa, &w1), y = exr_mean(pb, &w2);
			CHECK(isfinite(x) && isfinite(y) && w1 == w2);
			double rel = fabs(x - y) / fmax(fabs(x), 1e-30);
			if (!(rel <= worst))
				worst = rel;
			if (exact) {
				long bits = exr_diff_bits(pa, pb);
				int same = !strcmp(ea->files[k].sha256,
				                   eb->files[k].sha256);
				if (bits || !same) {
					printf("%s: %ld values differ, "
					       "checksums "
					       "%s\n",
					       ea->files[k].path, bits,
					       same ? "equal" : "differ");
					++*differing;
				}
			}
		}
	}
	manifest_free(ma);
	manifest_free(mb);
	return worst;
}

/* ---- modes -------------------------------------------------------------- */

static void mode_default(void)
{
	struct demo_sim d;
	char dir[600], path[700];
	const char *args[] = {"capture", "-y",    "--no-progress",
	                      "--roi",   "16x16", "-o",
	                      dir,       NULL};

	snprintf(dir, sizeof dir, "%s/default", tmp);
	if (start_sim(&d))
		return;
	struct timespec t0, t1;
	clock_gettime(CLOCK_MONOTONIC, &t0);
	CHECK_EQ(run(&d, args), 0);
	clock_gettime(CLOCK_MONOTONIC, &t1);
	CHECK_HAS("directions measured: 1296 (already done before: 0)");
	/* 648 x 2 passes x 6 + 6 darks, nothing retaken. */
	CHECK_EQ(stat_value("frames: "), 648 * 2 * 6 + 6);
	CHECK_EQ(stat_value("retaken: "), 0);
	/* Rig time: the exposures alone are 2 x 648 x 20.9475 s + darks. */
	{
		const char *p = strstr(out_text, "rig time ");
		double rig = p ? strtod(p + 9, NULL) : 0;
		double expo = (2 * 648 + 1) * 20.9475;
		CHECK(rig >= expo && rig < expo * 1.2);
		/* without a terminal, a progress line per minute of wall
		 * time (and the first and the last), not one per direction */
		double wall = (double)(t1.tv_sec - t0.tv_sec) +
		              (t1.tv_nsec - t0.tv_nsec) / 1e9;
		int lines = 0;
		for (const char *q = out_text; (q = strstr(q, ", ETA ")); q++)
			lines++;
		CHECK(lines >= 2 && lines <= 2 + (int)(wall / 60),
		      "%d progress lines in %.0f s", lines, wall);
		CHECK(strstr(out_text, "1295/1296 ") &&
		              strstr(out_text, "of rig time)"),
		      "no last progress line with its ETA");
		printf("default plan at 16x16: %.2f h rig time in %.1f s "
		       "wall\n",
		       rig / 3600,
		       (double)(t1.tv_sec - t0.tv_sec) +
		               (t1.tv_nsec - t0.tv_nsec) / 1e9);
	}
	snprintf(path, sizeof path, "%s/reflectance/sample/directions.csv",
	         dir);
	/* header + 648 rows: the pole is measured at each of the 8 azimuths */
	CHECK_EQ(count_lines(path), 1 + 648);
	snprintf(path, sizeof path, "%s/journal", dir);
	/* header, created, 6 darks, 1296 directions, 648 reflectance files,
	 * normalized, complete */
	CHECK_EQ(count_lines(path), 2 + 6 + 1296 + 648 + 2);
	{
		struct manifest *m = NULL;
		snprintf(path, sizeof path, "%s/manifest.json", dir);
		CHECK_EQ(manifest_read(path, &m, NULL, 0), OGM_OK);
		if (m) {
			CHECK_EQ(manifest_count(m), 1296);
			CHECK_EQ(manifest_verify(m, dir, NULL, 0), OGM_OK);
			const struct manifest_entry *e =
			        manifest_find(m, "sample", 15, 180);
			CHECK(e && e->nfiles == 2 && e->nexposures == 6);
			/* reached: light_el 15 deg = 667 steps */
			CHECK(e && e->position_steps[2] == 667 &&
			      e->position_steps[3] == 8000);
			manifest_free(m);
		}
	}
	/* Reflectance factors: finite; the red silk's specular peak at the
	 * mirror direction of the camera (15, 180) stands far above an
	 * off-specular direction, which is below the white plate's 0.99. */
	{
		int w = 0, w2 = 0;
		snprintf(path, sizeof path,
		         "%s/reflectance/sample/t015_p180.exr", dir);
		double peak = exr_mean(path, &w);
		snprintf(path, sizeof path,
		         "%s/reflectance/sample/t045_p090.exr", dir);
		double off = exr_mean(path, &w2);
		printf("reflectance factor R: %.4f at (15, 180), %.4f at (45, "
		       "90)\n",
		       peak, off);
		CHECK(w == 16 && w2 == 16);
		CHECK(off > 0.005 && off < 0.99);
		CHECK(peak > 3 * off);
	}
	/* The shutter is closed and nothing moves at the end. */
	{
		struct sim_endpoint_plant p;
		CHECK_EQ(plant(&d, &p), OGM_OK);
		CHECK_EQ(p.shutter_open_ppm, 0);
		CHECK_EQ(p.resets, 0);
	}
	demo_sim_stop(&d);
}

static const char small_plan[] = "sample: silk-red\n"
                                 "camera: {roi: [16, 16]}\n"
                                 "directions:\n"
                                 "  theta: {from: 10, to: 13}\n"
                                 "  phi: {from: 0, to: 270, step: 90}\n"
                                 "exposures: [1/400, 1/50, 0.8]\n";

static void mode_resume(void)
{
	struct demo_sim d;
	char ref[600], dir[600];
	const char *plan = write_file("small.yaml", small_plan);
	const char *args_ref[] = {"capture", "-y", "--no-progress", "-o", ref,
	                          plan,      NULL};
	const char *args[] = {"capture", "-y", "--no-progress", "-o", dir,
	                      plan,      NULL};
	const char *resume[] = {"capture",  "-y", "--no-progress",
	                        "--resume", dir,  NULL};
	unsigned seed = (unsigned)time(NULL);
	int kills = 0, runs = 0, rc = -1, retakes, differing = 0,
	    failed_runs = 0;
	char jp[700];

	snprintf(ref, sizeof ref, "%s/ref", tmp);
	snprintf(dir, sizeof dir, "%s/killed", tmp);
	if (start_sim(&d))
		return;
	CHECK_EQ(run(&d, args_ref), 0);
	retakes = count_retakes();
	snprintf(jp, sizeof jp, "%s/journal", ref);
	int total = count_lines(jp); /* a finished journal's lines */
	demo_sim_stop(&d);
	printf("resume: kill -9 seed %u\n", seed);
	srand(seed);
	if (start_sim(&d))
		return;
	snprintf(jp, sizeof jp, "%s/journal", dir);
	/* kill -9 at random points, then resume, until it finishes. A
	 * point is a random journal length (up to a third of what is left,
	 * so each run makes progress on any machine) plus a random 0-20 ms,
	 * so kills land between steps, inside them and at startup. */
	for (runs = 0; runs < 40; runs++) {
		int st, now = count_lines(jp);
		if (now < 0)
			now = 0;
		int target = now + rand() % ((total - now) / 3 + 1);
		/* Killed before the dataset existed: start afresh. */
		pid_t pid = spawn(&d, access(jp, F_OK) == 0 ? resume : args);
		pid_t ended = 0;
		while (!ended && count_lines(jp) < target) {
			ended = waitpid(pid, &st, WNOHANG);
			if (!ended)
				usleep(1000);
		}
		if (!ended) {
			usleep((useconds_t)(rand() % 20000));
			ended = waitpid(pid, &st, WNOHANG);
		}
		if (ended == pid) {
			read_out();
			retakes += count_retakes();
			rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
			if (rc == 0)
				break;
			/* kill -9 at any moment, then --resume continues:
			 * a run that fails on its own breaks that promise. */
			printf("run %d ended with %d:\n%s\n", runs, rc,
			       out_text);
			failed_runs++;
			continue;
		}
		if (kills >= 6) { /* enough kills: let it finish */
			waitpid(pid, &st, 0);
			read_out();
			retakes += count_retakes();
			rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
			break;
		}
		kill(pid, SIGKILL);
		waitpid(pid, &st, 0);
		read_out(); /* the log is on unbuffered stderr: complete */
		retakes += count_retakes();
		kills++;
	}
	CHECK_EQ(rc, 0);
	CHECK_EQ(failed_runs, 0);
	CHECK(kills >= 3);
	printf("resume: %d kills in %d runs\n", kills, runs + 1);
	/* ogm numbers each exposure by (pass, direction, exposure, retake)
	 * and ogm-sim seeds its noise by that number alone, so a resumed
	 * dataset is bit-identical to the uninterrupted one. A retake (a
	 * frame lost, late or stale, in any of the runs) legitimately
	 * changes that frame's number and so its noise: exactness is
	 * required of series without retakes only, the others are held to
	 * image means within 2 %. */
	double worst = compare_datasets(ref, dir, retakes == 0, &differing);
	printf("resume: %d retakes; largest relative difference of image "
	       "means %.4f; %s\n",
	       retakes, worst,
	       retakes ? "not compared bit for bit"
	               : "every HDR and reflectance file compared bit for bit");
	CHECK(worst < 0.02);
	CHECK_EQ(differing, 0);
	/* A finished dataset resumes to nothing more. */
	CHECK_EQ(run(&d, resume), 0);
	CHECK_HAS("directions measured: 0 (already done before: 32)");
	demo_sim_stop(&d);
}

/* One fault: the run's exit status and the counters it reports. */
static void one_fault(const char *fault, int want_rc, const char *counter,
                      const char *message, int pulse)
{
	struct demo_sim d;
	char dir[600];
	static int k;
	char text[512];
	snprintf(text, sizeof text, "%s%s",
	         pulse ? "" : "camera: {roi: [16, 16]}\n",
	         pulse ? "camera: {roi: [16, 16], trigger: pulse}\n" : "");
	strcat(text, small_plan + strlen("sample: silk-red\ncamera: {roi: "
	                                 "[16, 16]}\n"));
	const char *plan = write_file("fault.yaml", text);
	const char *args[] = {"capture", "-y", "--no-progress",
	                      "-o",      dir,  "--sim-fault",
	                      fault,     plan, NULL};
	int rc;

	snprintf(dir, sizeof dir, "%s/fault%d", tmp, k++);
	if (start_sim(&d))
		return;
	rc = run(&d, args);
	if (rc != want_rc)
		printf("fault '%s': exit %d, want %d:\n%s\n", fault, rc,
		       want_rc, out_text);
	CHECK_EQ(rc, want_rc);
	if (counter && stat_value(counter) < 1) {
		printf("fault '%s': %s 0:\n%s\n", fault, counter, out_text);
		check_failures++;
	}
	if (message)
		CHECK_HAS(message);
	if (want_rc == 0) {
		CHECK_HAS("directions measured: 32");
	} else {
		/* Stopped: shutter closed, and what was done is resumable. */
		struct sim_endpoint_plant p;
		CHECK_HAS("shutter closed");
		CHECK_HAS("--resume");
		CHECK_EQ(plant(&d, &p), OGM_OK);
		CHECK_EQ(p.shutter_open_ppm, 0);
	}
	demo_sim_stop(&d);
}

static void mode_faults(void)
{
	one_fault("on cmd trigger 20 link drop for 2s", 0,
	          "link reconnects: ", "reconnecting", 0);
	one_fault("on cmd trigger 20 reset", 0, "re-homings: ", "homing again",
	          0);
	one_fault("on cmd trigger 20 camera drop", 0, "retaken: ", "never came",
	          0);
	/* A stale exposure needs a camera that times itself (pulse). */
	one_fault("on cmd trigger 20 camera stale", 0, "retaken: ", "retaking",
	          1);
	one_fault("on cmd trigger 20 camera late 30s", 0, "retaken: ", NULL, 0);
	one_fault("on cmd trigger 20 host silent for 8s", 0,
	          "re-homings: ", "host silent", 0);
	one_fault("link corrupt 0.003 both", 0, NULL, "retransmits", 0);
	/* Unrecoverable: stopped with the shutter closed, resumable. */
	one_fault("shutter jam", 1, NULL, "shutter did not open", 0);
	one_fault("on cmd trigger 20 estop", 1, NULL, "emergency stop", 0);
}

/* Sum of the used exposures of one pass's manifest entries, seconds. */
static double pass_exposure_s(const char *dir, const char *pass)
{
	char path[700];
	struct manifest *m = NULL;
	double s = 0;

	snprintf(path, sizeof path, "%s/manifest.json", dir);
	if (manifest_read(path, &m, NULL, 0))
		return NAN;
	for (int i = 0; i < manifest_count(m); i++) {
		const struct manifest_entry *e = manifest_at(m, i);
		if (!strcmp(e->pass, pass))
			for (int k = 0; k < e->nexposures; k++)
				s += e->exposure_s[k];
	}
	manifest_free(m);
	return s;
}

/* The largest |R_adaptive - R_fixed| / sigma over every pixel and
 * channel of one direction, sigma the reflectance noise the rule allows
 * one run (docs/capture.md): sqrt((rate_max / (snr W_c) rho)^2 +
 * (R_c / snr)^2) (the sample's channel to floor = 1 of the pixel's
 * brightest, plus the white's own 1/snr), times sqrt(2) for two runs.
 * rate_max and W_c come from the fixed run's HDR images. NAN if a file
 * is unreadable or a pixel valid in one run is not in the other. */
static double adaptive_worst_sigma(const char *fixed, const char *adapt,
                                   const char *name, double snr)
{
	static const char *const ch[] = {"R", "G", "B"};
	char p[5][800];
	struct ogm_exr *x[5] = {NULL};
	double worst = NAN;

	snprintf(p[0], sizeof p[0], "%s/reflectance/sample/%s", fixed, name);
	snprintf(p[1], sizeof p[1], "%s/reflectance/sample/%s", adapt, name);
	snprintf(p[2], sizeof p[2], "%s/hdr/sample/%s", fixed, name);
	snprintf(p[3], sizeof p[3], "%s/hdr/white/%s", fixed, name);
	snprintf(p[4], sizeof p[4], "%s/hdr/sample/%s", adapt, name);
	for (int i = 0; i < 5; i++)
		if (ogm_exr_read(p[i], &x[i], NULL, 0))
			goto out;
	int n = ogm_exr_width(x[0]) * ogm_exr_height(x[0]);
	const float *ma = ogm_exr_plane_const(x[2], "mask");
	const float *mb = ogm_exr_plane_const(x[4], "mask");
	worst = 0;
	for (int i = 0; i < n; i++) {
		double rmax = 0;
		for (int c = 0; c < 3; c++)
			rmax = fmax(rmax, ogm_exr_plane_const(x[2], ch[c])[i]);
		if (!ma || !mb || ma[i] != mb[i]) {
			worst = NAN;
			goto out;
		}
		for (int c = 0; c < 3; c++) {
			double rf = ogm_exr_plane_const(x[0], ch[c])[i];
			double ra = ogm_exr_plane_const(x[1], ch[c])[i];
			double w = ogm_exr_plane_const(x[3], ch[c])[i];
			double sig = sqrt(2) *
			             hypot(rmax / (snr * w) * 0.99, rf / snr);
			double z = fabs(ra - rf) / sig;
			if (!(z <= worst))
				worst = z; /* NaN propagates */
		}
	}
out:
	for (int i = 0; i < 5; i++)
		ogm_exr_free(x[i]);
	return worst;
}

/* Adaptive bracketing on silk-red with the paper's six exposures and
 * SNR 100: at most half the fixed bracket's exposure time in the sample
 * pass, fewer frames, and every pixel's reflectance within the noise the
 * SNR target allows of the fixed bracket's. */
static void mode_adaptive(void)
{
	static const char plan[] = "sample: silk-red\n"
	                           "camera: {roi: [16, 16]}\n"
	                           "directions:\n"
	                           "  theta: {from: 10, to: 70, step: 20}\n"
	                           "  phi: {from: 0, to: 270, step: 90}\n";
	struct demo_sim d;
	char fixed[600], adapt[600];
	char text[600];
	snprintf(text, sizeof text,
	         "%sadaptive: {enabled: true, target_snr: 100}\n", plan);
	const char *pf = write_file("fixed.yaml", plan);
	const char *pa = write_file("adaptive.yaml", text);
	const char *af[] = {"capture", "-y", "--no-progress", "-o", fixed,
	                    pf,        NULL};
	const char *aa[] = {"capture", "-y", "--no-progress", "-o", adapt,
	                    pa,        NULL};
	double worst = 0, worst_z = 0;

	snprintf(fixed, sizeof fixed, "%s/fixed", tmp);
	snprintf(adapt, sizeof adapt, "%s/adaptive", tmp);
	if (start_sim(&d))
		return;
	CHECK_EQ(run(&d, af), 0);
	unsigned frames_fixed = stat_value("frames: ");
	CHECK_EQ(run(&d, aa), 0);
	unsigned frames_adapt = stat_value("frames: ");
	double ef = pass_exposure_s(fixed, "sample");
	double ea = pass_exposure_s(adapt, "sample");
	printf("adaptive: %u frames (fixed %u); sample pass exposure "
	       "%.2f s (fixed %.2f s): ratio %.3f\n",
	       frames_adapt, frames_fixed, ea, ef, ea / ef);
	/* 16 directions x the paper's bracket (20.9475 s) */
	CHECK(fabs(ef - 16 * 20.9475) < 1e-3);
	CHECK(ea <= 0.5 * ef);
	/* 32 metering shots are extra, and still fewer frames. */
	CHECK(frames_adapt < frames_fixed);
	for (int t = 10; t <= 70; t += 20)
		for (int ph = 0; ph <= 270; ph += 90) {
			char a[800], b[800], name[64];
			int w1, w2;
			snprintf(name, sizeof name, "t%03d_p%03d.exr", t, ph);
			snprintf(a, sizeof a, "%s/reflectance/sample/%s", fixed,
			         name);
			snprintf(b, sizeof b, "%s/reflectance/sample/%s", adapt,
			         name);
			double x = exr_mean(a, &w1), y = exr_mean(b, &w2);
			double rel = fabs(x - y) / fabs(x);
			CHECK(isfinite(rel));
			if (!(rel <= worst))
				worst = rel;
			double z =
			        adaptive_worst_sigma(fixed, adapt, name, 100);
			CHECK(isfinite(z));
			if (!(z <= worst_z))
				worst_z = z;
		}
	printf("adaptive: largest relative difference of reflectance means "
	       "%.4f; largest per-pixel difference %.2f sigma of the "
	       "target's noise\n",
	       worst, worst_z);
	CHECK(worst < 0.01);
	CHECK(worst_z < 5);
	demo_sim_stop(&d);
}

/* capture_run() on a session of its own: code, and message (in full). */
static int direct_run(const struct demo_sim *d, struct plan *plan,
                      const struct capture_opts *o, char *msg, size_t len)
{
	struct session_opts so = {0};
	struct capture_stats st;
	struct session s;
	char spec[400];
	int err;

	snprintf(spec, sizeof spec, "sim:%s", d->link);
	so.controller = spec;
	so.sim_endpoint = d->socket;
	memset(&s, 0, sizeof s);
	snprintf(msg, len, "(not set)");
	err = session_open(&s, &so, 1, msg, len);
	CHECK_EQ(err, OGM_OK);
	if (!err)
		err = plan_check(plan, &s.rig, 0, 0);
	if (!err)
		err = capture_run(&s, plan, o, &st, msg, len);
	session_close(&s);
	return err;
}

#define CHECK_MSG(msg, text)                                                   \
	do {                                                                   \
		if (!strstr(msg, text)) {                                      \
			printf("%s:%d: message lacks '%s': '%s'\n", __FILE__,  \
			       __LINE__, text, msg);                           \
			check_failures++;                                      \
		}                                                              \
	} while (0)

/* The message channel of capture_run: why it stopped, how the rig was
 * left, how to resume; empty after a complete run. */
static void mode_bad_direct(void)
{
	struct demo_sim d;
	struct plan plan;
	char dir[600], msg[1400], want[800];
	struct capture_opts o = {.yes = 1, .progress = 0, .dir = dir};

	if (start_sim(&d))
		return;
	CHECK_EQ(plan_defaults(&plan), OGM_OK);
	plan.roi_w = plan.roi_h = 16;
	plan.ndirs = 2; /* the first two of the default grid */
	plan.nexposures = 2;
	/* A camera that is not there. */
	snprintf(dir, sizeof dir, "%s/direct-nocam", tmp);
	snprintf(plan.camera, sizeof plan.camera, "v4l2:/dev/video77");
	CHECK_EQ(direct_run(&d, &plan, &o, msg, sizeof msg), OGM_ERR_NODEV);
	CHECK_MSG(msg, "capture stopped: cannot open camera v4l2:/dev/video77");
	CHECK_MSG(msg, "; shutter closed.");
	/* Nothing was recorded: nothing to resume, and nothing left. */
	snprintf(want, sizeof want,
	         "Nothing was recorded, so nothing is kept "
	         "in %s",
	         dir);
	CHECK_MSG(msg, want);
	CHECK(access(dir, F_OK) != 0);
	/* A resume of what is no dataset. */
	snprintf(plan.camera, sizeof plan.camera, "sim");
	o.resume = 1;
	o.dir = tmp;
	CHECK_EQ(direct_run(&d, &plan, &o, msg, sizeof msg), OGM_ERR_NOT_FOUND);
	CHECK_MSG(msg, "/journal: No such file or directory (not a capture "
	               "dataset?)");
	/* A fault the simulator does not know. */
	o.resume = 0;
	o.dir = dir;
	o.faults[0] = "no such fault";
	o.nfaults = 1;
	snprintf(dir, sizeof dir, "%s/direct-fault", tmp);
	CHECK(direct_run(&d, &plan, &o, msg, sizeof msg) != OGM_OK);
	CHECK_MSG(msg, "capture stopped: fault 'no such fault' refused: ");
	/* Complete: OGM_OK and no message. */
	o.nfaults = 0;
	snprintf(dir, sizeof dir, "%s/direct-ok", tmp);
	CHECK_EQ(direct_run(&d, &plan, &o, msg, sizeof msg), OGM_OK);
	CHECK_EQ(msg[0], 0);
	plan_clear(&plan);
	demo_sim_stop(&d);
}

static void mode_bad(void)
{
	struct demo_sim d;
	struct sim_endpoint_plant p0, p1;
	char dir[600], path[700];
	const char *bad = write_file("bad.yaml", "sample: x\n"
	                                         "camera: {uri: sim}\n"
	                                         "exposures: [1/400]\n"
	                                         "exposure_time: 3\n");
	const char *good = write_file("good.yaml", small_plan);

	snprintf(dir, sizeof dir, "%s/bad", tmp);
	if (start_sim(&d))
		return;
	CHECK_EQ(plant(&d, &p0), OGM_OK);
	/* Unknown key: file:line, exit 1, nothing moved. */
	{
		const char *a[] = {"capture", "-y", "-o", dir, bad, NULL};
		char want[700];
		CHECK_EQ(run(&d, a), 1);
		snprintf(want, sizeof want, "%s:4: unknown key 'exposure_time'",
		         bad);
		CHECK_HAS(want);
		CHECK(access(dir, F_OK) != 0);
	}
	/* --check with the same bad plan, and a good one. */
	{
		const char *a[] = {"capture", "--check", bad, NULL};
		const char *g[] = {"capture", "--check", "--offline", "-o",
		                   dir,       good,      NULL};
		const char *dev[] = {"capture",      "--check",
		                     "--controller", "sim:/nonexistent/link",
		                     "-o",           dir,
		                     good,           NULL};
		CHECK_EQ(run(NULL, a), 1);
		CHECK_EQ(run(NULL, g), 0);
		CHECK_HAS("plan ok: 16 directions x 3 exposures");
		CHECK(access(dir, F_OK) != 0);
		/* without --offline the devices are opened: none is an error */
		CHECK_EQ(run(NULL, dev), 1);
		CHECK_HAS("no controller at sim:/nonexistent/link");
		CHECK(access(dir, F_OK) != 0);
	}
	/* Unreachable direction (file:line), collision needs a rig file. */
	{
		const char *pl =
		        write_file("far.yaml", "directions:\n  - [10, 0]\n"
		                               "  - [88, 0]\n");
		const char *a[] = {"capture", "--check", pl, NULL};
		char want[700];
		CHECK_EQ(run(NULL, a), 1);
		snprintf(want, sizeof want, "%s:3: direction theta 88", pl);
		CHECK_HAS(want);
		const char *rig = write_file("rig.yaml", "collision_deg: 5\n");
		const char *pl2 =
		        write_file("near.yaml", "directions:\n  - [40, 0]\n"
		                                "  - [15, 0]\n");
		const char *b[] = {"capture", "--check", "--rig",
		                   rig,       pl2,       NULL};
		CHECK_EQ(run(NULL, b), 1);
		snprintf(want, sizeof want,
		         "%s:3: direction theta 15 phi 0: collides", pl2);
		CHECK_HAS(want);
		const char *r2 = write_file("badrig.yaml", "collision_deg: 5\n"
		                                           "axes:\n"
		                                           "  light_el: "
		                                           "{max_dg: 3}\n");
		const char *c[] = {"capture", "--check", "--rig",
		                   r2,        good,      NULL};
		CHECK_EQ(run(NULL, c), 1);
		snprintf(want, sizeof want, "%s:3: unknown key 'max_dg'", r2);
		CHECK_HAS(want);
	}
	/* A missing camera: refused before anything moves. */
	{
		const char *pl = write_file(
		        "nocam.yaml", "camera: {uri: \"v4l2:/dev/video77\", "
		                      "roi: [16, 16]}\n"
		                      "directions: [[10, 0]]\n");
		const char *a[] = {"capture", "-y", "-o", dir, pl, NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("cannot open camera v4l2:/dev/video77");
	}
	CHECK_EQ(plant(&d, &p1), OGM_OK);
	for (int i = 0; i < 5; i++)
		CHECK_EQ(p1.step_edges[i], p0.step_edges[i]);
	/* Ctrl-C mid-capture: stops safely, resumable; an existing dataset
	 * is never overwritten. */
	{
		char dir2[600];
		snprintf(dir2, sizeof dir2, "%s/intr", tmp);
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir2,
		                   good,      NULL};
		int st;
		pid_t pid = spawn(&d, a);
		/* Wait for the first finished direction, then SIGINT. */
		snprintf(path, sizeof path, "%s/journal", dir2);
		for (int i = 0; i < 3000 && count_lines(path) < 6; i++)
			usleep(2000);
		kill(pid, SIGINT);
		waitpid(pid, &st, 0);
		read_out();
		CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 130);
		CHECK_HAS("axes stopped, shutter closed, journal flushed");
		CHECK_EQ(plant(&d, &p1), OGM_OK);
		if (p1.shutter_open_ppm)
			printf("after Ctrl-C:\n%s\n", out_text);
		CHECK_EQ(p1.shutter_open_ppm, 0);
		/* Not overwritten: */
		int before = count_lines(path);
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("already a capture dataset");
		CHECK_EQ(count_lines(path), before);
		/* A damaged file is measured again on resume. */
		const char *r[] = {"capture",  "-y", "--no-progress",
		                   "--resume", dir2, NULL};
		CHECK_EQ(run(&d, r), 0);
		CHECK_HAS("directions measured: ");
		snprintf(path, sizeof path, "%s/hdr/sample/t010_p000.exr",
		         dir2);
		CHECK_EQ(truncate(path, 100), 0);
		/* Unfinish it: drop "normalized"/"complete" so resume works. */
		snprintf(path, sizeof path, "%s/journal", dir2);
		char cmd[1600];
		snprintf(cmd, sizeof cmd, "sed -i '$d' %s && sed -i '$d' %s",
		         path, path);
		CHECK_EQ(system(cmd), 0);
		CHECK_EQ(run(&d, r), 0);
		CHECK_HAS("directions measured: 1 (already done before: 31)");
		struct manifest *m = NULL;
		snprintf(path, sizeof path, "%s/manifest.json", dir2);
		CHECK_EQ(manifest_read(path, &m, NULL, 0), OGM_OK);
		if (m)
			CHECK_EQ(manifest_verify(m, dir2, NULL, 0), OGM_OK);
		manifest_free(m);
	}
	/* --resume of something that is no dataset. */
	{
		const char *a[] = {"capture", "--resume", tmp, NULL};
		CHECK_EQ(run(&d, a), 1);
	}
	/* A camera with non-linear (8-bit processed) output: refused with a
	 * clear message, not merged as if linear. */
	{
		struct demo_sim d8;
		const char *extra[] = {"-W", "32", "-H", "32", "--8bit", NULL};
		char dir8[600];
		snprintf(dir8, sizeof dir8, "%s/nonlinear", tmp);
		CHECK_EQ(demo_sim_start(&d8, simbin, extra), OGM_OK);
		const char *a[] = {"capture", "-y", "-o", dir8, good, NULL};
		CHECK_EQ(run(&d8, a), 1);
		CHECK_HAS("delivers non-linear 8-bit codes");
		demo_sim_stop(&d8);
	}
	demo_sim_stop(&d);
	mode_bad_direct();
}

/* ==== a measurement is never lost or silently wrong ====================
 *
 * The adversarial modes (ctest label "adversarial"): each case asserts the
 * exit status, the message, and that every input (the plan, the rig file,
 * a user's files, a dataset that is refused) is byte-identical after. A
 * case prints "case NAME: ok" or "FAILED", so a run against an older ogm
 * lists the cases it fails. */

static const char *case_name;
static int case_failures;

static void case_end(void)
{
	if (case_name)
		printf("case %-66s %s\n", case_name,
		       check_failures == case_failures ? "ok" : "FAILED");
	fflush(stdout);
	case_name = NULL;
}

static void case_begin(const char *name)
{
	case_end();
	case_name = name;
	case_failures = check_failures;
}

/* The whole of a small file (NUL-terminated, malloc'ed), NULL if absent. */
static char *slurp(const char *path)
{
	FILE *f = fopen(path, "rb");
	char *buf;
	long n;

	if (!f)
		return NULL;
	fseek(f, 0, SEEK_END);
	n = ftell(f);
	rewind(f);
	buf = malloc((size_t)n + 1);
	if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n)
		n = 0;
	if (buf)
		buf[n] = 0;
	fclose(f);
	return buf;
}

static void put(const char *path, const char *text)
{
	FILE *f = fopen(path, "w");

	CHECK(f != NULL, "%s", path);
	if (f) {
		fputs(text, f);
		fclose(f);
	}
}

/* ---- trees: every entry under a directory, for "nothing changed" ---- */

static char **tree_lines;
static size_t tree_n, tree_cap, tree_root;
static const char *tree_skip; /* "a,b": top-level names left out */

static int tree_add(const char *path, const struct stat *st, int flag,
                    struct FTW *ftw)
{
	char line[1400], what[600] = "dir", key[300];
	const char *rel = strlen(path) >= tree_root ? path + tree_root : "";

	(void)st;
	(void)ftw;
	snprintf(key, sizeof key, ",%s,", rel);
	if (rel[0] && strstr(tree_skip, key))
		return 0;
	if (flag == FTW_F && ogm_digest_file(path, what, NULL, 0))
		snprintf(what, sizeof what, "unreadable");
	if (flag == FTW_SL) {
		ssize_t n = readlink(path, what, sizeof what - 1);
		what[n > 0 ? n : 0] = 0;
	}
	snprintf(line, sizeof line, "%s %s\n", rel[0] ? rel : ".", what);
	if (tree_n == tree_cap) {
		tree_cap = tree_cap ? 2 * tree_cap : 64;
		tree_lines = realloc(tree_lines, tree_cap * sizeof *tree_lines);
	}
	tree_lines[tree_n++] = strdup(line);
	return 0;
}

static int cmp_lines(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Every entry under dir with its checksum (a file), "dir" or its target
 * (a symlink), sorted; skip: top-level names to leave out ("a,b").
 * "(absent)"
 * if dir does not exist. Caller frees. */
static char *tree_but(const char *dir, const char *skip)
{
	size_t len = 1;
	char *out;

	char skips[300];

	snprintf(skips, sizeof skips, ",%s,", skip ? skip : "");
	tree_n = 0;
	tree_root = strlen(dir) + 1;
	tree_skip = skips;
	if (nftw(dir, tree_add, 16, FTW_PHYS) != 0)
		return strdup("(absent)\n");
	if (tree_n)
		qsort(tree_lines, tree_n, sizeof *tree_lines, cmp_lines);
	for (size_t i = 0; i < tree_n; i++)
		len += strlen(tree_lines[i]);
	out = malloc(len);
	out[0] = 0;
	for (size_t i = 0; i < tree_n; i++) {
		strcat(out, tree_lines[i]);
		free(tree_lines[i]);
	}
	return out;
}

static char *tree(const char *dir)
{
	return tree_but(dir, NULL);
}

/* dir is what before says it was (and frees before). */
#define CHECK_TREE(before, dir) check_tree_((before), (dir), NULL, __LINE__)
#define CHECK_TREE_BUT(before, dir, skip)                                      \
	check_tree_((before), (dir), (skip), __LINE__)
static void check_tree_(char *before, const char *dir, const char *skip,
                        int line)
{
	char *after = tree_but(dir, skip);

	if (strcmp(before, after)) {
		printf("%s:%d: %s changed\nbefore:\n%safter:\n%s", __FILE__,
		       line, dir, before, after);
		check_failures++;
	}
	free(before);
	free(after);
}

/* The rig has not moved since p0. */
#define CHECK_STILL(d, p0) check_still_((d), (p0), __LINE__)
static void check_still_(const struct demo_sim *d,
                         const struct sim_endpoint_plant *p0, int line)
{
	struct sim_endpoint_plant p1;

	if (plant(d, &p1) != OGM_OK ||
	    memcmp(p1.step_edges, p0->step_edges, sizeof p1.step_edges)) {
		printf("%s:%d: the rig moved\n", __FILE__, line);
		check_failures++;
	}
}

/* ---- datasets ---------------------------------------------------------- */

static int last_line_is(const char *path, const char *want)
{
	char *text = slurp(path);
	size_t n = text ? strlen(text) : 0;
	int ok = 0;

	if (n && text[n - 1] == '\n') {
		text[--n] = 0;
		const char *nl = strrchr(text, '\n');
		ok = !strcmp(nl ? nl + 1 : text, want);
	}
	free(text);
	return ok;
}

/* dir is a complete dataset of entries captures: the manifest reads and
 * verifies (checksums and sizes), a file's size is right, each measured
 * pass's entry has its reflectance file, the journal ends with
 * "complete". */
/* The dark frames dir/dark/e<us>.exr (no temporary names). */
static int count_darks(const char *dir)
{
	char path[CAP_TEST_PATH];
	struct dirent *de;
	DIR *d;
	int n = 0;

	snprintf(path, sizeof path, "%s/dark", dir);
	if (!(d = opendir(path)))
		return 0;
	while ((de = readdir(d)))
		n += de->d_name[0] == 'e' && strstr(de->d_name, ".exr") &&
		     !strcmp(strstr(de->d_name, ".exr"), ".exr");
	closedir(d);
	return n;
}

#define CHECK_COMPLETE(dir, entries) check_complete_((dir), (entries), __LINE__)
static void check_complete_(const char *dir, int entries, int line)
{
	char path[CAP_TEST_PATH];
	struct manifest *m = NULL;
	int fails = check_failures;

	snprintf(path, sizeof path, "%s/manifest.json", dir);
	char why[512] = "";
	CHECK_EQ(manifest_read(path, &m, why, sizeof why), OGM_OK);
	if (m) {
		CHECK_EQ(manifest_count(m), entries);
		CHECK(manifest_verify(m, dir, why, sizeof why) == OGM_OK, "%s",
		      why);
		/* every dark frame in dark/ has its record (ogm verify) */
		CHECK_EQ(manifest_dark_count(m), count_darks(dir));
		for (int i = 0; i < manifest_count(m); i++) {
			const struct manifest_entry *e = manifest_at(m, i);
			int white = !strncmp(e->pass, "white", 5);
			CHECK(e->nfiles == (white ? 1 : 2),
			      "%s %g %g: %d files", e->pass, e->theta_deg,
			      e->phi_deg, e->nfiles);
			for (int k = 0; k < e->nfiles; k++) {
				struct stat st;
				snprintf(path, sizeof path, "%s/%s", dir,
				         e->files[k].path);
				/* that sizes are there: the "size" case */
				CHECK(stat(path, &st) == 0 &&
				              (e->files[k].size < 0 ||
				               e->files[k].size == st.st_size),
				      "%s: size %lld", e->files[k].path,
				      (long long)e->files[k].size);
			}
		}
		manifest_free(m);
	}
	snprintf(path, sizeof path, "%s/journal", dir);
	CHECK(last_line_is(path, "complete"));
	if (check_failures != fails)
		printf("%s:%d: %s is not a complete dataset\n", __FILE__, line,
		       dir);
}

static void copy_tree(const char *from, const char *to)
{
	char cmd[2000];

	snprintf(cmd, sizeof cmd, "rm -rf '%s' && cp -a '%s' '%s'", to, from,
	         to);
	CHECK_EQ(system(cmd), 0);
}

static void remove_tree(const char *dir)
{
	char cmd[1400];

	snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
	CHECK_EQ(system(cmd), 0);
}

/* Damage to a file: cut to 100 bytes, one byte in its middle inverted,
 * deleted. */
enum damage { CUT, FLIP, DELETE };

static void damage(const char *dir, const char *rel, enum damage how)
{
	char path[CAP_TEST_PATH];
	struct stat st;

	snprintf(path, sizeof path, "%s/%s", dir, rel);
	CHECK(stat(path, &st) == 0, "%s", path);
	if (how == CUT) {
		CHECK_EQ(truncate(path, 100), 0);
	} else if (how == DELETE) {
		CHECK_EQ(unlink(path), 0);
	} else {
		int fd = open(path, O_RDWR);
		unsigned char b = 0;
		CHECK(fd >= 0);
		if (fd < 0)
			return;
		CHECK_EQ(pread(fd, &b, 1, st.st_size / 2), 1);
		b ^= 0xff;
		CHECK_EQ(pwrite(fd, &b, 1, st.st_size / 2), 1);
		close(fd);
	}
}

static int start_sim_seed(struct demo_sim *d, const char *seed)
{
	const char *extra[] = {"-W", "32", "-H", "32", "--seed", seed, NULL};
	int err = demo_sim_start(d, simbin, extra);

	CHECK_EQ(err, OGM_OK);
	return err;
}

/* ---- rule 1: the output directory ------------------------------------ */

static void mode_outdir(void)
{
	struct demo_sim d;
	struct sim_endpoint_plant p0;
	char pdir[600], plan[700], user[600], want[2000], ds[600], x[700];
	char rdir[600], rig[700];
	char *tp, *tu;

	if (start_sim(&d))
		return;
	CHECK_EQ(plant(&d, &p0), OGM_OK);
	snprintf(pdir, sizeof pdir, "%s/plans", tmp);
	snprintf(plan, sizeof plan, "%s/small.yaml", pdir);
	snprintf(x, sizeof x, "%s/sub", pdir);
	CHECK_EQ(mkdir(pdir, 0777), 0);
	CHECK_EQ(mkdir(x, 0777), 0);
	put(plan, small_plan);
	snprintf(user, sizeof user, "%s/photos", tmp);
	CHECK_EQ(mkdir(user, 0777), 0);
	snprintf(x, sizeof x, "%s/notes.txt", user);
	put(x, "my notes\n");
	snprintf(x, sizeof x, "%s/raw", user);
	CHECK_EQ(mkdir(x, 0777), 0);
	snprintf(x, sizeof x, "%s/raw/t010_p000.exr", user);
	put(x, "not an exr\n");

	case_begin("outdir: a user's non-empty folder is refused, untouched");
	tp = tree(pdir);
	tu = tree(user);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", user,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		snprintf(want, sizeof want,
		         "output %s is not empty and not a capture dataset of "
		         "ogm",
		         user);
		CHECK_HAS(want);
	}
	CHECK_TREE(tu, user); /* no lock file either */
	CHECK_TREE(tp, pdir);
	CHECK_STILL(&d, &p0);

	case_begin("outdir: a folder holding only the user's plan.yaml is "
	           "refused");
	{
		char u2[600];
		snprintf(u2, sizeof u2, "%s/myplan", tmp);
		CHECK_EQ(mkdir(u2, 0777), 0);
		snprintf(x, sizeof x, "%s/plan.yaml", u2);
		put(x, "# mine, keep it\nsample: silk-red\n");
		tu = tree(u2);
		const char *a[] = {"capture", "-y", "--no-progress", "-o", u2,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("is not empty and not a capture dataset of ogm");
		CHECK_TREE(tu, u2);
	}

	case_begin("outdir: --check refuses a user's non-empty folder");
	tu = tree(user);
	{
		const char *a[] = {"capture", "--check", "-o",
		                   user,      plan,      NULL};
		CHECK_EQ(run(NULL, a), 1);
		CHECK_HAS("is not empty and not a capture dataset of ogm");
	}
	CHECK_TREE(tu, user);

	case_begin("outdir: the plan's own folder is refused (it holds the "
	           "plan)");
	tp = tree(pdir);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", pdir,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		snprintf(want, sizeof want,
		         "output %s is or contains %s, which the capture reads",
		         pdir, plan);
		CHECK_HAS(want);
	}
	CHECK_TREE(tp, pdir);
	CHECK_STILL(&d, &p0);

	case_begin("outdir: a symlink to the plan's folder is refused");
	tp = tree(pdir);
	snprintf(x, sizeof x, "%s/link-to-plans", tmp);
	CHECK_EQ(symlink(pdir, x), 0);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", x,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("which the capture reads");
	}
	CHECK_TREE(tp, pdir);

	case_begin("outdir: a path through .. to the plan's folder is "
	           "refused");
	tp = tree(pdir);
	snprintf(x, sizeof x, "%s/sub/..", pdir);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", x,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("which the capture reads");
	}
	CHECK_TREE(tp, pdir);

	case_begin("outdir: the plan file itself as the output is refused");
	tp = tree(pdir);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", plan,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("which the capture reads");
	}
	CHECK_TREE(tp, pdir);

	case_begin("outdir: a folder holding the --rig file is refused");
	snprintf(rdir, sizeof rdir, "%s/rigs", tmp);
	snprintf(rig, sizeof rig, "%s/rig.yaml", rdir);
	CHECK_EQ(mkdir(rdir, 0777), 0);
	put(rig, "settle_ms: 200\n");
	tu = tree(rdir);
	{
		const char *a[] = {"capture", "-y", "--no-progress",
		                   "--rig",   rig,  "-o",
		                   rdir,      plan, NULL};
		CHECK_EQ(run(&d, a), 1);
		snprintf(want, sizeof want, "output %s is or contains %s", rdir,
		         rig);
		CHECK_HAS(want);
	}
	CHECK_TREE(tu, rdir);

	case_begin("outdir: an existing file as the output is refused");
	snprintf(x, sizeof x, "%s/a-file", tmp);
	put(x, "data\n");
	{
		char *before = slurp(x);
		const char *a[] = {"capture", "-y", "--no-progress", "-o", x,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		snprintf(want, sizeof want,
		         "output %s exists and is not a directory", x);
		CHECK_HAS(want);
		char *after = slurp(x);
		CHECK(before && after && !strcmp(before, after));
		free(before);
		free(after);
	}

	case_begin("outdir: the plan's output: naming a user's folder is "
	           "refused");
	{
		char text[1400], p2[700];
		snprintf(text, sizeof text, "output: \"%s\"\n%s", user,
		         small_plan);
		snprintf(p2, sizeof p2, "%s/out-plan.yaml", tmp);
		put(p2, text);
		tu = tree(user);
		const char *a[] = {"capture", "-y", "--no-progress", p2, NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("is not empty and not a capture dataset of ogm");
		CHECK_TREE(tu, user);
	}

	case_begin("outdir: an empty folder is taken");
	snprintf(ds, sizeof ds, "%s/empty", tmp);
	CHECK_EQ(mkdir(ds, 0777), 0);
	tp = tree(pdir);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", ds,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 0);
		CHECK_HAS("directions measured: 32 (already done before: 0)");
	}
	CHECK_COMPLETE(ds, 32);
	CHECK_TREE(tp, pdir);

	case_begin("outdir: a new nested path is created");
	snprintf(x, sizeof x, "%s/new/a/b", tmp);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", x,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 0);
	}
	CHECK_COMPLETE(x, 32);

	case_begin("outdir: a complete dataset is not overwritten");
	tu = tree(ds);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", ds,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		snprintf(want, sizeof want,
		         "%s is already a capture dataset: use --resume %s", ds,
		         ds);
		CHECK_HAS(want);
	}
	CHECK_TREE(tu, ds);

	case_begin("outdir: --resume of a user's folder with a plan.yaml is "
	           "refused, untouched");
	{
		char u3[600];
		snprintf(u3, sizeof u3, "%s/other", tmp);
		CHECK_EQ(mkdir(u3, 0777), 0);
		snprintf(x, sizeof x, "%s/plan.yaml", u3);
		put(x, small_plan);
		snprintf(x, sizeof x, "%s/notes.txt", u3);
		put(x, "keep\n");
		tu = tree(u3);
		const char *a[] = {"capture",  "-y", "--no-progress",
		                   "--resume", u3,   NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("/journal: No such file or directory (not a capture "
		          "dataset?)");
		CHECK_TREE(tu, u3); /* no lock file left in it */
	}

	case_begin("outdir: --resume with the rig file inside the dataset is "
	           "refused");
	snprintf(rig, sizeof rig, "%s/rig.yaml", ds);
	put(rig, "settle_ms: 200\n");
	tu = tree(ds);
	{
		const char *a[] = {"capture", "-y", "--no-progress",
		                   "--rig",   rig,  "--resume",
		                   ds,        NULL};
		CHECK_EQ(run(&d, a), 1);
		snprintf(want, sizeof want, "output %s is or contains %s", ds,
		         rig);
		CHECK_HAS(want);
	}
	CHECK_TREE(tu, ds);
	case_end();
	demo_sim_stop(&d);
}

/* ---- rule 2: one writer per dataset ---------------------------------- */

/* A plan that keeps ogm busy for seconds of wall time (488 directions in
 * the sim's virtual time): long enough for the runs started beside it. */
static const char slow_plan[] = "sample: silk-red\n"
                                "camera: {roi: [16, 16]}\n"
                                "directions:\n"
                                "  theta: {from: 10, to: 70}\n"
                                "  phi: {from: 0, to: 270, step: 90}\n"
                                "exposures: [1/400]\n";
#define SLOW_ENTRIES (61 * 4 * 2)

/* Wait for pid; its exit status (or 128 + signal). */
static int wait_rc(pid_t pid)
{
	int st;

	waitpid(pid, &st, 0);
	return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

static double now_s(void)
{
	struct timespec t;

	clock_gettime(CLOCK_MONOTONIC, &t);
	return t.tv_sec + t.tv_nsec / 1e9;
}

/* Run args on d with the output into tmp/name; its text into out_text. */
static int run_named(const struct demo_sim *d, const char *const *args,
                     const char *name, double *secs)
{
	char outp[700];
	double t0 = now_s();
	int rc;

	snprintf(outp, sizeof outp, "%s/%s", tmp, name);
	rc = wait_rc(spawn_to(d, args, outp));
	if (secs)
		*secs = now_s() - t0;
	char *text = slurp(outp);
	snprintf(out_text, sizeof out_text, "%s", text ? text : "");
	free(text);
	return rc;
}

static void mode_lock(void)
{
	struct demo_sim da, db;
	char ds[600], jp[700], want[800], outa[700];
	const char *plan = write_file("slow.yaml", slow_plan);
	char *tp = NULL;
	double secs = 0;
	pid_t a;

	if (start_sim_seed(&da, "1") || start_sim_seed(&db, "1"))
		return;
	snprintf(ds, sizeof ds, "%s/locked", tmp);
	snprintf(jp, sizeof jp, "%s/journal", ds);
	snprintf(outa, sizeof outa, "%s/out-a", tmp);
	const char *args[] = {"capture", "-y", "--no-progress", "-o", ds,
	                      plan,      NULL};
	const char *resume[] = {"capture",  "-y", "--no-progress",
	                        "--resume", ds,   NULL};

	case_begin("lock: --resume while the capture runs fails at once, "
	           "naming its PID");
	{
		char *plan0 = slurp(plan);
		a = spawn_to(&da, args, outa);
		for (int i = 0; i < 4000 && count_lines(jp) < 3; i++)
			usleep(2000); /* a dark frame is on record */
		CHECK(count_lines(jp) >= 3);
		CHECK_EQ(run_named(&db, resume, "out-b", &secs), 1);
		snprintf(want, sizeof want,
		         "%s is in use by PID %d (ogm capture, started 20", ds,
		         (int)a);
		CHECK_HAS(want);
		CHECK(secs < 5, "took %.1f s", secs);
		CHECK(waitpid(a, NULL, WNOHANG) == 0, "the first capture ended "
		                                      "too early for the test");

		case_begin("lock: a second capture -o while the first runs "
		           "fails, naming its PID");
		CHECK_EQ(run_named(&db, args, "out-c", &secs), 1);
		CHECK_HAS(want);
		CHECK(waitpid(a, NULL, WNOHANG) == 0, "the first capture ended "
		                                      "too early for the test");

		case_begin(
		        "lock: the first capture's dataset ends complete and "
		        "verifies");
		CHECK_EQ(wait_rc(a), 0);
		CHECK_COMPLETE(ds, SLOW_ENTRIES);
		char *after = slurp(plan);
		CHECK(plan0 && after && !strcmp(plan0, after));
		free(plan0);
		free(after);
		tp = tree_but(ds, "journal,manifest.json");
		/* and the refused ones wrote nothing after it: */
		CHECK_EQ(run_named(&db, resume, "out-d", NULL), 0);
		snprintf(want, sizeof want,
		         "directions measured: 0 (already done before: %d)",
		         SLOW_ENTRIES);
		CHECK_HAS(want);
		CHECK_TREE_BUT(tp, ds, "journal,manifest.json");
	}

	case_begin("lock: two captures started at once into one new folder: "
	           "one wins, the other names it");
	{
		char ds2[600], ob[700];
		snprintf(ds2, sizeof ds2, "%s/raced", tmp);
		snprintf(ob, sizeof ob, "%s/out-b2", tmp);
		const char *a2[] = {"capture", "-y", "--no-progress", "-o", ds2,
		                    plan,      NULL};
		pid_t p1 = spawn_to(&da, a2, outa);
		pid_t p2 = spawn_to(&db, a2, ob);
		int r1 = wait_rc(p1), r2 = wait_rc(p2);
		char *t1 = slurp(outa), *t2 = slurp(ob);
		CHECK((r1 == 0) + (r2 == 0) == 1, "exits %d and %d", r1, r2);
		CHECK((r1 == 1) + (r2 == 1) == 1, "exits %d and %d", r1, r2);
		snprintf(want, sizeof want,
		         "%s is in use by PID %d (ogm capture, started 20", ds2,
		         (int)(r1 == 0 ? p1 : p2));
		const char *loser = r1 == 0 ? t2 : t1;
		CHECK(loser && strstr(loser, want), "wanted '%s' in:\n%s", want,
		      loser ? loser : "");
		CHECK_COMPLETE(ds2, SLOW_ENTRIES);
		free(t1);
		free(t2);
	}
	case_end();
	demo_sim_stop(&da);
	demo_sim_stop(&db);
}

/* ---- rule 3: resume repairs completely -------------------------------- */

/* The reference dataset (an uninterrupted run) the repaired ones must
 * equal, and the number of retakes in everything run since (exactness
 * holds only without: see mode_resume). */
static char repair_ref[600];
static int repair_retakes;

/* Every reflectance file is the one its HDR images give: all made again
 * from scratch, they are the same bits. */
static void check_reflectance_consistent(const struct demo_sim *d,
                                         const char *dir)
{
	char refl[700], saved[700];
	const char *resume[] = {"capture",  "-y", "--no-progress",
	                        "--resume", dir,  NULL};

	snprintf(refl, sizeof refl, "%s/reflectance", dir);
	snprintf(saved, sizeof saved, "%s.saved", dir);
	char *before = tree(refl);
	remove_tree(refl);
	CHECK_EQ(run(d, resume), 0);
	CHECK_HAS("directions measured: 0 (already done before: 32)");
	CHECK_HAS("white normalization: 16 files made again");
	CHECK_TREE(before, refl);
}

struct harm {
	const char *rel;
	enum damage how;
};

/* A copy of the reference, damaged, resumed (on d): exit 0, measured
 * directions re-measured and made reflectance files made again (-1: not
 * checked), the dataset complete, equal to the reference (exact: bit for
 * bit), every reflectance file what its HDR images give, and a second
 * resume finds nothing to do. */
static void repair(const struct demo_sim *d, const char *name,
                   const struct harm *h, int nh, int measured, int made,
                   int exact)
{
	static int k;
	char dir[600], want[200], path[700];
	const char *resume[] = {"capture",  "-y", "--no-progress",
	                        "--resume", dir,  NULL};
	int differing = 0;

	case_begin(name);
	snprintf(dir, sizeof dir, "%s/repair%d", tmp, k++);
	copy_tree(repair_ref, dir);
	for (int i = 0; i < nh; i++)
		damage(dir, h[i].rel, h[i].how);
	/* the damage to a dark frame is what `ogm verify` finds too */
	for (int i = 0; i < nh; i++) {
		struct manifest *m = NULL;
		char why[1024] = "";
		snprintf(path, sizeof path, "%s/manifest.json", dir);
		if (strncmp(h[i].rel, "dark/", 5) ||
		    manifest_read(path, &m, NULL, 0))
			continue;
		CHECK(manifest_verify(m, dir, why, sizeof why) != OGM_OK &&
		              strstr(why, h[i].rel),
		      "verify of damaged %s: '%s'", h[i].rel, why);
		manifest_free(m);
	}
	snprintf(path, sizeof path, "%s/plan.yaml", dir);
	char *plan0 = slurp(path), *ref0 = tree(repair_ref);
	CHECK_EQ(run(d, resume), 0);
	repair_retakes += count_retakes();
	snprintf(want, sizeof want,
	         "directions measured: %d (already done before: %d)", measured,
	         32 - measured);
	CHECK_HAS(want);
	if (made >= 0) {
		snprintf(want, sizeof want,
		         "white normalization: %d file%s made again", made,
		         made == 1 ? "" : "s");
		CHECK_HAS(want);
	}
	CHECK_COMPLETE(dir, 32);
	double worst = compare_datasets(repair_ref, dir,
	                                exact && !repair_retakes, &differing);
	CHECK(worst < 0.02);
	CHECK_EQ(differing, 0);
	/* directions.csv is no manifest entry, and the dark frames are
	 * compared here too: */
	for (int i = 0; exact && i < 3; i++) {
		static const char *const extra[] = {
		        "reflectance/sample/directions.csv", "dark/e2500.exr",
		        "dark/e20000.exr"};
		char a[700], b[700], ha[65] = "a", hb[65] = "b";
		snprintf(a, sizeof a, "%s/%s", repair_ref, extra[i]);
		snprintf(b, sizeof b, "%s/%s", dir, extra[i]);
		ogm_digest_file(a, ha, NULL, 0);
		ogm_digest_file(b, hb, NULL, 0);
		CHECK(!strcmp(ha, hb) || repair_retakes, "%s differs",
		      extra[i]);
	}
	char *plan1 = slurp(path);
	CHECK(plan0 && plan1 && !strcmp(plan0, plan1));
	free(plan0);
	free(plan1);
	check_reflectance_consistent(d, dir);
	char *t = tree_but(dir, "journal,manifest.json");
	CHECK_EQ(run(d, resume), 0);
	CHECK_HAS("directions measured: 0 (already done before: 32)");
	CHECK_HAS("white normalization: 0 files made again");
	CHECK_TREE_BUT(t, dir, "journal,manifest.json");
	CHECK_TREE(ref0, repair_ref);
}

static void mode_repair(void)
{
	struct demo_sim d, d2;
	const char *plan = write_file("small.yaml", small_plan);
	const char *args[] = {
	        "capture", "-y", "--no-progress", "-o", repair_ref, plan, NULL};
	const char *h = "hdr/sample/t010_p000.exr",
	           *w = "hdr/white/t011_p090.exr";
	const char *r = "reflectance/sample/t012_p180.exr";

	snprintf(repair_ref, sizeof repair_ref, "%s/ref", tmp);
	if (start_sim(&d))
		return;
	CHECK_EQ(run(&d, args), 0);
	repair_retakes = count_retakes();
	CHECK_COMPLETE(repair_ref, 32);

	repair(&d,
	       "repair: a cut hdr/sample file is measured and normalized "
	       "again",
	       (struct harm[]){{h, CUT}}, 1, 1, 0, 1);
	repair(&d, "repair: a flipped byte in hdr/sample",
	       (struct harm[]){{h, FLIP}}, 1, 1, 0, 1);
	repair(&d, "repair: a deleted hdr/sample file",
	       (struct harm[]){{h, DELETE}}, 1, 1, 0, 1);
	repair(&d, "repair: a cut white-plate HDR", (struct harm[]){{w, CUT}},
	       1, 1, 0, 1);
	repair(&d, "repair: a flipped byte in a reflectance file",
	       (struct harm[]){{r, FLIP}}, 1, 0, 1, 1);
	repair(&d, "repair: a deleted reflectance file",
	       (struct harm[]){{r, DELETE}}, 1, 0, 1, 1);
	repair(&d, "repair: a deleted directions.csv",
	       (struct harm[]){{"reflectance/sample/directions.csv", DELETE}},
	       1, 0, 0, 1);
	repair(&d, "repair: a cut dark frame is taken again",
	       (struct harm[]){{"dark/e20000.exr", CUT}}, 1, 0, 0, 1);
	repair(&d, "repair: a flipped byte in a dark frame",
	       (struct harm[]){{"dark/e2500.exr", FLIP}}, 1, 0, 0, 1);
	repair(&d, "repair: a deleted dark frame",
	       (struct harm[]){{"dark/e800000.exr", DELETE}}, 1, 0, 0, 1);
	repair(&d, "repair: a cut manifest.json is written anew",
	       (struct harm[]){{"manifest.json", CUT}}, 1, 0, 0, 1);
	repair(&d, "repair: every kind of damage at once",
	       (struct harm[]){{h, FLIP},
	                       {w, DELETE},
	                       {r, CUT},
	                       {"dark/e2500.exr", DELETE},
	                       {"manifest.json", DELETE}},
	       5, 2, -1, 1);
	/* A white image measured again with other noise: what was normalized
	 * with the old one is made again (the same seed would give the same
	 * bits, and the old file would rightly stay). */
	if (!start_sim_seed(&d2, "2")) {
		repair(&d2,
		       "repair: a white HDR measured again differently: "
		       "its reflectance file is made again",
		       (struct harm[]){{w, CUT}}, 1, 1, 1, 0);
		demo_sim_stop(&d2);
	}

	case_begin("repair: an interrupted dataset with a damaged file ends "
	           "equal to an uninterrupted run");
	{
		char dir[600], jp[700], first[300] = "";
		int differing = 0;
		snprintf(dir, sizeof dir, "%s/interrupted", tmp);
		snprintf(jp, sizeof jp, "%s/journal", dir);
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		const char *res[] = {"capture",  "-y", "--no-progress",
		                     "--resume", dir,  NULL};
		pid_t pid = spawn(&d, a);
		for (int i = 0; i < 5000 && count_lines(jp) < 14; i++)
			usleep(1000);
		kill(pid, SIGKILL);
		wait_rc(pid);
		read_out();
		repair_retakes += count_retakes();
		/* the first direction on record, damaged */
		char *text = slurp(jp),
		     *p = text ? strstr(text, "\ndone ") : NULL;
		if (p) {
			char f[300];
			if (sscanf(p,
			           "\ndone %*s %*s %*s %*s %*s %*s %*s %*s %*s "
			           "%*s %*s %*s %*s %*s %299s",
			           f) == 1)
				snprintf(first, sizeof first, "%s", f);
		}
		free(text);
		CHECK(first[0]);
		if (first[0])
			damage(dir, first, FLIP);
		CHECK_EQ(run(&d, res), 0);
		repair_retakes += count_retakes();
		CHECK_COMPLETE(dir, 32);
		CHECK(compare_datasets(repair_ref, dir, !repair_retakes,
		                       &differing) < 0.02);
		CHECK_EQ(differing, 0);
	}

	case_begin("repair: journal lines longer than 256 bytes (16 "
	           "exposures) are read back");
	{
		char dir[600], text[1200];
		snprintf(dir, sizeof dir, "%s/sixteen", tmp);
		snprintf(text, sizeof text,
		         "sample: silk-red\ncamera: {roi: [16, 16]}\n"
		         "directions: [[10, 0], [12, 90]]\n"
		         "exposures: [0.000125, 0.000177, 0.000250, 0.000354, "
		         "0.000500, 0.000707, 0.001000, 0.001414, 0.002000, "
		         "0.002828, 0.004000, 0.005657, 0.008000, 0.011314, "
		         "0.016000, 0.022627]\n");
		const char *p16 = write_file("sixteen.yaml", text);
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   p16,       NULL};
		const char *res[] = {"capture",  "-y", "--no-progress",
		                     "--resume", dir,  NULL};
		CHECK_EQ(run(&d, a), 0);
		char *t = tree_but(dir, "journal,manifest.json");
		CHECK_EQ(run(&d, res), 0);
		CHECK_HAS("directions measured: 0 (already done before: 4)");
		CHECK_TREE_BUT(t, dir, "journal,manifest.json");
		CHECK_COMPLETE(dir, 4);
	}
	case_end();
	demo_sim_stop(&d);
}

/* ---- rule 4: leftovers ------------------------------------------------- */

static void mode_leftovers(void)
{
	struct demo_sim d;
	char dir[600], x[800], want[1400];
	const char *plan = write_file("small.yaml", small_plan);
	const char *nocam = write_file(
	        "nocam.yaml", "camera: {uri: \"v4l2:/dev/video77\", roi: [16, "
	                      "16]}\ndirections: [[10, 0]]\n");
	char *tp = NULL;

	if (start_sim(&d))
		return;

	case_begin("leftovers: a killed run's temporary files go with the "
	           "resume; the user's file stays");
	{
		char jp[700];
		snprintf(dir, sizeof dir, "%s/killed", tmp);
		snprintf(jp, sizeof jp, "%s/journal", dir);
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		const char *r[] = {"capture",  "-y", "--no-progress",
		                   "--resume", dir,  NULL};
		pid_t pid = spawn(&d, a);
		for (int i = 0; i < 5000 && count_lines(jp) < 12; i++)
			usleep(1000);
		kill(pid, SIGKILL);
		CHECK(count_lines(jp) >= 12);
		int st;
		waitpid(pid, &st, 0);
		/* what a writer killed before its rename leaves */
		static const char *const temps[] = {
		        "hdr/sample/t013_p270.exr.tmp.Ab3dE9",
		        "dark/e2500.exr.tmp.x1Y2z3", "manifest.json.tmp.QwErTy",
		        "plan.yaml.tmp", "journal.tmp.000000"};
		for (size_t i = 0; i < sizeof temps / sizeof *temps; i++) {
			snprintf(x, sizeof x, "%s/%s", dir, temps[i]);
			put(x, "half a file");
		}
		snprintf(x, sizeof x, "%s/my-notes.txt", dir);
		put(x, "the user's, in the dataset\n");
		CHECK_EQ(run(&d, r), 0);
		CHECK_HAS("temporary files a stopped run left");
		for (size_t i = 0; i < sizeof temps / sizeof *temps; i++) {
			snprintf(x, sizeof x, "%s/%s", dir, temps[i]);
			CHECK(access(x, F_OK) != 0, "%s is still there", x);
		}
		snprintf(x, sizeof x, "%s/my-notes.txt", dir);
		char *notes = slurp(x);
		CHECK(notes && !strcmp(notes, "the user's, in the dataset\n"));
		free(notes);
		CHECK_COMPLETE(dir, 32);
	}

	case_begin("leftovers: a start with a missing camera leaves no "
	           "folder; the next capture works");
	snprintf(dir, sizeof dir, "%s/nocam", tmp);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   nocam,     NULL};
		const char *g[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("cannot open camera v4l2:/dev/video77");
		snprintf(want, sizeof want,
		         "Nothing was recorded, so nothing is kept in %s", dir);
		CHECK_HAS(want);
		CHECK(access(dir, F_OK) != 0);
		CHECK_EQ(run(&d, g), 0);
		CHECK_COMPLETE(dir, 32);
	}

	case_begin("leftovers: a failed start into an empty folder leaves it "
	           "empty");
	snprintf(dir, sizeof dir, "%s/was-empty", tmp);
	CHECK_EQ(mkdir(dir, 0777), 0);
	tp = tree(dir);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   nocam,     NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("Nothing was recorded");
	}
	CHECK_TREE(tp, dir);

	case_begin("leftovers: a refused fault at the start leaves no folder");
	snprintf(dir, sizeof dir, "%s/badfault", tmp);
	{
		const char *a[] = {"capture",     "-y", "--no-progress",
		                   "-o",          dir,  "--sim-fault",
		                   "no such one", plan, NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("fault 'no such one' refused");
		CHECK(access(dir, F_OK) != 0);
	}

	case_begin("leftovers: no controller: nothing is created");
	snprintf(dir, sizeof dir, "%s/noctrl", tmp);
	{
		char spec[700];
		snprintf(spec, sizeof spec, "sim:%s/no-such.sock", tmp);
		const char *a[] = {"capture",
		                   "-y",
		                   "--no-progress",
		                   "--controller",
		                   spec,
		                   "-o",
		                   dir,
		                   plan,
		                   NULL};
		CHECK_EQ(run(NULL, a), 1);
		CHECK(access(dir, F_OK) != 0);
	}

	/* What a capture killed at its start leaves (its own files only). */
	case_begin("leftovers: a capture killed before it recorded anything: "
	           "the next capture -o takes the folder");
	snprintf(dir, sizeof dir, "%s/unstarted", tmp);
	CHECK_EQ(mkdir(dir, 0777), 0);
	snprintf(x, sizeof x, "%s/.ogm-lock", dir);
	put(x, "pid 999999\ncommand capture\nsince 2026-01-01T00:00:00Z\n");
	snprintf(x, sizeof x, "%s/plan.yaml", dir);
	put(x, small_plan);
	snprintf(x, sizeof x, "%s/journal", dir);
	put(x, "ogm-capture-journal 1\n");
	snprintf(x, sizeof x, "%s/hdr", dir);
	CHECK_EQ(mkdir(x, 0777), 0);
	snprintf(x, sizeof x, "%s/hdr/sample", dir);
	CHECK_EQ(mkdir(x, 0777), 0);
	snprintf(x, sizeof x, "%s/dark", dir);
	CHECK_EQ(mkdir(x, 0777), 0);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 0);
		CHECK_HAS("directions measured: 32 (already done before: 0)");
		CHECK_COMPLETE(dir, 32);
	}

	case_begin("leftovers: killed before its journal was written: the "
	           "next capture -o takes it");
	snprintf(dir, sizeof dir, "%s/nojournal", tmp);
	CHECK_EQ(mkdir(dir, 0777), 0);
	snprintf(x, sizeof x, "%s/.ogm-lock", dir);
	put(x, "pid 999999\ncommand capture\nsince 2026-01-01T00:00:00Z\n");
	snprintf(x, sizeof x, "%s/plan.yaml.tmp", dir);
	put(x, "sample: silk-r");
	{
		const char *r[] = {"capture",  "-y", "--no-progress",
		                   "--resume", dir,  NULL};
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		/* --resume has no plan to go on: it says what to do */
		snprintf(x, sizeof x, "%s/plan.yaml", dir);
		put(x, small_plan);
		tp = tree(dir);
		CHECK_EQ(run(&d, r), 1);
		snprintf(want, sizeof want,
		         "a capture stopped before it began; start it again "
		         "with "
		         "ogm capture -o %s",
		         dir);
		CHECK_HAS(want);
		CHECK_TREE(tp, dir);
		CHECK_EQ(run(&d, a), 0);
		CHECK_COMPLETE(dir, 32);
	}
	case_end();
	demo_sim_stop(&d);
}

/* ---- rules 6 and 7: text and sizes ------------------------------------ */

/* The number of entries in dir (-1: unreadable). */
static int entries(const char *dir)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	int n = 0;

	if (!d)
		return -1;
	while ((e = readdir(d)))
		n += strcmp(e->d_name, ".") && strcmp(e->d_name, "..");
	closedir(d);
	return n;
}

/* A path of n bytes under tmp, in components of at most 200 (made when
 * make is set, but for the last). */
static void long_path(char *out, size_t cap, size_t n, int make)
{
	size_t len = (size_t)snprintf(out, cap, "%s/long", tmp);

	while (len + 1 < n && len + 2 < cap) {
		if (make)
			mkdir(out, 0777);
		out[len++] = '/';
		for (size_t i = 0; i < 200 && len < n; i++)
			out[len++] = 'a' + (char)(i % 26);
		out[len] = 0;
	}
}

static void mode_text(void)
{
	struct demo_sim d;
	struct sim_endpoint_plant p0;
	char dir[CAP_TEST_PATH], want[1400], x[CAP_TEST_PATH + 64];
	const char *plan = write_file("small.yaml", small_plan);

	if (start_sim(&d))
		return;
	CHECK_EQ(plant(&d, &p0), OGM_OK);

	case_begin("text: a sample name that is not UTF-8 is refused, naming "
	           "it");
	snprintf(dir, sizeof dir, "%s/t1", tmp);
	{
		const char *a[] = {"capture",  "-y",       "--no-progress",
		                   "--sample", "silk\xff", "-o",
		                   dir,        plan,       NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS(
		        "sample name 'silk\\xff' is not valid UTF-8 (byte 5)");
		CHECK(access(dir, F_OK) != 0);
	}

	case_begin("text: an output path that is not UTF-8 is refused");
	snprintf(dir, sizeof dir, "%s/out\xfe", tmp);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		snprintf(want, sizeof want,
		         "output path '%s/out\\xfe' is not valid UTF-8", tmp);
		CHECK_HAS(want);
		CHECK(access(dir, F_OK) != 0);
	}

	case_begin("text: a plan whose path is not UTF-8 is refused");
	{
		const char *pl = write_file("pl\xe9n.yaml", small_plan);
		snprintf(dir, sizeof dir, "%s/t3", tmp);
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   pl,        NULL};
		char *before = slurp(pl);
		CHECK_EQ(run(&d, a), 1);
		snprintf(want, sizeof want,
		         "plan file '%s/pl\\xe9n.yaml' is not valid UTF-8",
		         tmp);
		CHECK_HAS(want);
		char *after = slurp(pl);
		CHECK(before && after && !strcmp(before, after));
		free(before);
		free(after);
		CHECK(access(dir, F_OK) != 0);
	}

	case_begin("text: a rig file whose path is not UTF-8 is refused");
	{
		const char *rig = write_file("r\xe8g.yaml", "settle_ms: 200\n");
		snprintf(dir, sizeof dir, "%s/t4", tmp);
		const char *a[] = {"capture", "-y", "--no-progress",
		                   "--rig",   rig,  "-o",
		                   dir,       plan, NULL};
		char *before = slurp(rig);
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("rig file '");
		CHECK_HAS("/r\\xe8g.yaml' is not valid UTF-8");
		char *after = slurp(rig);
		CHECK(before && after && !strcmp(before, after));
		free(before);
		free(after);
		CHECK(access(dir, F_OK) != 0);
	}

	case_begin("text: a sample name plan.yaml cannot hold is refused");
	{
		const char *pl =
		        write_file("quote.yaml", "sample: 'silk \"red\"'\n"
		                                 "camera: {roi: [16, 16]}\n"
		                                 "directions: [[10, 0]]\n");
		snprintf(dir, sizeof dir, "%s/t5", tmp);
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   pl,        NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("sample name 'silk \"red\"' holds a character "
		          "plan.yaml cannot store");
		CHECK(access(dir, F_OK) != 0);
	}

	case_begin("text: a --sample longer than the plan holds is refused, "
	           "not cut");
	{
		char name[100];
		memset(name, 'n', 80);
		name[80] = 0;
		snprintf(dir, sizeof dir, "%s/t6", tmp);
		const char *a[] = {"capture",  "-y", "--no-progress",
		                   "--sample", name, "-o",
		                   dir,        plan, NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("--sample: the name is longer than 63 bytes");
		CHECK(access(dir, F_OK) != 0);
	}
	CHECK_STILL(&d, &p0);

	case_begin("text: an output path in UTF-8 with non-ASCII letters "
	           "works");
	snprintf(dir, sizeof dir, "%s/Messung-\xc3\xbc-\xe6\x97\xa5", tmp);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 0);
		CHECK_COMPLETE(dir, 32);
	}

	case_begin("text: a 2000-byte output path works (no buffer cuts "
	           "it)");
	long_path(dir, sizeof dir, 2000, 1);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 0);
		CHECK_COMPLETE(dir, 32);
		/* nothing written beside it (a cut path lands there): each
		 * directory on the way holds only the next */
		char up[CAP_TEST_PATH], top[700];
		snprintf(up, sizeof up, "%s", dir);
		snprintf(top, sizeof top, "%s/long", tmp);
		while (strlen(up) > strlen(top)) {
			*strrchr(up, '/') = 0;
			CHECK_EQ(entries(up), 1);
		}
	}

	case_begin("text: an output path too long for the dataset's names is "
	           "refused");
	long_path(dir, sizeof dir, PATH_MAX - 40, 0);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		CHECK_EQ(run(&d, a), 1);
		CHECK_HAS("output path too long");
	}

	case_begin("size: every file in manifest.json has its size");
	snprintf(dir, sizeof dir, "%s/sized", tmp);
	{
		const char *a[] = {"capture", "-y", "--no-progress", "-o", dir,
		                   plan,      NULL};
		json_error_t je;
		int n = 0;
		CHECK_EQ(run(&d, a), 0);
		snprintf(x, sizeof x, "%s/manifest.json", dir);
		json_t *root = json_load_file(x, 0, &je), *e, *f;
		size_t i, k;
		json_array_foreach(json_object_get(root, "captures"), i, e)
		{
			json_array_foreach(json_object_get(e, "files"), k, f)
			{
				char fp[CAP_TEST_PATH + 300];
				struct stat st;
				json_t *sz = json_object_get(f, "size");
				snprintf(fp, sizeof fp, "%s/%s", dir,
				         json_string_value(
				                 json_object_get(f, "path")));
				CHECK(json_is_integer(sz) &&
				              stat(fp, &st) == 0 &&
				              json_integer_value(sz) ==
				                      st.st_size,
				      "%s", fp);
				n++;
			}
		}
		CHECK_EQ(n, 48); /* 32 HDR + 16 reflectance */
		json_decref(root);
	}

	case_begin("size: a manifest without sizes (an older dataset) reads");
	{
		static const char old[] =
		        "{\"format\": \"ogm-dataset\", \"format_version\": 1, "
		        "\"captures\": [{\"pass\": \"sample\", \"theta_deg\": "
		        "10, "
		        "\"phi_deg\": 0, \"files\": [{\"path\": \"hdr/x.exr\", "
		        "\"sha256\": \"0000000000000000000000000000000000000000"
		        "000000000000000000000000\"}]}]}";
		struct manifest *m = NULL;
		CHECK_EQ(manifest_parse(old, sizeof old - 1, &m, NULL, 0),
		         OGM_OK);
		CHECK(m && manifest_at(m, 0)->files[0].size == -1);
		char *text = m ? manifest_dumps(m) : NULL;
		CHECK(text && !strstr(text, "\"size\""));
		free(text);
		manifest_free(m);
	}

	case_begin("size: verify names a file whose size is not the "
	           "manifest's");
	{
		struct manifest *m = NULL;
		snprintf(x, sizeof x, "%s/manifest.json", dir);
		char why[512] = "";
		CHECK_EQ(manifest_read(x, &m, why, sizeof why), OGM_OK);
		snprintf(x, sizeof x, "%s/reflectance/sample/t010_p000.exr",
		         dir);
		FILE *f = fopen(x, "a");
		fputs("x", f);
		fclose(f);
		CHECK_EQ(m ? manifest_verify(m, dir, why, sizeof why) : 0,
		         OGM_ERR_CRC);
		CHECK(strstr(why, "bytes, the manifest says"), "%s", why);
		manifest_free(m);
	}
	case_end();
	demo_sim_stop(&d);
}

int main(int argc, char **argv)
{
	char cmd[700];

	if (argc != 4) {
		fprintf(stderr, "usage: test_capture MODE OGM_SIM OGM\n");
		return 2;
	}
	simbin = argv[2];
	ogmbin = argv[3];
	if (!mkdtemp(tmp))
		return 1;
	signal(SIGPIPE, SIG_IGN);
	log_set_level(LOG_WARN);
	if (!strcmp(argv[1], "default"))
		mode_default();
	else if (!strcmp(argv[1], "resume"))
		mode_resume();
	else if (!strcmp(argv[1], "faults"))
		mode_faults();
	else if (!strcmp(argv[1], "bad"))
		mode_bad();
	else if (!strcmp(argv[1], "adaptive"))
		mode_adaptive();
	else if (!strcmp(argv[1], "outdir"))
		mode_outdir();
	else if (!strcmp(argv[1], "lock"))
		mode_lock();
	else if (!strcmp(argv[1], "repair"))
		mode_repair();
	else if (!strcmp(argv[1], "leftovers"))
		mode_leftovers();
	else if (!strcmp(argv[1], "text"))
		mode_text();
	else
		return 2;
	snprintf(cmd, sizeof cmd, "rm -rf %s", tmp);
	if (!check_failures && system(cmd) != 0)
		check_failures++;
	return check_report();
}
