/* test_hdr.c - HDR merge against the true radiance of synthetic brackets
 *
 * Subtests (argv[1]): accuracy, saturation, snr, args, opencv. The
 * brackets come from hdr_synth.c (the merge's own noise model, sampled),
 * exposures the paper's 1/400 .. 15 s.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "radiometry/cv_merge.h"
#include "radiometry/hdr.h"
#include "hdr_synth.h"
#include "ogm_err.h"
#include "hil/sensor.h" // the simulator's sensor model
#include "../check.h"

/* The reason of a library error (common/errmsg.h), shown by CHECK. */
static char msg[256];

#define W 64
#define H 64
#define C 3
#define NPIX (W * H)
#define COUNT (NPIX * C)
#define NEXP 6

static const double exposures[NEXP] = {1.0 / 400, 1.0 / 50, 1.0 / 8,
                                       0.8,       5.0,      15.0};

struct bracket {
	struct camera_sensor sensor;
	float *E; /* true radiance, DN/s */
	uint16_t *raw[NEXP];
	float *dark[NEXP];
	struct hdr_frame frames[NEXP];
};

static void bracket_make(struct bracket *b, uint64_t seed, double lo, double hi,
                         unsigned dark_n)
{
	struct synth_rng r = {seed};

	synth_sensor(&b->sensor);
	b->E = malloc(COUNT * sizeof(float));
	synth_radiance(&r, b->E, COUNT, lo, hi);
	for (int i = 0; i < NEXP; i++) {
		b->raw[i] = malloc(COUNT * sizeof(uint16_t));
		b->dark[i] = malloc(COUNT * sizeof(float));
		synth_expose(&r, &b->sensor, b->E, COUNT, exposures[i],
		             b->raw[i]);
		synth_dark(&r, &b->sensor, COUNT, exposures[i], dark_n,
		           b->dark[i]);
		/* reverse order on purpose: the merge must not assume one */
		b->frames[NEXP - 1 - i] = (struct hdr_frame){
		        b->raw[i], b->dark[i], dark_n, exposures[i]};
	}
}

static void bracket_free(struct bracket *b)
{
	free(b->E);
	for (int i = 0; i < NEXP; i++) {
		free(b->raw[i]);
		free(b->dark[i]);
	}
}

/* Cramer-Rao bound of one sample's radiance from the unsaturated frames
 * of its true value (what an ideal estimator reaches). */
static double crb(const struct bracket *b, size_t k, double thr)
{
	const struct camera_sensor *s = &b->sensor;
	double fisher = 0, r2 = s->read_noise_dn * s->read_noise_dn;

	for (int i = 0; i < NEXP; i++) {
		double t = b->frames[i].exposure_s;
		double sig = b->E[k] * t;
		double c = r2 * (1.0 + 1.0 / b->frames[i].dark_frames);
		if (sig + s->black_level_dn >= thr)
			continue;
		fisher += t * t / (sig / s->gain_e_per_dn + c);
	}
	return fisher > 0 ? 1.0 / fisher : INFINITY;
}

struct errstats {
	double rel_rmse; /* sqrt(mean(((est - E)/E)^2)) */
	double z2;       /* mean (est - E)^2 / CRB: 1 = efficient */
	double zbias;    /* mean (est - E)/sqrt(CRB): 0 = unbiased */
	size_t n;
};

static struct errstats errors(const struct bracket *b, const float *est,
                              const uint8_t *mask, const struct hdr_params *p)
{
	struct errstats e = {0};
	double thr = p->sensor.white_level_dn -
	             p->saturation_margin * (p->sensor.white_level_dn -
	                                     p->sensor.black_level_dn);
	double se = 0, z2 = 0, zb = 0;

	for (size_t k = 0; k < COUNT; k++) {
		double v = crb(b, k, thr), d = est[k] - b->E[k];
		if (mask && mask[k / C])
			continue;
		if (!isfinite(v))
			continue;
		se += (d / b->E[k]) * (d / b->E[k]);
		z2 += d * d / v;
		zb += d / sqrt(v);
		e.n++;
	}
	e.rel_rmse = sqrt(se / e.n);
	e.z2 = z2 / e.n;
	e.zbias = zb / e.n;
	return e;
}

