/* response.c - Debevec & Malik response recovery, its all-pixel
 * refinement, and the merge through a response (response.h)
 *
 * The least-squares system per channel has 256 + N unknowns (g(0..255) and
 * ln E of the N sample pixels) and N*P + 255 rows. It is solved through
 * its normal equations with a hand-written Cholesky factorisation: the
 * matrix is small (about 400 x 400, a few ms), dense, symmetric positive
 * definite once g(128) = 0 fixes the gauge and every sample pixel has at
 * least one well-exposed code, and well scaled (ln units, weights <= 128
 * lambda), so double precision loses nothing that matters here (the test
 * recovers a known curve to better than 1%). That keeps OpenCV out of
 * `ogm`'s own code path; cv_merge.cpp uses OpenCV only as the comparison.
 * The refinement's system is 256 x 256 whatever the number of pixels (the
 * pixels' ln E are eliminated as they are added).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/errmsg.h"  // ogm_errmsg_set
#include "radiometry/hdr.h" // HDR_MASK_*
#include "ogm_err.h"
#include "radiometry/response.h"

#define ZMID 128

/* Debevec's hat: trust mid-range codes, not the clipped ends. */
static double hat(unsigned z)
{
	return z <= 127 ? (double)z : (double)(255 - z);
}

void response_params_default(struct response_params *p)
{
	p->lambda = 50;
	p->samples = 150;
	p->refine = 4;
	p->smooth = 100;
}

/* Cholesky A = L L^T in place (lower triangle), then solve A x = b into
 * b. Returns 0, or -1 if A is not positive definite. */
static int cholesky_solve(double *a, double *b, size_t m)
{
	for (size_t j = 0; j < m; j++) {
		double d = a[j * m + j];
		for (size_t k = 0; k < j; k++)
			d -= a[j * m + k] * a[j * m + k];
		if (!(d > 0))
			return -1;
		d = sqrt(d);
		a[j * m + j] = d;
		for (size_t i = j + 1; i < m; i++) {
			double s = a[i * m + j];
			for (size_t k = 0; k < j; k++)
				s -= a[i * m + k] * a[j * m + k];
			a[i * m + j] = s / d;
		}
	}
	for (size_t i = 0; i < m; i++) { /* L y = b */
		double s = b[i];
		for (size_t k = 0; k < i; k++)
			s -= a[i * m + k] * b[k];
		b[i] = s / a[i * m + i];
	}
	for (size_t i = m; i-- > 0;) { /* L^T x = y */
		double s = b[i];
		for (size_t k = i + 1; k < m; k++)
			s -= a[k * m + i] * b[k];
		b[i] = s / a[i * m + i];
	}
	return 0;
}

/* Pick up to `want` pixels whose codes in the middle frame spread evenly
 * over 0..255 and that are well exposed in at least one frame. */
static size_t pick_samples(const struct response_frame *frames, size_t n,
                           size_t mid, size_t npix, uint32_t channels,
                           uint32_t ch, size_t want, size_t *pick)
{
	size_t got = 0;
	size_t *bin = malloc(want * sizeof(size_t));

	if (!bin)
		return 0;
	for (size_t b = 0; b < want; b++)
		bin[b] = SIZE_MAX;
	for (size_t px = 0; px < npix; px++) {
		unsigned z = frames[mid].data[px * channels + ch];
		size_t b = (size_t)z * want / 256;
		double w = 0;
		if (bin[b] != SIZE_MAX)
			continue;
		for (size_t i = 0; i < n; i++)
			w += hat(frames[i].data[px * channels + ch]);
		if (w > 0)
			bin[b] = px;
	}
	for (size_t b = 0; b < want; b++)
		if (bin[b] != SIZE_MAX)
			pick[got++] = bin[b];
	free(bin);
	return got;
}

