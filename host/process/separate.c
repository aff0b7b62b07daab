/* separate.c - four-component separation (method.md step 3-4), streaming
 *
 * Passes of the default (mean-sd) method; each reads every input once, in
 * CSV order, decoded ahead by a readpool:
 *
 *   dichromatic only:  T1  Welford mean/M2 of the channel sum s = R+G+B
 *                      T2  mean of v over D_tot = {s < mu + k sd} -> body
 *                          colour c per pixel
 *   always:            P1  Welford mean/M2 of each colour part's s_d
 *                      P2  sum of v over D per part -> diffuse
 *                      P3  specular per direction, written (parallel over
 *                          directions: no order needed, one file each)
 *
 * No pass can be merged with the next: each needs a per-pixel quantity
 * (threshold, colour, diffuse) that depends on all N samples. Welford's
 * update keeps the variance accurate when sd << mean (a dark, flat pixel).
 *
 * median-mad replaces T1..P2 by one band pass: rows [y0, y1) of all N
 * files are decoded together (memory N x W x rows x 12 bytes, rows chosen
 * from the budget) and separate_pixel() runs on each pixel; then P3.
 */
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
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
#include "files/readpool.h" // readpool_*
#include "process/separate.h"
#include "common/version.h" // OGM_VERSION

#define MAD_SCALE 1.482602218505602 /* 1 / Phi^-1(3/4): MAD -> sd */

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

/* argmin over a, b >= 0 of |v - a (1,1,1) - b c|^2. */
static inline void split_dichromatic(const double c[3], const double v[3],
                                     double *g, double b[3])
{
	double uc = c[0] + c[1] + c[2];
	double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
	double uv = v[0] + v[1] + v[2];
	double cv = c[0] * v[0] + c[1] * v[1] + c[2] * v[2];
	double det = 3.0 * cc - uc * uc, a, w;

	if (!(uc > 0) || !(det > 0)) { /* grey body colour */
		*g = uv / 3.0;
		b[0] = b[1] = b[2] = 0;
		return;
	}
	a = (cc * uv - uc * cv) / det;
	w = (3.0 * cv - uc * uv) / det;
	if (a < 0 || w < 0) {
		/* the optimum lies on an edge of the feasible quadrant: take
		 * the better of the two one-colour fits */
		double a1 = uv > 0 ? uv / 3.0 : 0, w2 = cv > 0 ? cv / cc : 0;
		double r1 = 0, r2 = 0;
		for (int i = 0; i < 3; i++) {
			double e1 = v[i] - a1, e2 = v[i] - w2 * c[i];
			r1 += e1 * e1;
			r2 += e2 * e2;
		}
		if (r1 <= r2) {
			a = a1;
			w = 0;
		} else {
			a = 0;
			w = w2;
		}
	}
	*g = a;
	for (int i = 0; i < 3; i++)
		b[i] = w * c[i];
}

void separate_split(const struct separate_opts *o, const double c[3],
                    const double v[3], double *g, double b[3])
{
	if (o->split == SEPARATE_DICHROMATIC)
		split_dichromatic(c, v, g, b);
	else
		split_minrgb(v, g, b);
}

/* k-th smallest of a[0..n-1] (reorders a); Hoare's quickselect. */
static double select_kth(double *a, int n, int k)
{
	int lo = 0, hi = n - 1;

	while (lo < hi) {
		double pivot = a[lo + (hi - lo) / 2];
		int i = lo, j = hi;
		while (i <= j) {
			while (a[i] < pivot)
				i++;
			while (a[j] > pivot)
				j--;
			if (i <= j) {
				double t = a[i];
				a[i] = a[j];
				a[j] = t;
				i++;
				j--;
			}
		}
		if (k <= j)
			hi = j;
		else if (k >= i)
			lo = i;
		else
			break;
	}
	return a[k];
}

static double median(double *a, int n)
{
	double hi = select_kth(a, n, n / 2);
	if (n % 2)
		return hi;
	/* the lower middle is the largest of the lower half */
	double lo = a[0];
	for (int i = 1; i < n / 2; i++)
		lo = a[i] > lo ? a[i] : lo;
	return 0.5 * (lo + hi);
}

/* Center and spread of s[0..n-1] for the chosen threshold; tmp: n doubles
 * of scratch (s is not modified). */