static void test_accuracy(void)
{
	struct bracket b;
	struct hdr_params p;
	struct hdr_stats st;
	float *est = malloc(COUNT * sizeof(float));
	float *obs = malloc(COUNT * sizeof(float));
	uint8_t *mask = malloc(NPIX);
	struct errstats e, eo;

	/* 2 .. 1e6 DN/s: the darkest only reach 30 DN in 15 s, the
	 * brightest are saturated in all but the 1/400 s frame. */
	bracket_make(&b, 42, 2.0, 1e6, 4);
	hdr_params_default(&p, &b.sensor);
	CHECK(hdr_merge(&p, b.frames, NEXP, W, H, C, est, mask, &st, msg,
	                sizeof msg) == OGM_OK,
	      "merge");
	CHECK(st.pixels == NPIX && st.saturated == 0 && st.low_snr == 0,
	      "stats %zu %zu %zu", st.pixels, st.saturated, st.low_snr);
	e = errors(&b, est, mask, &p);
	CHECK(e.n == COUNT, "all samples valid: %zu", e.n);
	CHECK(hdr_merge_observed(&p, b.frames, NEXP, W, H, C, obs, NULL, NULL,
	                         msg, sizeof msg) == OGM_OK,
	      "observed merge");
	eo = errors(&b, obs, NULL, &p);
	printf("predicted weights: rel RMSE %.5f, MSE/CRB %.3f, bias/sigma "
	       "%+.4f\n",
	       e.rel_rmse, e.z2, e.zbias);
	printf("observed weights:  rel RMSE %.5f, MSE/CRB %.3f, bias/sigma "
	       "%+.4f\n",
	       eo.rel_rmse, eo.z2, eo.zbias);
	/* Within 8% of the Cramer-Rao bound (measured 1.02) and unbiased to
	 * 3% of a sigma (12288 samples: the mean's own noise is 0.009
	 * sigma; measured -0.001). */
	CHECK(e.z2 < 1.08, "efficiency %.3f", e.z2);
	CHECK(fabs(e.zbias) < 0.03, "bias %.4f", e.zbias);
	CHECK(e.rel_rmse < 0.05, "rel RMSE %.4f", e.rel_rmse);
	/* Observed-value weights are biased low (see hdr.c; measured
	 * -0.043 sigma). */
	CHECK(eo.zbias < e.zbias - 0.02, "observed bias %.4f vs %.4f", eo.zbias,
	      e.zbias);
	bracket_free(&b);
	free(est);
	free(obs);
	free(mask);
}

/* Same bracket through both merges; the range decides how much the 8-bit
 * quantisation MergeDebevec needs costs it, so two ranges are checked:
 * the rig's (6 decades) and a bright one (3 decades, 1e3..1e6 DN/s,
 * where every sample has >= 15 DN in the 15 s frame). */
static void opencv_range(double lo, double hi, double min_ratio)
{
	struct bracket b;
	struct hdr_params p;
	float *est = malloc(COUNT * sizeof(float));
	float *cv = malloc(COUNT * sizeof(float));
	struct errstats e, ec;

	bracket_make(&b, 7, lo, hi, 4);
	hdr_params_default(&p, &b.sensor);
	CHECK(hdr_merge(&p, b.frames, NEXP, W, H, C, est, NULL, NULL, msg,
	                sizeof msg) == OGM_OK,
	      "merge");
	CHECK(cv_merge_debevec(&p, b.frames, NEXP, W, H, C, cv, msg,
	                       sizeof msg) == OGM_OK,
	      "opencv");
	e = errors(&b, est, NULL, &p);
	ec = errors(&b, cv, NULL, &p);
	printf("E %g..%g DN/s: rel RMSE ogm hdr_merge %.5f, OpenCV "
	       "MergeDebevec %.5f (%.1fx)\n",
	       lo, hi, e.rel_rmse, ec.rel_rmse, ec.rel_rmse / e.rel_rmse);
	CHECK(ec.rel_rmse > min_ratio * e.rel_rmse, "ours %.5f opencv %.5f",
	      e.rel_rmse, ec.rel_rmse);
	bracket_free(&b);
	free(est);
	free(cv);
}

static void test_opencv(void)
{
	opencv_range(2.0, 1e6, 10);
	opencv_range(1e3, 1e6, 2);
}

