/* hdr_synth.h - synthetic exposure brackets for the HDR tests and bench
 *
 * The same noise model hdr_merge() assumes, sampled: electrons ~ Poisson
 * (E t g), read noise ~ Normal(0, r), DN = round(e/g + black + read noise)
 * clipped to [0, white]. Deterministic per seed.
 */
#ifndef OGM_TEST_HDR_SYNTH_H
#define OGM_TEST_HDR_SYNTH_H

#include <stddef.h>
#include <stdint.h>

#include "radiometry/hdr.h"

struct synth_rng {
	uint64_t s;
};

double synth_uniform(struct synth_rng *r); /* (0, 1) */
double synth_normal(struct synth_rng *r);  /* N(0, 1) */
double synth_poisson(struct synth_rng *r, double mean);

/* A 12-bit sensor like the sim's default: gain 1.5 e-/DN, read noise
 * 2.5 DN, black 64, white 4095. */
void synth_sensor(struct camera_sensor *s);

/* One raw frame of radiance E (DN/s, `count` samples) exposed t s. */
void synth_expose(struct synth_rng *r, const struct camera_sensor *s,
                  const float *E, size_t count, double t, uint16_t *out);

/* A dark frame (E = 0) averaged over n frames, as float. */
void synth_dark(struct synth_rng *r, const struct camera_sensor *s,
                size_t count, double t, unsigned n, float *out);

/* Radiance log-uniform in [lo, hi] DN/s. */
void synth_radiance(struct synth_rng *r, float *E, size_t count, double lo,
                    double hi);

#endif
