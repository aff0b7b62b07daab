/* evaluate.c - separation vs polarization vs truth (see evaluate.h)
 *
 * One streaming pass: for each direction the readpool decodes, in order,
 * the crossed image, the parallel (or unpolarized) image, our two specular
 * images and, with --truth, the truth's two; the statistics are
 * accumulated in that fixed order, so results are reproducible bit for
 * bit. Memory: O(W x H) maps, independent of the number of directions.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "files/dataset.h" // dataset_*
#include "process/evaluate.h"
#include "common/errmsg.h"  // ogm_errmsg_set
#include "common/digest.h"  // ogm_digest_free
#include "common/exr.h"     // ogm_exr_*
#include "util/log.h"       // log_info
#include "files/manifest.h" // manifest_json_write
#include "ogm_err.h"
#include "common/outdir.h"  // ogm_outdir_*
#include "files/readpool.h" // readpool_*
#include "common/version.h" // OGM_VERSION

static const char *const rgb_names[] = {"R", "G", "B"};
static const char *const y_names[] = {"Y"};

/* Running comparison of an estimate x with a reference y (Welford
 * co-moments: stable for ~1e9 samples). */
struct cmp {
	double n, mx, my, m2x, m2y, cxy, se; /* se: sum of (x - y)^2 */
};

static void cmp_add(struct cmp *c, double x, double y)
{
	double dx, dy;

	c->n += 1;
	dx = x - c->mx;
	dy = y - c->my;
	c->mx += dx / c->n;
	c->my += dy / c->n;
	c->m2x += dx * (x - c->mx);
	c->m2y += dy * (y - c->my);
	c->cxy += dx * (y - c->my);
	c->se += (x - y) * (x - y);
}

static json_t *cmp_json(const struct cmp *c)
{
	double corr = (c->m2x > 0 && c->m2y > 0)
	                      ? c->cxy / sqrt(c->m2x * c->m2y)
	                      : NAN;
	json_t *o = json_pack("{s:f, s:f, s:f, s:f, s:f, s:I}", "mean", c->mx,
	                      "mean_reference", c->my, "bias", c->mx - c->my,
	                      "rmse", c->n > 0 ? sqrt(c->se / c->n) : 0.0,
	                      "relative_mean_error",
	                      c->my != 0 ? (c->mx - c->my) / c->my : 0.0,
	                      "samples", (json_int_t)c->n);
	/* RMSE over the RMS of the reference: the score of a component
	 * against truth (null for a reference that is zero everywhere) */
	double rms_ref = c->n > 0 ? sqrt(c->m2y / c->n + c->my * c->my) : 0;
	json_object_set_new(o, "rms_reference", json_real(rms_ref));
	json_object_set_new(o, "relative_rmse",
	                    rms_ref > 0
	                            ? json_real(sqrt(c->se / c->n) / rms_ref)
	                            : json_null());
	json_object_set_new(o, "correlation",
	                    isfinite(corr) ? json_real(corr) : json_null());
	return o;
}

/* Per-direction Table 3 entries: pixel means of the channel mean. */
struct dir_row {
	double theta, phi;
	double d_ours, s_ours, d_pol, s_pol;
	double d_true, s_true; /* with truth */
};

struct ectx {
	const struct evaluate_opts *o;
	struct dataset *cr, *par, *smp; /* par or smp NULL */
	int n, w, h, have_truth;
	size_t np;
	const char **paths; /* n * per files, in consumption order */
	char **owned;       /* the strings of paths we built */
	/* n * per: the dataset files' checks against their manifest (NULL
	 * for separation outputs, --no-verify, or data without one) */
	struct ogm_digest **checks;
	int per; /* files per direction */
	float *bd[3], *ld, *tbd[3], *tld;
	/* maps (np each, per channel) */
	double *derr[3], *serr[3], *sse[3], *terr_o[3], *terr_p[3];
	struct cmp diffuse, specular;   /* ours vs pol */
	struct cmp t_ours[6], t_pol[2]; /* vs truth */
	struct cmp t_ch[4][3]; /* per channel: bd, bs, diffuse, specular */
	struct dir_row *rows;
	char *msg;
	size_t len;
};

