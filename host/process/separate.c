/* separate.c - four-component separation (method.md step 3-4) in one pass
 *
 * Every method (both colour splits, both thresholds) is one pass over
 * bands of rows: rows [y0, y1) of all N inputs are decoded together (only
 * the chunks holding them, through readers kept open from validation on),
 * the per-pixel algorithm runs on each pixel of the band (the rule's
 * methods: separate_pixel()'s operations tile by tile, see "tiles" below;
 * the envelope: separate_pixel() itself on each pixel's gathered samples),
 * and the band's rows are appended to all 2N + 2 (+1) outputs, which stay
 * open and are written in increasing y. Each input is thus opened and
 * decoded once.
 *
 * Memory is the two bands in flight (N x W x rows x 12 bytes each: the one
 * computed and the one read ahead; one band when two do not fit) plus
 * O(W x rows) state and the open files; the band height is what the
 * budget holds (whole input chunks where the budget allows, the whole
 * image when that is less), so memory is about the budget whatever N is.
 *
 * Threads: while band k is computed (rows in parallel) and written
 * (blocks of rows x directions in parallel), band k + 1 is decoded (inputs
 * in parallel).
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
#include <sys/mman.h>
#include <sys/resource.h>
#include <time.h>

#include <jansson.h>

#include "files/dataset.h"  // dataset_open, dataset_at
#include "common/errmsg.h"  // ogm_errmsg_set
#include "common/exr.h"     // ogm_exr_*
#include "util/log.h"       // log_info, log_msg
#include "files/manifest.h" // manifest_json_write
#include "common/outdir.h"  // ogm_outdir_*
#include "util/path.h"      // path_join
#include "ogm_err.h"
#include "files/readpool.h"   // readpool_*
#include "process/envelope.h" // envelope_pixel, _specular, _band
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

/* separate_split with the pixel's constants computed once. */
static inline void split_with(const struct separate_opts *o,
                              const struct sepmath_dichro *k, const double v[3],
                              double *g, double b[3])
{
	if (o->split == SEPARATE_DICHROMATIC)
		sepmath_dichro_split(k, v, g, b);
	else
		split_minrgb(v, g, b);
}

/* Center and spread of s[0..n-1] for the chosen threshold; tmp: 2n
 * doubles of scratch (s is not modified); avx2: sepmath_cpu_avx2()'s
 * answer, asked once by the caller. */
