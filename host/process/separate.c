/* separate.c - four-component separation (method.md step 3-4) in one pass
 *
 * Every method (both colour splits, both thresholds) is one pass over
 * bands of rows: rows [y0, y1) of all N inputs are decoded together (only
 * the chunks holding them, through readers kept open from validation on),
 * separate_pixel() runs the whole per-pixel algorithm on each pixel of the
 * band, and the band's rows are appended to all 2N + 2 (+1) outputs, which
 * stay open and are written in increasing y. Each input is thus opened
 * and decoded once.
 *
 * Memory is the two bands in flight (N x W x rows x 12 bytes each: the one
 * computed and the one read ahead) plus O(W x rows) state; the band height
 * follows from the budget, so memory does not grow with N.
 *
 * Threads: while band k is computed (rows in parallel) and written
 * (directions in parallel), band k + 1 is decoded (inputs in parallel).
 * Every output value depends on one pixel's samples only and every sum
 * for summary.json is taken in pixel order, so the result does not depend
 * on the thread count.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include <jansson.h>

#include "files/dataset.h"  // dataset_open, dataset_at
#include "common/errmsg.h"  // ogm_errmsg_set
#include "common/exr.h"     // ogm_exr_*
#include "util/log.h"       // log_info
#include "files/manifest.h" // manifest_json_write
#include "common/outdir.h"  // ogm_outdir_*
#include "util/path.h"      // path_join
#include "ogm_err.h"
#include "files/readpool.h"   // readpool_*
#include "process/envelope.h" // envelope_pixel, envelope_specular
#include "process/separate.h"
#include "process/sepmath.h" // sepmath_dichromatic, sepmath_median
#include "common/version.h"  // OGM_VERSION

static const char *const rgb_names[] = {"R", "G", "B"};
static const char *const y_names[] = {"Y"};

void separate_opts_default(struct separate_opts *o)
{
	memset(o, 0, sizeof(*o));
	o->split = SEPARATE_MINRGB;
	o->threshold = SEPARATE_MEAN_SD;
	o->k = 1.0;
	o->grey_tol = 1e-4;
	o->chroma_k = 0.0;
	/* The 2N specular images are zero wherever a sample is diffuse: RLE
	 * stores them at 1.23x ZIP's size in a quarter of ZIP's encoding time
	 * (648 x 512^2: 278 MB in 2.8 s against 226 MB in 11.7 s; ZIP's
	 * encoding alone was 1.25x the decode floor, docs/performance.md). */
	o->compression = OGM_EXR_RLE;
}

const char *separate_split_name(enum separate_split s)
{
	return s == SEPARATE_DICHROMATIC ? "dichromatic" : "min-rgb";
}

const char *separate_threshold_name(enum separate_threshold t)
{
	return t == SEPARATE_MEDIAN_MAD ? "median-mad" : "mean-sd";
}

const char *const separate_method_names[] = {
        "paper",    "median-mad", "dichromatic", "dichromatic-median-mad",
        "envelope", NULL};

const char *separate_method_name(const struct separate_opts *o)
{
	if (o->method == SEPARATE_ENVELOPE)
		return "envelope";
	return separate_method_names[(o->split == SEPARATE_DICHROMATIC) * 2 +
	                             (o->threshold == SEPARATE_MEDIAN_MAD)];
}

double separate_default_k(const struct separate_opts *o)
{
	if (o->method == SEPARATE_ENVELOPE)
		return ENVELOPE_K;
	return o->threshold == SEPARATE_MEDIAN_MAD ? 3.0 : 1.0;
}

int separate_method_set(struct separate_opts *o, const char *name)
{
	for (int i = 0; separate_method_names[i]; i++)
		if (!strcmp(name, separate_method_names[i])) {
			o->method = i == 4 ? SEPARATE_ENVELOPE : SEPARATE_RULE;
			o->split = i == 2 || i == 3 ? SEPARATE_DICHROMATIC
			                            : SEPARATE_MINRGB;
			o->threshold = i == 1 || i == 3 ? SEPARATE_MEDIAN_MAD
			                                : SEPARATE_MEAN_SD;
			o->k = separate_default_k(o);
			return OGM_OK;
		}
	return OGM_ERR_INVAL;
}

/* ---- per-sample and per-pixel math (docs/separation.md) ---- */

/* Body colour from the mean of the diffuse-dominated samples: negative
 * channels (noise) clipped, scaled to unit sum; all zero when it is grey
 * within grey_tol (then the split puts everything in the light part, as
 * min-RGB does for a grey pixel). */
static void chroma_from_mean(const double m[3], double tol, double c[3])
{
	double x[3], sum = 0, dot = 0, cc = 0;

	for (int i = 0; i < 3; i++) {
		x[i] = m[i] > 0 ? m[i] : 0;
		sum += x[i];
	}
	c[0] = c[1] = c[2] = 0;
	if (!(sum > 0))
		return;
	for (int i = 0; i < 3; i++) {
		x[i] /= sum;
		dot += x[i];
		cc += x[i] * x[i];
	}
	/* sin^2 of the angle between x and (1,1,1) */
	if (1.0 - dot * dot / (3.0 * cc) < tol)
		return;
	memcpy(c, x, sizeof(x));
}

static inline void split_minrgb(const double v[3], double *g, double b[3])
{
	double m = v[0] < v[1] ? v[0] : v[1];
	m = m < v[2] ? m : v[2];
	*g = m;
	for (int i = 0; i < 3; i++)
		b[i] = v[i] - m;
}

void separate_split(const struct separate_opts *o, const double c[3],
                    const double v[3], double *g, double b[3])
{
	if (o->split == SEPARATE_DICHROMATIC)
		sepmath_dichromatic(c, v, g, b);
	else
		split_minrgb(v, g, b);
}

/* Center and spread of s[0..n-1] for the chosen threshold; tmp: n doubles
 * of scratch (s is not modified). */
static void center_spread(const struct separate_opts *o, const double *s, int n,
                          double *tmp, double *center, double *spread)
{
	if (o->threshold == SEPARATE_MEDIAN_MAD) {
		double m;
		memcpy(tmp, s, (size_t)n * sizeof(*s));
		m = sepmath_median(tmp, n);
		for (int i = 0; i < n; i++)
			tmp[i] = fabs(s[i] - m);
		*center = m;
		*spread = SEPMATH_MAD_SCALE * sepmath_median(tmp, n);
	} else {
		double sum = 0, ss = 0, mu;
		for (int i = 0; i < n; i++)
			sum += s[i];
		mu = sum / n;
		for (int i = 0; i < n; i++)
			ss += (s[i] - mu) * (s[i] - mu);
		*center = mu;
		*spread = sqrt(ss / n);
	}
}