static void test_saturation(void)
{
	struct bracket b;
	struct hdr_params p;
	struct hdr_stats st;
	float *est = malloc(COUNT * sizeof(float));
	uint8_t *mask = malloc(NPIX);
	size_t expect_sat = 0;
	const float t0 = 1.0f / 400;

	bracket_make(&b, 3, 10.0, 1e4, 1);
	/* Every 5th pixel: the green channel so bright it clips even at
	 * 1/400 s; every 7th (not 5th): all channels at 5e5 DN/s, which
	 * clips all but the 1/400 and 1/50 s frames (the 1/50 s one only
	 * sometimes: 10000 DN > white); both rendered again. */
	for (size_t px = 0; px < NPIX; px++) {
		if (px % 5 == 0) {
			b.E[px * C + 1] = 1e8f;
			expect_sat++;
		} else if (px % 7 == 0) {
			for (int c = 0; c < C; c++)
				b.E[px * C + c] = 5e5f;
		}
	}
	{
		struct synth_rng r = {99};
		for (int i = 0; i < NEXP; i++)
			synth_expose(&r, &b.sensor, b.E, COUNT, exposures[i],
			             b.raw[i]);
	}
	hdr_params_default(&p, &b.sensor);
	CHECK(hdr_merge(&p, b.frames, NEXP, W, H, C, est, mask, &st, msg,
	                sizeof msg) == OGM_OK,
	      "merge");
	CHECK(st.saturated == expect_sat, "saturated %zu, expected %zu",
	      st.saturated, expect_sat);
	for (size_t px = 0; px < NPIX; px++) {
		size_t k = px * C + 1;
		if (px % 5 == 0) {
			/* kept from the shortest exposure: (raw - dark)/t */
			float want = (b.raw[0][k] - b.dark[0][k]) / t0;
			CHECK(mask[px] == HDR_MASK_SATURATED, "px %zu mask %u",
			      px, mask[px]);
			CHECK(fabsf(est[k] - want) <= 1e-3f * want,
			      "px %zu: %g, want %g", px, est[k], want);
			CHECK(est[k] < 2e6f, "px %zu: a lower bound", px);
		} else {
			CHECK(mask[px] == 0, "px %zu mask %u", px, mask[px]);
		}
		if (px % 7 == 0 && px % 5) {
			/* from 1-2 frames: within 5 sigma of the CRB */
			for (int c = 0; c < C; c++) {
				size_t kk = px * C + c;
				double sd =
				        sqrt(crb(&b, kk, 4095 - 0.02 * 4031));
				CHECK(fabs(est[kk] - 5e5) < 5 * sd,
				      "px %zu: %g (sd %g)", px, est[kk], sd);
			}
		}
	}
	bracket_free(&b);
	free(est);
	free(mask);
}

static void test_snr(void)
{
	struct bracket b;
	struct hdr_params p;
	struct hdr_stats st;
	float *est = malloc(COUNT * sizeof(float));
	uint8_t *mask = malloc(NPIX);
	size_t expect = 0;

	/* 0.05 DN/s in the red channel of every 3rd pixel: 0.75 DN in
	 * 15 s against 2.5 DN read noise, SNR < 1. The rest >= 50 DN/s
	 * reach SNR > 20 in the 15 s frame. */
	bracket_make(&b, 11, 50.0, 1e5, 4);
	for (size_t px = 0; px < NPIX; px += 3) {
		b.E[px * C] = 0.05f;
		expect++;
	}
	{
		struct synth_rng r = {5};
		for (int i = 0; i < NEXP; i++)
			synth_expose(&r, &b.sensor, b.E, COUNT, exposures[i],
			             b.raw[i]);
	}
	hdr_params_default(&p, &b.sensor);
	p.min_snr = 5;
	CHECK(hdr_merge(&p, b.frames, NEXP, W, H, C, est, mask, &st, msg,
	                sizeof msg) == OGM_OK,
	      "merge");
	CHECK(st.low_snr == expect && st.saturated == 0, "low snr %zu of %zu",
	      st.low_snr, expect);
	for (size_t px = 0; px < NPIX; px++)
		CHECK(mask[px] == (px % 3 ? 0 : HDR_MASK_LOW_SNR),
		      "px %zu mask %u", px, mask[px]);
	bracket_free(&b);
	free(est);
	free(mask);
}

