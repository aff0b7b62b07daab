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
#include <string.h>

#include "hdr.h"
#include "log.h"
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
                      uint32_t height, uint32_t channels, const float *radiance)
{
	const struct camera_sensor *s;

	if (!p || !frames || !radiance || n == 0 || !width || !height ||
	    channels < 1 || channels > 4)
		return OGM_ERR_INVAL;
	if (n > HDR_MAX_FRAMES) {
		log_error("hdr: %zu frames in a bracket, at most %d", n,
		          HDR_MAX_FRAMES);
		return OGM_ERR_RANGE;
	}
	s = &p->sensor;
	if (!(s->gain_e_per_dn > 0) || !(s->read_noise_dn >= 0) ||
	    !(s->white_level_dn > s->black_level_dn) ||
	    !(p->saturation_margin >= 0 && p->saturation_margin < 1)) {
		log_error("hdr: bad sensor model (gain %g e-/DN, read noise %g "
		          "DN, black %g, white %g, margin %g)",
		          s->gain_e_per_dn, s->read_noise_dn, s->black_level_dn,
		          s->white_level_dn, p->saturation_margin);
		return OGM_ERR_INVAL;
	}
	for (size_t i = 0; i < n; i++) {
		if (!frames[i].data || !(frames[i].exposure_s > 0) ||
		    !isfinite(frames[i].exposure_s)) {
			log_error("hdr: frame %zu has no data or exposure %g s",
			          i, frames[i].exposure_s);
			return OGM_ERR_INVAL;
		}
	}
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

/* The merge proper; `predicted` selects the iterated weights. */
static int merge(const struct hdr_params *p, const struct hdr_frame *frames,
                 size_t n, uint32_t width, uint32_t height, uint32_t channels,
                 float *radiance, uint8_t *mask, struct hdr_stats *stats,
                 int predicted)
{
	struct frame_k k[HDR_MAX_FRAMES];
	unsigned order[HDR_MAX_FRAMES];
	float x[HDR_MAX_FRAMES];      /* per-frame estimate, DN/s */
	unsigned use[HDR_MAX_FRAMES]; /* indices of unsaturated frames */
	const struct camera_sensor *s = &p->sensor;
	float thr, g_inv = (float)(1.0 / s->gain_e_per_dn);
	size_t npix = (size_t)width * height, sat_count = 0, low_count = 0;
	unsigned iters = predicted ? p->iterations : 0;
	float min_snr2 = (float)(p->min_snr * p->min_snr);
	int err;

	err = check_args(p, frames, n, width, height, channels, radiance);
	if (err)
		return err;
	prepare(p, frames, n, k);
	sort_by_exposure(k, n, order);
	thr = (float)(s->white_level_dn -
	              p->saturation_margin *
	                      (s->white_level_dn - s->black_level_dn));

	for (size_t px = 0; px < npix; px++) {
		uint8_t m = 0;

		for (uint32_t ch = 0; ch < channels; ch++) {
			size_t idx = px * channels + ch;
			unsigned nu = 0;
			float e, sw, swx;

			/* Collect the unsaturated frames, shortest first. */
			for (size_t j = 0; j < n; j++) {
				const struct frame_k *f = &k[order[j]];
				float d = (float)f->data[idx];
				float dk = f->dark ? f->dark[idx] : f->black;

				x[j] = (d - dk) * f->inv_t;
				if (d < thr)
					use[nu++] = (unsigned)j;
			}
			if (nu == 0) {
				/* Saturated everywhere: the shortest exposure
				 * is the best lower bound we have. */
				radiance[idx] = x[0];
				m |= HDR_MASK_SATURATED;
				continue;
			}

			/* Initial estimate: weights from the observed
			 * signal (clamped at 0 so a negative noise excursion
			 * cannot make a variance negative). */
			sw = swx = 0;
			for (unsigned u = 0; u < nu; u++) {
				const struct frame_k *f = &k[order[use[u]]];
				float sig = x[use[u]] * f->t;
				float w = f->t2 /
				          (fmaxf(sig, 0.f) * g_inv + f->c);
				sw += w;
				swx += w * x[use[u]];
			}
			e = swx / sw;

			/* Re-weight at the predicted signal. */
			for (unsigned it = 0; it < iters; it++) {
				float ep = fmaxf(e, 0.f);

				sw = swx = 0;
				for (unsigned u = 0; u < nu; u++) {
					const struct frame_k *f =
					        &k[order[use[u]]];
					float var = ep * f->t_over_g + f->c;
					float dk = f->dark ? f->dark[idx]
					                   : f->black;
					float w;

					/* Predicted to saturate: drop (see
					 * the file comment), but never the
					 * shortest usable frame. */
					if (u > 0 && ep * f->t + dk >= thr)
						continue;
					w = f->t2 / var;
					sw += w;
					swx += w * x[use[u]];
				}
				e = swx / sw;
			}
			radiance[idx] = e;
			/* sw = 1/Var(E) for the weights used. */
			if (min_snr2 > 0 && e * e * sw < min_snr2)
				m |= HDR_MASK_LOW_SNR;
		}
		if (mask)
			mask[px] = m;
		sat_count += (m & HDR_MASK_SATURATED) != 0;
		low_count += (m & HDR_MASK_LOW_SNR) != 0;
	}
	if (stats) {
		stats->pixels = npix;
		stats->saturated = sat_count;
		stats->low_snr = low_count;
	}
	return OGM_OK;
}

int hdr_merge(const struct hdr_params *p, const struct hdr_frame *frames,
              size_t n, uint32_t width, uint32_t height, uint32_t channels,
              float *radiance, uint8_t *mask, struct hdr_stats *stats)
{
	return merge(p, frames, n, width, height, channels, radiance, mask,
	             stats, 1);
}

int hdr_merge_observed(const struct hdr_params *p,
                       const struct hdr_frame *frames, size_t n, uint32_t width,
                       uint32_t height, uint32_t channels, float *radiance,
                       uint8_t *mask, struct hdr_stats *stats)
{
	return merge(p, frames, n, width, height, channels, radiance, mask,
	             stats, 0);
}
