/* test_separate.c - `ogm separate` against an independent in-memory
 * reference, edge cases and bad input.
 *
 *   test_separate reference   random data, several sizes and N, all options
 *   test_separate identity    every method: the engine's outputs bit for
 *                             bit those of separate_pixel() run pixel by
 *                             pixel on the whole data in memory
 *   test_separate median      sepmath_median_mad against sorted arrays
 *   test_separate edge        N = 1, constant (sd = 0) and all-zero pixels;
 *                             the same bytes for any thread count and band
 *   test_separate bad [OGM]   every bad input: exact code, nothing written;
 *                             with the ogm binary: its exit statuses and
 *                             a budget of one band (no read-ahead)
 *
 * The reference below is written from method.md / docs/separation.md
 * without the library's code: whole arrays per pixel, two-pass mean and
 * sd, qsort medians, and a brute-force enumeration of the nonnegative
 * two-colour least-squares candidates. All of that is a peer of our own
 * writing (our-code-only test), to a tolerance; the identity mode checks
 * the one-pass engine (bands, tiles, vectorised splits, threads) against
 * the library's own per-pixel definition, exactly.
 */
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <jansson.h>

#include "files/dataset.h"
#include "common/exr.h"
#include "common/outdir.h" // OGM_OUTDIR_MARKER
#include "ogm_err.h"
#include "process/envelope.h" // envelope_specular, envelope_band
#include "process/separate.h"
#include "process/sepmath.h" // sepmath_median_mad
#include "../check.h"

static char root[256];
static unsigned long long rng = 88172645463325252ULL;

static double urand(void)
{
	rng ^= rng << 13;
	rng ^= rng >> 7;
	rng ^= rng << 17;
	return (double)(rng >> 11) / 9007199254740992.0;
}

/* ---- building an import dataset in memory and on disk ---- */

struct set {
	int w, h, n;
	float *v; /* n * w * h * 3: v[((d * h + y) * w + x) * 3 + c] */
	double *theta, *phi;
};

static float *px(struct set *s, int d, size_t i)
{
	return s->v + ((size_t)d * (size_t)s->w * (size_t)s->h + i) * 3;
}

static void set_init(struct set *s, int w, int h, int n)
{
	s->w = w;
	s->h = h;
	s->n = n;
	s->v = calloc((size_t)n * (size_t)w * (size_t)h * 3, sizeof(float));
	s->theta = calloc((size_t)n, sizeof(double));
	s->phi = calloc((size_t)n, sizeof(double));
	for (int d = 0; d < n; d++) {
		s->theta[d] = d % 81;
		s->phi[d] = 45.0 * (d / 81);
	}
}

static void set_free(struct set *s)
{
	free(s->v);
	free(s->theta);
	free(s->phi);
}

/* Reflectance-like data: per pixel a body colour and diffuse level, a
 * grey diffuse part, specular spikes in some directions (grey and
 * coloured), and noise. */
static void fill_random(struct set *s)
{
	size_t np = (size_t)s->w * (size_t)s->h;
	for (size_t i = 0; i < np; i++) {
		double col[3] = {urand(), urand(), urand()};
		double bd = 0.3 * urand(), ld = 0.05 * urand();
		for (int d = 0; d < s->n; d++) {
			float *p = px(s, d, i);
			double ls = urand() < 0.2 ? 2.0 * urand() : 0;
			double bs = urand() < 0.2 ? 3.0 * urand() : 0;
			for (int c = 0; c < 3; c++)
				p[c] = (float)(ld + ls + (bd + bs) * col[c] +
				               0.02 * (urand() - 0.5));
		}
	}
}

static void mkpath(char *buf, size_t len, const char *a, const char *b)
{
	snprintf(buf, len, "%s/%s", a, b);
}

static int write_set(const struct set *s, const char *dir)
{
	char p[512];
	const char **files = calloc((size_t)s->n, sizeof(*files));
	char(*names)[32] = calloc((size_t)s->n, 32);
	size_t np = (size_t)s->w * (size_t)s->h;
	int err = OGM_OK;

	mkdir(dir, 0755);
	for (int d = 0; d < s->n && !err; d++) {
		struct ogm_exr *img = ogm_exr_new_rgb(s->w, s->h, NULL, 0);
		dataset_filename(names[d], 32, s->theta[d], s->phi[d]);
		files[d] = names[d];
		for (size_t i = 0; i < np; i++)
			for (int c = 0; c < 3; c++)
				ogm_exr_plane(img, c == 0   ? "R"
				                   : c == 1 ? "G"
				                            : "B")[i] =
				        s->v[((size_t)d * np + i) * 3 + c];
		mkpath(p, sizeof(p), dir, names[d]);
		err = ogm_exr_write(img, p, NULL, 0);
		ogm_exr_free(img);
	}
	if (!err)
		err = dataset_write_csv(dir, s->theta, s->phi, files, s->n,
		                        NULL, 0);
	free(files);
	free(names);
	return err;
}

/* ---- the reference ---- */

struct ref {
	float *ld, *bd; /* np, np*3 */
	float *ls, *bs; /* n*np, n*np*3 */
	double mean[4]; /* ld, bd mean over RGB, ls, bs mean over RGB */
};

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

static double ref_median(const double *s, int n)
{
	double *t = malloc((size_t)n * sizeof(double)), m;
	memcpy(t, s, (size_t)n * sizeof(double));
	qsort(t, (size_t)n, sizeof(double), cmp_double);
	m = n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
	free(t);
	return m;
}

static double ref_threshold(const struct separate_opts *o, const double *s,
                            int n)
{
	if (o->threshold == SEPARATE_MEDIAN_MAD) {
		double m = ref_median(s, n), *dev = malloc((size_t)n * 8), mad;
		for (int d = 0; d < n; d++)
			dev[d] = fabs(s[d] - m);
		mad = ref_median(dev, n);
		free(dev);
		return m + o->k * 1.482602218505602 * mad;
	}
	double mu = 0, var = 0;
	for (int d = 0; d < n; d++)
		mu += s[d];
	mu /= n;
	for (int d = 0; d < n; d++)
		var += (s[d] - mu) * (s[d] - mu);
	return mu + o->k * sqrt(var / n);
}