static void test_args(void)
{
	struct hdr_params p;
	struct camera_sensor s;
	uint16_t raw[12] = {0};
	float out[12];
	struct hdr_frame f[HDR_MAX_FRAMES + 1];

	synth_sensor(&s);
	hdr_params_default(&p, &s);
	for (int i = 0; i <= HDR_MAX_FRAMES; i++)
		f[i] = (struct hdr_frame){raw, NULL, 0, 0.01 * (i + 1)};
	CHECK(hdr_merge(&p, f, 0, 2, 2, 3, out, NULL, NULL, msg, sizeof msg) ==
	              OGM_ERR_INVAL,
	      "n=0");
	CHECK(hdr_merge(&p, f, HDR_MAX_FRAMES + 1, 2, 2, 3, out, NULL, NULL,
	                msg, sizeof msg) == OGM_ERR_RANGE,
	      "too many frames");
	CHECK(!strcmp(msg, "hdr: 33 frames in a bracket, at most 32"),
	      "too many frames: %s", msg);
	CHECK(hdr_merge(&p, f, 2, 0, 2, 3, out, NULL, NULL, msg, sizeof msg) ==
	              OGM_ERR_INVAL,
	      "width 0");
	CHECK(hdr_merge(&p, f, 2, 2, 2, 3, NULL, NULL, NULL, msg, sizeof msg) ==
	              OGM_ERR_INVAL,
	      "no output");
	f[1].exposure_s = 0;
	CHECK(hdr_merge(&p, f, 2, 2, 2, 3, out, NULL, NULL, msg, sizeof msg) ==
	              OGM_ERR_INVAL,
	      "exposure 0");
	f[1].exposure_s = NAN;
	CHECK(hdr_merge(&p, f, 2, 2, 2, 3, out, NULL, NULL, msg, sizeof msg) ==
	              OGM_ERR_INVAL,
	      "exposure NaN");
	f[1].exposure_s = 0.02;
	p.sensor.white_level_dn = p.sensor.black_level_dn;
	CHECK(hdr_merge(&p, f, 2, 2, 2, 3, out, NULL, NULL, msg, sizeof msg) ==
	              OGM_ERR_INVAL,
	      "white <= black");
	CHECK(!strncmp(msg, "hdr: bad sensor model (", 23), "model: %s", msg);
	hdr_params_default(&p, &s);
	p.sensor.gain_e_per_dn = 0;
	CHECK(hdr_merge(&p, f, 2, 2, 2, 3, out, NULL, NULL, msg, sizeof msg) ==
	              OGM_ERR_INVAL,
	      "gain 0");
	hdr_params_default(&p, &s);
	CHECK(hdr_merge(&p, f, 2, 2, 2, 3, out, NULL, NULL, msg, sizeof msg) ==
	              OGM_OK,
	      "ok");
	/* raw 0 is below the black level 64: negative radiance is kept,
	 * not clamped (clamping would bias dark pixels) */
	CHECK(out[0] < 0, "negative kept: %g", out[0]);
}

/* The simulator's own sensor (hil/sensor.c, what `ogm-sim serve` renders
 * with: Poisson shot noise, read noise, dark current, full-well clip, ADC)
 * instead of hdr_synth's: the merge against the sim's true radiance. */