static int recover_channel(const struct response_params *p,
                           const struct response_frame *frames, size_t n,
                           size_t npix, uint32_t channels, uint32_t ch,
                           size_t mid, double *g, char *msg, size_t len)
{
	size_t want = p->samples, m, ns, rows = 0;
	size_t *pick = malloc(want * sizeof(size_t));
	double *a = NULL, *b = NULL;
	int err = OGM_OK;

	if (!pick)
		return OGM_ERR_NOMEM;
	ns = pick_samples(frames, n, mid, npix, channels, ch, want, pick);
	m = RESPONSE_LEVELS + ns;
	a = calloc(m * m, sizeof(double));
	b = calloc(m, sizeof(double));
	if (!a || !b) {
		err = OGM_ERR_NOMEM;
		goto out;
	}
	/* data: w(z) (g(z) - ln E_j) = w(z) ln t_i */
	for (size_t j = 0; j < ns; j++) {
		size_t e = RESPONSE_LEVELS + j;
		for (size_t i = 0; i < n; i++) {
			unsigned z = frames[i].data[pick[j] * channels + ch];
			double w = hat(z), w2 = w * w;
			double lt = log(frames[i].exposure_s);
			if (w == 0)
				continue;
			a[z * m + z] += w2;
			a[z * m + e] -= w2;
			a[e * m + z] -= w2;
			a[e * m + e] += w2;
			b[z] += w2 * lt;
			b[e] -= w2 * lt;
			rows++;
		}
	}
	if (rows + 255 <= RESPONSE_LEVELS + ns || ns < 2) {
		err = ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                     "response: channel %u: %zu usable "
		                     "observations of %zu pixels do not "
		                     "constrain the curve (more frames, or a "
		                     "scene with more contrast)",
		                     ch, rows, ns);
		goto out;
	}
	/* gauge: g(128) = 0 */
	a[ZMID * m + ZMID] += 1.0;
	/* smoothness: lambda w(z) (g(z-1) - 2 g(z) + g(z+1)) = 0 */
	for (unsigned z = 1; z < RESPONSE_LEVELS - 1; z++) {
		double c[3], l = p->lambda * hat(z);
		c[0] = l;
		c[1] = -2 * l;
		c[2] = l;
		for (int u = 0; u < 3; u++)
			for (int v = 0; v < 3; v++)
				a[(z - 1 + u) * m + (z - 1 + v)] += c[u] * c[v];
	}
	if (cholesky_solve(a, b, m)) {
		err = ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                     "response: channel %u: singular system",
		                     ch);
		goto out;
	}
	memcpy(g, b, RESPONSE_LEVELS * sizeof(double));
out:
	free(pick);
	free(a);
	free(b);
	return err;
}

/* Codes at or above this are treated as saturated: a sample at 250..254
 * is often one whose noise kept it just under the clip (its neighbours
 * in the same frame clipped), and keeping only those biases it low. */
#define ZSAT 250
#define ITERATIONS 3
/* The refinement's weights: g' over +-4 codes. The point derivative of
 * a curve being refined feeds its wiggles back into the next pass's
 * weights (measured on host.characterize_response8: one pass 1.14x the
 * noise bound, four 4.75x); over 9 codes it does not (1.10x both). */
#define REFINE_SPAN 4

/* Per channel: the curve made monotone, and the weight of each code,
 * 1 / g'(z)^2 (g' by differences over z +- span): the variance of g(z)
 * for a code noise that is about the same at every code (quantisation;
 * shot noise through a gamma-like curve is nearly constant in codes
 * too). */
struct curve {
	double g[RESPONSE_LEVELS];
	double w[RESPONSE_LEVELS];
};

static void curve_prepare(const double *g, unsigned span, struct curve *cv)
{
	double top = -INFINITY;
	for (unsigned z = 0; z < RESPONSE_LEVELS; z++) {
		top = g[z] > top ? g[z] : top;
		cv->g[z] = top;
	}
	for (unsigned z = 0; z < RESPONSE_LEVELS; z++) {
		unsigned lo = z > span ? z - span : 0,
		         hi = z + span < 255 ? z + span : 255;
		double d = (cv->g[hi] - cv->g[lo]) / (hi - lo);
		cv->w[z] = d > 1e-6 ? 1 / (d * d) : 1e12;
	}
}

/* The code a ln exposure v is expected to give (fractional, 0..255). */
static double curve_code(const struct curve *cv, double v)
{
	unsigned lo = 0, hi = RESPONSE_LEVELS - 1;
	if (v <= cv->g[0])
		return 0;
	if (v >= cv->g[hi])
		return hi;
	while (hi - lo > 1) {
		unsigned mid = (lo + hi) / 2;
		if (cv->g[mid] <= v)
			lo = mid;
		else
			hi = mid;
	}
	double d = cv->g[hi] - cv->g[lo];
	return lo + (d > 0 ? (v - cv->g[lo]) / d : 0);
}

