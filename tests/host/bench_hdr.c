/* bench_hdr.c - HDR merge throughput and accuracy, side by side
 *
 *   bench_hdr [SIZE [RUNS]]     default 512 x 512 x 3, 6 exposures, 5 runs
 *
 * One synthetic bracket (hdr_synth.c, the paper's exposures), merged by:
 *   floor     one read of every frame sample (a sum): the memory floor
 *   observed  hdr_merge_observed(): one pass, weights from the observation
 *   ogm       hdr_merge(): the rig's merge (3 re-weightings)
 *   opencv    OpenCV MergeDebevec through cv_merge.cpp (incl. its 8-bit
 *             conversion, which any user of it on 12-bit data must do)
 * Each timing is the median of RUNS; ratios are within this one run, since
 * the machine is shared and noisy. Also prints the relative RMSE against
 * the true radiance. As a ctest (small SIZE) it asserts the accuracy order
 * and, without sanitizers, that ogm is not slower than OpenCV.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "radiometry/cv_merge.h"
#include "radiometry/hdr.h"
#include "hdr_synth.h"
#include "ogm_err.h"

/* The reason of a library error (common/errmsg.h), shown by CHECK. */
static char msg[256];

#define NEXP 6
#define MAX_RUNS 15

#if defined(__SANITIZE_ADDRESS__)
#define SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SANITIZED 1
#endif
#endif
#ifndef SANITIZED
#define SANITIZED 0
#endif

static const double exposures[NEXP] = {1.0 / 400, 1.0 / 50, 1.0 / 8,
                                       0.8,       5.0,      15.0};

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
	qsort(v, (size_t)n, sizeof(double), cmp_double);
	return v[n / 2];
}

static volatile double sink;

/* The floor: read every sample of every frame and dark frame once. */
static void floor_pass(const struct hdr_frame *f, size_t count)
{
	double s = 0;
	for (int i = 0; i < NEXP; i++) {
		const uint16_t *d = f[i].data;
		const float *dk = f[i].dark;
		uint64_t acc = 0, acc2 = 0;
		for (size_t k = 0; k < count; k++)
			acc += d[k];
		/* the dark's bits as integers: a float sum would not
		 * vectorise (strict FP order) and measure the adder */
		for (size_t k = 0; k < count; k++) {
			uint32_t u;
			memcpy(&u, &dk[k], sizeof(u));
			acc2 += u;
		}
		s += (double)acc + (double)acc2;
	}
	sink = s;
}

static double rel_rmse(const float *est, const float *truth, size_t count)
{
	double s = 0;
	for (size_t k = 0; k < count; k++) {
		double d = (est[k] - truth[k]) / truth[k];
		s += d * d;
	}
	return sqrt(s / count);
}

int main(int argc, char **argv)
{
	uint32_t size = argc > 1 ? (uint32_t)atoi(argv[1]) : 512;
	int runs = argc > 2 ? atoi(argv[2]) : 5;
	size_t count;
	struct camera_sensor sensor;
	struct hdr_params p;
	struct hdr_frame frames[NEXP];
	uint16_t *raw[NEXP];
	float *E, *out, *dark[NEXP];
	double t_floor[MAX_RUNS], t_obs[MAX_RUNS], t_ogm[MAX_RUNS],
	        t_cv[MAX_RUNS], e_obs, e_ogm, e_cv, mb;
	struct synth_rng r = {2024};
	int fail = 0;

	if (size < 8 || size > 4096 || runs < 1 || runs > MAX_RUNS) {
		fprintf(stderr,
		        "usage: bench_hdr [SIZE 8..4096 [RUNS 1..%d]]\n",
		        MAX_RUNS);
		return 2;
	}
	count = (size_t)size * size * 3;
	synth_sensor(&sensor);
	hdr_params_default(&p, &sensor);
	E = malloc(count * sizeof(float));
	out = malloc(count * sizeof(float));
	synth_radiance(&r, E, count, 2.0, 1e6);
	for (int i = 0; i < NEXP; i++) {
		raw[i] = malloc(count * sizeof(uint16_t));
		dark[i] = malloc(count * sizeof(float));
		synth_expose(&r, &sensor, E, count, exposures[i], raw[i]);
		synth_dark(&r, &sensor, count, exposures[i], 1, dark[i]);
		frames[i] =
		        (struct hdr_frame){raw[i], dark[i], 1, exposures[i]};
	}

	for (int k = 0; k < runs; k++) {
		double t0 = now_s();
		floor_pass(frames, count);
		t_floor[k] = now_s() - t0;
		t0 = now_s();
		if (hdr_merge_observed(&p, frames, NEXP, size, size, 3, out,
		                       NULL, NULL, msg, sizeof msg))
			return 1;
		t_obs[k] = now_s() - t0;
		e_obs = rel_rmse(out, E, count);
		t0 = now_s();
		if (hdr_merge(&p, frames, NEXP, size, size, 3, out, NULL, NULL,
		              msg, sizeof msg))
			return 1;
		t_ogm[k] = now_s() - t0;
		e_ogm = rel_rmse(out, E, count);
		t0 = now_s();
		if (cv_merge_debevec(&p, frames, NEXP, size, size, 3, out, msg,
		                     sizeof msg))
			return 1;
		t_cv[k] = now_s() - t0;
		e_cv = rel_rmse(out, E, count);
	}
	/* input volume: the raw frames plus their dark frames */
	mb = (double)count * NEXP * (sizeof(uint16_t) + sizeof(float)) / 1e6;
	{
		double f = median(t_floor, runs), o = median(t_obs, runs),
		       g = median(t_ogm, runs), c = median(t_cv, runs);
		printf("HDR merge, %ux%ux3, %d exposures, median of %d%s\n",
		       size, size, NEXP, runs,
		       SANITIZED ? " (sanitized build: timings not meaningful)"
		                 : "");
		printf("%-9s %10s %10s %9s %12s\n", "merge", "ms", "MB/s",
		       "x floor", "rel RMSE");
		printf("%-9s %10.2f %10.0f %9.2f %12s\n", "floor", f * 1e3,
		       mb / f, 1.0, "-");
		printf("%-9s %10.2f %10.0f %9.2f %12.5f\n", "observed", o * 1e3,
		       mb / o, o / f, e_obs);
		printf("%-9s %10.2f %10.0f %9.2f %12.5f\n", "ogm", g * 1e3,
		       mb / g, g / f, e_ogm);
		printf("%-9s %10.2f %10.0f %9.2f %12.5f\n", "opencv", c * 1e3,
		       mb / c, c / f, e_cv);
		printf("ogm vs OpenCV: %.2fx the speed, %.1fx lower RMSE\n",
		       c / g, e_cv / e_ogm);
		if (!(e_ogm < e_cv) || !(e_ogm <= e_obs * 1.01)) {
			fprintf(stderr, "FAIL: accuracy order\n");
			fail = 1;
		}
		if (!SANITIZED && !(g < c)) {
			fprintf(stderr, "FAIL: slower than OpenCV\n");
			fail = 1;
		}
	}
	for (int i = 0; i < NEXP; i++) {
		free(raw[i]);
		free(dark[i]);
	}
	free(E);
	free(out);
	return fail;
}
