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
 */
#include <errno.h>
#include <fcntl.h>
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
#include "files/manifest.h"
#include "ogm_err.h"
#include "link/session.h"
#include "link/simlink.h"
#include "rig/plan.h"
#include "../check.h"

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
 * tmp/out. */
static pid_t spawn(const struct demo_sim *d, const char *const *args)
{
	char spec[400], outp[600];
	const char *argv[64];
	int n = 0;
	pid_t pid;

	snprintf(spec, sizeof spec, "sim:%s", d ? d->link : "/nonexistent");
	snprintf(outp, sizeof outp, "%s/out", tmp);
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

	if (ogm_exr_read(path, &img))
		return NAN;
	n = ogm_exr_width(img) * ogm_exr_height(img);
	*w = ogm_exr_width(img);
	const float *r = ogm_exr_plane_const(img, "R");
	for (int i = 0; i < n; i++)
		s += r[i];
	if (ogm_exr_check_finite(img, path))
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

	if (ogm_exr_read(pa, &x) || ogm_exr_read(pb, &y))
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
	CHECK_EQ(manifest_read(pa, &ma), OGM_OK);
	CHECK_EQ(manifest_read(pb, &mb), OGM_OK);
	if (!ma || !mb) {
		manifest_free(ma);
		manifest_free(mb);
		return 1e9;
	}
	CHECK_EQ(manifest_verify(ma, a), OGM_OK);
	CHECK_EQ(manifest_verify(mb, b), OGM_OK);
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
	/* header, 6 darks, 1296 directions, normalized, complete */
	CHECK_EQ(count_lines(path), 1 + 6 + 1296 + 2);
	{
		struct manifest *m = NULL;
		snprintf(path, sizeof path, "%s/manifest.json", dir);
		CHECK_EQ(manifest_read(path, &m), OGM_OK);
		if (m) {
			CHECK_EQ(manifest_count(m), 1296);
			CHECK_EQ(manifest_verify(m, dir), OGM_OK);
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
	if (manifest_read(path, &m))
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
		if (ogm_exr_read(p[i], &x[i]))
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
	snprintf(want, sizeof want, "ogm capture --resume %s", dir);
	CHECK_MSG(msg, want);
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
		const char *g[] = {"capture", "--check", "-o", dir, good, NULL};
		CHECK_EQ(run(NULL, a), 1);
		CHECK_EQ(run(NULL, g), 0);
		CHECK_HAS("plan ok: 16 directions x 3 exposures");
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
		CHECK_EQ(manifest_read(path, &m), OGM_OK);
		if (m)
			CHECK_EQ(manifest_verify(m, dir2), OGM_OK);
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
	else
		return 2;
	snprintf(cmd, sizeof cmd, "rm -rf %s", tmp);
	if (!check_failures && system(cmd) != 0)
		check_failures++;
	return check_report();
}