/* Nonnegative fit v ~ a (1,1,1) + b c by enumerating the candidates. */
static void ref_dichromatic(const double c[3], const double v[3], double *a,
                            double *b)
{
	double best = INFINITY, cand[4][2];
	double s11 = 3, s12 = c[0] + c[1] + c[2];
	double s22 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
	double r1 = v[0] + v[1] + v[2];
	double r2 = c[0] * v[0] + c[1] * v[1] + c[2] * v[2];
	double det = s11 * s22 - s12 * s12;
	int nc = 0;

	if (c[0] == 0 && c[1] == 0 && c[2] == 0) {
		*a = r1 / 3;
		*b = 0;
		return;
	}
	if (det > 0) {
		cand[nc][0] = (s22 * r1 - s12 * r2) / det;
		cand[nc][1] = (s11 * r2 - s12 * r1) / det;
		nc++;
	}
	cand[nc][0] = r1 / 3 > 0 ? r1 / 3 : 0;
	cand[nc++][1] = 0;
	cand[nc][0] = 0;
	cand[nc++][1] = r2 / s22 > 0 ? r2 / s22 : 0;
	for (int k = 0; k < nc; k++) {
		double e = 0;
		if (cand[k][0] < 0 || cand[k][1] < 0)
			continue;
		for (int i = 0; i < 3; i++) {
			double r = v[i] - cand[k][0] - cand[k][1] * c[i];
			e += r * r;
		}
		if (k == 0 && det > 0) {
			/* the interior optimum, when feasible, is the answer */
			*a = cand[k][0];
			*b = cand[k][1];
			return;
		}
		if (e < best) {
			best = e;
			*a = cand[k][0];
			*b = cand[k][1];
		}
	}
}

static void ref_split(const struct separate_opts *o, const double c[3],
                      const double v[3], double *g, double b[3])
{
	if (o->split == SEPARATE_DICHROMATIC) {
		double a = 0, w = 0;
		ref_dichromatic(c, v, &a, &w);
		*g = a;
		for (int i = 0; i < 3; i++)
			b[i] = w * c[i];
	} else {
		*g = fmin(v[0], fmin(v[1], v[2]));
		for (int i = 0; i < 3; i++)
			b[i] = v[i] - *g;
	}
}

static void ref_run(const struct separate_opts *o, struct set *s, struct ref *r)
{
	size_t np = (size_t)s->w * (size_t)s->h;
	int n = s->n;
	double *sl = malloc((size_t)n * 8), *sb = malloc((size_t)n * 8);
	double *g = malloc((size_t)n * 8), *b = malloc((size_t)n * 24);

	r->ld = calloc(np, sizeof(float));
	r->bd = calloc(np * 3, sizeof(float));
	r->ls = calloc(np * (size_t)n, sizeof(float));
	r->bs = calloc(np * 3 * (size_t)n, sizeof(float));
	memset(r->mean, 0, sizeof(r->mean));
	for (size_t i = 0; i < np; i++) {
		double c[3] = {0, 0, 0}, tl, tb, dl = 0, db[3] = {0, 0, 0};
		int nl = 0, nb = 0;
		if (o->split == SEPARATE_DICHROMATIC) {
			double m[3] = {0, 0, 0}, t, sum = 0, dot, cc = 0;
			int nd = 0;
			for (int d = 0; d < n; d++) {
				float *p = px(s, d, i);
				sl[d] = (double)p[0] + p[1] + p[2];
			}
			{
				struct separate_opts oc = *o;
				oc.k = o->chroma_k;
				t = ref_threshold(&oc, sl, n);
			}
			for (int d = 0; d < n; d++)
				if (sl[d] < t)
					nd++;
			for (int d = 0; d < n; d++) {
				float *p = px(s, d, i);
				if (nd && !(sl[d] < t))
					continue;
				for (int k = 0; k < 3; k++)
					m[k] += p[k];
			}
			for (int k = 0; k < 3; k++) {
				m[k] = m[k] > 0 ? m[k] : 0;
				sum += m[k];
			}
			if (sum > 0) {
				for (int k = 0; k < 3; k++) {
					c[k] = m[k] / sum;
					cc += c[k] * c[k];
				}
				dot = c[0] + c[1] + c[2];
				if (1 - dot * dot / (3 * cc) < o->grey_tol)
					c[0] = c[1] = c[2] = 0;
			}
		}
		for (int d = 0; d < n; d++) {
			float *p = px(s, d, i);
			double v[3] = {p[0], p[1], p[2]};
			ref_split(o, c, v, &g[d], &b[3 * d]);
			sl[d] = 3 * g[d];
			sb[d] = b[3 * d] + b[3 * d + 1] + b[3 * d + 2];
		}
		tl = ref_threshold(o, sl, n);
		tb = ref_threshold(o, sb, n);
		for (int d = 0; d < n; d++) {
			if (sl[d] < tl) {
				dl += g[d];
				nl++;
			}
			if (sb[d] < tb) {
				for (int k = 0; k < 3; k++)
					db[k] += b[3 * d + k];
				nb++;
			}
		}
		int all_l = !nl, all_b = !nb;
		if (all_l) /* D empty -> all */
			for (int d = 0; d < n; d++, nl++)
				dl += g[d];
		if (all_b)
			for (int d = 0; d < n; d++, nb++)
				for (int k = 0; k < 3; k++)
					db[k] += b[3 * d + k];
		dl /= nl;
		r->ld[i] = (float)dl;
		r->mean[0] += (float)dl;
		for (int k = 0; k < 3; k++) {
			db[k] /= nb;
			r->bd[3 * i + k] = (float)db[k];
			r->mean[1] += (float)db[k] / 3.0;
		}
		for (int d = 0; d < n; d++) {
			size_t j = (size_t)d * np + i;
			/* specular only for d not in D */
			if (!all_l && !(sl[d] < tl))
				r->ls[j] = (float)fmax(0, g[d] - (float)dl);
			if (!all_b && !(sb[d] < tb))
				for (int k = 0; k < 3; k++)
					r->bs[3 * j + k] = (float)fmax(
					        0, b[3 * d + k] - (float)db[k]);
			r->mean[2] += r->ls[j];
			for (int k = 0; k < 3; k++)
				r->mean[3] += r->bs[3 * j + k] / 3.0;
		}
	}
	r->mean[0] /= (double)np;
	r->mean[1] /= (double)np;
	r->mean[2] /= (double)np * n;
	r->mean[3] /= (double)np * n;
	free(sl);
	free(sb);
	free(g);
	free(b);
}

static void ref_free(struct ref *r)
{
	free(r->ld);
	free(r->bd);
	free(r->ls);
	free(r->bs);
}

/* ---- comparing ---- */

static double worst;

static int close_rel(double a, double b)
{
	double d = fabs(a - b), m = fmax(fabs(a), fabs(b));
	double rel = m > 1e-6 ? d / m : d / 1e-6;
	if (rel > worst)
		worst = rel;
	return rel <= 1e-6;
}

/* Compares one output EXR with reference planes (interleaved nch): to
 * close_rel's tolerance, or (exact) bit for bit; returns the mismatches. */
