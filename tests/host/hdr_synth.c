/* hdr_synth.c - synthetic brackets (see hdr_synth.h) */
#include <math.h>

#include "hdr_synth.h"

static uint64_t next(struct synth_rng *r)
{
	/* splitmix64: small, good enough for test noise */
	uint64_t z = (r->s += 0x9e3779b97f4a7c15ull);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
	return z ^ (z >> 31);
}

double synth_uniform(struct synth_rng *r)
{
	return ((double)(next(r) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

double synth_normal(struct synth_rng *r)
{
	double u = synth_uniform(r), v = synth_uniform(r);
	return sqrt(-2.0 * log(u)) * cos(6.283185307179586 * v);
}

double synth_poisson(struct synth_rng *r, double mean)
{
	if (mean <= 0)
		return 0;
	if (mean < 40) {
		/* Knuth: exact for small means */
		double l = exp(-mean), p = 1.0;
		int k = -1;
		do {
			k++;
			p *= synth_uniform(r);
		} while (p > l);
		return k;
	}
	/* Large means: the normal approximation with continuity; its
	 * skew error is far below the read noise at these levels. */
	double x = floor(mean + sqrt(mean) * synth_normal(r) + 0.5);
	return x < 0 ? 0 : x;
}

void synth_sensor(struct camera_sensor *s)
{
	camera_sensor_default(s, 12);
	s->gain_e_per_dn = 1.5;
	s->read_noise_dn = 2.5;
	s->black_level_dn = 64;
	s->white_level_dn = 4095;
	s->full_well_e = 4095 * 1.5;
	s->measured = 1;
}

void synth_expose(struct synth_rng *r, const struct camera_sensor *s,
                  const float *E, size_t count, double t, uint16_t *out)
{
	double g = s->gain_e_per_dn;

	for (size_t k = 0; k < count; k++) {
		double e = synth_poisson(r, E[k] * t * g);
		double dn = e / g + s->black_level_dn +
		            s->read_noise_dn * synth_normal(r);
		dn = floor(dn + 0.5);
		if (dn < 0)
			dn = 0;
		if (dn > s->white_level_dn)
			dn = s->white_level_dn;
		out[k] = (uint16_t)dn;
	}
}

void synth_dark(struct synth_rng *r, const struct camera_sensor *s,
                size_t count, double t, unsigned n, float *out)
{
	(void)t; /* no dark current in this model */
	for (size_t k = 0; k < count; k++) {
		double sum = 0;
		for (unsigned i = 0; i < n; i++) {
			double dn =
			        floor(s->black_level_dn +
			              s->read_noise_dn * synth_normal(r) + 0.5);
			sum += dn;
		}
		out[k] = (float)(sum / n);
	}
}

void synth_radiance(struct synth_rng *r, float *E, size_t count, double lo,
                    double hi)
{
	double a = log(lo), b = log(hi);
	for (size_t k = 0; k < count; k++)
		E[k] = (float)exp(a + (b - a) * synth_uniform(r));
}