/* The envelope method's pixel in the engine's per-pixel record: one
 * threshold (on R+G+B) for both parts; center and spread are the floor
 * and the noise (what `ogm analyze` draws in Fig. 3). */
static void pixel_envelope(const struct separate_opts *o, const float *rgb,
                           int n, double *work, struct separate_pixel *px)
{
	struct envelope_pixel e;

	envelope_pixel(rgb, n, o->k, work, &e);
	memset(px, 0, sizeof(*px));
	memcpy(px->chroma, e.chroma, sizeof(e.chroma));
	px->diffuse_l = e.diffuse_l;
	memcpy(px->diffuse_b, e.diffuse_b, sizeof(e.diffuse_b));
	px->thr[0] = px->thr[1] = e.thr;
	px->center[0] = px->center[1] = e.thr - o->k * e.noise;
	px->spread[0] = px->spread[1] = e.noise;
	px->ndiffuse[0] = px->ndiffuse[1] = e.ndiffuse;
	px->empty[0] = px->empty[1] = e.ndiffuse == n;
}

void separate_pixel(const struct separate_opts *o, const float *rgb, int n,
                    double *work, struct separate_pixel *r)
{
	double *sl = work, *sb = work + n, *tmp = work + 2 * n;
	double sum[4] = {0}, all[4] = {0};

	if (o->method == SEPARATE_ENVELOPE) {
		pixel_envelope(o, rgb, n, work, r);
		return;
	}
	memset(r, 0, sizeof(*r));
	if (o->split == SEPARATE_DICHROMATIC) {
		double c, sp, m[3] = {0}, ma[3] = {0};
		int nd = 0;
		for (int d = 0; d < n; d++)
			sl[d] = (double)rgb[3 * d] + rgb[3 * d + 1] +
			        rgb[3 * d + 2];
		center_spread(o, sl, n, tmp, &c, &sp);
		for (int d = 0; d < n; d++) {
			for (int i = 0; i < 3; i++)
				ma[i] += rgb[3 * d + i];
			if (sl[d] < c + o->chroma_k * sp) {
				for (int i = 0; i < 3; i++)
					m[i] += rgb[3 * d + i];
				nd++;
			}
		}
		for (int i = 0; i < 3; i++)
			m[i] = nd ? m[i] / nd : ma[i] / n;
		chroma_from_mean(m, o->grey_tol, r->chroma);
	}
	for (int d = 0; d < n; d++) {
		double v[3] = {rgb[3 * d], rgb[3 * d + 1], rgb[3 * d + 2]};
		double g, b[3];
		separate_split(o, r->chroma, v, &g, b);
		sl[d] = 3.0 * g;
		sb[d] = b[0] + b[1] + b[2];
	}
	for (int p = 0; p < 2; p++) {
		center_spread(o, p ? sb : sl, n, tmp, &r->center[p],
		              &r->spread[p]);
		r->thr[p] = r->center[p] + o->k * r->spread[p];
	}
	for (int d = 0; d < n; d++) {
		double v[3] = {rgb[3 * d], rgb[3 * d + 1], rgb[3 * d + 2]};
		double g, b[3];
		separate_split(o, r->chroma, v, &g, b);
		all[0] += g;
		if (3.0 * g < r->thr[0]) {
			sum[0] += g;
			r->ndiffuse[0]++;
		}
		for (int i = 0; i < 3; i++)
			all[1 + i] += b[i];
		if (b[0] + b[1] + b[2] < r->thr[1]) {
			for (int i = 0; i < 3; i++)
				sum[1 + i] += b[i];
			r->ndiffuse[1]++;
		}
	}
	r->diffuse_l = r->ndiffuse[0] ? sum[0] / r->ndiffuse[0] : all[0] / n;
	for (int i = 0; i < 3; i++)
		r->diffuse_b[i] = r->ndiffuse[1] ? sum[1 + i] / r->ndiffuse[1]
		                                 : all[1 + i] / n;
	for (int p = 0; p < 2; p++)
		if (!r->ndiffuse[p]) {
			r->ndiffuse[p] = n;
			r->empty[p] = 1;
		}
}

/* ---- the one-pass engine ---- */

/* Per-direction means for summary.json, accumulated band by band in pixel
 * order (the order, hence the rounding, of a whole-image loop). */
struct dir_stat {
	double acc[7];       /* sums: input RGB, light spec, body spec RGB */
	long long nspec[2];  /* pixels classified specular per part */
	double input[3];     /* mean input RGB */
	double ls;           /* mean light specular */
	double bs[3];        /* mean body specular RGB */
	double spec_frac[2]; /* fraction of pixels classified specular */
};

/* One band's decoded inputs (layout: line_of). */
struct band {
	float *px;
	int y0, y1;
};

struct ctx {
	const struct separate_opts *o;
	struct dataset *ds;
	const char **paths;
	/* per input, checked against the manifest as the band reads feed it
	 * (NULL: --no-verify, or data without a manifest) */
	struct ogm_digest **checks;
	struct ogm_exr_reader **rd; /* n, open from validation to the end */
	struct ogm_exr_writer **wls, **wbs; /* n: light/body specular */
	struct ogm_exr_writer *wdiff[3];    /* light, body diffuse, colour */
	int n, w, h, nth;
	size_t np;
	int rows;               /* rows per band (the last may have fewer) */
	size_t stride;          /* rows * w: floats per plane of a band */
	struct band bands[2];   /* the band computed and the one read ahead */
	const struct band *cur; /* the band being computed */
	/* per pixel of the current band (stride each) */
	double *thr[2];        /* thresholds: light, body */
	int32_t *nd[2];        /* |D| per part (N when D was empty) */
	unsigned char *empty;  /* bit p: D of part p was empty */
	double *chroma;        /* 3 * stride; dichromatic body colour */
	float *diff[4];        /* diffuse: light, body R, G, B */
	float *colour;         /* 3 * stride: body colour planes, as written */
	struct dir_stat *dirs; /* n */
	double diff_sum[4];    /* over all pixels, for summary.json */
	double nd_sum[2];
	long long empty_d[2]; /* pixels whose D was empty */
	struct ogm_outdir od; /* the output directory */
	const char *tmp;      /* its temporary path (od.tmp) */
	double seconds[3];    /* wall time: validation, bands, finish */
	char *msg;
	size_t len;
};