static int compare_exr_as(const char *path, const float *want, int nch,
                          size_t np, int exact)
{
	static const char *const rgb[] = {"R", "G", "B"};
	struct ogm_exr *img = NULL;
	char why[512];
	int bad = 0;

	if (ogm_exr_read(path, &img, why, sizeof(why))) {
		fprintf(stderr, "cannot read %s: %s\n", path, why);
		return 1;
	}
	for (int c = 0; c < nch; c++) {
		const float *p = ogm_exr_plane(img, nch == 1 ? "Y" : rgb[c]);
		if (!p) {
			bad++;
			break;
		}
		for (size_t i = 0; i < np; i++) {
			float w = want[i * (size_t)nch + (size_t)c];
			if (exact ? !memcmp(&p[i], &w, sizeof(w))
			          : close_rel(p[i], w))
				continue;
			if (bad < 3)
				fprintf(stderr,
				        "%s: %s[%zu] = %.9g, reference %.9g\n",
				        path, nch == 1 ? "Y" : rgb[c], i, p[i],
				        w);
			bad++;
		}
	}
	ogm_exr_free(img);
	return bad;
}

/* The diffuse images and every specular image of out against planes
 * (ld np, bd np*3, ls n*np, bs n*np*3). */
static void compare_images(const struct set *s, const char *out,
                           const float *ld, const float *bd, const float *ls,
                           const float *bs, int exact)
{
	size_t np = (size_t)s->w * (size_t)s->h;
	char p[512], name[32];

	mkpath(p, sizeof(p), out, "light_diffuse.exr");
	CHECK_EQ(compare_exr_as(p, ld, 1, np, exact), 0);
	mkpath(p, sizeof(p), out, "body_diffuse.exr");
	CHECK_EQ(compare_exr_as(p, bd, 3, np, exact), 0);
	for (int d = 0; d < s->n; d++) {
		dataset_filename(name, sizeof(name), s->theta[d], s->phi[d]);
		snprintf(p, sizeof(p), "%s/light_specular/%s", out, name);
		CHECK_EQ(compare_exr_as(p, ls + (size_t)d * np, 1, np, exact),
		         0);
		snprintf(p, sizeof(p), "%s/body_specular/%s", out, name);
		CHECK_EQ(compare_exr_as(p, bs + (size_t)d * np * 3, 3, np,
		                        exact),
		         0);
	}
}

static void compare_all(const struct set *s, const struct ref *r,
                        const char *out)
{
	char p[512];
	json_t *sum;
	json_error_t je;

	compare_images(s, out, r->ld, r->bd, r->ls, r->bs, 0);
	mkpath(p, sizeof(p), out, "summary.json");
	sum = json_load_file(p, 0, &je);
	CHECK(sum != NULL);
	if (sum) {
		json_t *m = json_object_get(sum, "mean");
		double bd = 0, bs = 0;
		for (int k = 0; k < 3; k++) {
			bd += json_real_value(json_array_get(
			              json_object_get(m, "body_diffuse"), k)) /
			      3;
			bs += json_real_value(json_array_get(
			              json_object_get(m, "body_specular"), k)) /
			      3;
		}
		CHECK(fabs(json_real_value(
		                   json_object_get(m, "light_diffuse")) -
		           r->mean[0]) <= 1e-6 * (fabs(r->mean[0]) + 1e-9));
		CHECK(fabs(bd - r->mean[1]) <=
		      1e-6 * (fabs(r->mean[1]) + 1e-9));
		CHECK(fabs(json_real_value(
		                   json_object_get(m, "light_specular")) -
		           r->mean[2]) <= 1e-6 * (fabs(r->mean[2]) + 1e-9));
		CHECK(fabs(bs - r->mean[3]) <=
		      1e-6 * (fabs(r->mean[3]) + 1e-9));
		CHECK_EQ(json_integer_value(json_object_get(
		                 json_object_get(sum, "input"), "directions")),
		         s->n);
		CHECK(json_string_value(json_object_get(
		              json_object_get(sum, "software"), "version")) !=
		      NULL);
		json_decref(sum);
	}
}

/* The compression byte of an EXR file's header (-1 if none found): the
 * attribute is "compression\0compression\0" + int32 size 1 + the value. */
static int file_compression(const char *path)
{
	static const char key[] = "compression\0compression\0\1\0\0\0";
	unsigned char buf[4096];
	FILE *f = fopen(path, "rb");
	size_t n = f ? fread(buf, 1, sizeof(buf), f) : 0;

	if (f)
		fclose(f);
	for (size_t i = 0; i + sizeof(key) < n; i++)
		if (!memcmp(buf + i, key, sizeof(key) - 1))
			return buf[i + sizeof(key) - 1];
	return -1;
}

/* PATH = the first regular entry of directory DIR (empty if none). */
static void first_in(const char *d, char *path, size_t len)
{
	DIR *dp = opendir(d);
	struct dirent *e;

	path[0] = 0;
	while (dp && (e = readdir(dp)))
		if (e->d_name[0] != '.') {
			if (snprintf(path, len, "%s/%s", d, e->d_name) >=
			    (int)len)
				path[0] = 0; /* too long: no file */
			break;
		}
	if (dp)
		closedir(dp);
}

static int file_has(const char *path, const char *text)
{
	char buf[1 << 16];
	FILE *f = fopen(path, "rb");
	size_t n = f ? fread(buf, 1, sizeof(buf) - 1, f) : 0;

	if (f)
		fclose(f);
	buf[n] = 0;
	return strstr(buf, text) != NULL;
}

static int run(const struct separate_opts *o, const char *in, const char *out)
{
	char msg[1024];
	int err = separate_run(in, out, o, msg, sizeof(msg));
	if (err)
		fprintf(stderr, "  (separate: %s [%s])\n", msg,
		        ogm_errname(err));
	return err;
}

static void check_case(const char *label, struct set *s,
                       const struct separate_opts *o)
{
	char in[300], out[300];
	struct ref r;

	snprintf(in, sizeof(in), "%s/in-%s", root, label);
	snprintf(out, sizeof(out), "%s/out-%s", root, label);
	CHECK_EQ(write_set(s, in), OGM_OK);
	worst = 0;
	CHECK_EQ(run(o, in, out), OGM_OK);
	{
		char p[400], d[350];
		snprintf(d, sizeof(d), "%s/body_specular", out);
		first_in(d, p, sizeof(p));
		CHECK_EQ(file_compression(p), (int)o->compression);
		snprintf(p, sizeof(p), "%s/light_diffuse.exr", out);
		CHECK_EQ(file_compression(p), (int)o->compression);
	}
	ref_run(o, s, &r);
	compare_all(s, &r, out);
	printf("  %-28s %3dx%-3d N=%-3d worst rel diff %.2g\n", label, s->w,
	       s->h, s->n, worst);
	ref_free(&r);
	check_rmtree(in);
	check_rmtree(out);
}