/* One sample: ln radiance from the n frames' codes z[] (lt: ln exposure,
 * order: shortest first); *usable 0 when no frame is below saturation
 * and above 0. Weights at the PREDICTED code of the current estimate
 * (weights from the observed code correlate with its noise), frames
 * predicted to saturate dropped unless the shortest usable one: as in
 * hdr.c. */
static double merge_sample(const struct curve *cv, const unsigned *z,
                           const double *lt, const unsigned *order, size_t n,
                           double *w, int *usable)
{
	double sw = 0, s = 0, e;
	for (size_t j = 0; j < n; j++) {
		unsigned i = order[j];
		w[i] = z[i] > 0 && z[i] < ZSAT ? cv->w[z[i]] : 0;
		sw += w[i];
		s += w[i] * (cv->g[z[i]] - lt[i]);
	}
	*usable = sw > 0;
	if (!*usable)
		return 0;
	e = s / sw;
	for (int it = 0; it < ITERATIONS; it++) {
		int seen = 0;
		sw = s = 0;
		for (size_t j = 0; j < n; j++) {
			unsigned i = order[j];
			w[i] = 0;
			if (!(z[i] > 0 && z[i] < ZSAT))
				continue;
			double zp = curve_code(cv, e + lt[i]);
			if (zp >= ZSAT - 0.5 && seen)
				continue;
			seen = 1;
			/* at the predicted code, rounded into the table */
			unsigned q = (unsigned)(zp + 0.5);
			q = q < 1 ? 1 : q > ZSAT - 1 ? ZSAT - 1 : q;
			w[i] = cv->w[q];
			sw += w[i];
			s += w[i] * (cv->g[z[i]] - lt[i]);
		}
		if (sw > 0)
			e = s / sw;
	}
	return e;
}

/* ln exposure times and the frames' order, shortest first. */
static void exposure_order(const struct response_frame *frames, size_t n,
                           double *lt, unsigned *order)
{
	for (size_t i = 0; i < n; i++) {
		size_t j = i;
		lt[i] = log(frames[i].exposure_s);
		while (j > 0 &&
		       frames[order[j - 1]].exposure_s > frames[i].exposure_s) {
			order[j] = order[j - 1];
			j--;
		}
		order[j] = (unsigned)i;
	}
}

/* One pass of the all-pixel refinement of channel ch's curve g: the
 * least squares of Debevec & Malik over EVERY pixel, with each pixel's
 * ln E eliminated (its Schur complement: sum_i w_i (r_i - mean r)^2,
 * r_i = g(z_i) - ln t_i, a pixel with one usable frame adds nothing)
 * and the observations and their weights those response_merge uses
 * with the current curve: 1/g'^2 at the predicted code (g' over
 * REFINE_SPAN), codes 0 and 250..255 out, frames predicted to saturate
 * out. A prior on the curvature over ln z, d2g/d(ln z)^2 = z^2 g'' + z g'
 * (zero for g = gamma ln z + c at any gamma), fills codes no pixel
 * produced and bounds what a constant exposure ratio leaves unseen;
 * g(128) = 0. */
static int refine_pass(const struct response_params *p,
                       const struct response_frame *frames, size_t n,
                       size_t npix, uint32_t channels, uint32_t ch,
                       const double *lt, const unsigned *order, double *g)
{
	enum { L = RESPONSE_LEVELS };
	double *a = calloc((size_t)L * L, sizeof(double)), b[L];
	double w[HDR_MAX_FRAMES];
	unsigned z[HDR_MAX_FRAMES];
	struct curve cv;

	if (!a)
		return OGM_ERR_NOMEM;
	memset(b, 0, sizeof(b));
	curve_prepare(g, REFINE_SPAN, &cv);
	for (size_t px = 0; px < npix; px++) {
		int usable;
		double sw = 0, swl = 0;
		for (size_t i = 0; i < n; i++)
			z[i] = frames[i].data[px * channels + ch];
		merge_sample(&cv, z, lt, order, n, w, &usable);
		for (size_t i = 0; i < n; i++) {
			sw += w[i];
			swl += w[i] * lt[i];
		}
		if (!usable)
			continue;
		for (size_t i = 0; i < n; i++) {
			if (w[i] == 0)
				continue;
			a[z[i] * L + z[i]] += w[i];
			b[z[i]] += w[i] * (lt[i] - swl / sw);
			for (size_t k = 0; k < n; k++)
				a[z[i] * L + z[k]] -= w[i] * w[k] / sw;
		}
	}
	for (unsigned q = 1; q < L - 1; q++) {
		/* sqrt(1/z) d2g/d(ln z)^2 by differences: the integral of
		 * the curvature over ln z, zero for any gamma curve */
		double c[3] = {(double)q * q - q / 2.0, -2.0 * q * q,
		               (double)q * q + q / 2.0};
		double l = p->smooth / q;
		for (int u = 0; u < 3; u++)
			for (int v = 0; v < 3; v++)
				a[(q - 1 + u) * L + (q - 1 + v)] +=
				        l * c[u] * c[v];
	}
	a[ZMID * L + ZMID] += 1.0;
	int bad = cholesky_solve(a, b, L);
	free(a);
	if (bad)
		return OGM_ERR_RANGE;
	for (unsigned q = 0; q < L; q++)
		g[q] = b[q] - b[ZMID];
	return OGM_OK;
}