/* The message into the caller's buffer; returns err. */
#define cfail(c, err, ...)                                                     \
	ogm_errmsg_set((c)->msg, (c)->len, (err), __VA_ARGS__)

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static inline void split_at(const struct ctx *c, size_t i, const double v[3],
                            double *g, double b[3])
{
	if (c->o->split == SEPARATE_DICHROMATIC)
		sepmath_dichromatic(c->chroma + 3 * i, v, g, b);
	else
		split_minrgb(v, g, b);
}

/* Row r of the band of channel k of input d. A band is row-major over
 * (row, input, channel): the 3N lines of one row of the band are
 * contiguous, which the per-pixel loops need (planes a band apart each
 * cost a TLB miss per sample: 4x slower at 192 rows of 512). */
static inline const float *line_of(const struct ctx *c, const struct band *b,
                                   int d, int k, int r)
{
	return b->px +
	       (((size_t)r * (size_t)c->n + (size_t)d) * 3 + (size_t)k) *
	               (size_t)c->w;
}

/* ---- a work list run by threads ---- */

/* fn(arg, i, scratch, msg, len) for every i < count, by nth threads, each
 * with `scratch` bytes of its own. The error of the lowest failing i is
 * kept (the items after a failure are skipped). */
typedef int (*item_fn)(void *arg, int i, void *scratch, char *msg, size_t len);

struct worklist {
	item_fn fn;
	void *arg;
	int count, nth, next, err, err_i;
	size_t scratch;
	char msg[PATH_MAX + 512];
	pthread_mutex_t lock;
};

static void *work_thread(void *arg)
{
	struct worklist *l = arg;
	void *scratch = l->scratch ? malloc(l->scratch) : NULL;
	char msg[PATH_MAX + 512];

	for (;;) {
		int i, err;
		pthread_mutex_lock(&l->lock);
		i = l->err ? l->count : l->next++;
		pthread_mutex_unlock(&l->lock);
		if (i >= l->count)
			break;
		msg[0] = 0;
		err = l->scratch && !scratch
		              ? ogm_errmsg_set(msg, sizeof(msg), OGM_ERR_NOMEM,
		                               "out of memory")
		              : l->fn(l->arg, i, scratch, msg, sizeof(msg));
		if (err) {
			pthread_mutex_lock(&l->lock);
			if (!l->err || i < l->err_i) {
				l->err = err;
				l->err_i = i;
				memcpy(l->msg, msg, sizeof(msg));
			}
			pthread_mutex_unlock(&l->lock);
		}
	}
	free(scratch);
	return NULL;
}

static int work_run(item_fn fn, void *arg, int count, int nth, size_t scratch,
                    char *msg, size_t len)
{
	struct worklist l = {
	        .fn = fn, .arg = arg, .count = count, .scratch = scratch};
	pthread_t th[64];
	int started = 0;

	pthread_mutex_init(&l.lock, NULL);
	if (nth > count)
		nth = count;
	for (; started < nth && started < 64; started++)
		if (pthread_create(&th[started], NULL, work_thread, &l))
			break;
	if (!started)
		work_thread(&l);
	for (int t = 0; t < started; t++)
		pthread_join(th[t], NULL);
	pthread_mutex_destroy(&l.lock);
	if (l.err)
		return ogm_errmsg_set(msg, len, l.err, "%s", l.msg);
	return OGM_OK;
}

/* ---- stage 1: decoding a band of every input ---- */

struct band_read {
	struct ctx *c;
	struct band *b;
	int err;
	char msg[PATH_MAX + 512];
};

/* NaN/Inf is refused (the message gives the file, channel and pixel). */
static int check_finite(const struct ctx *c, const struct band *b, int d,
                        char *msg, size_t len)
{
	for (int k = 0; k < 3; k++)
		for (int r = 0; r < b->y1 - b->y0; r++) {
			const float *p = line_of(c, b, d, k, r);
			for (int x = 0; x < c->w; x++)
				if (!isfinite(p[x]))
					return ogm_errmsg_set(
					        msg, len, OGM_ERR_RANGE,
					        "%s: %s pixel in channel '%s' "
					        "at x=%d y=%d",
					        c->paths[d],
					        isnan(p[x]) ? "NaN"
					                    : "infinite",
					        rgb_names[k], x, b->y0 + r);
		}
	return OGM_OK;
}

static int read_item(void *arg, int d, void *scratch, char *msg, size_t len)
{
	struct band_read *r = arg;
	const struct ctx *c = r->c;
	float *planes[3];
	int err;

	(void)scratch;
	for (int k = 0; k < 3; k++)
		planes[k] = (float *)line_of(c, r->b, d, k, 0);
	err = ogm_exr_reader_rows(c->rd[d], r->b->y0, r->b->y1, rgb_names, 3,
	                          planes, 3 * (size_t)c->n * (size_t)c->w, msg,
	                          len);
	return err ? err : check_finite(c, r->b, d, msg, len);
}

static void *read_band_thread(void *arg)
{
	struct band_read *r = arg;

	r->err = work_run(read_item, r, r->c->n, r->c->nth, 0, r->msg,
	                  sizeof(r->msg));
	return NULL;
}

/* ---- stage 2: the per-pixel algorithm on the band ---- */

/* g and the body part's channel sum of the min-RGB split, as
 * split_minrgb computes them. */
static inline void minrgb_parts(float r, float gr, float bl, double *g,
                                double b[3])
{
	double v[3] = {r, gr, bl};
	split_minrgb(v, g, b);
}

/* The default method (min-RGB, mean-sd) on row r of the band, line by
 * line over the 3N contiguous input lines instead of pixel by pixel: the
 * same operations in the same order per pixel as separate_pixel (sums
 * over d in CSV order, two-pass mean and sd), so the same bits, without
 * gathering every pixel's N samples. acc: 12 w doubles of scratch. */