static void test_reference(void)
{
	static const int sizes[][3] = {
	        {1, 1, 2}, {7, 5, 3}, {16, 9, 20}, {33, 17, 64}, {20, 40, 7}};
	struct separate_opts o;

	for (size_t k = 0; k < sizeof(sizes) / sizeof(*sizes); k++) {
		struct set s;
		char label[64];
		set_init(&s, sizes[k][0], sizes[k][1], sizes[k][2]);
		fill_random(&s);
		for (int variant = 0; variant < 6; variant++) {
			/* the method names of `--method`: each rule's name
			 * sets its options, and `paper` is the default */
			static const char *const names[] = {
			        "paper",      "dichromatic",
			        "median-mad", "dichromatic-median-mad",
			        NULL,         "paper"};
			separate_opts_default(&o);
			if (variant == 5)
				CHECK_EQ(separate_method_set(&o, "paper"),
				         OGM_OK);
			o.threads = 1 + (int)(k % 3);
			if (variant == 1)
				o.split = SEPARATE_DICHROMATIC;
			if (variant == 2) {
				o.threshold = SEPARATE_MEDIAN_MAD;
				o.k = 3;
				o.band_rows = 1; /* one row per band */
			}
			if (variant == 3) {
				o.split = SEPARATE_DICHROMATIC;
				o.threshold = SEPARATE_MEDIAN_MAD;
				o.k = 2;
			}
			if (variant == 4)
				o.k = 0.5;
			/* values do not depend on the output codec */
			if (variant == 2)
				o.compression = OGM_EXR_NONE;
			if (variant == 4)
				o.compression = OGM_EXR_ZIP;
			if (names[variant])
				CHECK(!strcmp(separate_method_name(&o),
				              names[variant]));
			snprintf(label, sizeof(label), "%s/%s/%s/k%g-%zu",
			         separate_method_name(&o),
			         separate_split_name(o.split),
			         separate_threshold_name(o.threshold), o.k, k);
			for (char *c = label; *c; c++)
				if (*c == '/')
					*c = '_';
			check_case(label, &s, &o);
		}
		set_free(&s);
	}
}

/* ---- the engine against separate_pixel(), bit for bit ---- */

struct exact {
	float *ld, *bd, *col; /* np, np*3, np*3 */
	float *ls, *bs;       /* n*np, n*np*3 */
};

/* The specular of sample v of a pixel whose separate_pixel() is px, as
 * the engine defines it from the diffuse images it writes (floats). */
static void exact_specular(const struct separate_opts *o,
                           const struct separate_pixel *px, const float ld,
                           const float bd[3], const double v[3], float *ls,
                           float bs[3])
{
	double g, b[3], db[3] = {bd[0], bd[1], bd[2]}, sl, sb[3];

	*ls = bs[0] = bs[1] = bs[2] = 0;
	if (o->method == SEPARATE_ENVELOPE) {
		if (envelope_specular(px->chroma, px->weight, px->thr[0], ld,
		                      db, v, &sl, sb)) {
			*ls = (float)sl;
			for (int k = 0; k < 3; k++)
				bs[k] = (float)sb[k];
		}
		return;
	}
	separate_split(o, px->chroma, v, &g, b);
	if (3.0 * g >= px->thr[0] && !px->empty[0])
		*ls = g - ld > 0 ? (float)(g - ld) : 0.0f;
	if (b[0] + b[1] + b[2] >= px->thr[1] && !px->empty[1])
		for (int k = 0; k < 3; k++)
			bs[k] = b[k] - bd[k] > 0 ? (float)(b[k] - bd[k]) : 0.0f;
}

/* The envelope's band step (envelope_band) on the diffuse of each band,
 * as the engine runs it: bands of o->band_rows rows rounded up to whole
 * chunks of the output codec, at most the image; with band_rows 0 the
 * budget's bands, the whole image for the small sets here. The body
 * colours it sets are px_all's (for the specular) and e->col. */
static void exact_bands(const struct separate_opts *o, const struct set *s,
                        struct exact *e, struct separate_pixel *px_all)
{
	size_t w = (size_t)s->w;
	int chunk = ogm_exr_compression_lines(o->compression), br;
	float *pl;
	double *ch;

	chunk = chunk > s->h ? s->h : chunk;
	br = o->band_rows + chunk - 1 - (o->band_rows + chunk - 1) % chunk;
	br = br > s->h || o->band_rows <= 0 ? s->h : br;
	pl = malloc(7 * w * (size_t)br * sizeof(float));
	ch = malloc(3 * w * (size_t)br * sizeof(double));
	for (int y0 = 0; y0 < s->h; y0 += br) {
		int rows = s->h - y0 < br ? s->h - y0 : br;
		size_t np = (size_t)rows * w, at = (size_t)y0 * w;
		float *diff[4] = {pl, pl + np, pl + 2 * np, pl + 3 * np};
		float *col[3] = {pl + 4 * np, pl + 5 * np, pl + 6 * np};
		double *chroma[3] = {ch, ch + np, ch + 2 * np};
		for (size_t i = 0; i < np; i++) {
			diff[0][i] = e->ld[at + i];
			for (int k = 0; k < 3; k++) {
				diff[1 + k][i] = e->bd[3 * (at + i) + k];
				col[k][i] = e->col[3 * (at + i) + k];
				chroma[k][i] = px_all[at + i].chroma[k];
			}
		}
		envelope_band(diff, chroma, col, np);
		for (size_t i = 0; i < np; i++) {
			e->ld[at + i] = diff[0][i];
			for (int k = 0; k < 3; k++) {
				e->bd[3 * (at + i) + k] = diff[1 + k][i];
				e->col[3 * (at + i) + k] = col[k][i];
				px_all[at + i].chroma[k] = chroma[k][i];
			}
		}
	}
	free(pl);
	free(ch);
}

static void exact_run(const struct separate_opts *o, struct set *s,
                      struct exact *e)
{
	size_t np = (size_t)s->w * (size_t)s->h, n = (size_t)s->n;
	float *rgb = malloc(3 * n * sizeof(float));
	double *work = malloc(4 * n * sizeof(double));
	struct separate_pixel *px_all = malloc(np * sizeof(*px_all));

	e->ld = malloc(np * sizeof(float));
	e->bd = malloc(3 * np * sizeof(float));
	e->col = malloc(3 * np * sizeof(float));
	e->ls = malloc(n * np * sizeof(float));
	e->bs = malloc(3 * n * np * sizeof(float));
	for (size_t i = 0; i < np; i++) {
		struct separate_pixel r;
		for (int d = 0; d < s->n; d++)
			memcpy(rgb + 3 * d, px(s, d, i), 3 * sizeof(float));
		separate_pixel(o, rgb, s->n, work, &r);
		e->ld[i] = (float)r.diffuse_l;
		for (int k = 0; k < 3; k++) {
			e->bd[3 * i + k] = (float)r.diffuse_b[k];
			e->col[3 * i + k] = (float)r.chroma[k];
		}
		px_all[i] = r;
	}
	if (o->method == SEPARATE_ENVELOPE)
		exact_bands(o, s, e, px_all);
	for (size_t i = 0; i < np; i++) {
		struct separate_pixel r = px_all[i];
		for (int d = 0; d < s->n; d++) {
			const float *p = px(s, d, i);
			double v[3] = {p[0], p[1], p[2]};
			exact_specular(o, &r, e->ld[i], e->bd + 3 * i, v,
			               e->ls + (size_t)d * np + i,
			               e->bs + ((size_t)d * np + i) * 3);
		}
	}
	free(rgb);
	free(work);
	free(px_all);
}

