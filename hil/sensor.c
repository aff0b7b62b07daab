/* sensor.c - shot/read/dark noise, full well, ADC and 8-bit response */
#include "sensor.h"

#include <math.h>

#include "ogm_err.h" // OGM_OK, OGM_ERR_INVAL

void sensor_model_default(struct sensor_model *m, int adc_bits)
{
	m->full_well_e = 20000.0;
	m->read_noise_e = 2.5;
	m->dark_e_per_s = 1.0;
	m->response_8bit = 0;
	m->response_gamma = 2.2;
	m->prnu = 0.0;
	m->dsnu_e = 0.0;
	m->fpn_seed = 1;
	switch (adc_bits) {
	case 12:
		m->adc_bits = 12;
		m->gain_e_per_dn = 5.0;
		m->black_level_dn = 64.0;
		break;
	case 16:
		m->adc_bits = 16;
		m->gain_e_per_dn = 0.3125;
		m->black_level_dn = 1024.0;
		break;
	default:
		m->adc_bits = 14;
		m->gain_e_per_dn = 1.25;
		m->black_level_dn = 256.0;
		break;
	}
}

int sensor_model_check(const struct sensor_model *m)
{
	if (!m)
		return OGM_ERR_INVAL;
	if (m->adc_bits != 12 && m->adc_bits != 14 && m->adc_bits != 16)
		return OGM_ERR_INVAL;
	/* The negated comparisons also reject NaN. */
	if (!(m->gain_e_per_dn > 0.0) || !(m->full_well_e > 0.0) ||
	    !(m->read_noise_e >= 0.0) || !(m->dark_e_per_s >= 0.0) ||
	    !(m->black_level_dn >= 0.0) ||
	    !(m->black_level_dn < (double)((1u << m->adc_bits) - 1u)))
		return OGM_ERR_INVAL;
	if (!(m->prnu >= 0.0) || !(m->prnu < 0.2) || !(m->dsnu_e >= 0.0) ||
	    !isfinite(m->dsnu_e))
		return OGM_ERR_INVAL;
	if (m->response_8bit && !(m->response_gamma > 0.0))
		return OGM_ERR_INVAL;
	return OGM_OK;
}

int sensor_output_bits(const struct sensor_model *m)
{
	return m->response_8bit ? 8 : m->adc_bits;
}

unsigned sensor_max_dn(const struct sensor_model *m)
{
	return (1u << sensor_output_bits(m)) - 1u;
}

double sensor_output_black(const struct sensor_model *m)
{
	return m->response_8bit ? 0.0 : m->black_level_dn;
}

double sensor_response(const struct sensor_model *m, double x)
{
	if (!(x > 0.0))
		return 0.0;
	if (x >= 1.0)
		return 255.0;
	return 255.0 * pow(x, 1.0 / m->response_gamma);
}

double sensor_mean_dn(const struct sensor_model *m, double e)
{
	return e / m->gain_e_per_dn + m->black_level_dn;
}

double sensor_var_dn(const struct sensor_model *m, double e)
{
	return (e + m->read_noise_e * m->read_noise_e) /
	       (m->gain_e_per_dn * m->gain_e_per_dn);
}

/* splitmix64: a small, fast, well-mixed stream; one per frame. */
static uint64_t mix64(uint64_t *state)
{
	uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
	return z ^ (z >> 31);
}

/* Uniform in (0, 1): never 0, so log() is safe. */
static double uniform(uint64_t *state)
{
	return ((double)(mix64(state) >> 11) + 0.5) *
	       (1.0 / 9007199254740992.0);
}

struct gauss {
	uint64_t state;
	double spare;
	int has_spare;
};

/* Standard normal by Marsaglia's polar method (no trigonometry), both
 * outputs used. */
static double gauss_next(struct gauss *g)
{
	if (g->has_spare) {
		g->has_spare = 0;
		return g->spare;
	}
	double x, y, r;
	do {
		x = 2.0 * uniform(&g->state) - 1.0;
		y = 2.0 * uniform(&g->state) - 1.0;
		r = x * x + y * y;
	} while (r >= 1.0);
	double f = sqrt(-2.0 * log(r) / r);
	g->spare = y * f;
	g->has_spare = 1;
	return x * f;
}

