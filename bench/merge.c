/* merge.c - bench_merge: HDR merge of simulated brackets, side by side
 *
 *   bench_merge SIZE THETA_STEP PHI_COUNT RUNS [SAMPLE]
 *
 * For each light direction of the grid (bench_gen's: PHI_COUNT azimuths x
 * theta 0..80 step THETA_STEP) the simulator's camera model renders
 * SAMPLE (default silk-red) at the rig's default optics (simcam_render:
 * the true photo-electron rate per pixel and channel), and its sensor
 * model (14-bit, the ogm-sim camera's default) exposes the paper's
 * bracket (1/400, 1/50, 1/8, 0.8, 5, 15 s) with shot and read noise;
 * one dark frame per exposure time (shutter closed) is shared by all
 * directions, as `ogm capture` does. The true radiance in the merge's
 * units is rate / gain (DN/s, dark subtracted).
 *
 * Each bracket is merged RUNS times by hdr_merge() (the rig's merge),
 * hdr_merge_observed() (weights from the observation) and OpenCV's
 * MergeDebevec (cv_merge.h); a method's time is the sum over brackets of
 * the median of its RUNS (generation is not timed). Accuracy: relative
 * RMSE against the true radiance over the samples hdr_merge() marks valid
 * (the others have no mask; saturated-everywhere samples are excluded for
 * all three alike), and the fraction of samples that set is.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "camera/camera.h"       // camera_sensor_default
#include "radiometry/cv_merge.h" // cv_merge_debevec
#include "radiometry/hdr.h"      // hdr_merge
#include "ogm_err.h"
#include "sample.h" // sample_new
#include "sensor.h" // sensor_expose
#include "simcam.h" // simcam_render

#define NEXP 6
#define NMETH 3
#define MAX_RUNS 31

static const double exposures[NEXP] = {1.0 / 400, 1.0 / 50, 1.0 / 8,
                                       0.8,       5.0,      15.0};
static const char *const meth_names[NMETH] = {"ogm", "observed", "opencv"};

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

static int run_method(int k, const struct hdr_params *p,
                      const struct hdr_frame *f, uint32_t size, float *out,
                      uint8_t *mask)
{
	switch (k) {
	case 0:
		return hdr_merge(p, f, NEXP, size, size, 3, out, mask, NULL,
		                 NULL, 0);
	case 1:
		return hdr_merge_observed(p, f, NEXP, size, size, 3, out, NULL,
		                          NULL, NULL, 0);
	default:
		return cv_merge_debevec(p, f, NEXP, size, size, 3, out, NULL,
		                        0);
	}
}

int main(int argc, char **argv)
{
	const char *name = "silk-red";
	int size, phin, runs, nth, nb = 0;
	double tstep;
	struct sensor_model m;
	struct camera_sensor cs;
	struct hdr_params hp;
	struct simcam_optics opt;
	struct sample *s;
	size_t np, count;
	float *rate[3], *zero[3], *truth, *out[NMETH], *dark[NEXP];
	uint16_t *raw[NEXP], *tmp;
	uint8_t *mask;
	struct hdr_frame fr[NEXP];
	double t_sum[NMETH] = {0}, se[NMETH] = {0}, sq[NMETH] = {0};
	long long valid = 0, total = 0;

	if (argc < 5 || argc > 6) {
		fprintf(stderr, "usage: bench_merge SIZE THETA_STEP PHI_COUNT "
		                "RUNS [SAMPLE]\n");
		return 2;
	}
	size = atoi(argv[1]);
	tstep = atof(argv[2]);
	phin = atoi(argv[3]);
	runs = atoi(argv[4]);
	if (argc > 5)
		name = argv[5];
	if (size < 8 || size > 4096 || !(tstep >= 1) || phin < 1 ||
	    phin > 360 || runs < 1 || runs > MAX_RUNS) {
		fprintf(stderr, "bench_merge: bad arguments\n");
		return 2;
	}
	nth = (int)floor(80.0 / tstep + 1e-9) + 1;
	np = (size_t)size * size;
	count = np * 3;
	sensor_model_default(&m, 14);
	camera_sensor_default(&cs, 14);
	cs.gain_e_per_dn = m.gain_e_per_dn;
	cs.read_noise_dn = m.read_noise_e / m.gain_e_per_dn;
	cs.black_level_dn = m.black_level_dn;
	cs.white_level_dn = m.full_well_e / m.gain_e_per_dn + m.black_level_dn;
	cs.full_well_e = m.full_well_e;
	cs.dark_current_e_s = m.dark_e_per_s;
	cs.measured = 1;
	hdr_params_default(&hp, &cs);
	simcam_optics_default(&opt);
	s = sample_new(name, 1);
	truth = malloc(count * sizeof(float));
	mask = malloc(np);
	tmp = malloc(count * sizeof(uint16_t));
	if (!s || !truth || !mask || !tmp)
		return 1;
	for (int c = 0; c < 3; c++) {
		rate[c] = malloc(np * sizeof(float));
		zero[c] = calloc(np, sizeof(float));
		if (!rate[c] || !zero[c])
			return 1;
	}
	for (int k = 0; k < NMETH; k++)
		if (!(out[k] = malloc(count * sizeof(float))))
			return 1;
	for (int i = 0; i < NEXP; i++) {
		raw[i] = malloc(count * sizeof(uint16_t));
		dark[i] = malloc(count * sizeof(float));
		if (!raw[i] || !dark[i] ||
		    sensor_expose(&m, (const float *const *)zero, np,
		                  exposures[i], 0.0, 7, 1000u + (unsigned)i,
		                  tmp))
			return 1;
		for (size_t k = 0; k < count; k++)
			dark[i][k] = tmp[k];
		fr[i] = (struct hdr_frame){raw[i], dark[i], 1, exposures[i]};
	}
	for (int pj = 0; pj < phin; pj++)
		for (int ti = 0; ti < nth; ti++, nb++) {
			struct simcam_scene sc;
			simcam_scene_default(&sc);
			sc.theta_i_deg = ti * tstep;
			sc.phi_i_deg = pj * 360.0 / phin;
			if (simcam_render(s, &opt, &sc, size, size, rate))
				return 1;
			for (size_t px = 0; px < np; px++)
				for (int c = 0; c < 3; c++)
					truth[px * 3 + c] =
					        (float)(rate[c][px] /
					                m.gain_e_per_dn);
			for (int i = 0; i < NEXP; i++)
				if (sensor_expose(
				            &m, (const float *const *)rate, np,
				            exposures[i], 1.0, 7,
				            (uint64_t)nb * NEXP + i, raw[i]))
					return 1;
			for (int k = 0; k < NMETH; k++) {
				double t[MAX_RUNS];
				for (int r = 0; r < runs; r++) {
					double t0 = now_s();
					if (run_method(k, &hp, fr,
					               (uint32_t)size, out[k],
					               mask)) {
						fprintf(stderr,
						        "bench_merge: %s "
						        "failed\n",
						        meth_names[k]);
						return 1;
					}
					t[r] = now_s() - t0;
				}
				qsort(t, (size_t)runs, sizeof(double),
				      cmp_double);
				t_sum[k] += t[runs / 2];
			}
			/* the mask is hdr_merge's (method 0, last run) */
			for (size_t px = 0; px < np; px++) {
				total += 3;
				if (mask[px])
					continue;
				for (int c = 0; c < 3; c++) {
					double e = truth[px * 3 + c];
					if (!(e > 0))
						continue;
					valid++;
					for (int k = 0; k < NMETH; k++) {
						double d =
						        out[k][px * 3 + c] - e;
						se[k] += (d / e) * (d / e);
						sq[k] += d * d;
					}
				}
			}
		}
	printf("{\"size\": %d, \"brackets\": %d, \"exposures\": %d, "
	       "\"runs\": %d, \"sample\": \"%s\", \"valid_fraction\": %.6f",
	       size, nb, NEXP, runs, name, (double)valid / (double)total);
	for (int k = 0; k < NMETH; k++)
		printf(", \"%s\": {\"seconds\": %.6f, \"mpix_per_s\": %.3f, "
		       "\"rel_rmse\": %.6g, \"rmse_dn_per_s\": %.6g}",
		       meth_names[k], t_sum[k],
		       (double)np * nb / t_sum[k] / 1e6,
		       sqrt(se[k] / (double)valid),
		       sqrt(sq[k] / (double)valid));
	printf("}\n");
	for (int c = 0; c < 3; c++) {
		free(rate[c]);
		free(zero[c]);
	}
	for (int k = 0; k < NMETH; k++)
		free(out[k]);
	for (int i = 0; i < NEXP; i++) {
		free(raw[i]);
		free(dark[i]);
	}
	free(truth);
	free(mask);
	free(tmp);
	sample_free(s);
	return 0;
}