static void exact_compare(const struct separate_opts *o, const struct set *s,
                          const struct exact *e, const char *out)
{
	size_t np = (size_t)s->w * (size_t)s->h;
	char p[512];

	compare_images(s, out, e->ld, e->bd, e->ls, e->bs, 1);
	mkpath(p, sizeof(p), out, "body_color.exr");
	if (o->split == SEPARATE_DICHROMATIC || o->method == SEPARATE_ENVELOPE)
		CHECK_EQ(compare_exr_as(p, e->col, 3, np, 1), 0);
}

/* Every method name, and the rule's options beyond the defaults, at
 * widths that leave a partial tile, one- and three-row bands, 1 and 2
 * threads; 280 directions (tiles narrower than 32 pixels, 37 = 28 + 9);
 * 160 x 120 in one band of two blocks of the writing step (103 + 17 rows
 * of 16384 pixels at most); the baseline and the AVX2 kernels. */
static void test_identity(void)
{
	static const int sizes[][3] = {{45, 4, 40},
	                               {33, 3, 67},
	                               {3, 5, 2},
	                               {37, 2, 280},
	                               {160, 120, 3}};
	char in[300], out[300];

	for (size_t k = 0; k < sizeof(sizes) / sizeof(*sizes); k++) {
		struct set s;
		set_init(&s, sizes[k][0], sizes[k][1], sizes[k][2]);
		fill_random(&s);
		snprintf(in, sizeof(in), "%s/in-identity%zu", root, k);
		CHECK_EQ(write_set(&s, in), OGM_OK);
		int names = 0;
		while (separate_method_names[names])
			names++;
		for (int m = 0; m < names + 3; m++) {
			struct separate_opts o;
			struct exact e;
			/* the names, then the options beyond their defaults */
			static const char *const extra[] = {
			        "paper", "dichromatic",
			        "dichromatic-median-mad"};
			separate_opts_default(&o);
			CHECK_EQ(separate_method_set(
			                 &o, m < names
			                             ? separate_method_names[m]
			                             : extra[m - names]),
			         OGM_OK);
			if (m == names)
				o.k = 0.4;
			if (m == names + 1) {
				o.chroma_k = 0.7;
				o.grey_tol = 0.05;
			}
			if (m == names + 2)
				o.k = 2.0;
			o.threads = 1 + (m + (int)k) % 2;
			/* the baseline kernels in half the cases (the
			 * others: AVX2 where the CPU has it) */
			o.portable = (m / 2 + (int)k) % 2;
			o.band_rows = sizes[k][0] * sizes[k][1] > 16384
			                      ? 0
			                      : 1 + 2 * (m % 2);
			snprintf(out, sizeof(out), "%s/out-identity%zu-%d",
			         root, k, m);
			CHECK_EQ(run(&o, in, out), OGM_OK);
			exact_run(&o, &s, &e);
			exact_compare(&o, &s, &e, out);
			printf("  %-24s %dx%d N=%d k=%g threads %d%s: "
			       "compared\n",
			       separate_method_name(&o), s.w, s.h, s.n, o.k,
			       o.threads, o.portable ? " baseline" : "");
			free(e.ld);
			free(e.bd);
			free(e.col);
			free(e.ls);
			free(e.bs);
			check_rmtree(out);
		}
		check_rmtree(in);
		set_free(&s);
	}
}

/* ---- edge cases ---- */

static float read_px(const char *path, const char *ch, size_t i)
{
	struct ogm_exr *img = NULL;
	float v = NAN;
	if (ogm_exr_read(path, &img, NULL, 0) == OGM_OK &&
	    ogm_exr_plane(img, ch))
		v = ogm_exr_plane(img, ch)[i];
	ogm_exr_free(img);
	return v;
}

/* 1 if files A and B hold the same bytes. */
static int same_bytes(const char *a, const char *b)
{
	FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
	int ca, cb, same = fa && fb;

	while (same && (ca = getc(fa)) != EOF) {
		cb = getc(fb);
		same = ca == cb;
	}
	if (same)
		same = getc(fb) == EOF;
	if (fa)
		fclose(fa);
	if (fb)
		fclose(fb);
	return same;
}

/* The outputs are the same bytes whatever the thread count and band
 * height (one row per band and 1 thread against one band and 3). */
static void check_reproducible(void)
{
	static const char *const files[] = {
	        "body_diffuse.exr", "light_diffuse.exr", "body_color.exr",
	        "body_specular/t003_p000.exr", "light_specular/t011_p000.exr"};
	struct separate_opts o;
	struct set s;
	char in[300], out[2][300], pa[400], pb[400], msg[512];

	set_init(&s, 13, 9, 24);
	fill_random(&s);
	snprintf(in, sizeof(in), "%s/in-repro", root);
	write_set(&s, in);
	for (int split = 0; split < 2; split++) {
		for (int k = 0; k < 2; k++) {
			separate_opts_default(&o);
			o.split =
			        split ? SEPARATE_DICHROMATIC : SEPARATE_MINRGB;
			o.threads = k ? 3 : 1;
			o.band_rows = k ? 0 : 1;
			snprintf(out[k], sizeof(out[k]), "%s/out-repro%d", root,
			         k);
			CHECK_EQ(separate_run(in, out[k], &o, msg, sizeof(msg)),
			         OGM_OK);
		}
		for (size_t f = 0; f < sizeof(files) / sizeof(*files); f++) {
			if (!split && f == 2)
				continue; /* no body colour for min-RGB */
			snprintf(pa, sizeof(pa), "%s/%s", out[0], files[f]);
			snprintf(pb, sizeof(pb), "%s/%s", out[1], files[f]);
			CHECK(same_bytes(pa, pb));
		}
		check_rmtree(out[0]);
		check_rmtree(out[1]);
	}
	check_rmtree(in);
	set_free(&s);
}

