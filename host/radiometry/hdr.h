/* hdr.h - HDR merge of an exposure bracket of linear sensor frames
 *
 * The rig's default merge (method.md step 1), for linear raw data:
 *  - dark-frame subtraction (a dark frame per exposure time, shutter
 *    closed; or the black level where there is none),
 *  - saturation masked per channel a margin below the white level,
 *  - noise-optimal weights: each frame's estimate x_i = (d_i - dark_i)/t_i
 *    is weighted by 1/Var(x_i) from the shot + read noise model
 *    (Var = (E t_i / g + r^2 + r^2/n_dark) / t_i^2), evaluated at the
 *    PREDICTED signal E t_i of the current radiance estimate, not at the
 *    observed d_i (weights from the observation correlate with its noise
 *    and bias the result low); the estimate is refined a few times,
 *  - where a channel is saturated in every exposure the shortest exposure
 *    is kept (a lower bound) and the pixel is flagged,
 *  - a per-pixel validity mask.
 * One pass over the bracket in blocks of samples (all frames read as
 * parallel streams, vectorised inner loops), one allocation per merge and
 * none per pixel: a 512x512x3 bracket of the paper's 6 exposures takes
 * 13-46 ms on one core of the CI machine, 15x faster than OpenCV's
 * MergeDebevec (tests/host/bench_hdr, docs/hdr.md).
 *
 * Non-linear 8-bit cameras go through response.h instead.
 */
#ifndef OGM_HDR_H
#define OGM_HDR_H

#include <stddef.h>
#include <stdint.h>

#include "camera/camera.h" // struct camera_sensor

/* The most frames one bracket may have (the paper uses 6). */
#define HDR_MAX_FRAMES 32

/* Merge parameters; hdr_params_default() fills sensible values. */
struct hdr_params {
	struct camera_sensor sensor; /* noise model, black and white level */
	double saturation_margin;    /* fraction of (white - black): samples at
	                             or above white - margin*(white-black) are
	                             saturated; default 0.02 */
	unsigned iterations;         /* re-weightings at the predicted value
	                             after the initial estimate; default 3 */
	double min_snr;              /* flag HDR_MASK_LOW_SNR where the merged
	                             SNR of any channel is below this; 0 off
	                             (default) */
};

/* One frame of the bracket. Frames may come in any exposure order. */
struct hdr_frame {
	const uint16_t *data; /* width*height*channels samples (camera_frame
	                         layout), raw DN including the black level */
	const float *dark;    /* dark frame for this exposure time in DN
	                         (same layout, black level included; averaged
	                         if several), or NULL: subtract the black
	                         level */
	unsigned dark_frames; /* frames averaged into dark (its noise is
	                         read_noise^2 / dark_frames); ignored when
	                         dark is NULL */
	double exposure_s;    /* exposure actually used, seconds, > 0 */
};

/* Per-pixel mask bits; a pixel is valid when its mask is 0. */
enum hdr_mask_bits {
	HDR_MASK_SATURATED = 1u << 0, /* some channel saturated in every frame:
	                                 its value is the shortest exposure's,
	                                 a lower bound */
	HDR_MASK_LOW_SNR = 1u << 1,   /* merged SNR < params.min_snr */
};

/* Counts from one merge. */
struct hdr_stats {
	size_t pixels;
	size_t saturated; /* pixels with HDR_MASK_SATURATED */
	size_t low_snr;   /* pixels with HDR_MASK_LOW_SNR */
};

/* Defaults for a sensor: margin 0.02, 3 iterations, min_snr 0. */
void hdr_params_default(struct hdr_params *p, const struct camera_sensor *s);

/* Merge n frames of width x height x channels into radiance (same layout,
 * float, DN per second with the dark subtracted: multiply by an exposure
 * to get DN) and mask (width*height bytes, may be NULL). stats may be
 * NULL. OGM_ERR_INVAL for bad sizes/params (n == 0, exposure <= 0,
 * white <= black, gain <= 0), OGM_ERR_RANGE for n > HDR_MAX_FRAMES,
 * OGM_ERR_NOMEM. radiance must not alias the inputs. On error msg (msg_len
 * bytes, may be NULL) holds the reason where there is more to say than
 * the code ("" otherwise: a NULL or empty input). */
int hdr_merge(const struct hdr_params *p, const struct hdr_frame *frames,
              size_t n, uint32_t width, uint32_t height, uint32_t channels,
              float *radiance, uint8_t *mask, struct hdr_stats *stats,
              char *msg, size_t msg_len);

/* The simple baseline the benchmark compares against and the tests use
 * as a reference: the same dark subtraction and saturation masking, but
 * weights t_i^2/(d_i/g + r^2) from the OBSERVED value, single pass. Same
 * arguments as hdr_merge(). */
int hdr_merge_observed(const struct hdr_params *p,
                       const struct hdr_frame *frames, size_t n, uint32_t width,
                       uint32_t height, uint32_t channels, float *radiance,
                       uint8_t *mask, struct hdr_stats *stats, char *msg,
                       size_t msg_len);

#endif /* OGM_HDR_H */