static void center_spread(const struct separate_opts *o, const double *s, int n,
                          double *tmp, int avx2, double *center, double *spread)
{
	if (o->threshold == SEPARATE_MEDIAN_MAD) {
		double mad;
		sepmath_median_mad(s, n, tmp, avx2, center, &mad);
		*spread = SEPMATH_MAD_SCALE * mad;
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
	memcpy(px->weight, e.weight, sizeof(e.weight));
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
	struct sepmath_dichro dk;
	int avx2;

	if (o->method == SEPARATE_ENVELOPE) {
		pixel_envelope(o, rgb, n, work, r);
		return;
	}
	memset(r, 0, sizeof(*r));
	avx2 = o->threshold == SEPARATE_MEDIAN_MAD && !o->portable &&
	       sepmath_cpu_avx2();
	if (o->split == SEPARATE_DICHROMATIC) {
		double c, sp, m[3] = {0}, ma[3] = {0};
		int nd = 0;
		for (int d = 0; d < n; d++)
			sl[d] = (double)rgb[3 * d] + rgb[3 * d + 1] +
			        rgb[3 * d + 2];
		center_spread(o, sl, n, tmp, avx2, &c, &sp);
		for (int d = 0; d < n; d++) {
			int in = sl[d] < c + o->chroma_k * sp;
			for (int i = 0; i < 3; i++) {
				ma[i] += rgb[3 * d + i];
				m[i] += in ? (double)rgb[3 * d + i] : 0.0;
			}
			nd += in;
		}
		for (int i = 0; i < 3; i++)
			m[i] = nd ? m[i] / nd : ma[i] / n;
		chroma_from_mean(m, o->grey_tol, r->chroma);
	}
	sepmath_dichro_init(r->chroma, &dk);
	for (int d = 0; d < n; d++) {
		double v[3] = {rgb[3 * d], rgb[3 * d + 1], rgb[3 * d + 2]};
		double g, b[3];
		split_with(o, &dk, v, &g, b);
		sl[d] = 3.0 * g;
		sb[d] = b[0] + b[1] + b[2];
	}
	for (int p = 0; p < 2; p++) {
		center_spread(o, p ? sb : sl, n, tmp, avx2, &r->center[p],
		              &r->spread[p]);
		r->thr[p] = r->center[p] + o->k * r->spread[p];
	}
	/* branch-free (the classification is noise): a sum that skips a
	 * sample adds +0.0, which leaves it as it was (it starts at +0.0, so
	 * it is never -0.0) */
	for (int d = 0; d < n; d++) {
		double v[3] = {rgb[3 * d], rgb[3 * d + 1], rgb[3 * d + 2]};
		double g, b[3];
		int in0, in1;
		split_with(o, &dk, v, &g, b);
		in0 = 3.0 * g < r->thr[0];
		in1 = b[0] + b[1] + b[2] < r->thr[1];
		all[0] += g;
		sum[0] += in0 ? g : 0.0;
		r->ndiffuse[0] += in0;
		for (int i = 0; i < 3; i++) {
			all[1 + i] += b[i];
			sum[1 + i] += in1 ? b[i] : 0.0;
		}
		r->ndiffuse[1] += in1;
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
	int rows;      /* rows per band (the last may have fewer) */
	int ahead;     /* 1: a second band is read ahead; 0: one band */
	size_t stride; /* rows * w: floats per plane of a band */
	int brows;     /* rows per block of the writing step */
	int tile;      /* pixels per tile (at most TILE) */
	int avx2;      /* 1: the kernels compiled for AVX2 (see "kernels") */
	void *map;     /* one mapping holds bands and state */
	size_t map_len;
	/* the writing step's order: the next block of each direction (n) */
	int *dir_block;
	pthread_mutex_t order_lock;
	pthread_cond_t order_cv;
	struct band bands[2];   /* the band computed and the one read ahead */
	const struct band *cur; /* the band being computed */
	int nonfinite;          /* set (atomically) when a sample of the
	                           band is NaN or infinite */
	/* per pixel of the current band (stride each) */
	double *thr[2];        /* thresholds: light, body */
	int32_t *nd[2];        /* |D| per part (N when D was empty) */
	unsigned char *empty;  /* bit p: D of part p was empty */
	double *kd[7];         /* dichromatic constants per pixel (struct
	                          sepmath_dichro's c0 c1 c2 uc cc det grey,
	                          one plane each: the loops over pixels
	                          vectorise); the envelope's body colour in
	                          kd[0..2], its channel weights in kd[3..5]
	                          (after envelope_classes: its case of
	                          envelope_specular in kd[6], its NNLS
	                          constants in kd[3..5] where it has one) */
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

	(void)scratch;
	for (int k = 0; k < 3; k++)
		planes[k] = (float *)line_of(c, r->b, d, k, 0);
	return ogm_exr_reader_rows(c->rd[d], r->b->y0, r->b->y1, rgb_names, 3,
	                           planes, 3 * (size_t)c->n * (size_t)c->w, msg,
	                           len);
}

static void *read_band_thread(void *arg)
{
	struct band_read *r = arg;

	r->err = work_run(read_item, r, r->c->n, r->c->nth, 0, r->msg,
	                  sizeof(r->msg));
	return NULL;
}

/* ---- stage 2: the per-pixel algorithm on the band ---- */

/* Every method works on tiles of TILE pixels of a row of the band, all N
 * samples of a tile at a time: each sample is split once into a
 * cache of N x TILE x 4 doubles (the scratch of a thread; it stays in the
 * L2 cache) that every pass then reads, the loops over the tile's pixels
 * vectorise, and every pixel gets the same operations in the same order
 * as separate_pixel (sums over d in CSV order, two-pass mean and sd, the
 * +0.0 of a skipped sample), so the same bits. */
#define TILE 32

/* Sums over d of a tile, one accumulator per pixel. */
struct tile {
	double k[7][TILE]; /* dichromatic constants: c0 c1 c2 uc cc det grey */
	double mu[2][TILE], ss[2][TILE], all[4][TILE], sum[4][TILE];
	int32_t nd[2][TILE];
};

/* Center + chroma_k spread of the R+G+B of each pixel's samples (as
 * center_spread does) into cthr; work: 2N doubles; cache: the tile's
 * cache, free until tile_split fills it (median-mad gathers each pixel's
 * sums there, N per pixel, direction by direction: one set of line
 * pointers per direction instead of one per sample). */
static void tile_chroma_center(const struct ctx *c, const struct band *b, int r,
                               int x0, int nx, double *mu, double *cthr,
                               double *work, double *cache)
{
	double n = c->n;

	if (c->o->threshold == SEPARATE_MEDIAN_MAD) {
		for (int d = 0; d < c->n; d++) {
			const float *p0 = line_of(c, b, d, 0, r) + x0,
			            *p1 = line_of(c, b, d, 1, r) + x0,
			            *p2 = line_of(c, b, d, 2, r) + x0;
			for (int x = 0; x < nx; x++)
				cache[(size_t)x * (size_t)c->n + (size_t)d] =
				        (double)p0[x] + p1[x] + p2[x];
		}
		for (int x = 0; x < nx; x++) {
			double cen, sp;
			center_spread(c->o, cache + (size_t)x * (size_t)c->n,
			              c->n, work, c->avx2, &cen, &sp);
			cthr[x] = cen + c->o->chroma_k * sp;
		}
		return;
	}
	for (int d = 0; d < c->n; d++) {
		const float *p0 = line_of(c, b, d, 0, r) + x0,
		            *p1 = line_of(c, b, d, 1, r) + x0,
		            *p2 = line_of(c, b, d, 2, r) + x0;
		for (int x = 0; x < nx; x++)
			mu[x] += (double)p0[x] + p1[x] + p2[x];
	}
	for (int x = 0; x < nx; x++)
		mu[x] /= n;
	for (int d = 0; d < c->n; d++) {
		const float *p0 = line_of(c, b, d, 0, r) + x0,
		            *p1 = line_of(c, b, d, 1, r) + x0,
		            *p2 = line_of(c, b, d, 2, r) + x0;
		for (int x = 0; x < nx; x++) {
			double e = (double)p0[x] + p1[x] + p2[x] - mu[x];
			cthr[x] += e * e;
		}
	}
	for (int x = 0; x < nx; x++)
		cthr[x] = mu[x] + c->o->chroma_k * sqrt(cthr[x] / n);
}

/* The body colour of each pixel: the mean of its samples with R+G+B below
 * center + chroma_k spread; sets t->k and the pixels' kd and colour
 * (cache: as tile_chroma_center's). */
static void tile_chroma(struct ctx *c, const struct band *b, int r, size_t o,
                        int x0, int nx, struct tile *t, double *work,
                        double *cache)
{
	double *cthr = t->ss[0];
	double(*ma)[TILE] = t->all, (*m)[TILE] = t->sum;
	double n = c->n;

	memset(t, 0, sizeof(*t));
	tile_chroma_center(c, b, r, x0, nx, t->mu[0], cthr, work, cache);
	for (int d = 0; d < c->n; d++) {
		const float *p[3] = {line_of(c, b, d, 0, r) + x0,
		                     line_of(c, b, d, 1, r) + x0,
		                     line_of(c, b, d, 2, r) + x0};
		for (int x = 0; x < nx; x++) {
			int in = (double)p[0][x] + p[1][x] + p[2][x] < cthr[x];
			for (int i = 0; i < 3; i++) {
				ma[i][x] += p[i][x];
				m[i][x] += in ? (double)p[i][x] : 0.0;
			}
			t->nd[0][x] += in;
		}
	}
	for (int x = 0; x < nx; x++) {
		double mm[3], ch[3];
		struct sepmath_dichro k;
		for (int i = 0; i < 3; i++)
			mm[i] = t->nd[0][x] ? m[i][x] / t->nd[0][x]
			                    : ma[i][x] / n;
		chroma_from_mean(mm, c->o->grey_tol, ch);
		sepmath_dichro_init(ch, &k);
		for (int i = 0; i < 3; i++) {
			t->k[i][x] = k.c[i];
			c->colour[(size_t)i * c->stride + o + (size_t)x] =
			        (float)ch[i];
		}
		t->k[3][x] = k.uc;
		t->k[4][x] = k.cc;
		t->k[5][x] = k.det;
		t->k[6][x] = k.grey;
		for (int i = 0; i < 7; i++)
			c->kd[i][o + (size_t)x] = t->k[i][x];
	}
}

/* The NaN/Inf check that rides on the loops reading a band's samples
 * (tile_split, row_envelope): one float per pixel summing p - p over its
 * samples stays +0 while every sample is finite (x - x is +0 for every
 * finite x) and is NaN for good after one that is not; a sum in the
 * reading loop vectorises with it, where a test per sample would not. */
static inline float nonfinite3(float a, float b, float c)
{
	return (a - a) + (b - b) + (c - c);
}

/* Marks the band when one of fin[0, nx) (nonfinite3's sums) is not +0. */
static void mark_nonfinite(struct ctx *c, const float *fin, int nx)
{
	int bad = 0;

	for (int x = 0; x < nx; x++)
		bad |= fin[x] != 0.0f;
	if (bad)
		__atomic_store_n(&c->nonfinite, 1, __ATOMIC_RELAXED);
}

/* sepmath_dichro_solve on four pixels at a time, for the pixels [0, w & ~3)
 * of a row whose samples are in g, b0, b1 (as doubles; overwritten with g
 * and b[0..2]): the same operations in the same order, lane by lane, so
 * the same bits; the selections are masks. GCC's vector extensions: two
 * SSE2 registers per vector in the baseline build, one AVX register in
 * the AVX2 kernels (see "kernels" below). GCC 12 does not vectorise the
 * scalar loop (its selections become branches). Returns the pixels
 * done. */
typedef double v4d __attribute__((vector_size(32)));
typedef double v4du __attribute__((vector_size(32), aligned(8)));
typedef long long v4l __attribute__((vector_size(32)));
/* unaligned load and store; a lane of m set: a, else b (macros: a
 * function returning a vector warns of the AVX ABI in the baseline) */
#define LD4(p) (*(const v4du *)(p))
#define ST4(p, v) (*(v4du *)(p) = (v))
#define SEL4(m, a, b) ((v4d)(((m) & (v4l)(a)) | (~(m) & (v4l)(b))))

/* The NNLS of sepmath_dichro_solve on four lanes: k[0..5] the pixels' c0
 * c1 c2 uc cc det, v[0..2] the samples; into *g and *w as there (a lane
 * of *grey set: g = the mean, w = 0). Pointers as arguments (see the
 * macros) and always inlined: the vectors stay in registers. */
static inline __attribute__((always_inline)) void
dichro_v4(const v4d k[6], const v4l *grey, const v4d v[3], v4d *g, v4d *w)
{
	const v4d zero = {0, 0, 0, 0}, three = {3.0, 3.0, 3.0, 3.0};
	v4d c0 = k[0], c1 = k[1], c2 = k[2], uc = k[3], cc = k[4], det = k[5];
	v4d v0 = v[0], v1 = v[1], v2 = v[2];
	v4d uv = v0 + v1 + v2;
	v4d cv = c0 * v0 + c1 * v1 + c2 * v2;
	v4d a = (cc * uv - uc * cv) / det;
	v4d b = (three * cv - uc * uv) / det;
	v4d u3 = uv / three, q = cv / cc;
	v4d a1 = SEL4(uv > zero, u3, zero);
	v4d w2 = SEL4(cv > zero, q, zero);
	v4d e0 = v0 - a1, e1 = v1 - a1, e2 = v2 - a1;
	v4d f0 = v0 - w2 * c0, f1 = v1 - w2 * c1, f2 = v2 - w2 * c2;
	v4d r1 = e0 * e0 + e1 * e1 + e2 * e2;
	v4d r2 = f0 * f0 + f1 * f1 + f2 * f2;
	v4l edge = (a < zero) | (b < zero), first = r1 <= r2;

	a = SEL4(edge, SEL4(first, a1, zero), a);
	b = SEL4(edge, SEL4(first, zero, w2), b);
	*w = SEL4(*grey, zero, b);
	*g = SEL4(*grey, u3, a);
}

static inline size_t dichro_solve_v4(const double *k0, const double *k1,
                                     const double *k2, const double *k3,
                                     const double *k4, const double *k5,
                                     const double *k6, size_t w, double *g,
                                     double *b0, double *b1, double *b2)
{
	const v4d zero = {0, 0, 0, 0};
	size_t x;

	for (x = 0; x + 4 <= w; x += 4) {
		v4d k[6] = {LD4(k0 + x), LD4(k1 + x), LD4(k2 + x),
		            LD4(k3 + x), LD4(k4 + x), LD4(k5 + x)};
		v4l grey = LD4(k6 + x) != zero;
		v4d v[3] = {LD4(g + x), LD4(b0 + x), LD4(b1 + x)}, a, wv;
		dichro_v4(k, &grey, v, &a, &wv);
		ST4(g + x, a);
		ST4(b0 + x, wv * k[0]);
		ST4(b1 + x, wv * k[1]);
		ST4(b2 + x, wv * k[2]);
	}
	return x;
}

/* The dichromatic split of the samples already in g, b0, b1 [0, n) (as
 * doubles) with the pixels' constants k[0..6][0, n), in place, into g,
 * b0..b2. */
static inline void dichro_solve_line(const double *const k[7], size_t n,
                                     double *restrict g, double *restrict b0,
                                     double *restrict b1, double *restrict b2)
{
	size_t x = dichro_solve_v4(k[0], k[1], k[2], k[3], k[4], k[5], k[6], n,
	                           g, b0, b1, b2);

	for (; x < n; x++) {
		double w;
		sepmath_dichro_solve(k[0][x], k[1][x], k[2][x], k[3][x],
		                     k[4][x], k[5][x], k[6][x], g[x], b0[x],
		                     b1[x], &g[x], &w);
		b0[x] = w * k[0][x];
		b1[x] = w * k[1][x];
		b2[x] = w * k[2][x];
	}
}

/* The dichromatic split of the samples p0, p1, p2 [0, n) with the
 * pixels' constants k[0..6][0, n) into g, b0..b2. */
static inline void dichro_split_line(const double *const k[7],
                                     const float *restrict p0,
                                     const float *restrict p1,
                                     const float *restrict p2, size_t n,
                                     double *restrict g, double *restrict b0,
                                     double *restrict b1, double *restrict b2)
{
	for (size_t x = 0; x < n; x++) {
		g[x] = p0[x];
		b0[x] = p1[x];
		b1[x] = p2[x];
	}
	dichro_solve_line(k, n, g, b0, b1, b2);
}

/* The min-RGB split of the samples p0, p1, p2 [0, n) into g, b0..b2. */
static inline void split_minrgb_line(const float *p0, const float *p1,
                                     const float *p2, size_t n, double *g,
                                     double *b0, double *b1, double *b2)
{
	for (size_t x = 0; x < n; x++) {
		double v[3] = {p0[x], p1[x], p2[x]}, bb[3];
		split_minrgb(v, &g[x], bb);
		b0[x] = bb[0];
		b1[x] = bb[1];
		b2[x] = bb[2];
	}
}

/* Every sample of the tile split into the cache: g, then b[0..2], each
 * N x TILE; a NaN or infinite sample marks the band. The check
 * (nonfinite3) rides on the loop that reads the samples (the dichromatic
 * split's conversion to doubles; a loop of its own before min-RGB's):
 * three checks of a tile's line each (12-32 samples) took 0.14 of the
 * tiles' instructions at 648 directions. */
static void tile_split(struct ctx *c, const struct band *b, int r, int x0,
                       int nx, const struct tile *t, double *cache)
{
	size_t plane = (size_t)c->n * (size_t)c->tile;
	float fin[TILE] = {0};

	for (int d = 0; d < c->n; d++) {
		const float *restrict p0 = line_of(c, b, d, 0, r) + x0,
		                      *restrict p1 =
		                              line_of(c, b, d, 1, r) + x0,
		                      *restrict p2 =
		                              line_of(c, b, d, 2, r) + x0;
		double *restrict g = cache + (size_t)d * (size_t)c->tile,
		                 *restrict b0 = g + plane,
		                 *restrict b1 = b0 + plane,
		                 *restrict b2 = b1 + plane;
		if (c->o->split == SEPARATE_DICHROMATIC) {
			const double *k[7] = {t->k[0], t->k[1], t->k[2],
			                      t->k[3], t->k[4], t->k[5],
			                      t->k[6]};
			for (int x = 0; x < nx; x++) {
				g[x] = p0[x];
				b0[x] = p1[x];
				b1[x] = p2[x];
				fin[x] += nonfinite3(p0[x], p1[x], p2[x]);
			}
			dichro_solve_line(k, (size_t)nx, g, b0, b1, b2);
			continue;
		}
		for (int x = 0; x < nx; x++)
			fin[x] += nonfinite3(p0[x], p1[x], p2[x]);
		split_minrgb_line(p0, p1, p2, (size_t)nx, g, b0, b1, b2);
	}
	mark_nonfinite(c, fin, nx);
}

/* Thresholds of the tile's pixels (center + k spread of both parts) by
 * median-mad: each pixel's samples gathered from the cache; work: 4N
 * doubles. */
static void tile_thresholds_mad(struct ctx *c, size_t o, int nx,
                                const double *cache, double *work)
{
	size_t plane = (size_t)c->n * (size_t)c->tile;
	double *sl = work, *sb = work + c->n, *tmp = work + 2 * c->n;

	for (int x = 0; x < nx; x++) {
		for (int d = 0; d < c->n; d++) {
			const double *g =
			        cache + (size_t)d * (size_t)c->tile + x;
			sl[d] = 3.0 * g[0];
			sb[d] = g[plane] + g[2 * plane] + g[3 * plane];
		}
		for (int p = 0; p < 2; p++) {
			double cen, sp;
			center_spread(c->o, p ? sb : sl, c->n, tmp, c->avx2,
			              &cen, &sp);
			c->thr[p][o + (size_t)x] = cen + c->o->k * sp;
		}
	}
}

/* Thresholds of the tile's pixels (mean + k sd of both parts). */
static void tile_thresholds(struct ctx *c, size_t o, int nx, struct tile *t,
                            const double *cache, double *work)
{
	size_t plane = (size_t)c->n * (size_t)c->tile;
	double n = c->n;

	if (c->o->threshold == SEPARATE_MEDIAN_MAD) {
		tile_thresholds_mad(c, o, nx, cache, work);
		return;
	}
	memset(t->mu, 0, sizeof(t->mu));
	memset(t->ss, 0, sizeof(t->ss));
	for (int d = 0; d < c->n; d++) {
		const double *g = cache + (size_t)d * (size_t)c->tile,
		             *b0 = g + plane, *b1 = b0 + plane,
		             *b2 = b1 + plane;
		for (int x = 0; x < nx; x++) {
			t->mu[0][x] += 3.0 * g[x];
			t->mu[1][x] += b0[x] + b1[x] + b2[x];
		}
	}
	for (int x = 0; x < nx; x++) {
		t->mu[0][x] /= n;
		t->mu[1][x] /= n;
	}
	for (int d = 0; d < c->n; d++) {
		const double *g = cache + (size_t)d * (size_t)c->tile,
		             *b0 = g + plane, *b1 = b0 + plane,
		             *b2 = b1 + plane;
		for (int x = 0; x < nx; x++) {
			double e0 = 3.0 * g[x] - t->mu[0][x];
			double e1 = (b0[x] + b1[x] + b2[x]) - t->mu[1][x];
			t->ss[0][x] += e0 * e0;
			t->ss[1][x] += e1 * e1;
		}
	}
	for (int p = 0; p < 2; p++)
		for (int x = 0; x < nx; x++)
			c->thr[p][o + (size_t)x] =
			        t->mu[p][x] + c->o->k * sqrt(t->ss[p][x] / n);
}

/* Diffuse = mean over D (all samples below the threshold; all of them
 * when there is none) of the tile's pixels. */
static void tile_diffuse(struct ctx *c, size_t o, int nx, struct tile *t,
                         const double *cache)
{
	size_t plane = (size_t)c->n * (size_t)c->tile;
	const double *thr0 = c->thr[0] + o, *thr1 = c->thr[1] + o;
	double n = c->n;

	memset(t->all, 0, sizeof(t->all));
	memset(t->sum, 0, sizeof(t->sum));
	memset(t->nd, 0, sizeof(t->nd));
	for (int d = 0; d < c->n; d++) {
		const double *g = cache + (size_t)d * (size_t)c->tile,
		             *b0 = g + plane, *b1 = b0 + plane,
		             *b2 = b1 + plane;
		for (int x = 0; x < nx; x++) {
			int in0 = 3.0 * g[x] < thr0[x];
			int in1 = b0[x] + b1[x] + b2[x] < thr1[x];
			t->all[0][x] += g[x];
			t->sum[0][x] += in0 ? g[x] : 0.0;
			t->nd[0][x] += in0;
			t->all[1][x] += b0[x];
			t->sum[1][x] += in1 ? b0[x] : 0.0;
			t->all[2][x] += b1[x];
			t->sum[2][x] += in1 ? b1[x] : 0.0;
			t->all[3][x] += b2[x];
			t->sum[3][x] += in1 ? b2[x] : 0.0;
			t->nd[1][x] += in1;
		}
	}
	for (int x = 0; x < nx; x++) {
		size_t i = o + (size_t)x;
		for (int k = 0; k < 4; k++) {
			int p = k ? 1 : 0;
			c->diff[k][i] =
			        (float)(t->nd[p][x] ? t->sum[k][x] / t->nd[p][x]
			                            : t->all[k][x] / n);
		}
		c->empty[i] = (unsigned char)((t->nd[0][x] == 0) |
		                              (t->nd[1][x] == 0) << 1);
		for (int p = 0; p < 2; p++)
			c->nd[p][i] = t->nd[p][x] ? t->nd[p][x] : c->n;
	}
}

/* Row r of the band, tile by tile; scratch: the cache (N x TILE x 4
 * doubles), then 4N doubles of work. */
static void row_tiles(struct ctx *c, const struct band *b, int r,
                      double *scratch)
{
	double *work = scratch + 4 * (size_t)c->n * (size_t)c->tile;
	struct tile t;

	for (int x0 = 0; x0 < c->w; x0 += c->tile) {
		int nx = c->w - x0 < c->tile ? c->w - x0 : c->tile;
		size_t o = (size_t)r * (size_t)c->w + (size_t)x0;
		if (c->o->split == SEPARATE_DICHROMATIC)
			tile_chroma(c, b, r, o, x0, nx, &t, work, scratch);
		tile_split(c, b, r, x0, nx, &t, scratch);
		tile_thresholds(c, o, nx, &t, scratch, work);
		tile_diffuse(c, o, nx, &t, scratch);
	}
}

/* The envelope's estimate of pixel i from its samples rgb (3N floats)
 * into the band's per-pixel state. */
static void envelope_store(struct ctx *c, size_t i, const float *rgb,
                           double *work)
{
	struct separate_pixel px;

	separate_pixel(c->o, rgb, c->n, work, &px);
	for (int k = 0; k < 3; k++) {
		c->kd[k][i] = px.chroma[k];
		c->kd[3 + k][i] = px.weight[k];
		c->colour[(size_t)k * c->stride + i] = (float)px.chroma[k];
	}
	c->diff[0][i] = (float)px.diffuse_l;
	for (int k = 0; k < 3; k++)
		c->diff[1 + k][i] = (float)px.diffuse_b[k];
	for (int p = 0; p < 2; p++) {
		c->thr[p][i] = px.thr[p];
		c->nd[p][i] = px.ndiffuse[p];
	}
	c->empty[i] = (unsigned char)(px.empty[0] | px.empty[1] << 1);
}

/* Pixels the envelope gathers at a time: each (direction, channel) line's
 * ENV_GROUP floats (one cache line) are read once per group, not once per
 * pixel. At 648 x 512^2 (perf samples of the gather, docs/performance.md)
 * 8, 16, 32 and 64 took 1.4, 1.0, 2.5 and 1.8 times 16's time; the
 * group's 3N-float buffers (124 KiB at 16 x 648) stay in the L2 cache. */
#define ENV_GROUP 16

/* The envelope method on row r of the band (its steps are iterated
 * selections on each pixel's N samples): ENV_GROUP pixels at a time, the
 * samples gathered direction by direction into each pixel's 3N floats
 * (interleaved, as envelope_pixel takes them), then separate_pixel on
 * each. A band row's 3N lines are 3N cache lines apart for one pixel (648
 * directions: 4 MiB, 1944 lines and as many TLB entries); read pixel by
 * pixel each line was fetched once per pixel. The NaN/Inf check
 * (nonfinite3) rides on the gather as tile_split's does. scratch:
 * ENV_GROUP x 3N floats, then envelope_pixel's work (4N doubles). */
static void row_envelope(struct ctx *c, const struct band *b, int r,
                         void *scratch)
{
	size_t n3 = 3 * (size_t)c->n;
	float *rgb = scratch;
	/* the doubles after the floats, 8-byte aligned */
	double *work = (double *)(rgb + ((ENV_GROUP * n3 + 1) & ~(size_t)1));

	for (int x0 = 0; x0 < c->w; x0 += ENV_GROUP) {
		int nx = c->w - x0 < ENV_GROUP ? c->w - x0 : ENV_GROUP;
		float fin[ENV_GROUP] = {0};
		for (int d = 0; d < c->n; d++) {
			const float *p0 = line_of(c, b, d, 0, r) + x0,
			            *p1 = line_of(c, b, d, 1, r) + x0,
			            *p2 = line_of(c, b, d, 2, r) + x0;
			float *q = rgb + 3 * (size_t)d;
			for (int j = 0; j < nx; j++, q += n3) {
				q[0] = p0[j];
				q[1] = p1[j];
				q[2] = p2[j];
				fin[j] += nonfinite3(p0[j], p1[j], p2[j]);
			}
		}
		mark_nonfinite(c, fin, nx);
		for (int j = 0; j < nx; j++)
			envelope_store(
			        c, (size_t)r * (size_t)c->w + (size_t)(x0 + j),
			        rgb + (size_t)j * n3, work);
	}
}

/* ---- kernels ---- */

/* The per-pixel loops (row_tiles and the writing step's rows) compiled a
 * second time for AVX2, chosen at run time where the CPU has it: the
 * loops over pixels and directions vectorise four doubles wide instead
 * of two. Every operation is the same IEEE operation in the same order
 * (no FMA: contraction is off in ISO C, and the target adds no FMA), so
 * the outputs are the same bits on either path; host.separate_identity
 * runs both (separate_opts.portable). */
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define KERNEL_AVX2 __attribute__((target("avx2"), flatten))
#else
#define KERNEL_AVX2
#endif

static void KERNEL_AVX2 row_tiles_avx2(struct ctx *c, const struct band *b,
                                       int r, double *scratch)
{
	row_tiles(c, b, r, scratch);
}

static int pixel_row(void *arg, int r, void *scratch, char *msg, size_t len)
{
	struct ctx *c = arg;

	(void)msg;
	(void)len;
	if (c->o->method == SEPARATE_ENVELOPE)
		row_envelope(c, c->cur, r, scratch);
	else if (c->avx2)
		row_tiles_avx2(c, c->cur, r, scratch);
	else
		row_tiles(c, c->cur, r, scratch);
	return OGM_OK;
}

/* ---- stage 3: the band's rows of every output ---- */

/* Every sample of row r of direction d split: g, b[0..2] into sp (4 w
 * doubles), in a loop that vectorises. */
static void split_row(const struct ctx *c, const struct band *b, int d, int r,
                      double *sp)
{
	size_t w = (size_t)c->w, o = (size_t)r * w;
	const float *restrict p0 = line_of(c, b, d, 0, r),
	                      *restrict p1 = line_of(c, b, d, 1, r),
	                      *restrict p2 = line_of(c, b, d, 2, r);
	double *restrict g = sp, *restrict b0 = sp + w,
	                 *restrict b1 = sp + 2 * w, *restrict b2 = sp + 3 * w;

	if (c->o->split == SEPARATE_DICHROMATIC) {
		const double *k[7];
		for (int i = 0; i < 7; i++)
			k[i] = c->kd[i] + o;
		dichro_split_line(k, p0, p1, p2, w, g, b0, b1, b2);
		return;
	}
	split_minrgb_line(p0, p1, p2, w, g, b0, b1, b2);
}

/* Light and body specular of row r of direction d into ol[0], ob[3]
 * (each w floats), and its sums in pixel order into acc[7] and nspec[2];
 * sp: 4 w doubles of scratch. */
static void specular_row(const struct ctx *c, const struct band *b, int d,
                         int r, float *ol, float *const ob[3], double *sp,
                         double acc[7], long long nspec[2])
{
	size_t w = (size_t)c->w, o = (size_t)r * w;
	const float *p0 = line_of(c, b, d, 0, r), *p1 = line_of(c, b, d, 1, r),
	            *p2 = line_of(c, b, d, 2, r);
	const double *thr0 = c->thr[0] + o, *thr1 = c->thr[1] + o;
	const int32_t *nd0 = c->nd[0] + o, *nd1 = c->nd[1] + o;
	const float *dl = c->diff[0] + o;
	const float *db[3] = {c->diff[1] + o, c->diff[2] + o, c->diff[3] + o};
	const double *g = sp, *bb[3] = {sp + w, sp + 2 * w, sp + 3 * w};
	int n = c->n;
	double a0 = acc[0], a1 = acc[1], a2 = acc[2], a3 = acc[3];
	double a4 = acc[4], a5 = acc[5], a6 = acc[6];
	long long n0 = nspec[0], n1 = nspec[1];

	split_row(c, b, d, r, sp);
	memset(ol, 0, w * sizeof(float));
	for (int k = 0; k < 3; k++)
		memset(ob[k], 0, w * sizeof(float));
	for (size_t x = 0; x < w; x++) {
		a0 += p0[x];
		a1 += p1[x];
		a2 += p2[x];
		/* d is not in D (if D was empty, D = all: no specular
		 * anywhere, nd = N). Specular pixels come in highlights, so
		 * these branches are well predicted and skip the work of the
		 * diffuse majority. */
		if (3.0 * g[x] >= thr0[x] && nd0[x] < n) {
			double s = g[x] - dl[x];
			ol[x] = s > 0 ? (float)s : 0.0f;
			a3 += ol[x];
			n0++;
		}
		if (bb[0][x] + bb[1][x] + bb[2][x] >= thr1[x] && nd1[x] < n) {
			double s0 = bb[0][x] - db[0][x],
			       s1 = bb[1][x] - db[1][x],
			       s2 = bb[2][x] - db[2][x];
			ob[0][x] = s0 > 0 ? (float)s0 : 0.0f;
			ob[1][x] = s1 > 0 ? (float)s1 : 0.0f;
			ob[2][x] = s2 > 0 ? (float)s2 : 0.0f;
			a4 += ob[0][x];
			a5 += ob[1][x];
			a6 += ob[2][x];
			n1++;
		}
	}
	acc[0] = a0;
	acc[1] = a1;
	acc[2] = a2;
	acc[3] = a3;
	acc[4] = a4;
	acc[5] = a5;
	acc[6] = a6;
	nspec[0] = n0;
	nspec[1] = n1;
}

/* specular_row on rows [r0, r1) of direction d into the block's planes
 * ol, ob[3]. */
static void specular_rows(const struct ctx *c, const struct band *b, int d,
                          int r0, int r1, float *ol, float *const ob[3],
                          double *sp, double acc[7], long long nspec[2])
{
	for (int r = r0; r < r1; r++) {
		size_t o = (size_t)(r - r0) * (size_t)c->w;
		float *obr[3] = {ob[0] + o, ob[1] + o, ob[2] + o};
		specular_row(c, b, d, r, ol + o, obr, sp, acc, nspec);
	}
}

static void KERNEL_AVX2 specular_rows_avx2(const struct ctx *c,
                                           const struct band *b, int d, int r0,
                                           int r1, float *ol,
                                           float *const ob[3], double *sp,
                                           double acc[7], long long nspec[2])
{
	specular_rows(c, b, d, r0, r1, ol, ob, sp, acc, nspec);
}

/* The envelope's specular (envelope_specular) in a loop that vectorises:
 * the three cases of a pixel (process/envelope.h step 4) are all computed
 * for four pixels at a time and selected by the class envelope_classes
 * stored in kd[6], with the constants it stored in kd[3..5]; the same
 * IEEE operations in the same order as envelope_specular's, lane by lane,
 * so the same bits. */
typedef float v4f __attribute__((vector_size(16)));
typedef float v4fu __attribute__((vector_size(16), aligned(4)));
/* four floats loaded as doubles; four doubles stored as floats */
#define LDF4(p) __builtin_convertvector(*(const v4fu *)(p), v4d)
#define STF4(p, v) (*(v4fu *)(p) = __builtin_convertvector((v), v4f))
/* nonzero when a lane of the mask m is set */
#define ANY4(m) (((m)[0] | (m)[1] | (m)[2] | (m)[3]) != 0)

/* kd[6] of an envelope pixel (kd[3..5] beside it): */
#define ENV_NNLS 0.0  /* body colour: uc cc det of sepmath_dichro */
#define ENV_GREYC 1.0 /* body colour but no 2-D split (sepmath's grey) */
#define ENV_ZERO 2.0  /* a body colour with a zero channel: min-RGB */
#define ENV_GREY 3.0  /* grey: the channel weights (as row_envelope) */

/* After envelope_band (which may give a grey pixel the band's colour):
 * each pixel's case of envelope_specular and its constants into kd[3..6]
 * (the conditions and sepmath_dichro_init, as envelope_specular
 * evaluates them per sample). */
static void envelope_classes(struct ctx *c, size_t np)
{
	for (size_t i = 0; i < np; i++) {
		double ch[3] = {c->kd[0][i], c->kd[1][i], c->kd[2][i]};
		struct sepmath_dichro k;
		if (!(ch[0] + ch[1] + ch[2] > 0)) {
			c->kd[6][i] = ENV_GREY;
			continue;
		}
		if (ch[0] == 0 || ch[1] == 0 || ch[2] == 0) {
			c->kd[6][i] = ENV_ZERO;
			continue;
		}
		sepmath_dichro_init(ch, &k);
		c->kd[3][i] = k.uc;
		c->kd[4][i] = k.cc;
		c->kd[5][i] = k.det;
		c->kd[6][i] = k.grey != 0 ? ENV_GREYC : ENV_NNLS;
	}
}

/* One row of one direction: the samples p, the pixels' threshold thr,
 * diffuse dl, db, constants k (kd); the outputs ol, ob. */
struct env_row {
	const float *p[3], *dl, *db[3];
	const double *thr, *k[7];
	float *ol, *ob[3];
};

/* envelope_specular of the row's pixels [0, w & ~3) into ol, ob (zeros
 * where not specular); returns the pixels done, their specular count
 * added to *nspec. */
static inline size_t envelope_specular_v4(const struct env_row *e, size_t w,
                                          long long *nspec)
{
	const v4d zero = {0, 0, 0, 0},
	          greyc = {ENV_GREYC, ENV_GREYC, ENV_GREYC, ENV_GREYC},
	          zc = {ENV_ZERO, ENV_ZERO, ENV_ZERO, ENV_ZERO},
	          gr = {ENV_GREY, ENV_GREY, ENV_GREY, ENV_GREY};
	v4l count = {0, 0, 0, 0};
	size_t x;

	for (x = 0; x + 4 <= w; x += 4) {
		v4d v0 = LDF4(e->p[0] + x), v1 = LDF4(e->p[1] + x),
		    v2 = LDF4(e->p[2] + x), dl = LDF4(e->dl + x);
		v4l spec = v0 + v1 + v2 >= LD4(e->thr + x);
		if (!ANY4(spec)) {
			/* the diffuse majority (of real data): zeros */
			STF4(e->ol + x, zero);
			for (int i = 0; i < 3; i++)
				STF4(e->ob[i] + x, zero);
			continue;
		}
		v4d r[3] = {v0 - dl - LDF4(e->db[0] + x),
		            v1 - dl - LDF4(e->db[1] + x),
		            v2 - dl - LDF4(e->db[2] + x)};
		v4d k[6] = {LD4(e->k[0] + x), LD4(e->k[1] + x),
		            LD4(e->k[2] + x), LD4(e->k[3] + x),
		            LD4(e->k[4] + x), LD4(e->k[5] + x)};
		v4d cls = LD4(e->k[6] + x), mn, ls0, m, ls1, g, wv;
		v4l grey = cls == greyc, is0 = cls == zc, is1 = cls == gr;
		/* a zero channel: the residuals' minimum is grey */
		mn = SEL4(r[0] < r[1], r[0], r[1]);
		mn = SEL4(mn < r[2], mn, r[2]);
		ls0 = SEL4(mn > zero, mn, zero);
		/* grey: the weighted mean (kd[3..5] are the weights) */
		m = k[3] * r[0] + k[4] * r[1] + k[5] * r[2];
		ls1 = SEL4(m > zero, m, zero);
		/* a body colour: the dichromatic NNLS, grey share >= 0 (skipped
		 * where no lane needs it: a material's pixels mostly share
		 * their case, so the branch is well predicted) */
		g = wv = zero;
		if (ANY4(~(is0 | is1))) {
			dichro_v4(k, &grey, r, &g, &wv);
			g = SEL4(g < zero, zero, g);
		}
		g = SEL4(is0, ls0, SEL4(is1, ls1, g));
		STF4(e->ol + x, SEL4(spec, g, zero));
		for (int i = 0; i < 3; i++) {
			v4d s = r[i] - ls0;
			v4d bi = SEL4(is0, SEL4(s > zero, s, zero),
			              SEL4(is1, zero, wv * k[i]));
			STF4(e->ob[i] + x, SEL4(spec, bi, zero));
		}
		count -= spec;
	}
	*nspec += count[0] + count[1] + count[2] + count[3];
	return x;
}

/* The envelope method's specular of row r of direction d, as
 * specular_row's: envelope_specular_v4, envelope_specular itself on the
 * last w % 4 pixels, then the sums in pixel order (a sample that is not
 * specular adds its outputs' +0, which leaves a sum of non-negative
 * terms as it is: the sums of skipping it). */
static void specular_row_envelope(const struct ctx *c, const struct band *b,
                                  int d, int r, float *ol, float *const ob[3],
                                  double acc[7], long long nspec[2])
{
	size_t w = (size_t)c->w, o = (size_t)r * w, x;
	struct env_row e = {
	        .p = {line_of(c, b, d, 0, r), line_of(c, b, d, 1, r),
	              line_of(c, b, d, 2, r)},
	        .dl = c->diff[0] + o,
	        .db = {c->diff[1] + o, c->diff[2] + o, c->diff[3] + o},
	        .thr = c->thr[0] + o,
	        .ol = ol,
	        .ob = {ob[0], ob[1], ob[2]}};
	long long ns = 0;
	double a[7];

	for (int i = 0; i < 7; i++)
		e.k[i] = c->kd[i] + o;
	x = envelope_specular_v4(&e, w, &ns);
	for (; x < w; x++) {
		double v[3] = {e.p[0][x], e.p[1][x], e.p[2][x]}, ls, bs[3];
		double ch[3] = {e.k[0][x], e.k[1][x], e.k[2][x]};
		double wt[3] = {e.k[3][x], e.k[4][x], e.k[5][x]};
		double db[3] = {e.db[0][x], e.db[1][x], e.db[2][x]};
		ns += envelope_specular(ch, wt, e.thr[x], e.dl[x], db, v, &ls,
		                        bs);
		ol[x] = (float)ls;
		for (int k = 0; k < 3; k++)
			ob[k][x] = (float)bs[k];
	}
	memcpy(a, acc, sizeof(a));
	for (x = 0; x < w; x++) {
		a[0] += e.p[0][x];
		a[1] += e.p[1][x];
		a[2] += e.p[2][x];
		a[3] += ol[x];
		a[4] += ob[0][x];
		a[5] += ob[1][x];
		a[6] += ob[2][x];
	}
	memcpy(acc, a, sizeof(a));
	nspec[0] += ns;
	nspec[1] += ns;
}

/* specular_row_envelope on rows [r0, r1) of direction d into the block's
 * planes ol, ob[3]. */
static void specular_rows_envelope(const struct ctx *c, const struct band *b,
                                   int d, int r0, int r1, float *ol,
                                   float *const ob[3], double acc[7],
                                   long long nspec[2])
{
	for (int r = r0; r < r1; r++) {
		size_t o = (size_t)(r - r0) * (size_t)c->w;
		float *obr[3] = {ob[0] + o, ob[1] + o, ob[2] + o};
		specular_row_envelope(c, b, d, r, ol + o, obr, acc, nspec);
	}
}

static void KERNEL_AVX2 specular_rows_envelope_avx2(
        const struct ctx *c, const struct band *b, int d, int r0, int r1,
        float *ol, float *const ob[3], double acc[7], long long nspec[2])
{
	specular_rows_envelope(c, b, d, r0, r1, ol, ob, acc, nspec);
}

/* The writing step runs block by block, every direction of a block before
 * the next block (item i: block i / N, direction i % N), so that the
 * per-pixel state of a block (thresholds, counts, diffuse, constants:
 * 40-100 bytes per pixel) stays in the cache while all N directions read
 * it; a direction at a time over the whole band read the band's state
 * once per direction from memory (81 x 512^2 in 256-row bands: 1.3x the
 * user time of 32-row bands). A direction's blocks are appended to its files in
 * increasing y, and their sums taken in pixel order: an item waits for
 * its direction's previous block (handed out N items earlier, so it is
 * rarely still running). */
static void block_wait(struct ctx *c, int d, int blk)
{
	pthread_mutex_lock(&c->order_lock);
	while (c->dir_block[d] != blk)
		pthread_cond_wait(&c->order_cv, &c->order_lock);
	pthread_mutex_unlock(&c->order_lock);
}

static void block_done(struct ctx *c, int d)
{
	pthread_mutex_lock(&c->order_lock);
	c->dir_block[d]++;
	pthread_cond_broadcast(&c->order_cv);
	pthread_mutex_unlock(&c->order_lock);
}

/* Light and body specular of one block of rows of direction d, appended
 * to its two files; scratch: 4 planes of a block, then 4 w doubles. */
static int block_item(struct ctx *c, int d, int r0, int r1, void *scratch,
                      char *msg, size_t len)
{
	const struct band *b = c->cur;
	size_t w = (size_t)c->w, np = (size_t)(r1 - r0) * w;
	float *ol = scratch, *ob[3];
	double *sp = (double *)(ol + 4 * (size_t)c->brows * w);
	struct dir_stat *st = &c->dirs[d];
	double acc[7];
	long long nspec[2] = {st->nspec[0], st->nspec[1]};
	int err;

	memcpy(acc, st->acc, sizeof(acc));
	for (int k = 0; k < 3; k++)
		ob[k] = ol + (size_t)(1 + k) * np;
	if (c->o->method == SEPARATE_ENVELOPE && c->avx2)
		specular_rows_envelope_avx2(c, b, d, r0, r1, ol, ob, acc,
		                            nspec);
	else if (c->o->method == SEPARATE_ENVELOPE)
		specular_rows_envelope(c, b, d, r0, r1, ol, ob, acc, nspec);
	else if (c->avx2)
		specular_rows_avx2(c, b, d, r0, r1, ol, ob, sp, acc, nspec);
	else
		specular_rows(c, b, d, r0, r1, ol, ob, sp, acc, nspec);
	memcpy(st->acc, acc, sizeof(acc));
	st->nspec[0] = nspec[0];
	st->nspec[1] = nspec[1];
	err = ogm_exr_writer_rows(c->wls[d], r1 - r0, (const float *const *)&ol,
	                          msg, len);
	if (!err)
		err = ogm_exr_writer_rows(c->wbs[d], r1 - r0,
		                          (const float *const *)ob, msg, len);
	return err;
}

static int direction_item(void *arg, int i, void *scratch, char *msg,
                          size_t len)
{
	struct ctx *c = arg;
	int blk = i / c->n, d = i % c->n, rows = c->cur->y1 - c->cur->y0;
	int r0 = blk * c->brows,
	    r1 = r0 + c->brows < rows ? r0 + c->brows : rows;
	int err;

	block_wait(c, d, blk);
	err = block_item(c, d, r0, r1, scratch, msg, len);
	block_done(c, d); /* also after a failure: no item waits forever */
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

/* Two one-chunk bands of 1296 x 512^2 (twice the paper's grid: 244 MiB)
 * and their 3891 open files fit; 162 directions do not reach 144-row
 * bands (309 MiB): over the series 81 x 2^k at 512^2 every N gets the
 * same 243 MiB of bands (81: the whole image; docs/performance.md). */
#define DEFAULT_BUDGET ((size_t)300 << 20)
/* Pixels per block of the writing step: a block's per-pixel state and
 * one direction's samples and outputs (about 70-130 bytes per pixel) stay
 * in the L2/L3 caches; 4096 (8 rows of 512) took as much CPU at 648 x
 * 512^2 and four times the write calls. */
#define BLOCK_PIXELS 16384
/* What an open reader and an open writer hold besides their chunk offset
 * tables (8 bytes per chunk), with margin: bench_filecost measured 3.0
 * and 2.8 KiB at 512^2 (context, header, paths). */
#define READER_BYTES ((size_t)3584)
#define WRITER_BYTES ((size_t)3328)
/* The program before its first band (ogm's resident libraries and heap:
 * 20 MiB measured) and the codecs' buffers of the threads. */
#define PROGRAM_BYTES ((size_t)24 << 20)

/* Bytes per row of a band: BANDS bands of N x 3 float planes (the one
 * computed and, with 2, the one read ahead) and the per-pixel state. */
static size_t row_bytes(const struct ctx *c, int bands)
{
	size_t w = (size_t)c->w, n = (size_t)c->n;
	size_t state = 2 * sizeof(double) + 2 * sizeof(int32_t) + 1 +
	               sizeof(struct sepmath_dichro) + 4 * sizeof(float) +
	               3 * sizeof(float);

	return w * ((size_t)bands * n * 3 * sizeof(float) + state);
}

/* A thread's scratch for the per-pixel algorithm: the tiles' split cache
 * and median-mad's 2N doubles of selection (row_tiles), or the envelope's
 * ENV_GROUP x 3N floats and 4N doubles (row_envelope; less, so that every
 * method plans the same bands: the envelope's band step depends on them). */
static size_t pixel_scratch_bytes(const struct ctx *c)
{
	size_t n = (size_t)c->n;
	size_t tiles = (4 * TILE + 4) * n * sizeof(double);
	size_t env = ((ENV_GROUP * 3 * n + 1) & ~(size_t)1) * sizeof(float) +
	             4 * n * sizeof(double);

	return tiles > env ? tiles : env;
}

/* Bytes that do not grow with the band: the open files, the per-thread
 * scratch of the per-pixel algorithm and of the writing step (a block's 4
 * output planes and their encoded batch, at most as large), the program
 * itself. IN, OUT: rows per chunk of the inputs and outputs. */
static size_t fixed_bytes(const struct ctx *c, int in, int out)
{
	size_t n = (size_t)c->n, h = (size_t)c->h;
	size_t rd = READER_BYTES + 8 * ((h + (size_t)in - 1) / (size_t)in);
	size_t wr = WRITER_BYTES + 8 * ((h + (size_t)out - 1) / (size_t)out);

	return PROGRAM_BYTES + n * rd + (2 * n + 3) * wr +
	       (size_t)c->nth * pixel_scratch_bytes(c) +
	       (size_t)c->nth * (size_t)c->brows * (size_t)c->w * 8 *
	               sizeof(float);
}

/* As many rows as SPACE holds at PER bytes a row (or the whole image), in
 * whole multiples of ALIGN where that leaves any, else of CHUNK. */
static size_t fit_rows(const struct ctx *c, size_t space, size_t per,
                       size_t align, size_t chunk)
{
	size_t rows = space / per;

	if (rows >= (size_t)c->h)
		return (size_t)c->h;
	return rows - rows % (rows >= align ? align : chunk);
}

/* The band height and whether a band is read ahead. As many rows as the
 * budget holds (so memory is about the budget whatever N is, or the
 * whole image when that is less), in whole chunks of the first input
 * (ZIP 16, PIZ 32 rows) and of the outputs when the budget allows: no
 * chunk decoded twice. The per-pixel loops read the band row by row and
 * the writing step block by block, so a tall band costs no more per
 * pixel than a short one. When two bands of one input chunk do not fit
 * but one does, there is one band and no read-ahead: decoding and
 * computing take turns (slower), which beats decoding chunks twice. */
static int plan_bands(struct ctx *c)
{
	size_t budget = c->o->mem_budget ? c->o->mem_budget : DEFAULT_BUDGET;
	int chunk = ogm_exr_compression_lines(c->o->compression);
	size_t in = (size_t)ogm_exr_reader_lines_per_chunk(c->rd[0]);
	size_t fixed, rows, a, b, align;

	if (chunk > c->h)
		chunk = c->h;
	/* tiles whose split cache (N x tile x 4 doubles) stays in a 256 KiB
	 * share of the L2 cache: 32 pixels up to 256 directions, 8 from
	 * 1024 on */
	c->tile = (int)(((size_t)256 << 10) / (32 * (size_t)c->n)) & ~3;
	c->tile = c->tile > TILE ? TILE : c->tile < 8 ? 8 : c->tile;
	/* blocks of whole output chunks, about BLOCK_PIXELS each */
	c->brows = (BLOCK_PIXELS + c->w - 1) / c->w;
	c->brows += chunk - 1 - (c->brows + chunk - 1) % chunk;
	fixed = fixed_bytes(c, (int)in, chunk);
	c->ahead = 1;
	if (budget < fixed + (size_t)chunk * row_bytes(c, 1))
		return cfail(
		        c, OGM_ERR_RANGE,
		        "--mem-mb %.0f is too little for %d directions of "
		        "%dx%d: the smallest band (%d row%s of every "
		        "input, plus the open files) needs %.0f MiB",
		        (double)budget / 1048576.0, c->n, c->w, c->h, chunk,
		        chunk > 1 ? "s" : "",
		        ceil((double)(fixed + (size_t)chunk * row_bytes(c, 1)) /
		             1048576.0));
	for (a = in, b = (size_t)chunk; b;) { /* align = lcm(in, chunk) */
		size_t t = a % b;
		a = b;
		b = t;
	}
	align = in / a * (size_t)chunk;
	if (c->o->band_rows > 0) {
		rows = (size_t)c->o->band_rows;
		rows += (size_t)chunk - 1 - (rows + (size_t)chunk - 1) % chunk;
	} else {
		rows = fixed + (size_t)chunk * row_bytes(c, 2) > budget
		               ? 0
		               : fit_rows(c, budget - fixed, row_bytes(c, 2),
		                          align, (size_t)chunk);
		if (rows < in && rows < (size_t)c->h) {
			c->ahead = 0;
			rows = fit_rows(c, budget - fixed, row_bytes(c, 1),
			                align, (size_t)chunk);
			log_msg(LOG_WARN,
			        "separate: --mem-mb %.0f holds one band of %zu "
			        "rows, not two: no band is read ahead, "
			        "decoding and computing take turns (slower; "
			        "--mem-mb %.0f reads ahead)",
			        (double)budget / 1048576.0, rows,
			        ceil((double)(fixed + in * row_bytes(c, 2)) /
			             1048576.0));
		}
		if (rows < in && rows < (size_t)c->h)
			log_msg(LOG_WARN,
			        "separate: bands of %zu rows, less than the "
			        "inputs' chunks of %zu: those are decoded more "
			        "than once (--mem-mb %.0f decodes each once)",
			        rows, in,
			        ceil((double)(fixed + in * row_bytes(c, 1)) /
			             1048576.0));
	}
	c->rows = rows > (size_t)c->h ? c->h : (int)rows;
	c->stride = (size_t)c->rows * (size_t)c->w;
	log_info(
	        "separate: bands of %d rows%s (%.0f MiB of %.0f)", c->rows,
	        c->ahead ? "" : ", none read ahead",
	        (double)(fixed + (size_t)c->rows * row_bytes(c, 1 + c->ahead)) /
	                1048576.0,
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

/* The next piece of BYTES from the mapping at *at (64-byte aligned). */
static void *carve(char **at, size_t bytes)
{
	void *p = *at;
	*at += (bytes + 63) & ~(size_t)63;
	return p;
}

/* Bytes of the mapping (carve's rounding included). */
static size_t map_bytes(const struct ctx *c)
{
	size_t s = c->stride, band = 3 * (size_t)c->n * s * sizeof(float);
	size_t per[] = {band,
	                c->ahead ? band : 0,
	                s * sizeof(double),
	                s * sizeof(double),
	                s * sizeof(int32_t),
	                s * sizeof(int32_t),
	                4 * s * sizeof(float),
	                s,
	                7 * s * sizeof(double),
	                3 * s * sizeof(float),
	                (size_t)c->n * sizeof(int)};
	size_t sum = 0;

	for (size_t i = 0; i < sizeof(per) / sizeof(per[0]); i++)
		sum += (per[i] + 63) & ~(size_t)63;
	return sum;
}

/* The bands and the per-pixel state in one anonymous mapping, allocated
 * once and reused by every band; in transparent huge pages where the
 * kernel offers them: each first touch of a 4 KiB page costs about 9 us
 * of system time in this VM (81 x 512^2 in 256-row bands: 0.55 s of
 * the run's 3.3 s CPU), a 2 MiB page costs 512 times fewer faults.
 * Pages a run never touches (the second band when one band is the whole
 * image, the dichromatic planes of min-RGB) take no memory. */
static int alloc_bands(struct ctx *c)
{
	size_t s = c->stride, huge = (size_t)2 << 20;
	size_t len = map_bytes(c) + huge;
	char *at;
	void *m = mmap(NULL, len, PROT_READ | PROT_WRITE,
	               MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);

	if (m == MAP_FAILED)
		return cfail(c, OGM_ERR_NOMEM, "out of memory (%.0f MiB)",
		             (double)len / 1048576.0);
	c->map = m;
	c->map_len = len;
	/* huge pages need 2 MiB-aligned addresses */
	at = (char *)(((uintptr_t)m + huge - 1) & ~(uintptr_t)(huge - 1));
#ifdef MADV_HUGEPAGE
	madvise(at, len - (size_t)(at - (char *)m), MADV_HUGEPAGE);
#endif
	c->bands[0].px = carve(&at, 3 * (size_t)c->n * s * sizeof(float));
	c->bands[1].px =
	        c->ahead ? carve(&at, 3 * (size_t)c->n * s * sizeof(float))
	                 : c->bands[0].px;
	for (int p = 0; p < 2; p++)
		c->thr[p] = carve(&at, s * sizeof(double));
	for (int p = 0; p < 2; p++)
		c->nd[p] = carve(&at, s * sizeof(int32_t));
	c->diff[0] = carve(&at, 4 * s * sizeof(float));
	for (int k = 1; k < 4; k++)
		c->diff[k] = c->diff[0] + (size_t)k * s;
	c->empty = carve(&at, s);
	c->kd[0] = carve(&at, 7 * s * sizeof(double));
	for (int k = 1; k < 7; k++)
		c->kd[k] = c->kd[0] + (size_t)k * s;
	c->colour = carve(&at, 3 * s * sizeof(float));
	c->dir_block = carve(&at, (size_t)c->n * sizeof(int));
	return OGM_OK;
}

/* Band k's rows of every output, from its decoded inputs. */
static int compute_band(struct ctx *c, const struct band *b)
{
	int rows = b->y1 - b->y0;
	size_t pixel_scratch = pixel_scratch_bytes(c);
	int err;

	int blocks = (rows + c->brows - 1) / c->brows;

	c->cur = b;
	memset(c->dir_block, 0, (size_t)c->n * sizeof(*c->dir_block));
	err = work_run(pixel_row, c, rows, c->nth, pixel_scratch, c->msg,
	               c->len);
	/* a NaN or infinite sample refuses the run (the message names the
	 * first input, channel and pixel), before this band is written */
	for (int d = 0; !err && c->nonfinite && d < c->n; d++)
		err = check_finite(c, b, d, c->msg, c->len);
	/* the envelope's light-colour diffuse (and the specular's body
	 * colour where a pixel's own showed none) from the band's pixels */
	if (!err && c->o->method == SEPARATE_ENVELOPE) {
		float *colour[3] = {c->colour, c->colour + c->stride,
		                    c->colour + 2 * c->stride};
		envelope_band(c->diff, c->kd, colour,
		              (size_t)rows * (size_t)c->w);
		envelope_classes(c, (size_t)rows * (size_t)c->w);
	}
	if (!err)
		err = work_run(direction_item, c, blocks * c->n, c->nth,
		               4 * (size_t)c->brows * (size_t)c->w *
		                               sizeof(float) +
		                       4 * (size_t)c->w * sizeof(double),
		               c->msg, c->len);
	if (!err)
		err = write_diffuse_rows(c);
	return err;
}

/* All bands in increasing y; band k + 1 is decoded (by its own threads)
 * while band k is computed and written, or after it when there is one
 * band (c->ahead 0). */
static int run_bands(struct ctx *c)
{
	struct band *b = &c->bands[0];
	struct band_read r = {.c = c, .b = b};
	int err = OGM_OK;

	log_info("separate: one pass over %d images in bands of %d rows", c->n,
	         c->rows);
	b->y0 = 0;
	b->y1 = c->rows;
	read_band_thread(&r);
	if (r.err)
		return cfail(c, r.err, "%s", r.msg);
	while (!err) {
		struct band *nb = &c->bands[c->ahead && b == &c->bands[0]];
		struct band_read next = {.c = c, .b = nb};
		int y1 = b->y1, more = y1 < c->h, threaded = 0;
		pthread_t th;

		if (more && c->ahead) {
			nb->y0 = y1;
			nb->y1 = y1 + c->rows < c->h ? y1 + c->rows : c->h;
			threaded = !pthread_create(&th, NULL, read_band_thread,
			                           &next);
		}
		err = compute_band(c, b);
		if (!err && c->o->progress)
			c->o->progress(c->o->progress_ctx, (unsigned)y1,
			               (unsigned)c->h);
		if (threaded)
			pthread_join(th, NULL);
		if (!more)
			break;
		if (!threaded && !err) {
			nb->y0 = y1;
			nb->y1 = y1 + c->rows < c->h ? y1 + c->rows : c->h;
			read_band_thread(&next);
		}
		if (!err && next.err)
			err = cfail(c, next.err, "%s", next.msg);
		b = nb;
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
	                                "specular residuals, else the "
	                                "band's; light-colour diffuse from "
	                                "the band's line)"));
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
	if (c->map)
		munmap(c->map, c->map_len);
	pthread_mutex_destroy(&c->order_lock);
	pthread_cond_destroy(&c->order_cv);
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
	                .order_lock = PTHREAD_MUTEX_INITIALIZER,
	                .order_cv = PTHREAD_COND_INITIALIZER,
	                .msg = msg ? msg : dummy,
	                .len = msg ? len : sizeof(dummy)};
	double t0 = now_s(), t1;
	int err;

	c.msg[0] = 0;
	c.tmp = c.od.tmp;
	c.nth = readpool_threads(o->threads);
	c.avx2 = !o->portable && sepmath_cpu_avx2();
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