static void row_minrgb_meansd(struct ctx *c, const struct band *b, int r,
                              double *acc)
{
	size_t w = (size_t)c->w, o = (size_t)r * w;
	double *mu[2] = {acc, acc + w}, *ss[2] = {acc + 2 * w, acc + 3 * w};
	double *all = acc + 4 * w, *sum = acc + 8 * w; /* 4 w each */
	double n = c->n;
	int32_t *nd[2] = {c->nd[0] + o, c->nd[1] + o};

	memset(acc, 0, 12 * w * sizeof(double));
	memset(nd[0], 0, w * sizeof(int32_t));
	memset(nd[1], 0, w * sizeof(int32_t));
	for (int d = 0; d < c->n; d++) {
		const float *p0 = line_of(c, b, d, 0, r),
		            *p1 = line_of(c, b, d, 1, r),
		            *p2 = line_of(c, b, d, 2, r);
		for (size_t x = 0; x < w; x++) {
			double g, bb[3];
			minrgb_parts(p0[x], p1[x], p2[x], &g, bb);
			mu[0][x] += 3.0 * g;
			mu[1][x] += bb[0] + bb[1] + bb[2];
		}
	}
	for (size_t x = 0; x < w; x++) {
		mu[0][x] /= n;
		mu[1][x] /= n;
	}
	for (int d = 0; d < c->n; d++) {
		const float *p0 = line_of(c, b, d, 0, r),
		            *p1 = line_of(c, b, d, 1, r),
		            *p2 = line_of(c, b, d, 2, r);
		for (size_t x = 0; x < w; x++) {
			double g, bb[3], e0, e1;
			minrgb_parts(p0[x], p1[x], p2[x], &g, bb);
			e0 = 3.0 * g - mu[0][x];
			e1 = (bb[0] + bb[1] + bb[2]) - mu[1][x];
			ss[0][x] += e0 * e0;
			ss[1][x] += e1 * e1;
		}
	}
	for (int p = 0; p < 2; p++)
		for (size_t x = 0; x < w; x++)
			c->thr[p][o + x] =
			        mu[p][x] + c->o->k * sqrt(ss[p][x] / n);
	for (int d = 0; d < c->n; d++) {
		const float *p0 = line_of(c, b, d, 0, r),
		            *p1 = line_of(c, b, d, 1, r),
		            *p2 = line_of(c, b, d, 2, r);
		for (size_t x = 0; x < w; x++) {
			double g, bb[3];
			minrgb_parts(p0[x], p1[x], p2[x], &g, bb);
			all[x] += g;
			if (3.0 * g < c->thr[0][o + x]) {
				sum[x] += g;
				nd[0][x]++;
			}
			for (int k = 0; k < 3; k++)
				all[(size_t)(1 + k) * w + x] += bb[k];
			if (bb[0] + bb[1] + bb[2] < c->thr[1][o + x]) {
				for (int k = 0; k < 3; k++)
					sum[(size_t)(1 + k) * w + x] += bb[k];
				nd[1][x]++;
			}
		}
	}
	for (size_t x = 0; x < w; x++) {
		for (int k = 0; k < 4; k++) {
			int p = k ? 1 : 0;
			size_t j = (size_t)k * w + x;
			c->diff[k][o + x] = (float)(nd[p][x] ? sum[j] / nd[p][x]
			                                     : all[j] / n);
		}
		c->empty[o + x] =
		        (unsigned char)((nd[0][x] == 0) | (nd[1][x] == 0) << 1);
		for (int p = 0; p < 2; p++)
			if (!nd[p][x])
				nd[p][x] = c->n;
	}
}

static int pixel_row(void *arg, int r, void *scratch, char *msg, size_t len)
{
	struct ctx *c = arg;
	const struct band *b = c->cur;
	float *rgb = scratch;
	/* the doubles after 3N floats, 8-byte aligned */
	double *work = (double *)(rgb + ((3 * (size_t)c->n + 1) & ~(size_t)1));

	(void)msg;
	(void)len;
	if (c->o->method == SEPARATE_RULE && c->o->split == SEPARATE_MINRGB &&
	    c->o->threshold == SEPARATE_MEAN_SD) {
		row_minrgb_meansd(c, b, r, scratch);
		return OGM_OK;
	}
	for (int x = 0; x < c->w; x++) {
		size_t i = (size_t)r * (size_t)c->w + (size_t)x;
		struct separate_pixel px;
		for (int d = 0; d < c->n; d++)
			for (int k = 0; k < 3; k++)
				rgb[3 * d + k] = line_of(c, b, d, k, r)[x];
		separate_pixel(c->o, rgb, c->n, work, &px);
		memcpy(c->chroma + 3 * i, px.chroma, sizeof(px.chroma));
		for (int k = 0; k < 3; k++) /* written for dichromatic only */
			c->colour[(size_t)k * c->stride + i] =
			        (float)px.chroma[k];
		c->diff[0][i] = (float)px.diffuse_l;
		for (int k = 0; k < 3; k++)
			c->diff[1 + k][i] = (float)px.diffuse_b[k];
		for (int p = 0; p < 2; p++) {
			c->thr[p][i] = px.thr[p];
			c->nd[p][i] = px.ndiffuse[p];
		}
		c->empty[i] = (unsigned char)(px.empty[0] | px.empty[1] << 1);
	}
	return OGM_OK;
}

/* ---- stage 3: the band's rows of every output ---- */

/* The envelope method's specular of sample v at pixel i of the band
 * (process/envelope.h), into the output planes and the direction's sums. */
static void specular_envelope(const struct ctx *c, struct dir_stat *st,
                              size_t i, const double v[3], float *ol,
                              float *ob[3])
{
	double ls, bs[3], db[3] = {c->diff[1][i], c->diff[2][i], c->diff[3][i]};

	if (!envelope_specular(c->chroma + 3 * i, c->thr[0][i], c->diff[0][i],
	                       db, v, &ls, bs))
		return;
	ol[i] = (float)ls;
	st->acc[3] += ol[i];
	st->nspec[0]++;
	for (int k = 0; k < 3; k++) {
		ob[k][i] = (float)bs[k];
		st->acc[4 + k] += ob[k][i];
	}
	st->nspec[1]++;
}

/* Light and body specular of direction d over the band, appended to its
 * two files; scratch: 4 planes of the band. */