enum { T_BD, T_LD, T_BS, T_LS, T_DIFF, T_SPEC };
static const char *const t_names[] = {"body_diffuse",  "light_diffuse",
                                      "body_specular", "light_specular",
                                      "diffuse",       "specular"};

/* The message into the caller's buffer; returns err. */
#define efail(c, err, ...)                                                     \
	ogm_errmsg_set((c)->msg, (c)->len, (err), __VA_ARGS__)

void evaluate_opts_default(struct evaluate_opts *o)
{
	memset(o, 0, sizeof(*o));
	o->theta_deg = 15;
	o->phi_deg = 180;
}

static char *path2(const char *a, const char *b, const char *c)
{
	size_t n = strlen(a) + strlen(b) + (c ? strlen(c) : 0) + 3;
	char *p = malloc(n);
	if (p) {
		if (c)
			snprintf(p, n, "%s/%s/%s", a, b, c);
		else
			snprintf(p, n, "%s/%s", a, b);
	}
	return p;
}

/* Reads a whole-image plane set (diffuse images), checking the layout. */
static int read_planes(struct ectx *c, const char *dir, const char *name,
                       int nch, float **planes)
{
	char *p = path2(dir, name, NULL);
	struct ogm_exr *img = NULL;
	int err;

	if (!p)
		return efail(c, OGM_ERR_NOMEM, "out of memory");
	err = ogm_exr_read(p, &img, c->msg, c->len);
	if (!err)
		err = ogm_exr_check_layout(img, p, c->w, c->h,
		                           nch == 3 ? rgb_names : y_names, nch,
		                           c->msg, c->len);
	if (!err)
		err = ogm_exr_check_finite(img, p, c->msg, c->len);
	free(p);
	if (err) {
		ogm_exr_free(img);
		return err;
	}
	for (int k = 0; k < nch; k++) {
		planes[k] = malloc(c->np * sizeof(float));
		if (!planes[k]) {
			ogm_exr_free(img);
			return efail(c, OGM_ERR_NOMEM, "out of memory");
		}
		memcpy(planes[k],
		       ogm_exr_plane(img, nch == 3 ? rgb_names[k] : "Y"),
		       c->np * sizeof(float));
	}
	ogm_exr_free(img);
	return OGM_OK;
}

static int open_pass(struct ectx *c, const char *dir, const char *pass,
                     struct dataset **ds)
{
	char why[PATH_MAX + 256];
	int err = dir ? dataset_read_dir(dir, ds, why, sizeof(why))
	              : dataset_open(c->o->dataset, pass, ds, why, sizeof(why));
	if (!err && !c->o->no_verify)
		err = dataset_attach_manifest(*ds, why, sizeof(why));
	if (err)
		return efail(c, err, "%s pass: %s", pass, why);
	return OGM_OK;
}

