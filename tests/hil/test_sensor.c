/* test_sensor.c - the camera's sensor model: noise statistics, dark
 * current, saturation, 8-bit response, determinism, argument checks. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../protocol/check.h"
#include "ogm_err.h"
#include "sensor.h"

#define W 128
#define H 128
#define N (W * H)

struct stats {
	double mean, var;
	unsigned min, max;
};

static void frame_stats(const uint16_t *rgb, size_t n, struct stats *s)
{
	double sum = 0.0, sum2 = 0.0;
	s->min = 65535;
	s->max = 0;
	for (size_t i = 0; i < n; i++) {
		sum += rgb[i];
		if (rgb[i] < s->min)
			s->min = rgb[i];
		if (rgb[i] > s->max)
			s->max = rgb[i];
	}
	s->mean = sum / (double)n;
	for (size_t i = 0; i < n; i++)
		sum2 += (rgb[i] - s->mean) * (rgb[i] - s->mean);
	s->var = sum2 / (double)(n - 1);
}

/* Expose a flat field of `rate` e-/s on all channels. */
static void flat(const struct sensor_model *m, double rate, double t,
                 double open, uint64_t seed, uint64_t seq, uint16_t *rgb)
{
	static float plane[N];
	for (size_t i = 0; i < N; i++)
		plane[i] = (float)rate;
	const float *const r[3] = {plane, plane, plane};
	CHECK_EQ(sensor_expose(m, r, N, t, open, seed, seq, rgb), OGM_OK);
}

/* Mean and variance within 5 standard errors of the model's prediction
 * (plus the 1/12 DN^2 of rounding); 3 * N samples. */
static void check_level(const struct sensor_model *m, double electrons)
{
	static uint16_t rgb[3 * N];
	static uint64_t seq;
	/* a fresh stream per level: shared draws would correlate them */
	flat(m, electrons, 1.0, 1.0, 7, ++seq, rgb);
	struct stats s;
	frame_stats(rgb, 3 * N, &s);
	double e = electrons + m->dark_e_per_s;
	double mu = sensor_mean_dn(m, e);
	double var = sensor_var_dn(m, e) + 1.0 / 12.0;
	double n = 3.0 * N;
	double se_mean = sqrt(var / n), se_var = var * sqrt(2.0 / (n - 1));
	printf("  %8.1f e-: mean %.3f (model %.3f +- %.3f), var %.3f "
	       "(model %.3f +- %.3f)\n",
	       electrons, s.mean, mu, se_mean, s.var, var, se_var);
	CHECK(fabs(s.mean - mu) < 5.0 * se_mean + 0.02);
	CHECK(fabs(s.var - var) < 5.0 * se_var + 0.02);
}

static void test_stats(void)
{
	struct sensor_model m;
	for (int bits = 12; bits <= 16; bits += 2) {
		sensor_model_default(&m, bits);
		CHECK_EQ(m.adc_bits, bits);
		CHECK_EQ(sensor_model_check(&m), OGM_OK);
		printf(" %d-bit, gain %.4f e-/DN:\n", bits, m.gain_e_per_dn);
		/* small means use the exact Poisson draw, larger the normal */
		double levels[] = {4.0, 25.0, 400.0, 5000.0, 15000.0};
		for (size_t k = 0; k < sizeof(levels) / sizeof(levels[0]); k++)
			if (bits != 12 || levels[k] >= 400.0)
				check_level(&m, levels[k]);
	}
	/* Read noise alone: gain 1, no dark current, large read noise. */
	sensor_model_default(&m, 16);
	m.gain_e_per_dn = 1.0;
	m.dark_e_per_s = 0.0;
	m.read_noise_e = 20.0;
	check_level(&m, 0.0);
}