static void center_spread(const struct separate_opts *o, const double *s, int n,
                          double *tmp, double *center, double *spread)
{
	if (o->threshold == SEPARATE_MEDIAN_MAD) {
		double m;
		memcpy(tmp, s, (size_t)n * sizeof(*s));
		m = median(tmp, n);
		for (int i = 0; i < n; i++)
			tmp[i] = fabs(s[i] - m);
		*center = m;
		*spread = MAD_SCALE * median(tmp, n);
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

void separate_pixel(const struct separate_opts *o, const float *rgb, int n,
                    double *work, struct separate_pixel *r)
{
	double *sl = work, *sb = work + n, *tmp = work + 2 * n;
	double sum[4] = {0}, all[4] = {0};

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

/* ---- the streaming engine ---- */

/* Per-direction means for summary.json. */
struct dir_stat {
	double input[3];     /* mean input RGB */
	double ls;           /* mean light specular */
	double bs[3];        /* mean body specular RGB */
	double spec_frac[2]; /* fraction of pixels classified specular */
};

struct ctx {
	const struct separate_opts *o;
	struct dataset *ds;
	const char **paths;
	/* per input, checked against the manifest as the first pass reads
	 * it (NULL: --no-verify, or data without a manifest) */
	struct ogm_digest **checks;
	int n, w, h;
	size_t np;
	int seen; /* samples accumulated so far in a Welford pass */
	/* per-pixel accumulators (np each) */
	double *mean[2], *m2[2]; /* Welford: light/body part (or total) */
	double *thr[2];          /* thresholds: light, body */
	double *sum[4];          /* sum over D: light, body R, G, B */
	double *all[4];          /* sum over all directions */
	int32_t *nd[2];          /* |D| per part */
	double *chroma;          /* 3 * np; dichromatic body colour */
	float *diff[4];          /* final diffuse: light, body R, G, B */
	struct dir_stat *dirs;   /* n */
	long long empty_d[2];    /* pixels whose D was empty */
	struct ogm_outdir od;    /* the output directory */
	const char *tmp;         /* its temporary path (od.tmp) */
	double seconds[6];       /* per pass wall time */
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

static inline void load(const float *const p[3], size_t i, double v[3])
{
	v[0] = p[0][i];
	v[1] = p[1][i];
	v[2] = p[2][i];
}

static inline void welford(double *mean, double *m2, double x, int k)
{
	double delta = x - *mean;
	*mean += delta / k;
	*m2 += delta * (x - *mean);
}

typedef void (*pass_fn)(struct ctx *c, const float *const p[3]);

/* T1: statistics of the total channel sum. */
static void pass_total_stats(struct ctx *c, const float *const p[3])
{
	for (size_t i = 0; i < c->np; i++)
		welford(&c->mean[0][i], &c->m2[0][i],
		        (double)p[0][i] + p[1][i] + p[2][i], c->seen);
}

/* T2: mean of v over D_tot (and over all, for an empty D_tot). */
static void pass_chroma(struct ctx *c, const float *const p[3])
{
	for (size_t i = 0; i < c->np; i++) {
		double v[3];
		load(p, i, v);
		for (int k = 0; k < 3; k++)
			c->all[1 + k][i] += v[k];
		if (v[0] + v[1] + v[2] < c->thr[0][i]) {
			for (int k = 0; k < 3; k++)
				c->sum[1 + k][i] += v[k];
			c->nd[0][i]++;
		}
	}
}

static inline void split_at(const struct ctx *c, size_t i, const double v[3],
                            double *g, double b[3])
{
	if (c->o->split == SEPARATE_DICHROMATIC)
		split_dichromatic(c->chroma + 3 * i, v, g, b);
	else
		split_minrgb(v, g, b);
}

/* P1 for the min-RGB split, the default: the same arithmetic as the
 * general loop below, over restrict-qualified planes and without the
 * per-pixel split choice, so that the compiler vectorises it (the general
 * loop stays scalar; 1.6 % of a paper-size separation, docs/performance.md).
 * P2's loop, with its two conditional sums, did not vectorise this way. */
static void part_stats_minrgb(size_t np, const float *restrict r,
                              const float *restrict gr,
                              const float *restrict bl, double *restrict m0,
                              double *restrict q0, double *restrict m1,
                              double *restrict q1, double k)
{
	for (size_t i = 0; i < np; i++) {
		double v0 = r[i], v1 = gr[i], v2 = bl[i];
		double m = v0 < v1 ? v0 : v1;
		double x0, x1, d0, d1;
		m = m < v2 ? m : v2;
		x0 = 3.0 * m;
		x1 = (v0 - m) + (v1 - m) + (v2 - m);
		d0 = x0 - m0[i];
		m0[i] += d0 / k;
		q0[i] += d0 * (x0 - m0[i]);
		d1 = x1 - m1[i];
		m1[i] += d1 / k;
		q1[i] += d1 * (x1 - m1[i]);
	}
}

/* P1: statistics of each colour part's channel sum. */
static void pass_part_stats(struct ctx *c, const float *const p[3])
{
	if (c->o->split == SEPARATE_MINRGB) {
		part_stats_minrgb(c->np, p[0], p[1], p[2], c->mean[0], c->m2[0],
		                  c->mean[1], c->m2[1], (double)c->seen);
		return;
	}
	for (size_t i = 0; i < c->np; i++) {
		double v[3], g, b[3];
		load(p, i, v);
		split_at(c, i, v, &g, b);
		welford(&c->mean[0][i], &c->m2[0][i], 3.0 * g, c->seen);
		welford(&c->mean[1][i], &c->m2[1][i], b[0] + b[1] + b[2],
		        c->seen);
	}
}

/* P2: sums over D per part. */
static void pass_diffuse(struct ctx *c, const float *const p[3])
{
	for (size_t i = 0; i < c->np; i++) {
		double v[3], g, b[3];
		load(p, i, v);
		split_at(c, i, v, &g, b);
		c->all[0][i] += g;
		if (3.0 * g < c->thr[0][i]) {
			c->sum[0][i] += g;
			c->nd[0][i]++;
		}
		for (int k = 0; k < 3; k++)
			c->all[1 + k][i] += b[k];
		if (b[0] + b[1] + b[2] < c->thr[1][i]) {
			for (int k = 0; k < 3; k++)
				c->sum[1 + k][i] += b[k];
			c->nd[1][i]++;
		}
	}
}

/* Checks what the header check promised still holds for decoded data
 * (ROWS: the expected height, a band's for median-mad). */
static int check_image(struct ctx *c, struct ogm_exr *img, int d, int rows)
{
	const char *path = c->paths[d];
	int err = ogm_exr_check_layout(img, path, c->w, rows, rgb_names, 3,
	                               c->msg, c->len);

	if (!err)
		err = ogm_exr_check_finite(img, path, c->msg, c->len);
	return err;
}

/* Runs one streaming pass over all inputs in CSV order. */
static int run_pass(struct ctx *c, const char *name, pass_fn fn, int slot)
{
	struct readpool *pool;
	double t0 = now_s();
	int err;

	log_info("separate: pass %s over %d images", name, c->n);
	err = readpool_new(c->paths, c->checks, c->n, 0, -1, c->o->threads, 0,
	                   &pool, c->msg, c->len);
	if (err)
		return err;
	c->seen = 0;
	for (int d = 0; d < c->n && !err; d++) {
		struct ogm_exr *img;
		err = readpool_next(pool, &img, c->msg, c->len);
		if (!err)
			err = check_image(c, img, d, c->h);
		if (!err) {
			const float *p[3];
			for (int k = 0; k < 3; k++)
				p[k] = ogm_exr_plane(img, rgb_names[k]);
			c->seen = d + 1;
			fn(c, p);
		}
		ogm_exr_free(img);
	}
	readpool_free(pool);
	c->seconds[slot] += now_s() - t0;
	/* the first pass read every file whole: all checked, none again */
	dataset_checks_free(c->ds, c->checks);
	c->checks = NULL;
	return err;
}

/* mean + k sd from the Welford accumulators, into thr[part]. */
static void thresholds_from_welford(struct ctx *c, int parts, double k)
{
	for (int p = 0; p < parts; p++)
		for (size_t i = 0; i < c->np; i++)
			c->thr[p][i] =
			        c->mean[p][i] + k * sqrt(c->m2[p][i] / c->n);
}

static void reset(struct ctx *c)
{
	for (int p = 0; p < 2; p++) {
		memset(c->mean[p], 0, c->np * sizeof(double));
		memset(c->m2[p], 0, c->np * sizeof(double));
		memset(c->nd[p], 0, c->np * sizeof(int32_t));
	}
	for (int k = 0; k < 4; k++) {
		memset(c->sum[k], 0, c->np * sizeof(double));
		memset(c->all[k], 0, c->np * sizeof(double));
	}
}

static void finish_diffuse(struct ctx *c)
{
	for (size_t i = 0; i < c->np; i++) {
		for (int k = 0; k < 4; k++) {
			int p = k ? 1 : 0;
			double d = c->nd[p][i] ? c->sum[k][i] / c->nd[p][i]
			                       : c->all[k][i] / c->n;
			c->diff[k][i] = (float)d;
		}
		for (int p = 0; p < 2; p++)
			if (!c->nd[p][i]) {
				c->empty_d[p]++;
				c->nd[p][i] = c->n;
			}
	}
}

static int streaming(struct ctx *c)
{
	int err;

	if (c->o->split == SEPARATE_DICHROMATIC) {
		if ((err = run_pass(c, "T1 (total statistics)",
		                    pass_total_stats, 0)))
			return err;
		thresholds_from_welford(c, 1, c->o->chroma_k);
		if ((err = run_pass(c, "T2 (body colour)", pass_chroma, 1)))
			return err;
		for (size_t i = 0; i < c->np; i++) {
			double m[3];
			for (int k = 0; k < 3; k++)
				m[k] = c->nd[0][i]
				               ? c->sum[1 + k][i] / c->nd[0][i]
				               : c->all[1 + k][i] / c->n;
			chroma_from_mean(m, c->o->grey_tol, c->chroma + 3 * i);
		}
		reset(c);
	}
	if ((err = run_pass(c, "P1 (statistics)", pass_part_stats, 2)))
		return err;
	thresholds_from_welford(c, 2, c->o->k);
	if ((err = run_pass(c, "P2 (diffuse)", pass_diffuse, 3)))
		return err;
	finish_diffuse(c);
	return OGM_OK;
}

/* median-mad: bands of rows with all N samples in memory. */
struct band_job {
	struct ctx *c;
	struct ogm_exr **imgs; /* n band images */
	const float **planes;  /* 3n: plane k of image d at [3 d + k] */
	int y0, rows;
	int next;           /* next row claimed (under lock) */
	long long empty[2]; /* pixels with an empty D (under lock) */
	pthread_mutex_t lock;
};

static void *band_worker(void *arg)
{
	struct band_job *j = arg;
	struct ctx *c = j->c;
	float *rgb = malloc((size_t)c->n * 3 * sizeof(float));
	double *work = malloc((size_t)c->n * 3 * sizeof(double));
	long long empty[2] = {0, 0};

	if (!rgb || !work) {
		free(rgb);
		free(work);
		return (void *)1;
	}
	for (;;) {
		int r;
		pthread_mutex_lock(&j->lock);
		r = j->next++;
		pthread_mutex_unlock(&j->lock);
		if (r >= j->rows)
			break;
		for (int x = 0; x < c->w; x++) {
			size_t bi = (size_t)r * (size_t)c->w + (size_t)x;
			size_t i =
			        (size_t)(j->y0 + r) * (size_t)c->w + (size_t)x;
			struct separate_pixel px;
			for (int d = 0; d < c->n; d++)
				for (int k = 0; k < 3; k++)
					rgb[3 * d + k] =
					        j->planes[3 * d + k][bi];
			separate_pixel(c->o, rgb, c->n, work, &px);
			memcpy(c->chroma + 3 * i, px.chroma, sizeof(px.chroma));
			c->thr[0][i] = px.thr[0];
			c->thr[1][i] = px.thr[1];
			c->diff[0][i] = (float)px.diffuse_l;
			for (int k = 0; k < 3; k++)
				c->diff[1 + k][i] = (float)px.diffuse_b[k];
			for (int p = 0; p < 2; p++) {
				c->nd[p][i] = px.ndiffuse[p];
				empty[p] += px.empty[p];
			}
		}
	}
	pthread_mutex_lock(&j->lock);
	j->empty[0] += empty[0];
	j->empty[1] += empty[1];
	pthread_mutex_unlock(&j->lock);
	free(rgb);
	free(work);
	return NULL;
}

static int banded(struct ctx *c)
{
	size_t budget = c->o->mem_budget ? c->o->mem_budget : (size_t)512 << 20;
	size_t per_row = (size_t)c->n * (size_t)c->w * 3 * sizeof(float);
	int rows = (int)(budget / per_row),
	    nth = readpool_threads(c->o->threads);
	struct ogm_exr **imgs = calloc((size_t)c->n, sizeof(*imgs));
	const float **planes = calloc((size_t)c->n * 3, sizeof(*planes));
	double t0 = now_s();
	int err = OGM_OK;

	if (!imgs || !planes) {
		free(imgs);
		free(planes);
		return cfail(c, OGM_ERR_NOMEM, "out of memory");
	}
	if (rows < 1)
		rows = 1;
	if (rows > 32)
		rows -= rows %
		        32; /* whole ZIP/PIZ chunks: no chunk decoded twice */
	if (rows > c->h)
		rows = c->h;
	log_info("separate: median-mad in bands of %d rows (%.0f MiB)", rows,
	         (double)rows * (double)per_row / 1048576.0);
	for (int y0 = 0; y0 < c->h && !err; y0 += rows) {
		int y1 = y0 + rows < c->h ? y0 + rows : c->h;
		struct readpool *pool;
		struct band_job job = {
		        .c = c, .imgs = imgs, .y0 = y0, .rows = y1 - y0};
		pthread_t th[64];
		int started = 0;

		err = readpool_new(c->paths, c->checks, c->n, y0, y1,
		                   c->o->threads, 0, &pool, c->msg, c->len);
		if (err)
			break;
		for (int d = 0; d < c->n && !err; d++) {
			err = readpool_next(pool, &imgs[d], c->msg, c->len);
			if (!err)
				err = check_image(c, imgs[d], d, y1 - y0);
		}
		readpool_free(pool);
		/* plane lookups by name once per band, not per pixel */
		for (int d = 0; !err && d < c->n; d++)
			for (int k = 0; k < 3; k++)
				planes[3 * d + k] =
				        ogm_exr_plane(imgs[d], rgb_names[k]);
		job.planes = planes;
		if (!err) {
			pthread_mutex_init(&job.lock, NULL);
			for (; started < nth && started < 64; started++)
				if (pthread_create(&th[started], NULL,
				                   band_worker, &job))
					break;
			if (!started)
				band_worker(&job);
			for (int t = 0; t < started; t++) {
				void *rv;
				pthread_join(th[t], &rv);
				if (rv)
					err = cfail(c, OGM_ERR_NOMEM,
					            "out of memory");
			}
			pthread_mutex_destroy(&job.lock);
			c->empty_d[0] += job.empty[0];
			c->empty_d[1] += job.empty[1];
		}
		for (int d = 0; d < c->n; d++) {
			ogm_exr_free(imgs[d]);
			imgs[d] = NULL;
		}
	}
	free(imgs);
	free(planes);
	/* every band read: the bytes no band needed are hashed now */
	if (!err)
		err = dataset_checks_finish(c->ds, c->checks, c->msg, c->len);
	c->seconds[2] += now_s() - t0;
	return err;
}

/* ---- output ---- */

static int join_path(struct ctx *c, char *buf, size_t len, const char *a,
                     const char *b, const char *d)
{
	if (path_join(buf, len, a, b, d))
		return cfail(c, OGM_ERR_INVAL, "path too long: %s/%s", a, b);
	return OGM_OK;
}

/* Attributes and compression of an output image. */
static int set_attrs(struct ogm_exr *img, const struct ctx *c,
                     const char *component, const struct ogm_direction *dir,
                     char *msg, size_t len)
{
	char desc[160];
	int err = ogm_exr_set_compression(img, c->o->compression, msg, len);

	if (err)
		return err;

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

struct spec_job {
	struct ctx *c;
	int next;
	int err;
	char msg[512];
	pthread_mutex_t lock;
};

static int write_specular(struct ctx *c, int d, char *msg, size_t len)
{
	const struct ogm_direction *dir = dataset_at(c->ds, d);
	struct ogm_exr *in = NULL, *bs = NULL, *ls = NULL;
	char path[PATH_MAX + 64];
	struct dir_stat *st = &c->dirs[d];
	double acc[7] = {0};
	long long nspec[2] = {0, 0};
	int err;

	err = ogm_exr_read(c->paths[d], &in, msg, len);
	if (!err)
		err = ogm_exr_check_layout(in, c->paths[d], c->w, c->h,
		                           rgb_names, 3, msg, len);
	if (!err)
		err = ogm_exr_check_finite(in, c->paths[d], msg, len);
	if (err) {
		ogm_exr_free(in);
		return err;
	}
	bs = ogm_exr_new(c->w, c->h, rgb_names, 3, NULL, 0);
	ls = ogm_exr_new(c->w, c->h, y_names, 1, NULL, 0);
	if (!bs || !ls) {
		err = OGM_ERR_NOMEM;
		snprintf(msg, len, "out of memory");
		goto out;
	}
	{
		const float *p[3];
		float *ob[3], *ol = ogm_exr_plane(ls, "Y");
		for (int k = 0; k < 3; k++) {
			p[k] = ogm_exr_plane(in, rgb_names[k]);
			ob[k] = ogm_exr_plane(bs, rgb_names[k]);
		}
		for (size_t i = 0; i < c->np; i++) {
			double v[3], g, b[3];
			load(p, i, v);
			split_at(c, i, v, &g, b);
			for (int k = 0; k < 3; k++)
				acc[k] += v[k];
			/* d is not in D (if D was empty, D = all: no
			 * specular anywhere, nd = N) */
			if (3.0 * g >= c->thr[0][i] && c->nd[0][i] < c->n) {
				double s = g - c->diff[0][i];
				ol[i] = s > 0 ? (float)s : 0.0f;
				acc[3] += ol[i];
				nspec[0]++;
			}
			if (b[0] + b[1] + b[2] >= c->thr[1][i] &&
			    c->nd[1][i] < c->n) {
				for (int k = 0; k < 3; k++) {
					double s = b[k] - c->diff[1 + k][i];
					ob[k][i] = s > 0 ? (float)s : 0.0f;
					acc[4 + k] += ob[k][i];
				}
				nspec[1]++;
			}
		}
	}
	for (int k = 0; k < 3; k++) {
		st->input[k] = acc[k] / (double)c->np;
		st->bs[k] = acc[4 + k] / (double)c->np;
	}
	st->ls = acc[3] / (double)c->np;
	st->spec_frac[0] = (double)nspec[0] / (double)c->np;
	st->spec_frac[1] = (double)nspec[1] / (double)c->np;
	err = set_attrs(bs, c, "body_specular", dir, msg, len);
	if (!err)
		err = set_attrs(ls, c, "light_specular", dir, msg, len);
	if (err)
		goto out;
	if (snprintf(path, sizeof(path), "%s/body_specular/%s", c->tmp,
	             dir->base) >= (int)sizeof(path) ||
	    (err = ogm_exr_write_unsynced(bs, path, msg, len)) ||
	    snprintf(path, sizeof(path), "%s/light_specular/%s", c->tmp,
	             dir->base) >= (int)sizeof(path) ||
	    (err = ogm_exr_write_unsynced(ls, path, msg, len))) {
		if (!err)
			err = ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
			                     "path too long: %s/.../%s", c->tmp,
			                     dir->base);
	}
out:
	ogm_exr_free(in);
	ogm_exr_free(bs);
	ogm_exr_free(ls);
	return err;
}

static void *spec_worker(void *arg)
{
	struct spec_job *j = arg;

	for (;;) {
		char msg[512] = "";
		int d, err;
		pthread_mutex_lock(&j->lock);
		d = j->err ? j->c->n : j->next++;
		pthread_mutex_unlock(&j->lock);
		if (d >= j->c->n)
			return NULL;
		err = write_specular(j->c, d, msg, sizeof(msg));
		if (err) {
			pthread_mutex_lock(&j->lock);
			if (!j->err) {
				j->err = err;
				memcpy(j->msg, msg, sizeof(msg));
			}
			pthread_mutex_unlock(&j->lock);
		}
	}
}

static int pass_specular(struct ctx *c)
{
	struct spec_job j = {.c = c};
	int nth = readpool_threads(c->o->threads), started = 0;
	pthread_t th[64];
	double t0 = now_s();

	log_info("separate: pass P3 (specular) writing %d x 2 images", c->n);
	pthread_mutex_init(&j.lock, NULL);
	if (nth > c->n)
		nth = c->n;
	for (; started < nth && started < 64; started++)
		if (pthread_create(&th[started], NULL, spec_worker, &j))
			break;
	if (!started)
		spec_worker(&j);
	for (int t = 0; t < started; t++)
		pthread_join(th[t], NULL);
	pthread_mutex_destroy(&j.lock);
	c->seconds[4] += now_s() - t0;
	if (j.err)
		return cfail(c, j.err, "%s", j.msg);
	return OGM_OK;
}

static int write_diffuse(struct ctx *c)
{
	struct ogm_exr *bd = ogm_exr_new(c->w, c->h, rgb_names, 3, NULL, 0);
	struct ogm_exr *ld = ogm_exr_new(c->w, c->h, y_names, 1, NULL, 0);
	struct ogm_exr *bc = NULL;
	char path[PATH_MAX + 32];
	int err = OGM_OK;

	if (!bd || !ld) {
		err = cfail(c, OGM_ERR_NOMEM, "out of memory");
		goto out;
	}
	memcpy(ogm_exr_plane(ld, "Y"), c->diff[0], c->np * sizeof(float));
	for (int k = 0; k < 3; k++)
		memcpy(ogm_exr_plane(bd, rgb_names[k]), c->diff[1 + k],
		       c->np * sizeof(float));
	if ((err = set_attrs(bd, c, "body_diffuse", NULL, c->msg, c->len)) ||
	    (err = set_attrs(ld, c, "light_diffuse", NULL, c->msg, c->len)) ||
	    (err = join_path(c, path, sizeof(path), c->tmp, "body_diffuse.exr",
	                     NULL)) ||
	    (err = ogm_exr_write_unsynced(bd, path, c->msg, c->len)) ||
	    (err = join_path(c, path, sizeof(path), c->tmp, "light_diffuse.exr",
	                     NULL)) ||
	    (err = ogm_exr_write_unsynced(ld, path, c->msg, c->len)))
		goto out;
	if (c->o->split == SEPARATE_DICHROMATIC) {
		/* the estimated body colour, for inspection */
		bc = ogm_exr_new(c->w, c->h, rgb_names, 3, NULL, 0);
		if (!bc) {
			err = cfail(c, OGM_ERR_NOMEM, "out of memory");
			goto out;
		}
		for (int k = 0; k < 3; k++) {
			float *p = ogm_exr_plane(bc, rgb_names[k]);
			for (size_t i = 0; i < c->np; i++)
				p[i] = (float)c->chroma[3 * i + k];
		}
		if ((err = set_attrs(bc, c, "body_color", NULL, c->msg,
		                     c->len)) ||
		    (err = join_path(c, path, sizeof(path), c->tmp,
		                     "body_color.exr", NULL)) ||
		    (err = ogm_exr_write_unsynced(bc, path, c->msg, c->len)))
			goto out;
	}
out:
	ogm_exr_free(bd);
	ogm_exr_free(ld);
	ogm_exr_free(bc);
	return err;
}

static json_t *rgb_json(const double v[3])
{
	return json_pack("[f,f,f]", v[0], v[1], v[2]);
}

static int write_summary(struct ctx *c, const char *in, double total_s)
{
	double bd[3] = {0}, ld = 0, bs[3] = {0}, ls = 0, inp[3] = {0};
	double frac[2] = {0}, ndsum[2] = {0};
	json_t *root, *dirs = json_array();
	char path[PATH_MAX + 32];
	int err;

	for (size_t i = 0; i < c->np; i++) {
		ld += c->diff[0][i];
		for (int k = 0; k < 3; k++)
			bd[k] += c->diff[1 + k][i];
		ndsum[0] += c->nd[0][i];
		ndsum[1] += c->nd[1][i];
	}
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
	        "s:{s:f, s:f, s:f, s:f, s:f, s:f, s:f}}",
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
	        dirs, "timing_s", "total", total_s, "T1", c->seconds[0], "T2",
	        c->seconds[1], "P1_or_bands", c->seconds[2], "P2",
	        c->seconds[3], "P3", c->seconds[4], "threads",
	        (double)readpool_threads(c->o->threads));
	if (!root)
		return cfail(c, OGM_ERR_NOMEM, "cannot build summary.json");
	json_object_set_new(json_object_get(root, "parameters"), "chroma_k",
	                    json_real(c->o->chroma_k));
	json_object_set_new(
	        root, "output_compression",
	        json_string(ogm_exr_compression_name(c->o->compression)));
	err = join_path(c, path, sizeof(path), c->tmp, "summary.json", NULL);
	if (!err)
		err = manifest_json_write(root, path, c->msg, c->len);
	json_decref(root);
	return err;
}

static int alloc_ctx(struct ctx *c)
{
	size_t np = c->np;
	int ok = 1;

	for (int p = 0; p < 2; p++) {
		ok &= !!(c->mean[p] = calloc(np, sizeof(double)));
		ok &= !!(c->m2[p] = calloc(np, sizeof(double)));
		ok &= !!(c->thr[p] = calloc(np, sizeof(double)));
		ok &= !!(c->nd[p] = calloc(np, sizeof(int32_t)));
	}
	for (int k = 0; k < 4; k++) {
		ok &= !!(c->sum[k] = calloc(np, sizeof(double)));
		ok &= !!(c->all[k] = calloc(np, sizeof(double)));
		ok &= !!(c->diff[k] = calloc(np, sizeof(float)));
	}
	ok &= !!(c->chroma = calloc(3 * np, sizeof(double)));
	ok &= !!(c->dirs = calloc((size_t)c->n, sizeof(*c->dirs)));
	return ok ? OGM_OK : cfail(c, OGM_ERR_NOMEM, "out of memory");
}

static void free_ctx(struct ctx *c)
{
	for (int p = 0; p < 2; p++) {
		free(c->mean[p]);
		free(c->m2[p]);
		free(c->thr[p]);
		free(c->nd[p]);
	}
	for (int k = 0; k < 4; k++) {
		free(c->sum[k]);
		free(c->all[k]);
		free(c->diff[k]);
	}
	free(c->chroma);
	free(c->dirs);
	free(c->paths);
	dataset_checks_free(c->ds, c->checks);
	dataset_free(c->ds);
}

/* Step 0: CSV, then the header of every file (channels, equal sizes). */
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
	if (!c->paths)
		return cfail(c, OGM_ERR_NOMEM, "out of memory");
	for (int d = 0; d < c->n; d++) {
		const struct ogm_direction *dir = dataset_at(c->ds, d);
		struct ogm_exr *h;
		char where[PATH_MAX + 64], why[PATH_MAX + 256];
		snprintf(where, sizeof(where), "%s (directions.csv line %d)",
		         dir->path, dir->line);
		err = ogm_exr_read_header(dir->path, &h, why, sizeof(why));
		if (err)
			return cfail(c, err, "%s (directions.csv line %d)", why,
			             dir->line);
		c->paths[d] = dir->path;
		if (d == 0) {
			c->w = ogm_exr_width(h);
			c->h = ogm_exr_height(h);
		}
		err = ogm_exr_check_layout(h, where, c->w, c->h, rgb_names, 3,
		                           c->msg, c->len);
		ogm_exr_free(h);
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
	double t0 = now_s();
	int err;

	c.msg[0] = 0;
	c.tmp = c.od.tmp;
	if (!(o->k >= -10 && o->k <= 100) || !(o->grey_tol >= 0))
		return cfail(&c, OGM_ERR_INVAL, "bad threshold parameters");
	if ((err = ogm_outdir_check(&c.od, "separate", out, &in, 1,
	                            o->overwrite, c.msg, c.len)) ||
	    (err = validate_inputs(&c, in)) || (err = alloc_ctx(&c)))
		goto out;
	if (o->threshold == SEPARATE_MEDIAN_MAD)
		err = banded(&c);
	else
		err = streaming(&c);
	if (err)
		goto out;
	/* every input has now been fully decoded and checked */
	if ((err = ogm_outdir_create(&c.od, subdirs, c.msg, c.len)) ||
	    (err = pass_specular(&c)) || (err = write_diffuse(&c)) ||
	    (err = write_summary(&c, in, now_s() - t0)) ||
	    (err = ogm_outdir_commit(&c.od, c.msg, c.len)))
		goto out;
	log_info("separate: wrote %s (%d directions, %dx%d) in %.2f s", out,
	         c.n, c.w, c.h, now_s() - t0);
out:
	ogm_outdir_abort(&c.od);
	free_ctx(&c);
	return err;
}
