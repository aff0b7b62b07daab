/* sensor.h - the simulated camera's image sensor and ADC
 *
 * Per pixel and channel, for an exposure of t seconds with the light
 * shutter open for a fraction f of it:
 *
 *   signal  = rate * t * f * p_i + dark_e_per_s * t    (electrons, mean)
 *   n       ~ Poisson(signal), clipped at full_well_e  (shot noise, full well)
 *   v       = n + o_i + N(0, read_noise_e^2)           (DSNU, read noise)
 *   DN      = round(v / gain_e_per_dn + black_level_dn), clamped to
 *             [0, 2^adc_bits - 1]                      (ADC saturation)
 *
 * p_i = 1 + prnu * z and o_i = dsnu_e * z' are the pixel's fixed pattern
 * (photo-response and dark-signal non-uniformity), z, z' standard normal
 * draws that depend on (fpn_seed, pixel index in the frame, channel) only,
 * so every frame of one ROI has the same maps (sensor_fpn()); both are 0
 * by default. EMVA 1288's PRNU is then prnu (as a fraction) and its DSNU
 * dsnu_e (electrons), up to the sampling of the maps.
 *
 * With response_8bit set, the linear DN goes through the camera's
 * non-linear 8-bit response instead (sensor_response()): out =
 * round(255 * x^(1/response_gamma)), x = (DN - black) / (max - black)
 * clamped to [0, 1]; the frame's bit depth is then 8 and its black 0.
 *
 * Poisson draws are exact below 30 electrons (inversion) and normal with
 * variance = mean above (the error in the variance is zero, in the
 * skewness < 0.2); when the full well is more than 10 sigma away, shot
 * and read noise are drawn as one normal of variance mean + read^2. Noise is deterministic for a given (seed, frame_seq):
 * the same pair renders the same frame bit for bit.
 */
#ifndef HIL_SENSOR_H
#define HIL_SENSOR_H

#include <stddef.h>
#include <stdint.h>

struct sensor_model {
	double gain_e_per_dn;  /* conversion gain, electrons per DN */
	double full_well_e;    /* pixel saturation, electrons */
	double read_noise_e;   /* rms read noise, electrons */
	double dark_e_per_s;   /* dark current, electrons per second */
	double black_level_dn; /* offset added before quantisation, DN */
	int adc_bits;          /* 12, 14 or 16 */
	int response_8bit;     /* 1: 8-bit non-linear output (see above) */
	double response_gamma; /* exponent of the 8-bit response (2.2) */
	double prnu;           /* rms photo-response non-uniformity, fraction
	                          of the signal (0.01 = 1 %); default 0 */
	double dsnu_e;         /* rms dark-signal non-uniformity, electrons;
	                          default 0 */
	uint64_t fpn_seed;     /* seeds the two maps; default 1 */
};

/* Defaults for an ADC of 12, 14 or 16 bits (anything else: 14): full well
 * 20000 e-, read noise 2.5 e-, dark 1 e-/s, gain and black level such that
 * full well saturates just before the ADC does (12: 5 e-/DN, black 64;
 * 14: 1.25 e-/DN, black 256; 16: 0.3125 e-/DN, black 1024); linear, no
 * fixed-pattern noise. */
void sensor_model_default(struct sensor_model *m, int adc_bits);

/* The fixed pattern of pixel i (index in the frame), channel c: gain
 * factor p_i and dark offset o_i in electrons (see above). */
void sensor_fpn(const struct sensor_model *m, size_t i, int c, double *gain,
                double *offset_e);

/* OGM_OK, or OGM_ERR_INVAL for a model the simulator cannot run. */
int sensor_model_check(const struct sensor_model *m);

/* Bit depth of the output frame (adc_bits, or 8 with response_8bit). */
int sensor_output_bits(const struct sensor_model *m);
/* Largest output value (2^output_bits - 1). */
unsigned sensor_max_dn(const struct sensor_model *m);
/* Black level of the output frame, DN (0 with response_8bit). */
double sensor_output_black(const struct sensor_model *m);

/* The 8-bit response: linear fraction x in [0, 1] -> 0..255 (unrounded). */
double sensor_response(const struct sensor_model *m, double x);

/* Expected linear DN (before clipping and rounding) for a mean of e
 * electrons, and its variance in DN^2 (shot + read; no quantisation). */
double sensor_mean_dn(const struct sensor_model *m, double e);
double sensor_var_dn(const struct sensor_model *m, double e);

/* Expose npix pixels: rate[c][i] is channel c's photo-electron rate of
 * pixel i (electrons per second, e.g. simcam_render()); writes npix * 3
 * interleaved RGB values to rgb. OGM_OK or OGM_ERR_INVAL. */
int sensor_expose(const struct sensor_model *m, const float *const rate[3],
                  size_t npix, double exposure_s, double open_fraction,
                  uint64_t seed, uint64_t frame_seq, uint16_t *rgb);

#endif /* HIL_SENSOR_H */