static int direction_item(void *arg, int d, void *scratch, char *msg,
                          size_t len)
{
	struct ctx *c = arg;
	const struct band *b = c->cur;
	size_t np = (size_t)(b->y1 - b->y0) * (size_t)c->w;
	float *ol = scratch, *ob[3];
	const float *p[3];
	struct dir_stat *st = &c->dirs[d];
	int err;

	for (int k = 0; k < 3; k++)
		ob[k] = ol + (size_t)(1 + k) * np;
	memset(ol, 0, 4 * np * sizeof(float));
	for (size_t i = 0; i < np; i++) {
		size_t x = i % (size_t)c->w;
		double g, bb[3];
		if (!x)
			for (int k = 0; k < 3; k++)
				p[k] = line_of(c, b, d, k,
				               (int)(i / (size_t)c->w));
		double v[3] = {p[0][x], p[1][x], p[2][x]};
		for (int k = 0; k < 3; k++)
			st->acc[k] += v[k];
		if (c->o->method == SEPARATE_ENVELOPE) {
			specular_envelope(c, st, i, v, ol, ob);
			continue;
		}
		split_at(c, i, v, &g, bb);
		/* d is not in D (if D was empty, D = all: no specular
		 * anywhere, nd = N) */
		if (3.0 * g >= c->thr[0][i] && c->nd[0][i] < c->n) {
			double s = g - c->diff[0][i];
			ol[i] = s > 0 ? (float)s : 0.0f;
			st->acc[3] += ol[i];
			st->nspec[0]++;
		}
		if (bb[0] + bb[1] + bb[2] >= c->thr[1][i] &&
		    c->nd[1][i] < c->n) {
			for (int k = 0; k < 3; k++) {
				double s = bb[k] - c->diff[1 + k][i];
				ob[k][i] = s > 0 ? (float)s : 0.0f;
				st->acc[4 + k] += ob[k][i];
			}
			st->nspec[1]++;
		}
	}
	err = ogm_exr_writer_rows(c->wls[d], b->y1 - b->y0,
	                          (const float *const *)&ol, msg, len);
	if (!err)
		err = ogm_exr_writer_rows(c->wbs[d], b->y1 - b->y0,
		                          (const float *const *)ob, msg, len);
	return err;
}

/* The band's rows of the diffuse images (and the body colour), and their
 * sums for summary.json in pixel order. */
static int write_diffuse_rows(struct ctx *c)
{
	const struct band *b = c->cur;
	int rows = b->y1 - b->y0, err;
	size_t np = (size_t)rows * (size_t)c->w;
	const float *body[3] = {c->diff[1], c->diff[2], c->diff[3]};
	const float *colour[3] = {c->colour, c->colour + c->stride,
	                          c->colour + 2 * c->stride};

	for (size_t i = 0; i < np; i++) {
		for (int k = 0; k < 4; k++)
			c->diff_sum[k] += c->diff[k][i];
		c->nd_sum[0] += c->nd[0][i];
		c->nd_sum[1] += c->nd[1][i];
		c->empty_d[0] += c->empty[i] & 1;
		c->empty_d[1] += c->empty[i] >> 1;
	}
	err = ogm_exr_writer_rows(c->wdiff[0], rows,
	                          (const float *const *)&c->diff[0], c->msg,
	                          c->len);
	if (!err)
		err = ogm_exr_writer_rows(c->wdiff[1], rows, body, c->msg,
		                          c->len);
	if (!err && c->wdiff[2])
		err = ogm_exr_writer_rows(c->wdiff[2], rows, colour, c->msg,
		                          c->len);
	return err;
}

/* ---- planning: band height and open files ---- */

#define DEFAULT_BUDGET ((size_t)256 << 20)
/* The library's state per open file (context, header, offset table) and
 * ours; what the first bands of a run showed, with margin. */
#define FILE_STATE ((size_t)24 << 10)

/* Bytes per row of a band: two bands of N x 3 float planes (the one
 * computed and the one read ahead), the per-pixel state, and per thread
 * the 4 output planes and their encoded batch (at most as large). */
static size_t row_bytes(const struct ctx *c)
{
	size_t w = (size_t)c->w, n = (size_t)c->n;
	size_t state = 2 * sizeof(double) + 2 * sizeof(int32_t) + 1 +
	               3 * sizeof(double) + 4 * sizeof(float) +
	               3 * sizeof(float);

	return w * (2 * n * 3 * sizeof(float) + state) +
	       (size_t)c->nth * w * 8 * sizeof(float);
}

/* Bytes that do not grow with the band: the open files, the per-thread
 * scratch of the per-pixel algorithm, the program itself. */
static size_t fixed_bytes(const struct ctx *c)
{
	return ((size_t)16 << 20) + (size_t)(3 * c->n + 3) * FILE_STATE +
	       (size_t)c->nth * (size_t)c->n * 9 * sizeof(double);
}

static int plan_bands(struct ctx *c)
{
	size_t budget = c->o->mem_budget ? c->o->mem_budget : DEFAULT_BUDGET;
	int chunk = ogm_exr_compression_lines(c->o->compression);
	size_t per = row_bytes(c), fixed = fixed_bytes(c);
	size_t rows;

	if (chunk > c->h)
		chunk = c->h;
	if (budget < fixed + (size_t)chunk * per)
		return cfail(
		        c, OGM_ERR_RANGE,
		        "--mem-mb %.0f is too little for %d directions of "
		        "%dx%d: the smallest band (%d row%s of every input, "
		        "read ahead, plus the open files) needs %.0f MiB",
		        (double)budget / 1048576.0, c->n, c->w, c->h, chunk,
		        chunk > 1 ? "s" : "",
		        ceil((double)(fixed + (size_t)chunk * per) /
		             1048576.0));
	if (c->o->band_rows > 0) {
		rows = (size_t)c->o->band_rows;
		rows += (size_t)chunk - 1 - (rows + (size_t)chunk - 1) % chunk;
	} else {
		/* Whole chunks of the first input (ZIP 16, PIZ 32 rows)
		 * and of the outputs when the budget allows: no chunk
		 * decoded twice. No more than 32 (or one input chunk): a
		 * band that stays in the caches is faster than a taller one
		 * (81 x 512^2: 32 rows took a quarter of the time of 192). */
		size_t in = (size_t)ogm_exr_reader_lines_per_chunk(c->rd[0]);
		size_t a = in, b = (size_t)chunk, align, cap;
		while (b) { /* align = lcm(in, chunk) */
			size_t t = a % b;
			a = b;
			b = t;
		}
		align = in / a * (size_t)chunk;
		cap = align > 32 ? align : 32 - 32 % align;
		rows = (budget - fixed) / per;
		if (rows > cap)
			rows = cap;
		rows -= rows % (rows >= align ? align : (size_t)chunk);
	}
	c->rows = rows > (size_t)c->h ? c->h : (int)rows;
	c->stride = (size_t)c->rows * (size_t)c->w;
	log_info("separate: bands of %d rows (%.0f MiB of %.0f)", c->rows,
	         (double)(fixed + (size_t)c->rows * per) / 1048576.0,
	         (double)budget / 1048576.0);
	return OGM_OK;
}

/* Every input and output stays open: N + 2N + 3 descriptors and some
 * spare. The soft limit is raised as far as needed. */