static void test_dark(void)
{
	static uint16_t rgb[3 * N];
	struct sensor_model m;
	sensor_model_default(&m, 16);
	m.dark_e_per_s = 50.0;
	/* Shutter closed: only dark current over the whole exposure. */
	flat(&m, 1e6, 10.0, 0.0, 3, 1, rgb);
	struct stats s;
	frame_stats(rgb, 3 * N, &s);
	double mu = sensor_mean_dn(&m, 500.0);
	double se = sqrt((sensor_var_dn(&m, 500.0) + 1.0 / 12.0) / (3.0 * N));
	CHECK(fabs(s.mean - mu) < 5.0 * se);
	/* Open for half the exposure: half the light. */
	flat(&m, 1000.0, 10.0, 0.5, 3, 2, rgb);
	frame_stats(rgb, 3 * N, &s);
	mu = sensor_mean_dn(&m, 5500.0);
	se = sqrt((sensor_var_dn(&m, 5500.0) + 1.0 / 12.0) / (3.0 * N));
	CHECK(fabs(s.mean - mu) < 5.0 * se);
}

static void test_saturation(void)
{
	static uint16_t rgb[3 * N];
	struct sensor_model m;
	struct stats s;
	/* Full well first (defaults): 20000 e- -> 16256 DN at 14 bit, then
	 * only read noise (2.5 e- = 2 DN) on top. */
	sensor_model_default(&m, 14);
	flat(&m, 1e7, 1.0, 1.0, 5, 1, rgb);
	frame_stats(rgb, 3 * N, &s);
	double fw = m.full_well_e / m.gain_e_per_dn + m.black_level_dn;
	CHECK(fabs(s.mean - fw) < 0.1);
	CHECK(s.max <= (unsigned)fw + 12 && s.min >= (unsigned)fw - 12);
	CHECK(s.max < sensor_max_dn(&m));
	/* ADC first: gain 1 e-/DN puts full well beyond 16383. */
	m.gain_e_per_dn = 1.0;
	flat(&m, 1e7, 1.0, 1.0, 5, 2, rgb);
	frame_stats(rgb, 3 * N, &s);
	CHECK_EQ(s.min, 16383);
	CHECK_EQ(s.max, 16383);
	/* 12 bit, ADC first. */
	sensor_model_default(&m, 12);
	m.gain_e_per_dn = 2.0;
	flat(&m, 1e7, 1.0, 1.0, 5, 3, rgb);
	frame_stats(rgb, 3 * N, &s);
	CHECK_EQ(s.min, 4095);
	CHECK_EQ(s.max, 4095);
	CHECK_EQ(sensor_max_dn(&m), 4095);
	/* Nothing below 0: black level 0 and read noise clip at 0. */
	sensor_model_default(&m, 16);
	m.black_level_dn = 0.0;
	m.dark_e_per_s = 0.0;
	flat(&m, 0.0, 1.0, 1.0, 5, 4, rgb);
	frame_stats(rgb, 3 * N, &s);
	CHECK_EQ(s.min, 0);
	CHECK(s.max > 0);
}

static void test_response(void)
{
	static uint16_t rgb[3 * N];
	struct sensor_model m;
	sensor_model_default(&m, 14);
	m.response_8bit = 1;
	CHECK_EQ(sensor_output_bits(&m), 8);
	CHECK_EQ(sensor_max_dn(&m), 255);
	CHECK(sensor_output_black(&m) == 0.0);
	CHECK(sensor_response(&m, 0.0) == 0.0);
	CHECK(sensor_response(&m, 1.0) == 255.0);
	CHECK(fabs(sensor_response(&m, 0.5) - 255.0 * pow(0.5, 1 / 2.2)) <
	      1e-9);
	double span = (16383.0 - m.black_level_dn) * m.gain_e_per_dn;
	double prev = -1.0;
	for (double x = 0.05; x < 1.0; x += 0.15) {
		flat(&m, x * span, 1.0, 1.0, 9, 1, rgb);
		struct stats s;
		frame_stats(rgb, 3 * N, &s);
		CHECK(s.max <= 255);
		/* mean of the rounded curve ~ curve at the mean (noise of
		 * ~0.01 in x is small against the curvature here) */
		double want = sensor_response(&m, x + m.dark_e_per_s / span);
		CHECK(fabs(s.mean - want) < 0.6);
		CHECK(s.mean > prev);
		prev = s.mean;
	}
}

