/* response.h - camera response recovery for non-linear 8-bit cameras
 *
 * Debevec & Malik (SIGGRAPH 1997): from a bracket of a static scene, find
 * g(z) = ln(E t) for every code z in 0..255 (per channel) by least squares
 * over a sample of pixels, with a smoothness term on g'' and the hat
 * weighting that trusts mid-range codes most. g(128) = 0 fixes the scale,
 * so radiance is relative. `ogm calibrate` writes the curve; merging
 * through it (response_merge) is the 8-bit counterpart of hdr_merge().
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
};

void response_params_default(struct response_params *p);

/* Recover the response from n >= 2 frames of width x height x channels.
 * OGM_ERR_INVAL for bad arguments or codes > 255, OGM_ERR_RANGE when the
 * bracket does not constrain the curve (too few distinct pixels, all
 * saturated), OGM_ERR_NOMEM. */
int response_recover(const struct response_params *p,
                     const struct response_frame *frames, size_t n,
                     uint32_t width, uint32_t height, uint32_t channels,
                     struct response *out);

/* Merge through a response: radiance (relative units: exp(g) per second)
 * and a per-pixel mask with HDR_MASK_SATURATED where a channel is 255 (or
 * 0) in every frame (hdr.h's bits; value from the shortest/longest
 * frame). mask may be NULL. */
int response_merge(const struct response *r,
                   const struct response_frame *frames, size_t n,
                   uint32_t width, uint32_t height, uint32_t channels,
                   float *radiance, uint8_t *mask);

/* Text file: "ogm-response 1", "channels N", then 256 lines of N values. */
int response_save(const struct response *r, const char *path);
int response_load(const char *path, struct response *r);

#endif /* OGM_RESPONSE_H */