static int check_frames(const struct response_frame *frames, size_t n,
                        uint32_t width, uint32_t height, uint32_t channels,
                        char *msg, size_t len)
{
	size_t count = (size_t)width * height * channels;

	if (!frames || !n || !width || !height ||
	    (channels != 1 && channels != 3))
		return OGM_ERR_INVAL;
	for (size_t i = 0; i < n; i++) {
		if (!frames[i].data || !(frames[i].exposure_s > 0) ||
		    !isfinite(frames[i].exposure_s))
			return OGM_ERR_INVAL;
		for (size_t k = 0; k < count; k++)
			if (frames[i].data[k] > 255)
				return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
				                      "response: frame %zu has "
				                      "code %u: not 8-bit data",
				                      i, frames[i].data[k]);
	}
	return OGM_OK;
}

/* The refinement passes over every channel of a Debevec-Malik curve. */
static int refine(const struct response_params *p,
                  const struct response_frame *frames, size_t n, size_t npix,
                  struct response *out, char *msg, size_t len)
{
	double lt[HDR_MAX_FRAMES];
	unsigned order[HDR_MAX_FRAMES];

	if (!p->refine)
		return OGM_OK;
	exposure_order(frames, n, lt, order);
	for (unsigned c = 0; c < out->channels; c++)
		for (unsigned it = 0; it < p->refine; it++) {
			int err = refine_pass(p, frames, n, npix, out->channels,
			                      c, lt, order, out->g[c]);
			if (err)
				return ogm_errmsg_set(
				        msg, len, err,
				        "response: channel %u: the all-pixel "
				        "refinement %s",
				        c,
				        err == OGM_ERR_NOMEM
				                ? "ran out of memory"
				                : "is singular");
		}
	return OGM_OK;
}

int response_recover(const struct response_params *p,
                     const struct response_frame *frames, size_t n,
                     uint32_t width, uint32_t height, uint32_t channels,
                     struct response *out, char *msg, size_t len)
{
	size_t mid = 0, order_mid;
	double *ts;
	int err;

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!p || !out || n < 2 || !(p->lambda >= 0) || p->samples < 2 ||
	    !(p->smooth > 0))
		return OGM_ERR_INVAL;
	if (p->refine && n > HDR_MAX_FRAMES)
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "response: %zu frames: at most %d can "
		                      "be refined",
		                      n, HDR_MAX_FRAMES);
	err = check_frames(frames, n, width, height, channels, msg, len);
	if (err)
		return err;
	/* the middle exposure spreads the scene over the codes best */
	ts = malloc(n * sizeof(double));
	if (!ts)
		return OGM_ERR_NOMEM;
	for (size_t i = 0; i < n; i++)
		ts[i] = frames[i].exposure_s;
	order_mid = n / 2;
	for (size_t i = 0; i < n; i++) {
		size_t below = 0;
		for (size_t j = 0; j < n; j++)
			below += ts[j] < ts[i];
		if (below == order_mid)
			mid = i;
	}
	free(ts);
	memset(out, 0, sizeof(*out));
	out->channels = channels;
	for (uint32_t c = 0; c < channels; c++) {
		err = recover_channel(p, frames, n, (size_t)width * height,
		                      channels, c, mid, out->g[c], msg, len);
		if (err)
			return err;
	}
	return refine(p, frames, n, (size_t)width * height, out, msg, len);
}

