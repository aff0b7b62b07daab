/* hdr.c - noise-optimal HDR merge of linear exposure brackets
 *
 * Per sample (pixel x channel) and frame i, with raw value d_i, dark D_i
 * and exposure t_i: s_i = d_i - D_i is the signal in DN and x_i = s_i/t_i
 * the radiance estimate in DN/s. Its variance from the sensor model is
 *   Var(x_i) = (max(E t_i, 0)/g + c_i) / t_i^2,
 *   c_i = r^2 + r^2/n_dark + dark-current shot noise (frame and dark),
 * with E the radiance, g the conversion gain (e-/DN), r the read noise.
 * The inverse-variance weighted mean is the minimum-variance unbiased
 * combination, but only if the weights do not depend on the noise of the
 * x_i themselves: weighting by the observed d_i gives frames that came out
 * low a larger weight and biases the result low. So the weights are taken
 * at the predicted signal E t_i of the current estimate: start from the
 * observed-value weights, then iterate E <- sum w_i(E) x_i / sum w_i(E).
 *
 * A frame is used for a sample when its raw value is below the saturation
 * threshold. A frame whose observed value came out below the threshold
 * while its PREDICTED raw value is above it is a low noise excursion of a
 * saturating sample (keeping only those truncates the distribution and
 * biases the result low), so the iterations drop it too, unless it is the
 * shortest usable one. (Dropping within 3 sigma of the threshold instead
 * was tried: it throws away information, MSE 1.09x the Cramer-Rao bound
 * instead of 1.02x in host.hdr_accuracy, for no measurable bias gain.)
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "radiometry/hdr.h"
#include "ogm_err.h"

/* Frame-constant terms, computed once per merge. */
struct frame_k {
	const uint16_t *data;
	const float *dark;
	float black;    /* subtracted when dark == NULL */
	float t;        /* exposure, s */
	float inv_t;    /* 1/t */
	float t2;       /* t^2 */
	float c;        /* signal-independent variance of s_i, DN^2 */
	float t_over_g; /* t/g: shot-noise variance of s_i per unit E */
};

void hdr_params_default(struct hdr_params *p, const struct camera_sensor *s)
{
	memset(p, 0, sizeof(*p));
	if (s)
		p->sensor = *s;
	else
		camera_sensor_default(&p->sensor, 16);
	p->saturation_margin = 0.02;
	p->iterations = 3;
	p->min_snr = 0;
}

static int check_args(const struct hdr_params *p,
                      const struct hdr_frame *frames, size_t n, uint32_t width,
                      uint32_t height, uint32_t channels, const float *radiance,
                      char *msg, size_t msg_len)
{
	const struct camera_sensor *s;

	if (!p || !frames || !radiance || n == 0 || !width || !height ||
	    channels < 1 || channels > 4)
		return OGM_ERR_INVAL;
	if (n > HDR_MAX_FRAMES)
		return ogm_errmsg_set(
		        msg, msg_len, OGM_ERR_RANGE,
		        "hdr: %zu frames in a bracket, at most %d", n,
		        HDR_MAX_FRAMES);
	s = &p->sensor;
	if (!(s->gain_e_per_dn > 0) || !(s->read_noise_dn >= 0) ||
	    !(s->white_level_dn > s->black_level_dn) ||
	    !(p->saturation_margin >= 0 && p->saturation_margin < 1))
		return ogm_errmsg_set(
		        msg, msg_len, OGM_ERR_INVAL,
		        "hdr: bad sensor model (gain %g e-/DN, read "
		        "noise %g DN, black %g, white %g, margin %g)",
		        s->gain_e_per_dn, s->read_noise_dn, s->black_level_dn,
		        s->white_level_dn, p->saturation_margin);
	for (size_t i = 0; i < n; i++)
		if (!frames[i].data || !(frames[i].exposure_s > 0) ||
		    !isfinite(frames[i].exposure_s))
			return ogm_errmsg_set(msg, msg_len, OGM_ERR_INVAL,
			                      "hdr: frame %zu has no data or "
			                      "exposure %g s",
			                      i, frames[i].exposure_s);
	return OGM_OK;
}