static int raise_fd_limit(struct ctx *c)
{
	rlim_t need = (rlim_t)3 * (rlim_t)c->n + 3 + 64;
	struct rlimit rl;

	if (getrlimit(RLIMIT_NOFILE, &rl) || rl.rlim_cur >= need)
		return OGM_OK;
	if (rl.rlim_max != RLIM_INFINITY && rl.rlim_max < need)
		return cfail(c, OGM_ERR_RANGE,
		             "%d directions need %llu open files (%d inputs, "
		             "%d outputs and spare), but the hard limit "
		             "(RLIMIT_NOFILE) is %llu: raise it (ulimit -Hn, "
		             "LimitNOFILE= of a systemd unit)",
		             c->n, (unsigned long long)need, c->n, 2 * c->n + 3,
		             (unsigned long long)rl.rlim_max);
	rl.rlim_cur = need;
	if (setrlimit(RLIMIT_NOFILE, &rl))
		return cfail(c, OGM_ERR_IO,
		             "cannot raise the open-file limit "
		             "to %llu: %s",
		             (unsigned long long)need, strerror(errno));
	return OGM_OK;
}

/* ---- output files ---- */

/* Attributes and compression of an output image. */
static int set_attrs(struct ogm_exr *img, const struct ctx *c,
                     const char *component, const struct ogm_direction *dir,
                     char *msg, size_t len)
{
	char desc[160];
	int err = ogm_exr_set_compression(img, c->o->compression, msg, len);

	if (err)
		return err;

	if (c->o->method == SEPARATE_ENVELOPE)
		snprintf(desc, sizeof(desc), "method=envelope k=%g", c->o->k);
	else
		snprintf(desc, sizeof(desc), "color-split=%s threshold=%s k=%g",
		         separate_split_name(c->o->split),
		         separate_threshold_name(c->o->threshold), c->o->k);
	err = ogm_exr_set_standard(img, dir ? dir->theta_deg : NAN,
	                           dir ? dir->phi_deg : NAN,
	                           "reflectance factor", msg, len);
	if (!err)
		err = ogm_exr_set_string(img, "ogm:component", component, msg,
		                         len);
	if (!err)
		err = ogm_exr_set_string(img, "ogm:separation", desc, msg, len);
	return err;
}

/* Opens OUT-tmp/SUB/NAME (SUB NULL: OUT-tmp/NAME) for COMPONENT. */
static int open_writer(struct ctx *c, const char *sub, const char *name,
                       const char *component, const struct ogm_direction *dir,
                       int rgb, struct ogm_exr_writer **w)
{
	char path[PATH_MAX + 64];
	struct ogm_exr *like = ogm_exr_new(1, 1, rgb ? rgb_names : y_names,
	                                   rgb ? 3 : 1, c->msg, c->len);
	int err;

	if (!like)
		return OGM_ERR_NOMEM;
	if (snprintf(path, sizeof(path), "%s/%s%s%s", c->tmp, sub ? sub : "",
	             sub ? "/" : "", name) >= (int)sizeof(path))
		err = cfail(c, OGM_ERR_INVAL, "path too long: %s/%s", c->tmp,
		            name);
	else
		err = set_attrs(like, c, component, dir, c->msg, c->len);
	if (!err)
		err = ogm_exr_writer_open(path, c->w, c->h, like, w, c->msg,
		                          c->len);
	ogm_exr_free(like);
	return err;
}

static int open_outputs(struct ctx *c)
{
	int err = OGM_OK;

	c->wls = calloc((size_t)c->n, sizeof(*c->wls));
	c->wbs = calloc((size_t)c->n, sizeof(*c->wbs));
	if (!c->wls || !c->wbs)
		return cfail(c, OGM_ERR_NOMEM, "out of memory");
	for (int d = 0; d < c->n && !err; d++) {
		const struct ogm_direction *dir = dataset_at(c->ds, d);
		err = open_writer(c, "light_specular", dir->base,
		                  "light_specular", dir, 0, &c->wls[d]);
		if (!err)
			err = open_writer(c, "body_specular", dir->base,
			                  "body_specular", dir, 1, &c->wbs[d]);
	}
	if (!err)
		err = open_writer(c, NULL, "light_diffuse.exr", "light_diffuse",
		                  NULL, 0, &c->wdiff[0]);
	if (!err)
		err = open_writer(c, NULL, "body_diffuse.exr", "body_diffuse",
		                  NULL, 1, &c->wdiff[1]);
	/* the estimated body colour, for inspection */
	if (!err && (c->o->split == SEPARATE_DICHROMATIC ||
	             c->o->method == SEPARATE_ENVELOPE))
		err = open_writer(c, NULL, "body_color.exr", "body_color", NULL,
		                  1, &c->wdiff[2]);
	return err;
}

/* Closes every output (renamed into place on success); the first error
 * is kept, the files after it are removed. */
static int close_outputs(struct ctx *c, int err)
{
	for (int d = 0; d < c->n && c->wls; d++) {
		struct ogm_exr_writer *w[2] = {c->wls[d], c->wbs[d]};
		for (int k = 0; k < 2; k++) {
			if (w[k] && !err)
				err = ogm_exr_writer_close(w[k], c->msg,
				                           c->len);
			else
				ogm_exr_writer_abort(w[k]);
		}
		c->wls[d] = c->wbs[d] = NULL;
	}
	for (int k = 0; k < 3; k++) {
		if (c->wdiff[k] && !err)
			err = ogm_exr_writer_close(c->wdiff[k], c->msg, c->len);
		else
			ogm_exr_writer_abort(c->wdiff[k]);
		c->wdiff[k] = NULL;
	}
	return err;
}

/* ---- the pass ---- */

static int alloc_bands(struct ctx *c)
{
	size_t s = c->stride;
	int ok = 1;

	for (int k = 0; k < 2; k++)
		ok &= !!(c->bands[k].px =
		                 malloc(3 * (size_t)c->n * s * sizeof(float)));
	for (int p = 0; p < 2; p++) {
		ok &= !!(c->thr[p] = malloc(s * sizeof(double)));
		ok &= !!(c->nd[p] = malloc(s * sizeof(int32_t)));
	}
	for (int k = 0; k < 4; k++)
		ok &= !!(c->diff[k] = malloc(s * sizeof(float)));
	ok &= !!(c->empty = malloc(s));
	ok &= !!(c->chroma = malloc(3 * s * sizeof(double)));
	ok &= !!(c->colour = malloc(3 * s * sizeof(float)));
	return ok ? OGM_OK : cfail(c, OGM_ERR_NOMEM, "out of memory");
}