static void test_determinism(void)
{
	static uint16_t a[3 * N], b[3 * N];
	struct sensor_model m;
	sensor_model_default(&m, 12);
	flat(&m, 3000.0, 0.5, 1.0, 42, 7, a);
	flat(&m, 3000.0, 0.5, 1.0, 42, 7, b);
	CHECK(memcmp(a, b, sizeof(a)) == 0);
	flat(&m, 3000.0, 0.5, 1.0, 42, 8, b);
	CHECK(memcmp(a, b, sizeof(a)) != 0);
	flat(&m, 3000.0, 0.5, 1.0, 43, 7, b);
	CHECK(memcmp(a, b, sizeof(a)) != 0);
	/* Neighbouring frames are uncorrelated. */
	flat(&m, 3000.0, 0.5, 1.0, 42, 8, b);
	double ma = 0, mb = 0, cab = 0, va = 0, vb = 0;
	for (size_t i = 0; i < 3 * N; i++) {
		ma += a[i];
		mb += b[i];
	}
	ma /= 3 * N;
	mb /= 3 * N;
	for (size_t i = 0; i < 3 * N; i++) {
		cab += (a[i] - ma) * (b[i] - mb);
		va += (a[i] - ma) * (a[i] - ma);
		vb += (b[i] - mb) * (b[i] - mb);
	}
	double r = cab / sqrt(va * vb);
	CHECK(fabs(r) < 5.0 / sqrt(3.0 * N));
}

static void test_check(void)
{
	struct sensor_model m;
	static uint16_t rgb[3 * 4];
	float p[4] = {1, 2, 3, 4};
	const float *const r[3] = {p, p, p};
	sensor_model_default(&m, 13); /* falls back to 14 */
	CHECK_EQ(m.adc_bits, 14);
	m.adc_bits = 10;
	CHECK_EQ(sensor_model_check(&m), OGM_ERR_INVAL);
	CHECK_EQ(sensor_expose(&m, r, 4, 1.0, 1.0, 0, 0, rgb), OGM_ERR_INVAL);
	sensor_model_default(&m, 14);
	m.gain_e_per_dn = 0.0;
	CHECK_EQ(sensor_model_check(&m), OGM_ERR_INVAL);
	sensor_model_default(&m, 14);
	m.read_noise_e = NAN;
	CHECK_EQ(sensor_model_check(&m), OGM_ERR_INVAL);
	sensor_model_default(&m, 14);
	m.black_level_dn = 16383.0;
	CHECK_EQ(sensor_model_check(&m), OGM_ERR_INVAL);
	sensor_model_default(&m, 14);
	CHECK_EQ(sensor_expose(&m, r, 4, -1.0, 1.0, 0, 0, rgb), OGM_ERR_INVAL);
	CHECK_EQ(sensor_expose(&m, r, 4, 1.0, 1.5, 0, 0, rgb), OGM_ERR_INVAL);
	CHECK_EQ(sensor_expose(&m, r, 4, 1.0, 1.0, 0, 0, NULL), OGM_ERR_INVAL);
	CHECK_EQ(sensor_expose(&m, r, 4, 1.0, 1.0, 0, 0, rgb), OGM_OK);
}

static const struct {
	const char *name;
	void (*fn)(void);
} cases[] = {
        {"stats", test_stats},
        {"dark", test_dark},
        {"saturation", test_saturation},
        {"response", test_response},
        {"determinism", test_determinism},
        {"check", test_check},
};

int main(int argc, char **argv)
{
	int ran = 0;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++)
		if (argc < 2 || strcmp(argv[1], cases[i].name) == 0) {
			printf("sensor_%s\n", cases[i].name);
			cases[i].fn();
			ran++;
		}
	CHECK(ran > 0);
	return check_report();
}