/* Builds the per-direction file list and checks every header. */
static int setup(struct ectx *c)
{
	const struct evaluate_opts *o = c->o;
	int err, k = 0;

	if ((err = open_pass(c, o->crossed, "crossed", &c->cr)))
		return err;
	if (o->parallel || (!o->sample && o->dataset)) {
		err = open_pass(c, o->parallel, "parallel", &c->par);
		if (err && (o->parallel || err != OGM_ERR_NOT_FOUND))
			return err;
		if (err)
			c->par = NULL;
	}
	if (!c->par && (err = open_pass(c, o->sample, "sample", &c->smp))) {
		char why[512];
		snprintf(why, sizeof(why), "%s", c->msg);
		return efail(c, err,
		             "%s (need a parallel or an unpolarized pass)",
		             why);
	}
	c->n = dataset_count(c->cr);
	c->have_truth = o->truth != NULL;
	c->per = 4 + 2 * c->have_truth;
	c->paths = calloc((size_t)c->n * (size_t)c->per, sizeof(*c->paths));
	c->owned = calloc((size_t)c->n * (size_t)c->per, sizeof(*c->owned));
	c->checks = calloc((size_t)c->n * (size_t)c->per, sizeof(*c->checks));
	c->rows = calloc((size_t)c->n, sizeof(*c->rows));
	if (!c->paths || !c->owned || !c->checks || !c->rows)
		return efail(c, OGM_ERR_NOMEM, "out of memory");
	for (int d = 0; d < c->n; d++) {
		const struct ogm_direction *r = dataset_at(c->cr, d);
		const struct dataset *other = c->par ? c->par : c->smp;
		int j = dataset_find(other, r->theta_deg, r->phi_deg);
		if (j < 0)
			return efail(c, OGM_ERR_NOT_FOUND,
			             "direction (%g, %g) of the crossed pass "
			             "(%s line %d) is missing from the %s pass",
			             r->theta_deg, r->phi_deg, DATASET_CSV,
			             r->line, c->par ? "parallel" : "sample");
		c->rows[d].theta = r->theta_deg;
		c->rows[d].phi = r->phi_deg;
		if ((err = dataset_check(c->cr, d, &c->checks[k], c->msg,
		                         c->len)))
			return err;
		c->paths[k++] = r->path;
		if ((err = dataset_check(other, j, &c->checks[k], c->msg,
		                         c->len)))
			return err;
		c->paths[k++] = dataset_at(other, j)->path;
		for (int t = 0; t < 1 + c->have_truth; t++) {
			const char *base = t ? o->truth : o->separated;
			for (int s = 0; s < 2; s++) {
				char *p = path2(base,
				                s ? "light_specular"
				                  : "body_specular",
				                r->base);
				if (!p)
					return efail(c, OGM_ERR_NOMEM,
					             "out of memory");
				c->owned[k] = p;
				c->paths[k++] = p;
			}
		}
	}
	/* every header before any work: sizes and channels */
	for (int i = 0; i < c->n * c->per; i++) {
		struct ogm_exr *h = NULL;
		int slot = i % c->per;
		int grey = slot >= 2 && (slot % 2) == 1;
		err = ogm_exr_read_header(c->paths[i], &h, c->msg, c->len);
		if (!err && i == 0) {
			c->w = ogm_exr_width(h);
			c->h = ogm_exr_height(h);
		}
		if (!err)
			err = ogm_exr_check_layout(h, c->paths[i], c->w, c->h,
			                           grey ? y_names : rgb_names,
			                           grey ? 1 : 3, c->msg,
			                           c->len);
		ogm_exr_free(h);
		if (err)
			return err;
	}
	c->np = (size_t)c->w * (size_t)c->h;
	if ((err = read_planes(c, o->separated, "body_diffuse.exr", 3,
	                       c->bd)) ||
	    (err = read_planes(c, o->separated, "light_diffuse.exr", 1,
	                       &c->ld)))
		return err;
	if (c->have_truth &&
	    ((err = read_planes(c, o->truth, "body_diffuse.exr", 3, c->tbd)) ||
	     (err = read_planes(c, o->truth, "light_diffuse.exr", 1, &c->tld))))
		return err;
	for (int k2 = 0; k2 < 3; k2++) {
		c->derr[k2] = calloc(c->np, sizeof(double));
		c->serr[k2] = calloc(c->np, sizeof(double));
		c->sse[k2] = calloc(c->np, sizeof(double));
		c->terr_o[k2] = calloc(c->np, sizeof(double));
		c->terr_p[k2] = calloc(c->np, sizeof(double));
		if (!c->derr[k2] || !c->serr[k2] || !c->sse[k2] ||
		    !c->terr_o[k2] || !c->terr_p[k2])
			return efail(c, OGM_ERR_NOMEM, "out of memory");
	}
	return OGM_OK;
}