static void test_edge(void)
{
	check_reproducible();
	struct separate_opts o;
	struct set s;
	char in[300], out[300], p[400];

	/* one direction: sd = 0, D empty -> all: diffuse = the sample */
	set_init(&s, 4, 3, 1);
	fill_random(&s);
	for (int split = 0; split < 2; split++) {
		separate_opts_default(&o);
		o.split = split ? SEPARATE_DICHROMATIC : SEPARATE_MINRGB;
		check_case(split ? "one-direction-dichromatic"
		                 : "one-direction",
		           &s, &o);
	}
	snprintf(in, sizeof(in), "%s/in-one", root);
	snprintf(out, sizeof(out), "%s/out-one", root);
	write_set(&s, in);
	separate_opts_default(&o);
	CHECK_EQ(run(&o, in, out), OGM_OK);
	snprintf(p, sizeof(p), "%s/light_diffuse.exr", out);
	{
		float *v = px(&s, 0, 5);
		float m = fminf(v[0], fminf(v[1], v[2]));
		CHECK(read_px(p, "Y", 5) == m);
		snprintf(p, sizeof(p), "%s/body_diffuse.exr", out);
		CHECK(read_px(p, "G", 5) == (float)((double)v[1] - m));
		snprintf(p, sizeof(p), "%s/light_specular/t000_p000.exr", out);
		CHECK(read_px(p, "Y", 5) == 0.0f);
	}
	check_rmtree(in);
	check_rmtree(out);
	set_free(&s);

	/* a constant pixel (sd = 0) and an all-zero pixel among others */
	set_init(&s, 5, 4, 12);
	fill_random(&s);
	for (int d = 0; d < s.n; d++) {
		float *c = px(&s, d, 7), *z = px(&s, d, 13);
		c[0] = 0.7f;
		c[1] = 0.35f;
		c[2] = 0.1f;
		z[0] = z[1] = z[2] = 0;
	}
	for (int variant = 0; variant < 3; variant++) {
		separate_opts_default(&o);
		if (variant == 1)
			o.split = SEPARATE_DICHROMATIC;
		if (variant == 2)
			o.threshold = SEPARATE_MEDIAN_MAD;
		check_case(variant == 0   ? "constant+zero"
		           : variant == 1 ? "constant+zero-dichromatic"
		                          : "constant+zero-median",
		           &s, &o);
	}
	snprintf(in, sizeof(in), "%s/in-const", root);
	snprintf(out, sizeof(out), "%s/out-const", root);
	write_set(&s, in);
	separate_opts_default(&o);
	CHECK_EQ(run(&o, in, out), OGM_OK);
	snprintf(p, sizeof(p), "%s/light_diffuse.exr", out);
	CHECK(read_px(p, "Y", 7) == 0.1f);
	CHECK(read_px(p, "Y", 13) == 0.0f);
	snprintf(p, sizeof(p), "%s/body_diffuse.exr", out);
	CHECK(read_px(p, "R", 7) == (float)(0.7f - 0.1f));
	CHECK(read_px(p, "B", 7) == 0.0f);
	CHECK(read_px(p, "G", 13) == 0.0f);
	for (int d = 0; d < s.n; d++) {
		char name[32];
		dataset_filename(name, sizeof(name), s.theta[d], s.phi[d]);
		snprintf(p, sizeof(p), "%s/body_specular/%s", out, name);
		CHECK(read_px(p, "R", 7) == 0.0f &&
		      read_px(p, "R", 13) == 0.0f);
		snprintf(p, sizeof(p), "%s/light_specular/%s", out, name);
		CHECK(read_px(p, "Y", 7) == 0.0f &&
		      read_px(p, "Y", 13) == 0.0f);
	}
	/* dichromatic on the constant pixel: body colour = its colour, so
	 * it is all body colour */
	check_rmtree(out);
	o.split = SEPARATE_DICHROMATIC;
	CHECK_EQ(run(&o, in, out), OGM_OK);
	snprintf(p, sizeof(p), "%s/light_diffuse.exr", out);
	CHECK(fabsf(read_px(p, "Y", 7)) < 1e-7f);
	snprintf(p, sizeof(p), "%s/body_diffuse.exr", out);
	CHECK(fabsf(read_px(p, "B", 7) - 0.1f) < 1e-6f);
	check_rmtree(in);
	check_rmtree(out);
	set_free(&s);
}

/* ---- bad input ---- */

static int count_entries(const char *dir)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	int n = 0;
	if (!d)
		return -1;
	while ((e = readdir(d)))
		if (e->d_name[0] != '.')
			n++;
	closedir(d);
	return n;
}

/* Runs separate on IN, expecting ERR and no output at all. */
/* separate_run with options o fails with err and a message holding
 * needle, and writes nothing. */
static void expect_fail_opts(const char *label, const char *in, int err,
                             const char *needle, const struct separate_opts *o)
{
	char out[300], msg[1024];
	int before = count_entries(root), got;

	snprintf(out, sizeof(out), "%s/out-bad", root);
	got = separate_run(in, out, o, msg, sizeof(msg));
	if (got != err || (needle && !strstr(msg, needle))) {
		fprintf(stderr, "%s: got %s '%s', expected %s with '%s'\n",
		        label, ogm_errname(got), msg, ogm_errname(err),
		        needle ? needle : "");
		check_failures++;
	} else {
		printf("  %-22s -> %s: %s\n", label, ogm_errname(got), msg);
	}
	CHECK(access(out, F_OK) != 0);         /* nothing at OUT */
	CHECK_EQ(count_entries(root), before); /* no temp dir left */
}

static void expect_fail(const char *label, const char *in, int err,
                        const char *needle)
{
	struct separate_opts o;

	separate_opts_default(&o);
	expect_fail_opts(label, in, err, needle, &o);
}

/* expect_fail for both colour splits and the envelope method, each with
 * the AVX2 and the baseline kernels (the tiles check the samples in the
 * split's own loop, the envelope in its gather). */
static void expect_fail_splits(const char *label, const char *in, int err,
                               const char *needle)
{
	static const char *const methods[] = {"paper", "dichromatic",
	                                      "envelope"};

	for (int i = 0; i < 6; i++) {
		struct separate_opts o;
		separate_opts_default(&o);
		CHECK_EQ(separate_method_set(&o, methods[i % 3]), OGM_OK);
		o.portable = i / 3;
		expect_fail_opts(label, in, err, needle, &o);
	}
}

static void write_csv_text(const char *dir, const char *text)
{
	char p[400];
	FILE *f;
	snprintf(p, sizeof(p), "%s/directions.csv", dir);
	f = fopen(p, "w");
	fputs(text, f);
	fclose(f);
}

/* Bad input: each refused with its code and a message naming the file
 * (and CSV line), before anything is written. */