static void test_sim_sensor(void)
{
	struct sensor_model m;
	struct hdr_params p;
	struct bracket b;
	float *rate[3], *zero[3], *est = malloc(COUNT * sizeof(float));
	float *cv = malloc(COUNT * sizeof(float));
	uint8_t *mask = malloc(NPIX);
	struct synth_rng r = {31};
	struct errstats e, ec;
	struct hdr_stats st;
	const unsigned ndark = 4;

	sensor_model_default(&m, 12);
	memset(&b, 0, sizeof(b));
	camera_sensor_default(&b.sensor, 12);
	b.sensor.gain_e_per_dn = m.gain_e_per_dn;
	b.sensor.read_noise_dn = m.read_noise_e / m.gain_e_per_dn;
	b.sensor.black_level_dn = m.black_level_dn;
	b.sensor.white_level_dn =
	        m.full_well_e / m.gain_e_per_dn + m.black_level_dn;
	b.sensor.dark_current_e_s = m.dark_e_per_s;
	b.sensor.full_well_e = m.full_well_e;
	b.E = malloc(COUNT * sizeof(float));
	/* 10 .. 5e6 e-/s: the darkest collect 150 e- in 15 s, the brightest
	 * fill the well in 4 ms (only the 1/400 s frame is unsaturated) */
	for (int c = 0; c < 3; c++) {
		rate[c] = malloc(NPIX * sizeof(float));
		zero[c] = calloc(NPIX, sizeof(float));
		synth_radiance(&r, rate[c], NPIX, 10, 5e6);
		for (size_t px = 0; px < NPIX; px++)
			b.E[px * C + c] =
			        (float)(rate[c][px] / m.gain_e_per_dn);
	}
	for (int i = 0; i < NEXP; i++) {
		uint16_t *tmp = malloc(COUNT * sizeof(uint16_t));
		b.raw[i] = malloc(COUNT * sizeof(uint16_t));
		b.dark[i] = calloc(COUNT, sizeof(float));
		CHECK(sensor_expose(&m, (const float *const *)rate, NPIX,
		                    exposures[i], 1.0, 5, (uint64_t)i,
		                    b.raw[i]) == 0,
		      "expose");
		for (unsigned d = 0; d < ndark; d++) {
			CHECK(sensor_expose(&m, (const float *const *)zero,
			                    NPIX, exposures[i], 0.0, 5,
			                    100u + i * ndark + d, tmp) == 0,
			      "dark");
			for (size_t k = 0; k < COUNT; k++)
				b.dark[i][k] += tmp[k] / (float)ndark;
		}
		free(tmp);
		b.frames[i] = (struct hdr_frame){b.raw[i], b.dark[i], ndark,
		                                 exposures[i]};
	}
	hdr_params_default(&p, &b.sensor);
	CHECK(hdr_merge(&p, b.frames, NEXP, W, H, C, est, mask, &st, msg,
	                sizeof msg) == OGM_OK,
	      "merge");
	CHECK(st.saturated == 0, "saturated %zu", st.saturated);
	CHECK(cv_merge_debevec(&p, b.frames, NEXP, W, H, C, cv, msg,
	                       sizeof msg) == OGM_OK,
	      "opencv");
	e = errors(&b, est, mask, &p);
	ec = errors(&b, cv, NULL, &p);
	printf("sim sensor: ogm rel RMSE %.5f (MSE/CRB %.3f, bias/sigma "
	       "%+.4f), OpenCV %.5f\n",
	       e.rel_rmse, e.z2, e.zbias, ec.rel_rmse);
	CHECK(e.n == COUNT, "valid %zu", e.n);
	/* the CRB here leaves out dark-current shot noise (1 e-/s: at most
	 * 15 e- against >= 150 e- of signal), hence a little slack */
	CHECK(e.z2 < 1.15, "efficiency %.3f", e.z2);
	CHECK(fabs(e.zbias) < 0.04, "bias %.4f", e.zbias);
	CHECK(ec.rel_rmse > 5 * e.rel_rmse, "opencv %.5f ours %.5f",
	      ec.rel_rmse, e.rel_rmse);
	for (int c = 0; c < 3; c++) {
		free(rate[c]);
		free(zero[c]);
	}
	bracket_free(&b);
	free(est);
	free(cv);
	free(mask);
}

int main(int argc, char **argv)
{
	const char *which = argc > 1 ? argv[1] : "all";
	int all = !strcmp(which, "all"), ran = 0;

	if (all || !strcmp(which, "accuracy"))
		test_accuracy(), ran++;
	if (all || !strcmp(which, "opencv"))
		test_opencv(), ran++;
	if (all || !strcmp(which, "saturation"))
		test_saturation(), ran++;
	if (all || !strcmp(which, "snr"))
		test_snr(), ran++;
	if (all || !strcmp(which, "sim_sensor"))
		test_sim_sensor(), ran++;
	if (all || !strcmp(which, "args"))
		test_args(), ran++;
	if (!ran) {
		fprintf(stderr, "unknown subtest %s\n", which);
		return 2;
	}
	return check_report();
}
