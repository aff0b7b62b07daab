/* simcam.c - radiance of a scene and the raw frame the sensor makes of it */
#include "simcam.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ogm_err.h" // OGM_OK, OGM_ERR_*

#define DEG (M_PI / 180.0)

void simcam_optics_default(struct simcam_optics *o)
{
	o->light_e_per_s[0] = 120000.0;
	o->light_e_per_s[1] = 140000.0;
	o->light_e_per_s[2] = 100000.0;
	o->analyzer_transmittance = 0.9;
	o->has_colour = 0;
	for (int i = 0; i < 3; i++)
		for (int k = 0; k < 3; k++)
			o->colour[i][k] = i == k;
}

void simcam_optics_colour_default(struct simcam_optics *o)
{
	static const double m[3][3] = {
	        {0.78, 0.18, 0.04}, {0.10, 0.80, 0.10}, {0.03, 0.17, 0.80}};
	o->has_colour = 1;
	memcpy(o->colour, m, sizeof(m));
}

int simcam_write_truth(FILE *f, const struct sensor_model *m,
                       const struct simcam_optics *o, int width, int height)
{
	/* Numbers only (no user text), so printf is enough; %.17g keeps
	 * every double exact. */
	fprintf(f,
	        "{\n  \"format\": \"ogm-sim-camera-truth\",\n  \"version\": "
	        "1,\n"
	        "  \"width\": %d,\n  \"height\": %d,\n"
	        "  \"gain_e_per_dn\": %.17g,\n  \"k_dn_per_e\": %.17g,\n"
	        "  \"read_noise_e\": %.17g,\n  \"dark_current_e_s\": %.17g,\n"
	        "  \"black_level_dn\": %.17g,\n  \"full_well_e\": %.17g,\n"
	        "  \"adc_bits\": %d,\n  \"output_bits\": %d,\n"
	        "  \"saturation_e\": %.17g,\n"
	        "  \"prnu\": %.17g,\n  \"dsnu_e\": %.17g,\n"
	        "  \"fpn_seed\": %llu,\n  \"response_8bit\": %s,\n"
	        "  \"response_gamma\": %.17g,\n",
	        width, height, m->gain_e_per_dn, 1.0 / m->gain_e_per_dn,
	        m->read_noise_e, m->dark_e_per_s, m->black_level_dn,
	        m->full_well_e, m->adc_bits, sensor_output_bits(m),
	        simcam_saturation_e(m), m->prnu, m->dsnu_e,
	        (unsigned long long)m->fpn_seed,
	        m->response_8bit ? "true" : "false", m->response_gamma);
	fprintf(f, "  \"light_e_per_s\": [%.17g, %.17g, %.17g],\n",
	        o->light_e_per_s[0], o->light_e_per_s[1], o->light_e_per_s[2]);
	fprintf(f, "  \"colour_matrix\": [");
	for (int i = 0; i < 3; i++)
		fprintf(f, "%s[%.17g, %.17g, %.17g]", i ? ", " : "",
		        o->has_colour ? o->colour[i][0] : (double)(i == 0),
		        o->has_colour ? o->colour[i][1] : (double)(i == 1),
		        o->has_colour ? o->colour[i][2] : (double)(i == 2));
	fprintf(f, "]\n}\n");
	return ferror(f) ? OGM_ERR_IO : OGM_OK;
}

double simcam_saturation_e(const struct sensor_model *m)
{
	/* The smaller of the full well and the ADC's range above black. */
	double adc = ((double)((1u << m->adc_bits) - 1u) - m->black_level_dn) *
	             m->gain_e_per_dn;
	return adc < m->full_well_e ? adc : m->full_well_e;
}

void simcam_scene_default(struct simcam_scene *sc)
{
	sc->theta_c_deg = 15.0;
	sc->phi_c_deg = 0.0;
	sc->theta_i_deg = 15.0;
	sc->phi_i_deg = 180.0;
	sc->stage_deg = 0.0;
	sc->light_pol_deg = 0.0;
	sc->analyzer_in = 0;
	sc->analyzer_deg = 0.0;
	sc->shutter_open = 1.0;
	sc->exposure_s = 1.0 / 50.0;
}

