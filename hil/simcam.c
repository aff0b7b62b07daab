/* simcam.c - radiance of a scene and the raw frame the sensor makes of it */
#include "simcam.h"

#include <math.h>
#include <stdlib.h>

#include "ogm_err.h" // OGM_OK, OGM_ERR_*

#define DEG (M_PI / 180.0)

void simcam_optics_default(struct simcam_optics *o)
{
	o->light_e_per_s[0] = 120000.0;
	o->light_e_per_s[1] = 140000.0;
	o->light_e_per_s[2] = 100000.0;
	o->analyzer_transmittance = 0.9;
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