static void prepare(const struct hdr_params *p, const struct hdr_frame *frames,
                    size_t n, struct frame_k *k)
{
	const struct camera_sensor *s = &p->sensor;
	double g = s->gain_e_per_dn, r2 = s->read_noise_dn * s->read_noise_dn;

	for (size_t i = 0; i < n; i++) {
		double t = frames[i].exposure_s;
		double nd = frames[i].dark ? (frames[i].dark_frames
		                                      ? frames[i].dark_frames
		                                      : 1)
		                           : 0;
		/* Dark current: its shot noise (e- variance = rate * t) stays
		 * after subtracting the mean dark; the dark frame adds its
		 * own, reduced by averaging. */
		double dc = s->dark_current_e_s * t / (g * g);
		double c = r2 + dc;

		if (nd > 0)
			c += (r2 + dc) / nd;
		k[i].data = frames[i].data;
		k[i].dark = frames[i].dark;
		k[i].black = (float)s->black_level_dn;
		k[i].t = (float)t;
		k[i].inv_t = (float)(1.0 / t);
		k[i].t2 = (float)(t * t);
		k[i].c = (float)c;
		k[i].t_over_g = (float)(t / g);
	}
}

/* Order frame indices by exposure, shortest first (insertion sort: n is
 * at most HDR_MAX_FRAMES). */
static void sort_by_exposure(const struct frame_k *k, size_t n, unsigned *order)
{
	for (size_t i = 0; i < n; i++) {
		size_t j = i;
		while (j > 0 && k[order[j - 1]].t > k[i].t) {
			order[j] = order[j - 1];
			j--;
		}
		order[j] = (unsigned)i;
	}
}

/* Samples per block. The merge runs over a block of consecutive samples
 * frame by frame, so every inner loop is a branch-free loop over the block
 * that the compiler vectorises; per-block scratch lives on the stack. A
 * multiple of 3 and 4 keeps whole pixels of 1-4 channels in a block. */
#define BLOCK 240

struct block {
	float x[HDR_MAX_FRAMES][BLOCK];  /* per-frame estimate, DN/s */
	float hr[HDR_MAX_FRAMES][BLOCK]; /* headroom: threshold - dark, DN */
	float ok[HDR_MAX_FRAMES][BLOCK]; /* 1: observed below saturation */
	float e[BLOCK], sw[BLOCK], swx[BLOCK], seen[BLOCK];
};

/* max without fmaxf's NaN rules, so the loops vectorise (maxps). */
static inline float maxf(float a, float b)
{
	return a > b ? a : b;
}

static void merge_block(const struct frame_k *k, const unsigned *order,
                        size_t n, size_t base, size_t len, float thr,
                        float g_inv, unsigned iters, float *radiance,
                        float *inv_var, uint8_t *sat, struct block *b)
{
	/* restrict: the block's arrays never overlap, which the compiler
	 * cannot see through one struct pointer (it would not vectorise). */
	float *restrict e = b->e, *restrict sw = b->sw, *restrict swx = b->swx,
	                *restrict seen = b->seen;

	/* Per-frame estimates, saturation, headroom; shortest first. */
	for (size_t j = 0; j < n; j++) {
		const struct frame_k *f = &k[order[j]];
		const uint16_t *restrict d = f->data + base;
		float *restrict x = b->x[j], *restrict hr = b->hr[j],
		                *restrict ok = b->ok[j];
		const float inv_t = f->inv_t;
		if (f->dark) {
			const float *restrict dk = f->dark + base;
			for (size_t i = 0; i < len; i++) {
				float v = (float)d[i];
				x[i] = (v - dk[i]) * inv_t;
				hr[i] = thr - dk[i];
				ok[i] = v < thr ? 1.f : 0.f;
			}
		} else {
			const float black = f->black;
			for (size_t i = 0; i < len; i++) {
				float v = (float)d[i];
				x[i] = (v - black) * inv_t;
				hr[i] = thr - black;
				ok[i] = v < thr ? 1.f : 0.f;
			}
		}
	}
	/* Initial estimate: weights from the observed signal (clamped at 0
	 * so a negative noise excursion cannot make a variance negative). */
	for (size_t i = 0; i < len; i++)
		sw[i] = swx[i] = 0;
	for (size_t j = 0; j < n; j++) {
		const struct frame_k *f = &k[order[j]];
		const float *restrict x = b->x[j], *restrict ok = b->ok[j];
		const float t = f->t, t2 = f->t2, c = f->c;
		for (size_t i = 0; i < len; i++) {
			float sig = maxf(x[i] * t, 0.f);
			float w = ok[i] * t2 / (sig * g_inv + c);
			sw[i] += w;
			swx[i] += w * x[i];
		}
	}
	for (size_t i = 0; i < len; i++)
		e[i] = sw[i] > 0 ? swx[i] / sw[i] : 0.f;

	/* Re-weight at the predicted signal; a frame predicted to saturate
	 * is dropped (file comment) unless it is the shortest usable. */
	for (unsigned it = 0; it < iters; it++) {
		for (size_t i = 0; i < len; i++)
			sw[i] = swx[i] = seen[i] = 0;
		for (size_t j = 0; j < n; j++) {
			const struct frame_k *f = &k[order[j]];
			const float *restrict x = b->x[j],
			                      *restrict ok = b->ok[j],
			                      *restrict hr = b->hr[j];
			const float t = f->t, t2 = f->t2, c = f->c,
			            tog = f->t_over_g;
			for (size_t i = 0; i < len; i++) {
				float ep = maxf(e[i], 0.f);
				float fits = ep * t < hr[i] ? 1.f : 0.f;
				float keep = ok[i] * maxf(fits, 1.f - seen[i]);
				float w = keep * t2 / (ep * tog + c);
				sw[i] += w;
				swx[i] += w * x[i];
				seen[i] = maxf(seen[i], ok[i]);
			}
		}
		for (size_t i = 0; i < len; i++)
			e[i] = sw[i] > 0 ? swx[i] / sw[i] : 0.f;
	}
	/* Saturated in every frame: the shortest exposure, flagged. */
	for (size_t i = 0; i < len; i++) {
		int all = !(sw[i] > 0);
		radiance[base + i] = all ? b->x[0][i] : e[i];
		inv_var[i] = sw[i];
		sat[i] = (uint8_t)all;
	}
}