/* Band k's rows of every output, from its decoded inputs. */
static int compute_band(struct ctx *c, const struct band *b)
{
	int rows = b->y1 - b->y0;
	size_t pixel_scratch =
	        ((3 * (size_t)c->n + 1) & ~(size_t)1) * sizeof(float) +
	        4 * (size_t)c->n * sizeof(double);
	int err;

	if (pixel_scratch < 12 * (size_t)c->w * sizeof(double))
		pixel_scratch = 12 * (size_t)c->w * sizeof(double);

	c->cur = b;
	err = work_run(pixel_row, c, rows, c->nth, pixel_scratch, c->msg,
	               c->len);
	if (!err)
		err = work_run(direction_item, c, c->n, c->nth,
		               4 * (size_t)rows * (size_t)c->w * sizeof(float),
		               c->msg, c->len);
	if (!err)
		err = write_diffuse_rows(c);
	return err;
}

/* All bands in increasing y; band k + 1 is decoded (by its own threads)
 * while band k is computed and written. */
static int run_bands(struct ctx *c)
{
	struct band_read r = {.c = c, .b = &c->bands[0]};
	int err, k = 0;

	log_info("separate: one pass over %d images in bands of %d rows", c->n,
	         c->rows);
	c->bands[0].y0 = 0;
	c->bands[0].y1 = c->rows;
	read_band_thread(&r);
	if (r.err)
		return cfail(c, r.err, "%s", r.msg);
	for (err = OGM_OK; !err && c->bands[k].y0 < c->h; k ^= 1) {
		struct band *b = &c->bands[k], *nb = &c->bands[k ^ 1];
		struct band_read next = {.c = c, .b = nb};
		pthread_t th;
		int ahead = b->y1 < c->h, threaded = 0;

		nb->y0 = b->y1;
		nb->y1 = nb->y0 + c->rows < c->h ? nb->y0 + c->rows : c->h;
		if (ahead)
			threaded = !pthread_create(&th, NULL, read_band_thread,
			                           &next);
		err = compute_band(c, b);
		if (!err && c->o->progress)
			c->o->progress(c->o->progress_ctx, (unsigned)b->y1,
			               (unsigned)c->h);
		if (threaded)
			pthread_join(th, NULL);
		else if (ahead && !err)
			read_band_thread(&next);
		if (!err && ahead && next.err)
			err = cfail(c, next.err, "%s", next.msg);
	}
	if (err)
		return err;
	/* every band read: the bytes no band needed are hashed now, and
	 * every input is known to be the recorded one */
	return dataset_checks_finish(c->ds, c->checks, c->msg, c->len);
}

/* Means per direction from the band sums. */
static void finish_dirs(struct ctx *c)
{
	for (int d = 0; d < c->n; d++) {
		struct dir_stat *st = &c->dirs[d];
		for (int k = 0; k < 3; k++) {
			st->input[k] = st->acc[k] / (double)c->np;
			st->bs[k] = st->acc[4 + k] / (double)c->np;
		}
		st->ls = st->acc[3] / (double)c->np;
		st->spec_frac[0] = (double)st->nspec[0] / (double)c->np;
		st->spec_frac[1] = (double)st->nspec[1] / (double)c->np;
	}
}

static int join_path(struct ctx *c, char *buf, size_t len, const char *a,
                     const char *b, const char *d)
{
	if (path_join(buf, len, a, b, d))
		return cfail(c, OGM_ERR_INVAL, "path too long: %s/%s", a, b);
	return OGM_OK;
}

static json_t *rgb_json(const double v[3])
{
	return json_pack("[f,f,f]", v[0], v[1], v[2]);
}

/* The method's name in "parameters" (and, for the envelope, what its
 * colour split and threshold are instead of the rule's options). */
static void summary_method(const struct separate_opts *o, json_t *par)
{
	json_object_set_new(par, "method",
	                    json_string(separate_method_name(o)));
	if (o->method != SEPARATE_ENVELOPE)
		return;
	json_object_set_new(par, "color_split",
	                    json_string("dichromatic (body colour from the "
	                                "specular residuals)"));
	json_object_set_new(par, "threshold",
	                    json_string("envelope (median + k lower-side "
	                                "1.4826 MAD of R+G+B, iterated)"));
	json_object_set_new(par, "classification", json_string("R+G+B"));
	json_object_del(par, "chroma_k");
	json_object_del(par, "grey_tolerance");
	json_object_del(par, "sd");
}

static int write_summary(struct ctx *c, const char *in, double total_s)
{
	double bd[3] = {0}, ld = 0, bs[3] = {0}, ls = 0, inp[3] = {0};
	double frac[2] = {0}, ndsum[2] = {0};
	json_t *root, *dirs = json_array();
	char path[PATH_MAX + 32];
	int err;

	ld = c->diff_sum[0];
	for (int k = 0; k < 3; k++)
		bd[k] = c->diff_sum[1 + k];
	ndsum[0] = c->nd_sum[0];
	ndsum[1] = c->nd_sum[1];
	ld /= (double)c->np;
	for (int k = 0; k < 3; k++)
		bd[k] /= (double)c->np;
	for (int d = 0; d < c->n; d++) {
		const struct ogm_direction *dir = dataset_at(c->ds, d);
		const struct dir_stat *st = &c->dirs[d];
		ls += st->ls / c->n;
		for (int k = 0; k < 3; k++) {
			bs[k] += st->bs[k] / c->n;
			inp[k] += st->input[k] / c->n;
		}
		frac[0] += st->spec_frac[0] / c->n;
		frac[1] += st->spec_frac[1] / c->n;
		json_array_append_new(
		        dirs,
		        json_pack("{s:f, s:f, s:s, s:o, s:f, s:o, s:f, s:f}",
		                  "theta_deg", dir->theta_deg, "phi_deg",
		                  dir->phi_deg, "file", dir->base, "input_mean",
		                  rgb_json(st->input), "light_specular_mean",
		                  st->ls, "body_specular_mean",
		                  rgb_json(st->bs), "light_specular_fraction",
		                  st->spec_frac[0], "body_specular_fraction",
		                  st->spec_frac[1]));
	}
	root = json_pack(
	        "{s:s, s:{s:s, s:s, s:s}, s:{s:s, s:s, s:s, s:i, s:i, s:i}, "
	        "s:{s:s, s:s, s:f, s:s, s:s, s:f}, "
	        "s:{s:o, s:f, s:o, s:f, s:o}, "
	        "s:{s:f, s:f, s:f, s:f, s:I, s:I}, s:o, "
	        "s:{s:f, s:f, s:f, s:f, s:f}}",
	        "generator", "ogm separate", "software", "name", "ogm",
	        "version", OGM_VERSION, "build", OGM_VERSION_BUILD, "input",
	        "path", in, "kind",
	        dataset_kind(c->ds) == DATASET_CAPTURE ? "capture" : "import",
	        "dir", dataset_dir(c->ds), "directions", c->n, "width", c->w,
	        "height", c->h, "parameters", "color_split",
	        separate_split_name(c->o->split), "threshold",
	        separate_threshold_name(c->o->threshold), "k", c->o->k,
	        "classification", "channel sum of each colour part", "sd",
	        "population", "grey_tolerance", c->o->grey_tol, "mean",
	        "body_diffuse", rgb_json(bd), "light_diffuse", ld,
	        "body_specular", rgb_json(bs), "light_specular", ls, "input",
	        rgb_json(inp), "classification", "light_diffuse_fraction",
	        ndsum[0] / ((double)c->np * c->n), "body_diffuse_fraction",
	        ndsum[1] / ((double)c->np * c->n), "light_specular_fraction",
	        frac[0], "body_specular_fraction", frac[1],
	        "light_empty_d_pixels", (json_int_t)c->empty_d[0],
	        "body_empty_d_pixels", (json_int_t)c->empty_d[1], "directions",
	        dirs, "timing_s", "total", total_s, "validation", c->seconds[0],
	        "bands", c->seconds[1], "finish", c->seconds[2], "threads",
	        (double)c->nth);
	if (!root)
		return cfail(c, OGM_ERR_NOMEM, "cannot build summary.json");
	json_object_set_new(json_object_get(root, "parameters"), "chroma_k",
	                    json_real(c->o->chroma_k));
	summary_method(c->o, json_object_get(root, "parameters"));
	json_object_set_new(
	        root, "output_compression",
	        json_string(ogm_exr_compression_name(c->o->compression)));
	err = join_path(c, path, sizeof(path), c->tmp, "summary.json", NULL);
	if (!err)
		err = manifest_json_write(root, path, c->msg, c->len);
	json_decref(root);
	return err;
}