void simcam_pol_factors(const struct simcam_optics *o,
                        const struct simcam_scene *sc, double *diffuse,
                        double *specular)
{
	if (!sc->analyzer_in) {
		*diffuse = 1.0;
		*specular = 1.0;
		return;
	}
	double k = o->analyzer_transmittance;
	double c = cos((sc->analyzer_deg - sc->light_pol_deg) * DEG);
	double c2 = c * c;
	/* cos(90 deg) is 6e-17, not 0: crossed must remove specular
	 * exactly, as a real crossed pair does to the extinction ratio. */
	if (c2 < 1e-12)
		c2 = 0.0;
	*diffuse = 0.5 * k;
	*specular = k * c2;
}

static int scene_check(const struct simcam_scene *sc)
{
	if (!sc || !isfinite(sc->theta_c_deg) || !isfinite(sc->phi_c_deg) ||
	    !isfinite(sc->theta_i_deg) || !isfinite(sc->phi_i_deg) ||
	    !isfinite(sc->stage_deg) || !isfinite(sc->light_pol_deg) ||
	    !isfinite(sc->analyzer_deg) || !(sc->shutter_open >= 0.0) ||
	    !(sc->shutter_open <= 1.0) || !(sc->exposure_s >= 0.0) ||
	    !isfinite(sc->exposure_s))
		return OGM_ERR_INVAL;
	return OGM_OK;
}

/* The camera's channels from Rec.709 ones, times the light (simcam.h). */
static void mix_colour(const struct simcam_optics *o, size_t n,
                       float *const rate[3])
{
	float m[3][3];
	for (int c = 0; c < 3; c++)
		for (int k = 0; k < 3; k++)
			m[c][k] =
			        (float)(o->colour[c][k] * o->light_e_per_s[c]);
	for (size_t i = 0; i < n; i++) {
		float r = rate[0][i], g = rate[1][i], b = rate[2][i];
		for (int c = 0; c < 3; c++)
			rate[c][i] = m[c][0] * r + m[c][1] * g + m[c][2] * b;
	}
}

int simcam_render(struct sample *s, const struct simcam_optics *o,
                  const struct simcam_scene *sc, int width, int height,
                  float *const rate[3])
{
	if (!s || !o || !rate || !rate[0] || !rate[1] || !rate[2] ||
	    scene_check(sc) != OGM_OK)
		return OGM_ERR_INVAL;
	if (width <= 0 || height <= 0)
		return OGM_ERR_INVAL;
	struct sample_geometry g = {
	        .theta_i_deg = sc->theta_i_deg,
	        .phi_i_deg = sc->phi_i_deg,
	        .theta_c_deg = sc->theta_c_deg,
	        .phi_c_deg = sc->phi_c_deg,
	        .stage_deg = sc->stage_deg,
	};
	double pd, ps;
	simcam_pol_factors(o, sc, &pd, &ps);
	/* Irradiance on the sample plane: cos(theta_i), none from below. */
	double ci = cos(sc->theta_i_deg * DEG);
	if (ci < 0.0)
		ci = 0.0;
	double kd[3], ks[3];
	if (o->has_colour) {
		for (int c = 0; c < 3; c++) {
			kd[c] = ci * pd;
			ks[c] = ci * ps;
		}
		int err = sample_combine(s, &g, width, height, kd, ks, rate);
		if (!err)
			mix_colour(o, (size_t)width * (size_t)height, rate);
		return err;
	}
	for (int c = 0; c < 3; c++) {
		kd[c] = o->light_e_per_s[c] * ci * pd;
		ks[c] = o->light_e_per_s[c] * ci * ps;
	}
	return sample_combine(s, &g, width, height, kd, ks, rate);
}

int simcam_capture(struct sample *s, const struct simcam_optics *o,
                   const struct sensor_model *m, const struct simcam_scene *sc,
                   int width, int height, uint64_t seed, uint64_t frame_seq,
                   uint16_t *rgb)
{
	if (!rgb || sensor_model_check(m) != OGM_OK || width <= 0 ||
	    height <= 0)
		return OGM_ERR_INVAL;
	size_t n = (size_t)width * (size_t)height;
	float *buf = malloc(3 * n * sizeof(float));
	if (!buf)
		return OGM_ERR_NOMEM;
	float *const rate[3] = {buf, buf + n, buf + 2 * n};
	int err = simcam_render(s, o, sc, width, height, rate);
	if (!err)
		err = sensor_expose(m, (const float *const *)rate, n,
		                    sc->exposure_s, sc->shutter_open, seed,
		                    frame_seq, rgb);
	free(buf);
	return err;
}
