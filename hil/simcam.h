/* simcam.h - the simulated rig camera: scene -> radiance -> raw frame
 *
 * (Named simcam, not camera, because the host's camera module owns the
 * camera_ prefix and host/camera/camera.h; ogm-sim links both.)
 *
 * The camera looks at the stage centre from (theta_c, phi_c) with a macro
 * lens; light and view are both distant (orthographic), so per pixel only
 * the sample's texture varies. The radiance a pixel records, expressed as
 * its photo-electron rate, is
 *
 *   rate_c = light_e_per_s[c] * cos(theta_i) * (P_d * (ld + bd_c) +
 *                                               P_s * (ls + bs_c))
 *
 * with the four components of sample.h. The light polarizer (axis 4) is
 * always in the light path (its loss is part of light_e_per_s); through
 * the camera's analyzer specular light keeps the light's polarization,
 * P_s = k cos^2(analyzer - light polarizer), and diffuse light is
 * depolarized, P_d = k / 2 (k = analyzer_transmittance); without the
 * analyzer P_s = P_d = 1. Dividing a sample's rate by the white plate's in
 * the same configuration and multiplying by SAMPLE_WHITE_REFLECTANCE
 * therefore returns its reflectance factor exactly (noise-free), with the
 * analyzer crossed returns the diffuse components alone.
 *
 * With a camera colour matrix (optics.has_colour), the sample's
 * components, which are linear Rec.709 reflectance factors, reach the
 * camera's channels mixed: rate_c = light_e_per_s[c] * sum_k colour[c][k]
 * * (the expression above without light_e_per_s, for channel k). A
 * matrix whose rows sum to 1 keeps a neutral sample neutral, so white
 * normalization still returns the white plate exactly; a colour sample
 * then reads colour x its true colour, which `ogm characterize --chart`
 * inverts.
 */
#ifndef HIL_SIMCAM_H
#define HIL_SIMCAM_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "sample.h" // struct sample
#include "sensor.h" // struct sensor_model

struct simcam_scene {
	double theta_c_deg;   /* camera elevation (rig: 15) */
	double phi_c_deg;     /* camera azimuth (rig: 0) */
	double theta_i_deg;   /* light elevation */
	double phi_i_deg;     /* light azimuth */
	double stage_deg;     /* stage rotation */
	double light_pol_deg; /* light polarizer's transmission axis */
	int analyzer_in;      /* 1: camera polarizer in the path */
	double analyzer_deg;  /* camera polarizer's transmission axis */
	double shutter_open; /* fraction of the exposure the shutter was open */
	double exposure_s;   /* exposure time, seconds */
};

struct simcam_optics {
	double light_e_per_s[3]; /* electron rate per pixel and channel of a
	                            perfect Lambertian reflector lit at normal
	                            incidence: E(λ) x optics x QE */
	double analyzer_transmittance; /* k: analyzer's transmission of light
	                                  polarized along its axis */
	int has_colour;      /* 1: colour[][] mixes the channels; 0 (the
	                         default): the camera's RGB is Rec.709 */
	double colour[3][3]; /* camera channel c = sum_k colour[c][k] *
	                         Rec.709 channel k (file comment) */
};

/* Rig defaults: light (120000, 140000, 100000) e-/s (a xenon lamp through
 * an RGB filter array: green most sensitive), k = 0.9, no colour matrix
 * (identity in colour[][]). */
void simcam_optics_default(struct simcam_optics *o);

/* A camera colour matrix like a real RGB filter array's (broad,
 * overlapping channels), rows summing to 1, into o (has_colour = 1):
 * R = 0.78 R709 + 0.18 G709 + 0.04 B709, G = 0.10, 0.80, 0.10,
 * B = 0.03, 0.17, 0.80. Every ColorChecker patch stays positive. */
void simcam_optics_colour_default(struct simcam_optics *o);

/* EMVA 1288's saturation capacity of the model, electrons: the full well
 * or the ADC's range above black, whichever comes first. */
double simcam_saturation_e(const struct sensor_model *m);

/* The camera's parameters as JSON (ogm-sim serve --camera-truth): sensor
 * model, colour matrix and light, what `ogm characterize` should find.
 * OGM_OK or OGM_ERR_IO. */
int simcam_write_truth(FILE *f, const struct sensor_model *m,
                       const struct simcam_optics *o, int width, int height);

/* Rig default scene: camera (15, 0), light (15, 180), stage 0, no
 * analyzer, shutter open, 1/50 s. */
void simcam_scene_default(struct simcam_scene *sc);

/* Transmission factors of the diffuse and specular components (P_d, P_s
 * above) for a scene. */
void simcam_pol_factors(const struct simcam_optics *o,
                        const struct simcam_scene *sc, double *diffuse,
                        double *specular);

/* Render the noise-free radiance (electrons per second, per channel,
 * before shutter and exposure) of a width x height view into three planes
 * rate[0..2] of width * height floats. OGM_ERR_INVAL, OGM_ERR_NOMEM. */
int simcam_render(struct sample *s, const struct simcam_optics *o,
                  const struct simcam_scene *sc, int width, int height,
                  float *const rate[3]);

/* simcam_render() + sensor_expose(): a raw frame of width * height
 * interleaved RGB values (sensor.h), deterministic per (seed, frame_seq). */
int simcam_capture(struct sample *s, const struct simcam_optics *o,
                   const struct sensor_model *m, const struct simcam_scene *sc,
                   int width, int height, uint64_t seed, uint64_t frame_seq,
                   uint16_t *rgb);

#endif /* HIL_SIMCAM_H */