/* One direction's images: crossed, other, bs, ls[, tbs, tls]. */
static void accumulate(struct ectx *c, int d, struct ogm_exr **img)
{
	const float *cr[3], *ot[3], *bs[3], *ls, *tbs[3] = {0}, *tls = NULL;
	struct dir_row *row = &c->rows[d];
	double acc[6] = {0};

	for (int k = 0; k < 3; k++) {
		cr[k] = ogm_exr_plane(img[0], rgb_names[k]);
		ot[k] = ogm_exr_plane(img[1], rgb_names[k]);
		bs[k] = ogm_exr_plane(img[2], rgb_names[k]);
		if (c->have_truth)
			tbs[k] = ogm_exr_plane(img[4], rgb_names[k]);
	}
	ls = ogm_exr_plane(img[3], "Y");
	if (c->have_truth)
		tls = ogm_exr_plane(img[5], "Y");
	for (size_t i = 0; i < c->np; i++) {
		for (int k = 0; k < 3; k++) {
			double dp = cr[k][i];
			double sp = c->par ? 0.5 * ((double)ot[k][i] - cr[k][i])
			                   : (double)ot[k][i] - cr[k][i];
			double dour = (double)c->bd[k][i] + c->ld[i];
			double sour = (double)bs[k][i] + ls[i];
			cmp_add(&c->diffuse, dour, dp);
			cmp_add(&c->specular, sour, sp);
			c->derr[k][i] += dour - dp;
			c->serr[k][i] += sour - sp;
			c->sse[k][i] += (sour - sp) * (sour - sp);
			acc[0] += dour;
			acc[1] += sour;
			acc[2] += dp;
			acc[3] += sp;
			if (c->have_truth) {
				double dt = (double)c->tbd[k][i] + c->tld[i];
				double st = (double)tbs[k][i] + tls[i];
				cmp_add(&c->t_ours[T_BS], bs[k][i], tbs[k][i]);
				cmp_add(&c->t_ours[T_SPEC], sour, st);
				cmp_add(&c->t_ch[1][k], bs[k][i], tbs[k][i]);
				cmp_add(&c->t_ch[3][k], sour, st);
				cmp_add(&c->t_pol[1], sp, st);
				cmp_add(&c->t_pol[0], dp, dt);
				c->terr_p[k][i] += dp - dt;
				acc[4] += dt;
				acc[5] += st;
			}
		}
		if (c->have_truth)
			cmp_add(&c->t_ours[T_LS], ls[i], tls[i]);
	}
	row->d_ours = acc[0] / (3.0 * (double)c->np);
	row->s_ours = acc[1] / (3.0 * (double)c->np);
	row->d_pol = acc[2] / (3.0 * (double)c->np);
	row->s_pol = acc[3] / (3.0 * (double)c->np);
	row->d_true = acc[4] / (3.0 * (double)c->np);
	row->s_true = acc[5] / (3.0 * (double)c->np);
}

static int stream(struct ectx *c)
{
	struct readpool *pool;
	struct ogm_exr *img[6] = {0};
	int err, total = c->n * c->per;

	err = readpool_new(c->paths, c->checks, total, 0, -1, c->o->threads, 0,
	                   &pool, c->msg, c->len);
	if (err)
		return err;
	for (int d = 0; d < c->n && !err; d++) {
		for (int s = 0; s < c->per && !err; s++) {
			err = readpool_next(pool, &img[s], c->msg, c->len);
			if (!err)
				err = ogm_exr_check_finite(
				        img[s], c->paths[d * c->per + s],
				        c->msg, c->len);
			if (!err && (ogm_exr_width(img[s]) != c->w ||
			             ogm_exr_height(img[s]) != c->h))
				err = efail(c, OGM_ERR_FORMAT,
				            "%s changed size while reading",
				            c->paths[d * c->per + s]);
		}
		if (!err)
			accumulate(c, d, img);
		if (!err && c->o->progress)
			c->o->progress(c->o->progress_ctx, (unsigned)d + 1,
			               (unsigned)c->n);
		for (int s = 0; s < c->per; s++) {
			ogm_exr_free(img[s]);
			img[s] = NULL;
		}
	}
	readpool_free(pool);
	if (err)
		return err;
	/* direction-independent comparisons */
	if (c->have_truth)
		for (size_t i = 0; i < c->np; i++) {
			for (int k = 0; k < 3; k++) {
				double dour = (double)c->bd[k][i] + c->ld[i];
				double dt = (double)c->tbd[k][i] + c->tld[i];
				cmp_add(&c->t_ours[T_BD], c->bd[k][i],
				        c->tbd[k][i]);
				cmp_add(&c->t_ours[T_DIFF], dour, dt);
				cmp_add(&c->t_ch[0][k], c->bd[k][i],
				        c->tbd[k][i]);
				cmp_add(&c->t_ch[2][k], dour, dt);
				c->terr_o[k][i] = dour - dt;
			}
			cmp_add(&c->t_ours[T_LD], c->ld[i], c->tld[i]);
		}
	return OGM_OK;
}