void sensor_fpn(const struct sensor_model *m, size_t i, int c, double *gain,
                double *offset_e)
{
	/* One short stream per (seed, pixel, channel): two normals by the
	 * polar method, the first for the gain, the second for the offset. */
	uint64_t s0 = m->fpn_seed ^ 0x66706e2d6d617073ull;
	struct gauss g = {.state = mix64(&s0) ^
	                           ((uint64_t)i * 3u + (uint64_t)c) *
	                                   0x9fb21c651e98df25ull};
	(void)mix64(&g.state);
	double z = gauss_next(&g), z2 = gauss_next(&g);
	*gain = 1.0 + m->prnu * z;
	*offset_e = m->dsnu_e * z2;
}

/* Poisson(lambda): exact by inversion for small means, normal above. */
static double poisson(struct gauss *g, double lambda)
{
	if (lambda <= 0.0)
		return 0.0;
	if (lambda < 30.0) {
		double u = uniform(&g->state);
		double p = exp(-lambda), cdf = p;
		int k = 0;
		while (u > cdf && k < 200) {
			k++;
			p *= lambda / k;
			cdf += p;
		}
		return k;
	}
	double n = lambda + sqrt(lambda) * gauss_next(g);
	return n > 0.0 ? n : 0.0;
}

int sensor_expose(const struct sensor_model *m, const float *const rate[3],
                  size_t npix, double exposure_s, double open_fraction,
                  uint64_t seed, uint64_t frame_seq, uint16_t *rgb)
{
	if (sensor_model_check(m) != OGM_OK || !rate || !rate[0] || !rate[1] ||
	    !rate[2] || !rgb || !(exposure_s >= 0.0) ||
	    !(open_fraction >= 0.0) || !(open_fraction <= 1.0))
		return OGM_ERR_INVAL;

	/* Seed the frame's stream from both numbers so that neighbouring
	 * seeds or frames do not share streams. */
	uint64_t s0 = seed ^ 0x6f676d2d73656e73ull;
	struct gauss g = {.state = mix64(&s0) ^
	                           frame_seq * 0xd1b54a32d192ed03ull};
	(void)mix64(&g.state);

	double light_t = exposure_s * open_fraction;
	double dark = m->dark_e_per_s * exposure_s;
	double inv_gain = 1.0 / m->gain_e_per_dn;
	double adc_max = (double)((1u << m->adc_bits) - 1u);
	double span = adc_max - m->black_level_dn;
	double read_var = m->read_noise_e * m->read_noise_e;
	int fpn = m->prnu > 0.0 || m->dsnu_e > 0.0;

	for (size_t i = 0; i < npix; i++) {
		for (int c = 0; c < 3; c++) {
			double r = rate[c][i], pg = 1.0, off = 0.0;
			if (fpn)
				sensor_fpn(m, i, c, &pg, &off);
			double lambda =
			        (r > 0.0 ? r * pg : 0.0) * light_t + dark;
			double v;
			if (lambda >= 30.0 &&
			    lambda + 10.0 * sqrt(lambda) < m->full_well_e) {
				/* normal shot + normal read noise in one
				 * draw; the full well is 10 sigma away */
				v = lambda +
				    sqrt(lambda + read_var) * gauss_next(&g);
			} else {
				double n = poisson(&g, lambda);
				if (n > m->full_well_e)
					n = m->full_well_e;
				v = n + m->read_noise_e * gauss_next(&g);
			}
			double dn = floor((v + off) * inv_gain +
			                  m->black_level_dn + 0.5);
			if (dn < 0.0)
				dn = 0.0;
			if (dn > adc_max)
				dn = adc_max;
			if (m->response_8bit)
				dn = floor(sensor_response(
				                   m, (dn - m->black_level_dn) /
				                              span) +
				           0.5);
			rgb[i * 3 + (size_t)c] = (uint16_t)dn;
		}
	}
	return OGM_OK;
}