static void bad_inputs(struct set *s, const char *in)
{
	char p[400];
	struct ogm_exr *img;

	/* missing file */
	write_set(s, in);
	snprintf(p, sizeof(p), "%s/t002_p000.exr", in);
	unlink(p);
	expect_fail("missing file", in, OGM_ERR_NOT_FOUND, "line 4");
	/* unreadable: a directory where a file should be */
	mkdir(p, 0755);
	expect_fail("unreadable file", in, OGM_ERR_IO, "t002_p000.exr");
	rmdir(p);
	/* not an EXR */
	write_csv_text(in, "theta_deg,phi_deg,file\n0,0,t000_p000.exr\n"
	                   "1,0,directions.csv\n");
	expect_fail("not an EXR", in, OGM_ERR_FORMAT, "directions.csv");
	check_rmtree(in);

	/* size mismatch */
	write_set(s, in);
	img = ogm_exr_new_rgb(6, 4, NULL, 0);
	snprintf(p, sizeof(p), "%s/t003_p000.exr", in);
	ogm_exr_write(img, p, NULL, 0);
	ogm_exr_free(img);
	expect_fail("size mismatch", in, OGM_ERR_FORMAT, "6x4");
	/* a channel missing */
	img = ogm_exr_new(6, 5, (const char *const[]){"Y"}, 1, NULL, 0);
	ogm_exr_write(img, p, NULL, 0);
	ogm_exr_free(img);
	expect_fail("no RGB", in, OGM_ERR_FORMAT, "'R'");
	/* NaN in the last file: found in the first pass, before output */
	img = ogm_exr_new_rgb(6, 5, NULL, 0);
	ogm_exr_plane(img, "G")[17] = NAN;
	ogm_exr_write(img, p, NULL, 0);
	expect_fail_splits("NaN pixel", in, OGM_ERR_RANGE, "x=5 y=2");
	ogm_exr_plane(img, "G")[17] = INFINITY;
	ogm_exr_write(img, p, NULL, 0);
	expect_fail_splits("Inf pixel", in, OGM_ERR_RANGE, "infinite");
	ogm_exr_free(img);
	check_rmtree(in);

	/* truncated pixel data (header fine): found while decoding */
	write_set(s, in);
	snprintf(p, sizeof(p), "%s/t003_p000.exr", in);
	{
		struct stat st;
		stat(p, &st);
		CHECK(truncate(p, st.st_size - 40) == 0);
	}
	expect_fail("truncated file", in, OGM_ERR_FORMAT, "t003_p000.exr");
	check_rmtree(in);

	/* malformed CSV, with its line number */
	write_set(s, in);
	write_csv_text(in, "theta_deg,phi_deg,file\n0,0,t000_p000.exr\n"
	                   "1,zero,t001_p000.exr\n");
	expect_fail("bad CSV number", in, OGM_ERR_PARSE, "directions.csv:3:");
	write_csv_text(in, "theta,phi,file\n");
	expect_fail("bad CSV header", in, OGM_ERR_PARSE, "directions.csv:1:");
	write_csv_text(in, "theta_deg,phi_deg,file\n0,0,t000_p000.exr\n"
	                   "0,0,t001_p000.exr\n");
	expect_fail("duplicate direction", in, OGM_ERR_PARSE,
	            "directions.csv:3:");
	snprintf(p, sizeof(p), "%s/directions.csv", in);
	unlink(p);
	expect_fail("no directions.csv", in, OGM_ERR_NOT_FOUND, NULL);
	expect_fail("no such IN", "/nonexistent/in", OGM_ERR_NOT_FOUND, NULL);
	check_rmtree(in);
}

/* OUT: a full one is refused and left untouched, an empty one or --force
 * is fine. */
static void bad_out(struct set *s, const char *in, const char *out)
{
	struct separate_opts o;
	char p[400], msg[512];

	write_set(s, in);
	mkdir(out, 0755);
	snprintf(p, sizeof(p), "%s/keep.txt", out);
	write_csv_text(out, "x");
	separate_opts_default(&o);
	CHECK_EQ(separate_run(in, out, &o, msg, sizeof(msg)), OGM_ERR_EXISTS);
	CHECK_EQ(count_entries(out), 1);
	/* --force replaces only an earlier output of separate (its marker),
	 * never a directory it did not write */
	o.overwrite = 1;
	CHECK_EQ(separate_run(in, out, &o, msg, sizeof(msg)), OGM_ERR_EXISTS);
	CHECK(strstr(msg, "was not written by `ogm separate`") != NULL);
	CHECK_EQ(count_entries(out), 1);
	/* an empty OUT is fine (4 outputs and summary.json) */
	check_rmtree(out);
	mkdir(out, 0755);
	o.overwrite = 0;
	CHECK_EQ(separate_run(in, out, &o, msg, sizeof(msg)), OGM_OK);
	CHECK_EQ(count_entries(out), 5);
	snprintf(p, sizeof(p), "%s/" OGM_OUTDIR_MARKER, out);
	CHECK_EQ(access(p, F_OK), 0);
	o.overwrite = 1;
	CHECK_EQ(separate_run(in, out, &o, msg, sizeof(msg)), OGM_OK);
	CHECK_EQ(count_entries(out), 5);
	check_rmtree(out);
}

/* Memory and file limits: a budget smaller than the smallest band and a
 * hard open-file limit below what the pass keeps open are refused before
 * anything is written, naming the limit; a soft limit below it is raised. */
static void bad_limits(const char *ogm, const char *in, const char *out)
{
	char p[400], cmd[1200];

	snprintf(p, sizeof(p), "%s/err.txt", root);
	snprintf(cmd, sizeof(cmd), "%s separate --mem-mb 1 %s %s 2>%s", ogm, in,
	         out, p);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 1);
	CHECK(file_has(p, "--mem-mb 1 is too little"));
	CHECK(access(out, F_OK) != 0);
	snprintf(cmd, sizeof(cmd),
	         "ulimit -n 30 && exec %s separate %s %s 2>%s", ogm, in, out,
	         p);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 1);
	CHECK(file_has(p, "RLIMIT_NOFILE"));
	CHECK(access(out, F_OK) != 0);
	/* 4 directions keep 4 + 11 files open: a soft limit of 30 is below
	 * the 79 asked for (3 N + 3 + 64) and is raised */
	snprintf(cmd, sizeof(cmd),
	         "ulimit -Sn 30 && exec %s -q separate %s %s 2>%s", ogm, in,
	         out, p);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 0);
	CHECK(access(out, F_OK) == 0);
	check_rmtree(out);
}

/* A budget that holds one band of one input chunk but not two: the run
 * goes without read-ahead (saying so) and writes the same bytes as with
 * the default budget. 40 inputs of 256 x 32 in ZIP chunks of 16 rows: a
 * band is 1.97 MB, so the smallest budget the refusal names (rounded up
 * to a MiB) holds one band and not two. */