static int write_map(struct ectx *c, const char *tmp, const char *name,
                     double *const m[3], double scale, int sqrt_it,
                     const char *what)
{
	struct ogm_exr *img = ogm_exr_new(c->w, c->h, rgb_names, 3, NULL, 0);
	char *p = path2(tmp, "maps", name);
	int err;

	if (!img || !p) {
		ogm_exr_free(img);
		free(p);
		return efail(c, OGM_ERR_NOMEM, "out of memory");
	}
	for (int k = 0; k < 3; k++) {
		float *o = ogm_exr_plane(img, rgb_names[k]);
		for (size_t i = 0; i < c->np; i++) {
			double v = m[k][i] * scale;
			o[i] = (float)(sqrt_it ? sqrt(v) : v);
		}
	}
	err = ogm_exr_set_string(img, OGM_EXR_ATTR_UNITS, "reflectance factor",
	                         c->msg, c->len);
	if (!err)
		err = ogm_exr_set_string(img, "ogm:quantity", what, c->msg,
		                         c->len);
	if (!err)
		err = ogm_exr_set_chroma(img, &ogm_exr_chroma_rec709, c->msg,
		                         c->len);
	if (!err)
		err = ogm_exr_write_unsynced(img, p, c->msg, c->len);
	ogm_exr_free(img);
	free(p);
	return err;
}

static int find_row(const struct ectx *c, double theta, double phi)
{
	return dataset_find(c->cr, theta, phi);
}

/* Table 3 over all directions: the means of ours (diffuse, specular),
 * polarized and truth, in that order. */
static void table3_means(const struct ectx *c, double t3[6])
{
	memset(t3, 0, 6 * sizeof(*t3));
	for (int d = 0; d < c->n; d++) {
		const struct dir_row *w = &c->rows[d];
		t3[0] += w->d_ours / c->n;
		t3[1] += w->s_ours / c->n;
		t3[2] += w->d_pol / c->n;
		t3[3] += w->s_pol / c->n;
		t3[4] += w->d_true / c->n;
		t3[5] += w->s_true / c->n;
	}
}

/* "per_direction" of evaluation.json. */
static json_t *per_direction_json(const struct ectx *c)
{
	json_t *rows = json_array();

	for (int d = 0; d < c->n; d++) {
		const struct dir_row *w = &c->rows[d];
		json_array_append_new(
		        rows,
		        json_pack("{s:f, s:f, s:f, s:f, s:f, s:f}", "theta_deg",
		                  w->theta, "phi_deg", w->phi, "diffuse_ours",
		                  w->d_ours, "specular_ours", w->s_ours,
		                  "diffuse_pol", w->d_pol, "specular_pol",
		                  w->s_pol));
		if (c->have_truth) {
			json_t *o = json_array_get(rows, (size_t)d);
			json_object_set_new(o, "diffuse_true",
			                    json_real(w->d_true));
			json_object_set_new(o, "specular_true",
			                    json_real(w->s_true));
		}
	}
	return rows;
}

/* "at_direction": Table 3 at row r (null when the direction is not in
 * the input, r < 0). */
static json_t *at_direction_json(const struct ectx *c, int r)
{
	const struct dir_row *w;
	json_t *at;

	if (r < 0)
		return json_null();
	w = &c->rows[r];
	at = json_pack("{s:f, s:f, s:{s:f, s:f}, s:{s:f, s:f}}", "theta_deg",
	               w->theta, "phi_deg", w->phi, "ours", "diffuse",
	               w->d_ours, "specular", w->s_ours, "polarized", "diffuse",
	               w->d_pol, "specular", w->s_pol);
	if (c->have_truth)
		json_object_set_new(at, "truth",
		                    json_pack("{s:f, s:f}", "diffuse",
		                              w->d_true, "specular",
		                              w->s_true));
	return at;
}

