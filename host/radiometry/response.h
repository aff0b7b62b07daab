/* response.h - camera response recovery for non-linear 8-bit cameras
 *
 * Debevec & Malik (SIGGRAPH 1997): from a bracket of a static scene, find
 * g(z) = ln(E t) for every code z in 0..255 (per channel) by least squares
 * over a sample of pixels, with a smoothness term on g'' and the hat
 * weighting that trusts mid-range codes most. g(128) = 0 fixes the scale,
 * so radiance is relative. That curve is then refined over every pixel
 * of the bracket with the merge's own weights (response_recover).
 * `ogm calibrate` writes the curve; merging through it (response_merge)
 * is the 8-bit counterpart of hdr_merge().
 */
#ifndef OGM_RESPONSE_H
#define OGM_RESPONSE_H

#include <stddef.h>
#include <stdint.h>

#define RESPONSE_LEVELS 256

struct response {
	unsigned channels;            /* 1 or 3 */
	double g[3][RESPONSE_LEVELS]; /* ln exposure of code z */
};

/* One 8-bit frame of the bracket (camera_frame layout, values 0..255). */
struct response_frame {
	const uint16_t *data;
	double exposure_s;
};

struct response_params {
	double lambda;    /* smoothness weight; default 50 */
	unsigned samples; /* pixels used; default 150 (need samples *
	                     (frames - 1) > 255) */
	unsigned refine;  /* all-pixel refinement passes after it (see
	                     response_recover); default 4, 0: none */
	double smooth;    /* the refinement's weight on the curvature of g
	                     over ln z (zero for a gamma curve); default
	                     100 */
};

void response_params_default(struct response_params *p);

/* Every function below returns OGM_OK or an enum ogm_err and, on error,
 * leaves the reason in msg (len bytes, may be NULL) where there is more to
 * say than the code ("" otherwise: NULL arguments, bad sizes, no memory).
 */

/* Recover the response from n >= 2 frames of width x height x channels:
 * Debevec-Malik on p->samples pixels, then p->refine passes of the same
 * least squares over EVERY pixel (each pixel's ln E eliminated), with
 * the observations and weights response_merge() would use with the
 * current curve (1/g'^2 at the predicted code, g' over +-4 codes; codes
 * 0 and 250..255 and frames predicted to saturate left out) and a prior
 * on the curvature of g over ln z (p->smooth; zero for every gamma curve,
 * so it does not pull the low codes, where a gamma curve bends most in z,
 * as a second difference in z would). With a bracket of constant
 * exposure ratio the data cannot see an error periodic in ln E with the
 * ratio's period (every frame of a sample has the same error, so the
 * merge keeps it): only the prior bounds it (docs/hdr.md). OGM_ERR_INVAL
 * for bad arguments or codes > 255, OGM_ERR_RANGE when the bracket does
 * not constrain the curve (too few distinct pixels, all saturated) or
 * n > HDR_MAX_FRAMES with refinement, OGM_ERR_NOMEM. */
int response_recover(const struct response_params *p,
                     const struct response_frame *frames, size_t n,
                     uint32_t width, uint32_t height, uint32_t channels,
                     struct response *out, char *msg, size_t len);

/* Merge through a response: radiance (relative units: exp(g) per second)
 * and a per-pixel mask (hdr.h's bits). Per sample, the frames' g(z) - ln t
 * are averaged with weights 1/g'(z)^2 (the variance of g(z) for a code
 * noise the same at every code) taken at the code PREDICTED by the
 * current estimate, re-weighted 3 times; codes 0 and 250..255 are not
 * used, nor a frame predicted to reach 250 unless it is the shortest
 * usable (hdr.c's rule: keeping the frames whose noise happened to stay
 * under the clip biases the result low). HDR_MASK_SATURATED where a
 * channel is at 250 or more in every frame with a code (value from the
 * shortest frame, a lower bound), HDR_MASK_LOW_SNR where it is 0
 * everywhere. mask may be NULL. */
int response_merge(const struct response *r,
                   const struct response_frame *frames, size_t n,
                   uint32_t width, uint32_t height, uint32_t channels,
                   float *radiance, uint8_t *mask, char *msg, size_t len);

/* Text file: "ogm-response 1", "channels N", then 256 lines of N values,
 * written to a temporary name and renamed. Loading: OGM_ERR_NOT_FOUND,
 * OGM_ERR_IO, OGM_ERR_FORMAT. */
int response_save(const struct response *r, const char *path, char *msg,
                  size_t len);
int response_load(const char *path, struct response *r, char *msg, size_t len);

#endif /* OGM_RESPONSE_H */