static void one_band(const char *ogm)
{
	static const char *const files[] = {
	        "body_diffuse.exr", "light_diffuse.exr",
	        "body_specular/t003_p000.exr", "light_specular/t017_p000.exr"};
	struct set s;
	char in[300], out[2][300], p[400], pa[400], pb[400], cmd[1400];
	const char *need;
	int mb = 0;
	FILE *f;

	set_init(&s, 256, 32, 40);
	fill_random(&s);
	snprintf(in, sizeof(in), "%s/in-oneband", root);
	write_set(&s, in);
	snprintf(p, sizeof(p), "%s/err-oneband.txt", root);
	for (int k = 0; k < 2; k++)
		snprintf(out[k], sizeof(out[k]), "%s/out-oneband%d", root, k);
	snprintf(cmd, sizeof(cmd),
	         "%s separate --compression zip --mem-mb 1 %s %s 2>%s", ogm, in,
	         out[0], p);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 1);
	CHECK(access(out[0], F_OK) != 0);
	if ((f = fopen(p, "r"))) {
		char text[1024] = "";
		size_t n = fread(text, 1, sizeof(text) - 1, f);
		text[n] = 0;
		fclose(f);
		need = strstr(text, "needs ");
		if (!need || sscanf(need, "needs %d MiB", &mb) != 1)
			mb = 0;
	}
	CHECK(mb > 1);
	snprintf(cmd, sizeof(cmd),
	         "%s separate --compression zip --mem-mb %d %s %s 2>%s", ogm,
	         mb, in, out[0], p);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 0);
	CHECK(file_has(p, "no band is read ahead"));
	snprintf(cmd, sizeof(cmd), "%s -q separate --compression zip %s %s",
	         ogm, in, out[1]);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 0);
	for (size_t i = 0; i < sizeof(files) / sizeof(*files); i++) {
		snprintf(pa, sizeof(pa), "%s/%s", out[0], files[i]);
		snprintf(pb, sizeof(pb), "%s/%s", out[1], files[i]);
		CHECK(same_bytes(pa, pb));
	}
	for (int k = 0; k < 2; k++)
		check_rmtree(out[k]);
	check_rmtree(in);
	set_free(&s);
}

/* The command line: exit statuses and the message. */
static void bad_cli(const char *ogm, const char *in, const char *out)
{
	char p[400], cmd[1200];

	snprintf(cmd, sizeof(cmd), "%s separate --k x %s %s 2>/dev/null", ogm,
	         in, out);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 2);
	snprintf(cmd, sizeof(cmd), "%s separate %s 2>/dev/null", ogm, in);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 2);
	snprintf(cmd, sizeof(cmd), "%s separate %s/nope %s 2>/dev/null", ogm,
	         in, out);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 1);
	CHECK(access(out, F_OK) != 0);
	snprintf(cmd, sizeof(cmd),
	         "%s -q separate --color-split dichromatic %s %s", ogm, in,
	         out);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 0);
	snprintf(p, sizeof(p), "%s/body_color.exr", out);
	CHECK(access(p, F_OK) == 0);
	check_rmtree(out);
	/* the output codec: named in the header, summary and error */
	snprintf(cmd, sizeof(cmd),
	         "%s separate --compression dwaa %s %s 2>%s/err.txt", ogm, in,
	         out, root);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 2);
	snprintf(p, sizeof(p), "%s/err.txt", root);
	CHECK(file_has(p, "unknown compression 'dwaa'"));
	CHECK(access(out, F_OK) != 0);
	snprintf(cmd, sizeof(cmd), "%s -q separate --compression zip %s %s",
	         ogm, in, out);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 0);
	{
		char d[350];
		snprintf(d, sizeof(d), "%s/light_specular", out);
		first_in(d, p, sizeof(p));
		CHECK_EQ(file_compression(p), OGM_EXR_ZIP);
	}
	snprintf(p, sizeof(p), "%s/summary.json", out);
	CHECK(file_has(p, "\"output_compression\": \"zip\""));
	check_rmtree(out);
	bad_limits(ogm, in, out);
}

static void test_bad(const char *ogm)
{
	struct set s;
	char in[300], out[300];

	set_init(&s, 6, 5, 4);
	fill_random(&s);
	snprintf(in, sizeof(in), "%s/in-bad", root);
	snprintf(out, sizeof(out), "%s/out-full", root);
	bad_inputs(&s, in);
	bad_out(&s, in, out);
	if (ogm) {
		bad_cli(ogm, in, out);
		one_band(ogm);
	}
	check_rmtree(in);
	set_free(&s);
}

/* ---- median and MAD against qsort ---- */

static double sorted_median(double *a, int n)
{
	qsort(a, (size_t)n, sizeof(*a), cmp_double);
	return n % 2 ? a[n / 2] : 0.5 * (a[n / 2 - 1] + a[n / 2]);
}

/* sepmath_median_mad (the vectorised partitions where the CPU has AVX2,
 * and every fifth array the scalar selections, as without it) equals the
 * median and MAD of the sorted values, for n = 1..1400 and data with many
 * equal values, signed zeros and outliers; a NaN gives what the scalar
 * selections give. */
static void test_median(void)
{
	enum { MAXN = 1400 };
	double *s = malloc(MAXN * sizeof(double)),
	       *t = malloc(MAXN * sizeof(double));
	double *tmp = malloc(2 * MAXN * sizeof(double));
	int bad = 0, avx2 = sepmath_cpu_avx2();

	for (int it = 0; it < 6000; it++) {
		int n = 1 + (int)(urand() * (it % 3 ? MAXN : 80)),
		    kind = it % 4;
		double m, mad, m2, mad2;
		for (int i = 0; i < n; i++) {
			double x = 1 + 0.1 * (urand() + urand() - 1);
			x += urand() < 0.1 ? 5 * urand() : 0;
			if (kind == 1)
				x = floor(x * 8) / 8;
			if (kind == 2)
				x = (double)(int)(urand() * 3);
			if (kind == 3)
				x = (urand() < 0.5 ? -1 : 1) *
				    floor(urand() * 4) * 0.5;
			s[i] = x;
		}
		sepmath_median_mad(s, n, tmp, it % 5 ? avx2 : 0, &m, &mad);
		memcpy(t, s, (size_t)n * sizeof(*s));
		m2 = sorted_median(t, n);
		for (int i = 0; i < n; i++)
			t[i] = fabs(s[i] - m2);
		mad2 = sorted_median(t, n);
		bad += !(m == m2) || !(mad == mad2);
	}
	CHECK_EQ(bad, 0);
	for (int i = 0; i < 300; i++)
		s[i] = i % 7;
	s[150] = NAN;
	{
		double m, mad, ms;
		sepmath_median_mad(s, 300, tmp, avx2, &m, &mad);
		memcpy(t, s, 300 * sizeof(*s));
		ms = sepmath_median(t, 300);
		CHECK(m == ms || (isnan(m) && isnan(ms)));
	}
	printf("  median and MAD: 6000 arrays compared (AVX2: %s)\n",
	       avx2 ? "yes" : "no");
	free(s);
	free(t);
	free(tmp);
}

int main(int argc, char **argv)
{
	const char *mode = argc > 1 ? argv[1] : "reference";

	setenv("OGM_NO_FSYNC", "1", 1); /* many small files */
	if (check_tmpdir(root, sizeof(root), "test_separate"))
		return check_report();
	if (!strcmp(mode, "reference"))
		test_reference();
	else if (!strcmp(mode, "identity"))
		test_identity();
	else if (!strcmp(mode, "edge"))
		test_edge();
	else if (!strcmp(mode, "median"))
		test_median();
	else if (!strcmp(mode, "bad"))
		test_bad(argc > 2 ? argv[2] : NULL);
	else
		return 2;
	if (!check_failures)
		check_rmtree(root);
	return check_report();
}