/* "ours_per_channel": the RGB components (and sums) per channel. */
static json_t *per_channel_json(const struct ectx *c)
{
	static const int comp[4] = {T_BD, T_BS, T_DIFF, T_SPEC};
	json_t *o = json_object();

	for (int j = 0; j < 4; j++) {
		json_t *ch = json_object();
		for (int k = 0; k < 3; k++)
			json_object_set_new(ch, rgb_names[k],
			                    cmp_json(&c->t_ch[j][k]));
		json_object_set_new(o, t_names[comp[j]], ch);
	}
	return o;
}

/* "truth": both methods scored against the ground truth. */
static json_t *truth_json(const struct ectx *c, const double t3[6])
{
	json_t *t = json_object(), *to = json_object(), *tp = json_object();

	for (int k = 0; k < 6; k++)
		json_object_set_new(to, t_names[k], cmp_json(&c->t_ours[k]));
	json_object_set_new(tp, "diffuse", cmp_json(&c->t_pol[0]));
	json_object_set_new(tp, "specular", cmp_json(&c->t_pol[1]));
	json_object_set_new(t, "ours", to);
	json_object_set_new(t, "polarized", tp);
	json_object_set_new(t, "ours_per_channel", per_channel_json(c));
	json_object_set_new(
	        t, "table3",
	        json_pack("{s:f, s:f}", "diffuse", t3[4], "specular", t3[5]));
	json_object_set_new(t, "dir", json_string(c->o->truth));
	return t;
}

static int write_json(struct ectx *c, const char *tmp, const double t3[6],
                      int r)
{
	json_t *root, *rows = per_direction_json(c),
	              *at = at_direction_json(c, r);
	char *p;
	int err;

	root = json_pack(
	        "{s:s, s:{s:s, s:s, s:s}, s:{s:s, s:s, s:s, s:i, s:i, s:i}, "
	        "s:{s:s, s:{s:f, s:f}, s:{s:f, s:f}, s:o}, s:o, s:o, s:o}",
	        "generator", "ogm evaluate", "software", "name", "ogm",
	        "version", OGM_VERSION, "build", OGM_VERSION_BUILD, "input",
	        "separated", c->o->separated, "crossed", dataset_dir(c->cr),
	        "specular_pol",
	        c->par ? "(parallel - crossed) / 2" : "sample - crossed",
	        "directions", c->n, "width", c->w, "height", c->h, "table3",
	        "definition",
	        "mean over all pixels and directions of (R+G+B)/3", "ours",
	        "diffuse", t3[0], "specular", t3[1], "polarized", "diffuse",
	        t3[2], "specular", t3[3], "at_direction", at, "diffuse",
	        cmp_json(&c->diffuse), "specular", cmp_json(&c->specular),
	        "per_direction", rows);
	if (!root)
		return efail(c, OGM_ERR_NOMEM, "cannot build evaluation.json");
	if (c->have_truth)
		json_object_set_new(root, "truth", truth_json(c, t3));
	p = path2(tmp, "evaluation.json", NULL);
	if (!p)
		err = efail(c, OGM_ERR_NOMEM, "out of memory");
	else
		err = manifest_json_write(root, p, c->msg, c->len);
	free(p);
	json_decref(root);
	return err;
}

static int write_table3(struct ectx *c, const char *tmp, const double t3[6],
                        int r)
{
	char *p = path2(tmp, "table3.csv", NULL);
	FILE *f;
	int err;

	if (!p)
		return efail(c, OGM_ERR_NOMEM, "out of memory");
	f = fopen(p, "w");
	if (!f) {
		free(p);
		return efail(c, OGM_ERR_IO, "table3.csv: %s", strerror(errno));
	}
	fprintf(f, "method,direction,diffuse,specular\n");
	fprintf(f, "ours,all,%.9g,%.9g\n", t3[0], t3[1]);
	fprintf(f, "polarized,all,%.9g,%.9g\n", t3[2], t3[3]);
	if (c->have_truth)
		fprintf(f, "truth,all,%.9g,%.9g\n", t3[4], t3[5]);
	if (r >= 0) {
		const struct dir_row *w = &c->rows[r];
		fprintf(f, "ours,t%g_p%g,%.9g,%.9g\n", w->theta, w->phi,
		        w->d_ours, w->s_ours);
		fprintf(f, "polarized,t%g_p%g,%.9g,%.9g\n", w->theta, w->phi,
		        w->d_pol, w->s_pol);
		if (c->have_truth)
			fprintf(f, "truth,t%g_p%g,%.9g,%.9g\n", w->theta,
			        w->phi, w->d_true, w->s_true);
	}
	err = fclose(f) ? efail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno))
	                : OGM_OK;
	free(p);
	return err;
}