/* The merge proper; `predicted` selects the iterated weights. */
static int merge(const struct hdr_params *p, const struct hdr_frame *frames,
                 size_t n, uint32_t width, uint32_t height, uint32_t channels,
                 float *radiance, uint8_t *mask, struct hdr_stats *stats,
                 int predicted, char *msg, size_t msg_len)
{
	struct frame_k k[HDR_MAX_FRAMES];
	unsigned order[HDR_MAX_FRAMES];
	struct block *b;
	const struct camera_sensor *s = &p->sensor;
	float thr, g_inv = (float)(1.0 / s->gain_e_per_dn);
	size_t npix = (size_t)width * height, count, sat_count = 0,
	       low_count = 0;
	size_t block = BLOCK - BLOCK % channels; /* whole pixels */
	unsigned iters = predicted ? p->iterations : 0;
	float min_snr2 = (float)(p->min_snr * p->min_snr);
	float inv_var[BLOCK];
	uint8_t sat[BLOCK];
	int err;

	ogm_errmsg_set(msg, msg_len, OGM_OK, "%s", "");
	err = check_args(p, frames, n, width, height, channels, radiance, msg,
	                 msg_len);
	if (err)
		return err;
	/* One allocation per merge (the scratch is too big for a thread's
	 * stack), none per pixel. */
	b = malloc(sizeof(*b));
	if (!b)
		return OGM_ERR_NOMEM;
	prepare(p, frames, n, k);
	sort_by_exposure(k, n, order);
	thr = (float)(s->white_level_dn -
	              p->saturation_margin *
	                      (s->white_level_dn - s->black_level_dn));
	count = npix * channels;

	for (size_t base = 0; base < count; base += block) {
		size_t len = count - base < block ? count - base : block;

		merge_block(k, order, n, base, len, thr, g_inv, iters, radiance,
		            inv_var, sat, b);
		for (size_t i = 0; i < len; i += channels) {
			uint8_t m = 0;
			for (uint32_t c = 0; c < channels; c++) {
				float e = radiance[base + i + c];
				if (sat[i + c])
					m |= HDR_MASK_SATURATED;
				/* inv_var = 1/Var(E) for the weights used */
				else if (min_snr2 > 0 &&
				         e * e * inv_var[i + c] < min_snr2)
					m |= HDR_MASK_LOW_SNR;
			}
			if (mask)
				mask[(base + i) / channels] = m;
			sat_count += (m & HDR_MASK_SATURATED) != 0;
			low_count += (m & HDR_MASK_LOW_SNR) != 0;
		}
	}
	free(b);
	if (stats) {
		stats->pixels = npix;
		stats->saturated = sat_count;
		stats->low_snr = low_count;
	}
	return OGM_OK;
}

int hdr_merge(const struct hdr_params *p, const struct hdr_frame *frames,
              size_t n, uint32_t width, uint32_t height, uint32_t channels,
              float *radiance, uint8_t *mask, struct hdr_stats *stats,
              char *msg, size_t msg_len)
{
	return merge(p, frames, n, width, height, channels, radiance, mask,
	             stats, 1, msg, msg_len);
}

int hdr_merge_observed(const struct hdr_params *p,
                       const struct hdr_frame *frames, size_t n, uint32_t width,
                       uint32_t height, uint32_t channels, float *radiance,
                       uint8_t *mask, struct hdr_stats *stats, char *msg,
                       size_t msg_len)
{
	return merge(p, frames, n, width, height, channels, radiance, mask,
	             stats, 0, msg, msg_len);
}