int response_merge(const struct response *r,
                   const struct response_frame *frames, size_t n,
                   uint32_t width, uint32_t height, uint32_t channels,
                   float *radiance, uint8_t *mask, char *msg, size_t len)
{
	size_t npix = (size_t)width * height;
	double lt[HDR_MAX_FRAMES], w[HDR_MAX_FRAMES];
	unsigned order[HDR_MAX_FRAMES], z[HDR_MAX_FRAMES];
	struct curve *cv;
	int err;

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!r || !radiance || r->channels != channels || n > HDR_MAX_FRAMES)
		return OGM_ERR_INVAL;
	err = check_frames(frames, n, width, height, channels, msg, len);
	if (err)
		return err;
	cv = malloc(channels * sizeof(*cv));
	if (!cv)
		return OGM_ERR_NOMEM;
	for (uint32_t c = 0; c < channels; c++)
		curve_prepare(r->g[c], 1, &cv[c]);
	exposure_order(frames, n, lt, order);
	for (size_t px = 0; px < npix; px++) {
		uint8_t m = 0;
		for (uint32_t c = 0; c < channels; c++) {
			size_t k = px * channels + c;
			int usable, sat = 0;
			for (size_t i = 0; i < n; i++) {
				z[i] = frames[i].data[k];
				sat |= z[i] >= ZSAT;
			}
			double e = merge_sample(&cv[c], z, lt, order, n, w,
			                        &usable);
			if (usable) {
				radiance[k] = (float)exp(e);
			} else if (sat) { /* a lower bound, flagged */
				unsigned i = order[0];
				radiance[k] = (float)exp(cv[c].g[z[i]] - lt[i]);
				m |= HDR_MASK_SATURATED;
			} else { /* black in every frame */
				unsigned i = order[n - 1];
				radiance[k] = (float)exp(cv[c].g[z[i]] - lt[i]);
				m |= HDR_MASK_LOW_SNR;
			}
		}
		if (mask)
			mask[px] = m;
	}
	free(cv);
	return OGM_OK;
}

int response_save(const struct response *r, const char *path, char *msg,
                  size_t len)
{
	char tmp[4096];
	FILE *f;
	int ok;

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!r || !path || (r->channels != 1 && r->channels != 3))
		return OGM_ERR_INVAL;
	/* temporary name + rename: never a half-written curve */
	if (snprintf(tmp, sizeof(tmp), "%s.tmp", path) >= (int)sizeof(tmp))
		return OGM_ERR_INVAL;
	f = fopen(tmp, "w");
	if (!f)
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "response: %s: %s",
		                      tmp, strerror(errno));
	fprintf(f, "ogm-response 1\nchannels %u\n", r->channels);
	for (unsigned z = 0; z < RESPONSE_LEVELS; z++)
		for (unsigned c = 0; c < r->channels; c++)
			fprintf(f, "%.17g%c", r->g[c][z],
			        c + 1 == r->channels ? '\n' : ' ');
	ok = !ferror(f);
	ok &= fflush(f) == 0;
	ok &= fclose(f) == 0;
	if (!ok || rename(tmp, path) != 0) {
		ogm_errmsg_set(msg, len, OGM_ERR_IO, "response: writing %s: %s",
		               path, strerror(errno));
		remove(tmp);
		return OGM_ERR_IO;
	}
	return OGM_OK;
}

int response_load(const char *path, struct response *r, char *msg, size_t len)
{
	FILE *f;
	unsigned version = 0, channels = 0;
	int err = OGM_OK;

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!path || !r)
		return OGM_ERR_INVAL;
	f = fopen(path, "r");
	if (!f) {
		int e = errno;
		return ogm_errmsg_set(
		        msg, len, e == ENOENT ? OGM_ERR_NOT_FOUND : OGM_ERR_IO,
		        "response: %s: %s", path, strerror(e));
	}
	memset(r, 0, sizeof(*r));
	if (fscanf(f, "ogm-response %u channels %u", &version, &channels) !=
	            2 ||
	    version != 1 || (channels != 1 && channels != 3)) {
		err = ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                     "response: %s: not an ogm response file",
		                     path);
		goto out;
	}
	r->channels = channels;
	for (unsigned z = 0; z < RESPONSE_LEVELS && !err; z++)
		for (unsigned c = 0; c < channels; c++)
			if (fscanf(f, "%lf", &r->g[c][z]) != 1 ||
			    !isfinite(r->g[c][z])) {
				err = ogm_errmsg_set(
				        msg, len, OGM_ERR_FORMAT,
				        "response: %s: bad value at "
				        "code %u",
				        path, z);
				break;
			}
out:
	fclose(f);
	return err;
}