static int write_maps(struct ectx *c, const char *tmp)
{
	int err;

	if ((err = write_map(c, tmp, "diffuse_error.exr", c->derr, 1.0 / c->n,
	                     0,
	                     "mean over directions of diffuse_ours - "
	                     "diffuse_pol")) ||
	    (err = write_map(c, tmp, "specular_error.exr", c->serr, 1.0 / c->n,
	                     0,
	                     "mean over directions of specular_ours - "
	                     "specular_pol")) ||
	    (err = write_map(c, tmp, "specular_rmse.exr", c->sse, 1.0 / c->n, 1,
	                     "RMS over directions of specular_ours - "
	                     "specular_pol")))
		return err;
	if (c->have_truth &&
	    ((err = write_map(c, tmp, "truth_diffuse_error_ours.exr", c->terr_o,
	                      1.0, 0, "diffuse_ours - diffuse_true")) ||
	     (err = write_map(c, tmp, "truth_diffuse_error_pol.exr", c->terr_p,
	                      1.0 / c->n, 0,
	                      "mean over directions of diffuse_pol - "
	                      "diffuse_true"))))
		return err;
	return OGM_OK;
}

static int write_results(struct ectx *c, const char *tmp)
{
	int r = find_row(c, c->o->theta_deg, c->o->phi_deg), err;
	double t3[6];

	table3_means(c, t3);
	if ((err = write_json(c, tmp, t3, r)) ||
	    (err = write_table3(c, tmp, t3, r)) || (err = write_maps(c, tmp)))
		return err;
	log_info("evaluate: Table 3 ours %.6g / %.6g, polarized %.6g / %.6g "
	         "(diffuse / specular)",
	         t3[0], t3[1], t3[2], t3[3]);
	return OGM_OK;
}

static void free_ectx(struct ectx *c)
{
	dataset_free(c->cr);
	dataset_free(c->par);
	dataset_free(c->smp);
	for (int i = 0; c->owned && i < c->n * c->per; i++)
		free(c->owned[i]);
	free(c->owned);
	for (int i = 0; c->checks && i < c->n * c->per; i++)
		ogm_digest_free(c->checks[i]);
	free(c->checks);
	free((void *)c->paths);
	free(c->rows);
	for (int k = 0; k < 3; k++) {
		free(c->bd[k]);
		free(c->tbd[k]);
		free(c->derr[k]);
		free(c->serr[k]);
		free(c->sse[k]);
		free(c->terr_o[k]);
		free(c->terr_p[k]);
	}
	free(c->ld);
	free(c->tld);
}

int evaluate_run(const struct evaluate_opts *o, const char *out, char *msg,
                 size_t len)
{
	static const char *const subdirs[] = {"maps", NULL};
	char dummy[8];
	struct ectx c = {.o = o,
	                 .msg = msg ? msg : dummy,
	                 .len = msg ? len : sizeof(dummy)};
	struct ogm_outdir od;
	int err;

	c.msg[0] = 0;
	if (!o->separated || (!o->dataset && !o->crossed))
		return efail(&c, OGM_ERR_INVAL,
		             "need the separated output and a dataset or "
		             "--crossed");
	const char *const inputs[] = {o->separated, o->dataset, o->crossed,
	                              o->parallel,  o->sample,  o->truth};
	if ((err = ogm_outdir_check(&od, "evaluate", out, inputs, 6,
	                            o->overwrite, c.msg, c.len)))
		return err;
	if (!(err = setup(&c)) && !(err = stream(&c)) &&
	    !(err = ogm_outdir_create(&od, subdirs, c.msg, c.len)) &&
	    !(err = write_results(&c, od.tmp)))
		err = ogm_outdir_commit(&od, c.msg, c.len);
	ogm_outdir_abort(&od);
	free_ectx(&c);
	return err;
}