static void free_ctx(struct ctx *c)
{
	close_outputs(c, OGM_ERR_INTERRUPTED);
	free(c->wls);
	free(c->wbs);
	for (int d = 0; c->rd && d < c->n; d++)
		ogm_exr_reader_close(c->rd[d]);
	free(c->rd);
	for (int k = 0; k < 2; k++)
		free(c->bands[k].px);
	for (int p = 0; p < 2; p++) {
		free(c->thr[p]);
		free(c->nd[p]);
	}
	for (int k = 0; k < 4; k++)
		free(c->diff[k]);
	free(c->empty);
	free(c->chroma);
	free(c->colour);
	free(c->dirs);
	free(c->paths);
	dataset_checks_free(c->ds, c->checks);
	dataset_free(c->ds);
}

/* Step 0: CSV, then every file opened, its header checked (channels,
 * equal sizes); the readers stay open for the pass. */
static int validate_inputs(struct ctx *c, const char *in)
{
	int err = dataset_open(in, c->o->pass, &c->ds, c->msg, c->len);

	if (!err && !c->o->no_verify &&
	    !(err = dataset_attach_manifest(c->ds, c->msg, c->len)))
		err = dataset_checks_new(c->ds, &c->checks, c->msg, c->len);
	if (err)
		return err;
	c->n = dataset_count(c->ds);
	c->paths = calloc((size_t)c->n, sizeof(*c->paths));
	c->rd = calloc((size_t)c->n, sizeof(*c->rd));
	c->dirs = calloc((size_t)c->n, sizeof(*c->dirs));
	if (!c->paths || !c->rd || !c->dirs)
		return cfail(c, OGM_ERR_NOMEM, "out of memory");
	if ((err = raise_fd_limit(c)))
		return err;
	for (int d = 0; d < c->n; d++) {
		const struct ogm_direction *dir = dataset_at(c->ds, d);
		const struct ogm_exr *h;
		char where[PATH_MAX + 64], why[PATH_MAX + 256];
		snprintf(where, sizeof(where), "%s (directions.csv line %d)",
		         dir->path, dir->line);
		err = ogm_exr_reader_open(dir->path,
		                          c->checks ? c->checks[d] : NULL,
		                          &c->rd[d], why, sizeof(why));
		if (err)
			return cfail(c, err, "%s (directions.csv line %d)", why,
			             dir->line);
		c->paths[d] = dir->path;
		h = ogm_exr_reader_header(c->rd[d]);
		if (d == 0) {
			c->w = ogm_exr_width(h);
			c->h = ogm_exr_height(h);
		}
		err = ogm_exr_check_layout(h, where, c->w, c->h, rgb_names, 3,
		                           c->msg, c->len);
		if (err)
			return err;
	}
	c->np = (size_t)c->w * (size_t)c->h;
	return OGM_OK;
}

int separate_run(const char *in, const char *out, const struct separate_opts *o,
                 char *msg, size_t len)
{
	static const char *const subdirs[] = {"body_specular", "light_specular",
	                                      NULL};
	char dummy[8];
	struct ctx c = {.o = o,
	                .msg = msg ? msg : dummy,
	                .len = msg ? len : sizeof(dummy)};
	double t0 = now_s(), t1;
	int err;

	c.msg[0] = 0;
	c.tmp = c.od.tmp;
	c.nth = readpool_threads(o->threads);
	if (!(o->k >= -10 && o->k <= 100) || !(o->grey_tol >= 0))
		return cfail(&c, OGM_ERR_INVAL, "bad threshold parameters");
	if ((err = ogm_outdir_check(&c.od, "separate", out, &in, 1,
	                            o->overwrite, c.msg, c.len)) ||
	    (err = validate_inputs(&c, in)) || (err = plan_bands(&c)) ||
	    (err = alloc_bands(&c)))
		goto out;
	/* Written into the temporary directory as the bands are computed;
	 * an input that fails its check or holds a NaN in the last band
	 * aborts it, so OUT is complete or absent. */
	t1 = now_s();
	c.seconds[0] = t1 - t0;
	if ((err = ogm_outdir_create(&c.od, subdirs, c.msg, c.len)) ||
	    (err = open_outputs(&c)) || (err = run_bands(&c)))
		goto out;
	c.seconds[1] = now_s() - t1;
	t1 = now_s();
	finish_dirs(&c);
	if ((err = close_outputs(&c, OGM_OK)))
		goto out;
	c.seconds[2] = now_s() - t1;
	if ((err = write_summary(&c, in, now_s() - t0)) ||
	    (err = ogm_outdir_commit(&c.od, c.msg, c.len)))
		goto out;
	log_info("separate: wrote %s (%d directions, %dx%d) in %.2f s", out,
	         c.n, c.w, c.h, now_s() - t0);
out:
	free_ctx(&c);
	ogm_outdir_abort(&c.od);
	return err;
}
