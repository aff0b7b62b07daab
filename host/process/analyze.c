/* analyze.c - Table 2, Fig. 3, 6, 7 (see analyze.h)
 *
 * Reads only what each figure needs: the rows of the regions (ogm_exr_
 * read_rows decodes just their chunks) and, for Fig. 3, one row of every
 * input, decoded in parallel by a readpool.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "process/analyze.h"
#include "files/dataset.h"  // dataset_*
#include "common/errmsg.h"  // ogm_errmsg_set
#include "common/exr.h"     // ogm_exr_*
#include "util/log.h"       // log_info
#include "files/manifest.h" // manifest_json_write
#include "ogm_err.h"
#include "common/outdir.h"    // ogm_outdir_*
#include "util/path.h"        // path_join
#include "process/plot.h"     // plot_*
#include "files/readpool.h"   // readpool_*
#include "process/separate.h" // separate_pixel, opts
#include "common/version.h"   // OGM_VERSION

static const char *const rgb_names[] = {"R", "G", "B"};

struct actx {
	const struct analyze_opts *o;
	struct dataset *ds;
	/* per input direction, checked against IN's manifest as its rows
	 * are read and finished before the output is committed (NULL:
	 * --no-verify or no manifest) */
	struct ogm_digest **checks;
	struct separate_opts sep; /* the separation that was run */
	int w, h;
	struct analyze_region t2, fr;
	int px, py;
	char *msg;
	size_t len;
	json_t *root;
};

/* The message into the caller's buffer; returns err. */
#define afail(c, err, ...)                                                     \
	ogm_errmsg_set((c)->msg, (c)->len, (err), __VA_ARGS__)

void analyze_opts_default(struct analyze_opts *o)
{
	memset(o, 0, sizeof(*o));
	o->theta_deg = 15;
	o->phi_deg = 180;
	o->fig_phi_deg = 180;
	o->pixel_x = o->pixel_y = -1;
	o->bins = 40;
}

/* Rows [y0, y1) of DIR/SUB/NAME (SUB may be NULL), channels checked. */
static int read_band(struct actx *c, const char *dir, const char *sub,
                     const char *name, int y0, int y1, int grey,
                     struct ogm_exr **img)
{
	char p[PATH_MAX];
	int err;

	if (sub)
		path_join(p, sizeof(p), dir, sub, name);
	else
		path_join(p, sizeof(p), dir, name, NULL);
	err = ogm_exr_read_rows(p, y0, y1, img, c->msg, c->len);
	if (!err)
		err = ogm_exr_check_layout(*img, p, c->w, 0,
		                           grey ? (const char *const[]){"Y"}
		                                : rgb_names,
		                           grey ? 1 : 3, c->msg, c->len);
	if (!err)
		err = ogm_exr_check_finite(*img, p, c->msg, c->len);
	if (err) {
		ogm_exr_free(*img);
		*img = NULL;
		return err;
	}
	return OGM_OK;
}

/* The separation's parameters from SEPARATED/summary.json. */
static int read_params(struct actx *c)
{
	char p[PATH_MAX];
	json_error_t je;
	json_t *root, *par;
	const char *split, *thr;

	path_join(p, sizeof(p), c->o->separated, "summary.json", NULL);
	root = json_load_file(p, 0, &je);
	if (!root)
		return afail(
		        c, errno == ENOENT ? OGM_ERR_NOT_FOUND : OGM_ERR_PARSE,
		        "%s: %s", p, je.text);
	separate_opts_default(&c->sep);
	par = json_object_get(root, "parameters");
	split = json_string_value(json_object_get(par, "color_split"));
	thr = json_string_value(json_object_get(par, "threshold"));
	if (!split || !thr || !json_is_number(json_object_get(par, "k"))) {
		json_decref(root);
		return afail(c, OGM_ERR_FORMAT,
		             "%s: no \"parameters\" of a separation", p);
	}
	c->sep.split = strcmp(split, "dichromatic") ? SEPARATE_MINRGB
	                                            : SEPARATE_DICHROMATIC;
	c->sep.threshold = strcmp(thr, "median-mad") ? SEPARATE_MEAN_SD
	                                             : SEPARATE_MEDIAN_MAD;
	if (json_is_string(json_object_get(par, "method")))
		separate_method_set(&c->sep, json_string_value(json_object_get(
		                                     par, "method")));
	c->sep.k = json_number_value(json_object_get(par, "k"));
	if (json_is_number(json_object_get(par, "chroma_k")))
		c->sep.chroma_k =
		        json_number_value(json_object_get(par, "chroma_k"));
	if (json_is_number(json_object_get(par, "grey_tolerance")))
		c->sep.grey_tol = json_number_value(
		        json_object_get(par, "grey_tolerance"));
	json_decref(root);
	return OGM_OK;
}

static int region_ok(const struct analyze_region *r, int w, int h)
{
	return r->x >= 0 && r->y >= 0 && r->w > 0 && r->h > 0 &&
	       r->x + r->w <= w && r->y + r->h <= h;
}

/* ---- Table 2 ---- */

/* Region sums of channel sums of the four components (a grey component
 * counts 3 times). */
struct shares {
	double ls, bs, ld, bd;
};

/* Rows [y0, y1) of the four components in DIR (a separation or the
 * truth) at the direction file BASE: body and light specular, body and
 * light diffuse. */
static int read_components(struct actx *c, const char *dir, const char *base,
                           int y0, int y1, struct ogm_exr *img[4])
{
	int err;

	if ((err = read_band(c, dir, "body_specular", base, y0, y1, 0,
	                     &img[0])) ||
	    (err = read_band(c, dir, "light_specular", base, y0, y1, 1,
	                     &img[1])) ||
	    (err = read_band(c, dir, NULL, "body_diffuse.exr", y0, y1, 0,
	                     &img[2])) ||
	    (err = read_band(c, dir, NULL, "light_diffuse.exr", y0, y1, 1,
	                     &img[3])))
		return err;
	return OGM_OK;
}

/* Sum over the Table 2 region of the input's R+G+B (in: the region's
 * rows). */
static double region_total(const struct actx *c, const struct ogm_exr *in)
{
	const struct analyze_region *r = &c->t2;
	double tot = 0;

	for (int y = 0; y < r->h; y++)
		for (int x = r->x; x < r->x + r->w; x++) {
			size_t i = (size_t)y * (size_t)c->w + (size_t)x;
			for (int k = 0; k < 3; k++)
				tot += ogm_exr_plane_const(in, rgb_names[k])[i];
		}
	return tot;
}

/* The shares' sums over the Table 2 region of the components of
 * read_components(). */
static void region_sums(const struct actx *c, struct ogm_exr *const img[4],
                        struct shares *s)
{
	const struct analyze_region *r = &c->t2;

	memset(s, 0, sizeof(*s));
	for (int y = 0; y < r->h; y++)
		for (int x = r->x; x < r->x + r->w; x++) {
			size_t i = (size_t)y * (size_t)c->w + (size_t)x;
			for (int k = 0; k < 3; k++) {
				s->bs += ogm_exr_plane(img[0], rgb_names[k])[i];
				s->bd += ogm_exr_plane(img[2], rgb_names[k])[i];
			}
			s->ls += 3.0 * ogm_exr_plane(img[1], "Y")[i];
			s->ld += 3.0 * ogm_exr_plane(img[3], "Y")[i];
		}
}

/* Table 2 into analysis.json and table2.csv: our shares s of the input's
 * total tot and, when given, the truth's t of its own total. */
static int table2_write(struct actx *c, const char *tmp,
                        const struct ogm_direction *dir, double tot,
                        const struct shares *s, const struct shares *t)
{
	const struct analyze_region *r = &c->t2;
	double t_tot = t ? t->ls + t->bs + t->ld + t->bd : 0;
	/* the method need not conserve energy: what the four components
	 * leave of the observed total (docs/separation.md) */
	double residual = 1.0 - (s->ls + s->bs + s->ld + s->bd) / tot;
	char p[PATH_MAX];
	json_t *j;
	FILE *f;
	int err = OGM_OK;

	j = json_pack(
	        "{s:f, s:f, s:{s:i, s:i, s:i, s:i}, s:s, s:{s:f, s:f, "
	        "s:f, s:f, s:f}}",
	        "theta_deg", dir->theta_deg, "phi_deg", dir->phi_deg, "region",
	        "x", r->x, "y", r->y, "w", r->w, "h", r->h, "definition",
	        "region sums of channel sums over the input's total", "ours",
	        "light_specular", s->ls / tot, "body_specular", s->bs / tot,
	        "light_diffuse", s->ld / tot, "body_diffuse", s->bd / tot,
	        "total_reflectance_mean", tot / (3.0 * r->w * r->h));
	json_object_set_new(json_object_get(j, "ours"), "residual",
	                    json_real(residual));
	if (t && t_tot > 0)
		json_object_set_new(j, "truth",
		                    json_pack("{s:f, s:f, s:f, s:f}",
		                              "light_specular", t->ls / t_tot,
		                              "body_specular", t->bs / t_tot,
		                              "light_diffuse", t->ld / t_tot,
		                              "body_diffuse", t->bd / t_tot));
	json_object_set_new(c->root, "table2", j);
	path_join(p, sizeof(p), tmp, "table2.csv", NULL);
	f = fopen(p, "w");
	if (!f)
		return afail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno));
	fprintf(f, "source,theta_deg,phi_deg,light_specular,body_specular,"
	           "light_diffuse,body_diffuse,residual\n");
	fprintf(f, "ours,%g,%g,%.6f,%.6f,%.6f,%.6f,%.6f\n", dir->theta_deg,
	        dir->phi_deg, s->ls / tot, s->bs / tot, s->ld / tot,
	        s->bd / tot, residual);
	if (t && t_tot > 0)
		fprintf(f, "truth,%g,%g,%.6f,%.6f,%.6f,%.6f,0\n",
		        dir->theta_deg, dir->phi_deg, t->ls / t_tot,
		        t->bs / t_tot, t->ld / t_tot, t->bd / t_tot);
	if (fclose(f))
		err = afail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno));
	log_info("analyze: Table 2 at (%g, %g): light-colour specular %.1f %%, "
	         "body-colour specular %.1f %%",
	         dir->theta_deg, dir->phi_deg, 100 * s->ls / tot,
	         100 * s->bs / tot);
	return err;
}

static int table2(struct actx *c, const char *tmp)
{
	const struct analyze_region *r = &c->t2;
	int d = dataset_find(c->ds, c->o->theta_deg, c->o->phi_deg);
	struct ogm_exr *in = NULL, *ours[4] = {0}, *truth[4] = {0};
	struct shares s, t;
	const struct ogm_direction *dir;
	double tot;
	int err;

	if (d < 0)
		return afail(c, OGM_ERR_NOT_FOUND,
		             "Table 2: direction (%g, %g) is not in the input",
		             c->o->theta_deg, c->o->phi_deg);
	dir = dataset_at(c->ds, d);
	err = ogm_exr_read_checked(dir->path, r->y, r->y + r->h,
	                           c->checks ? c->checks[d] : NULL, &in, c->msg,
	                           c->len);
	if (err)
		return err;
	if ((err = ogm_exr_check_layout(in, dir->path, c->w, 0, rgb_names, 3,
	                                c->msg, c->len)) ||
	    (err = ogm_exr_check_finite(in, dir->path, c->msg, c->len)))
		goto out;
	if ((err = read_components(c, c->o->separated, dir->base, r->y,
	                           r->y + r->h, ours)) ||
	    (c->o->truth && (err = read_components(c, c->o->truth, dir->base,
	                                           r->y, r->y + r->h, truth))))
		goto out;
	tot = region_total(c, in);
	region_sums(c, ours, &s);
	if (truth[0])
		region_sums(c, truth, &t);
	if (!(tot > 0)) {
		err = afail(c, OGM_ERR_RANGE,
		            "Table 2: the region's total reflectance is %g",
		            tot);
		goto out;
	}
	err = table2_write(c, tmp, dir, tot, &s, truth[0] ? &t : NULL);
out:
	ogm_exr_free(in);
	for (int k = 0; k < 4; k++) {
		ogm_exr_free(ours[k]);
		ogm_exr_free(truth[k]);
	}
	return err;
}

/* ---- Fig. 6 and 7 ---- */

static double wrap360(double p)
{
	p = fmod(p, 360);
	return p < 0 ? p + 360 : p;
}

struct curve_pt {
	int d;
	double theta;
};

static int cmp_theta(const void *a, const void *b)
{
	const struct curve_pt *x = a, *y = b;
	return x->theta < y->theta ? -1 : x->theta > y->theta;
}

/* The curves of Fig. 6 and 7: the m directions at the figures' azimuth,
 * by theta, with the region's specular parts at each. */
struct curves {
	int m, npx;           /* directions, pixels of the region */
	struct curve_pt *pts; /* m */
	double *th;           /* m: theta */
	double *mls, *mbs;    /* m: region means, light / body (R+G+B)/3 */
	double *tls, *tbs;    /* m: the same of the truth */
	float *pls, *pbs;     /* per pixel: npx x m */
};

static void curves_free(struct curves *v)
{
	free(v->pts);
	free(v->th);
	free(v->mls);
	free(v->mbs);
	free(v->tls);
	free(v->tbs);
	free(v->pls);
	free(v->pbs);
}

/* Chooses the directions at fig_phi_deg and allocates the curves. */
static int curves_new(struct actx *c, struct curves *v)
{
	int n = dataset_count(c->ds), m = 0;
	size_t mp;

	memset(v, 0, sizeof(*v));
	v->npx = c->fr.w * c->fr.h;
	v->pts = calloc((size_t)n, sizeof(*v->pts));
	if (!v->pts)
		return afail(c, OGM_ERR_NOMEM, "out of memory");
	for (int d = 0; d < n; d++) {
		const struct ogm_direction *dir = dataset_at(c->ds, d);
		double dp = fabs(wrap360(dir->phi_deg) -
		                 wrap360(c->o->fig_phi_deg));
		/* the pole too only at this azimuth: the paper's grid
		 * measures it at every one */
		if (dp < 1e-6 || fabs(dp - 360) < 1e-6) {
			v->pts[m].d = d;
			v->pts[m++].theta = dir->theta_deg;
		}
	}
	if (m == 0)
		return afail(c, OGM_ERR_NOT_FOUND,
		             "Fig. 6: no input direction has phi = %g",
		             c->o->fig_phi_deg);
	qsort(v->pts, (size_t)m, sizeof(*v->pts), cmp_theta);
	v->m = m;
	mp = (size_t)m * (size_t)v->npx;
	v->th = calloc((size_t)m, sizeof(double));
	v->mls = calloc((size_t)m, sizeof(double));
	v->mbs = calloc((size_t)m, sizeof(double));
	v->tls = calloc((size_t)m, sizeof(double));
	v->tbs = calloc((size_t)m, sizeof(double));
	v->pls = calloc(mp, sizeof(float));
	v->pbs = calloc(mp, sizeof(float));
	if (!v->th || !v->mls || !v->mbs || !v->tls || !v->tbs || !v->pls ||
	    !v->pbs)
		return afail(c, OGM_ERR_NOMEM, "out of memory");
	return OGM_OK;
}

/* Point j of the curves from the separation (src 0) or the truth (1):
 * the region means, and for the separation each pixel's values. */
static int curve_point(struct actx *c, struct curves *v, int j, int src)
{
	const struct analyze_region *r = &c->fr;
	const struct ogm_direction *dir = dataset_at(c->ds, v->pts[j].d);
	const char *base = src ? c->o->truth : c->o->separated;
	struct ogm_exr *bs = NULL, *ls = NULL;
	double sl = 0, sb = 0;
	int err;

	if ((err = read_band(c, base, "body_specular", dir->base, r->y,
	                     r->y + r->h, 0, &bs)) ||
	    (err = read_band(c, base, "light_specular", dir->base, r->y,
	                     r->y + r->h, 1, &ls))) {
		ogm_exr_free(bs);
		return err;
	}
	for (int y = 0; y < r->h; y++)
		for (int x = 0; x < r->w; x++) {
			size_t i =
			        (size_t)y * (size_t)c->w + (size_t)(r->x + x);
			double vl = ogm_exr_plane(ls, "Y")[i];
			double vb = 0;
			for (int k = 0; k < 3; k++)
				vb += ogm_exr_plane(bs, rgb_names[k])[i];
			vb /= 3;
			sl += vl;
			sb += vb;
			if (!src) {
				size_t q =
				        (size_t)(y * r->w + x) * (size_t)v->m +
				        (size_t)j;
				v->pls[q] = (float)vl;
				v->pbs[q] = (float)vb;
			}
		}
	(src ? v->tls : v->mls)[j] = sl / v->npx;
	(src ? v->tbs : v->mbs)[j] = sb / v->npx;
	v->th[j] = dir->theta_deg;
	ogm_exr_free(bs);
	ogm_exr_free(ls);
	return OGM_OK;
}

/* fig6.csv, fig7.csv and Fig. 6 in analysis.json. */
static int fig67_data(struct actx *c, const char *tmp, const struct curves *v)
{
	const struct analyze_region *r = &c->fr;
	const int m = v->m;
	char p[PATH_MAX];
	FILE *f6, *f7;
	json_t *arr;

	path_join(p, sizeof(p), tmp, "fig6.csv", NULL);
	f6 = fopen(p, "w");
	path_join(p, sizeof(p), tmp, "fig7.csv", NULL);
	f7 = fopen(p, "w");
	if (!f6 || !f7) {
		int err = afail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno));
		if (f6)
			fclose(f6);
		if (f7)
			fclose(f7);
		return err;
	}
	fprintf(f6, "theta_deg,light_specular,body_specular%s\n",
	        c->o->truth ? ",light_specular_true,body_specular_true" : "");
	arr = json_array();
	for (int j = 0; j < m; j++) {
		fprintf(f6, "%g,%.9g,%.9g", v->th[j], v->mls[j], v->mbs[j]);
		if (c->o->truth)
			fprintf(f6, ",%.9g,%.9g", v->tls[j], v->tbs[j]);
		fprintf(f6, "\n");
		json_array_append_new(arr, json_pack("[f,f,f]", v->th[j],
		                                     v->mls[j], v->mbs[j]));
	}
	json_object_set_new(
	        c->root, "fig6",
	        json_pack("{s:f, s:{s:i, s:i, s:i, s:i}, s:s, s:o}", "phi_deg",
	                  c->o->fig_phi_deg, "region", "x", r->x, "y", r->y,
	                  "w", r->w, "h", r->h, "columns",
	                  "theta_deg, light_specular, body_specular (R+G+B)/3",
	                  "rows", arr));
	fprintf(f7, "x,y,theta_deg,light_specular,body_specular\n");
	for (int q = 0; q < v->npx; q++)
		for (int j = 0; j < m; j++)
			fprintf(f7, "%d,%d,%g,%.9g,%.9g\n", r->x + q % r->w,
			        r->y + q / r->w, v->th[j],
			        v->pls[(size_t)q * (size_t)m + (size_t)j],
			        v->pbs[(size_t)q * (size_t)m + (size_t)j]);
	if (fclose(f6) | fclose(f7))
		return afail(c, OGM_ERR_IO, "fig6/fig7.csv: %s",
		             strerror(errno));
	return OGM_OK;
}

/* fig6.png: the region means over theta (dashed: the truth's). */
static int fig6_png(struct actx *c, const char *tmp, const struct curves *v)
{
	const struct analyze_region *r = &c->fr;
	char title[128], p[PATH_MAX];
	struct plot_series s[4] = {
	        {.x = v->th,
	         .y = v->mls,
	         .n = v->m,
	         .rgba = {0.1, 0.3, 0.9, 1},
	         .label = "light-colour specular",
	         .markers = 1},
	        {.x = v->th,
	         .y = v->mbs,
	         .n = v->m,
	         .rgba = {0.9, 0.3, 0.1, 1},
	         .label = "body-colour specular",
	         .markers = 1},
	        {.x = v->th,
	         .y = v->tls,
	         .n = v->m,
	         .rgba = {0.1, 0.3, 0.9, 1},
	         .label = "light-colour (truth)",
	         .dashed = 1},
	        {.x = v->th,
	         .y = v->tbs,
	         .n = v->m,
	         .rgba = {0.9, 0.3, 0.1, 1},
	         .label = "body-colour (truth)",
	         .dashed = 1},
	};
	struct plot_axes ax = {.title = title,
	                       .xlabel = "light elevation θi (deg)",
	                       .ylabel = "reflectance factor"};
	int err;

	snprintf(title, sizeof(title),
	         "Fig. 6: specular vs θi at φi = %g°, %dx%d region at "
	         "(%d, %d)",
	         c->o->fig_phi_deg, r->w, r->h, r->x, r->y);
	path_join(p, sizeof(p), tmp, "fig6.png", NULL);
	if ((err = plot_lines(p, &ax, s, c->o->truth ? 4 : 2)))
		return afail(c, err, "%s: cannot draw", p);
	return OGM_OK;
}

/* fig7.png: one light and one body curve per pixel of the region. */
static int fig7_png(struct actx *c, const char *tmp, const struct curves *v)
{
	const struct analyze_region *r = &c->fr;
	const int m = v->m, npx = v->npx, ns = 2 * npx;
	struct plot_series *s = calloc((size_t)ns, sizeof(*s));
	double *ys = calloc((size_t)ns * (size_t)m, sizeof(double));
	char title[128], p[PATH_MAX];
	struct plot_axes ax = {.title = title,
	                       .xlabel = "light elevation θi (deg)",
	                       .ylabel = "reflectance factor"};
	int err;

	if (!s || !ys) {
		free(s);
		free(ys);
		return afail(c, OGM_ERR_NOMEM, "out of memory");
	}
	for (int q = 0; q < npx; q++)
		for (int k = 0; k < 2; k++) {
			struct plot_series *z = &s[2 * q + k];
			double *y = ys + (size_t)(2 * q + k) * (size_t)m;
			for (int j = 0; j < m; j++)
				y[j] = (k ? v->pbs
				          : v->pls)[(size_t)q * (size_t)m +
				                    (size_t)j];
			z->x = v->th;
			z->y = y;
			z->n = m;
			z->width = 1;
			z->rgba[0] = k ? 0.9 : 0.1;
			z->rgba[1] = 0.3;
			z->rgba[2] = k ? 0.1 : 0.9;
			z->rgba[3] = npx > 50 ? 0.25 : 0.6;
			if (q == 0)
				z->label = k ? "body-colour specular"
				             : "light-colour specular";
		}
	snprintf(title, sizeof(title),
	         "Fig. 7: per pixel of the %dx%d region, φi = %g°", r->w, r->h,
	         c->o->fig_phi_deg);
	path_join(p, sizeof(p), tmp, "fig7.png", NULL);
	err = plot_lines(p, &ax, s, ns);
	free(s);
	free(ys);
	if (err)
		return afail(c, err, "%s: cannot draw", p);
	return OGM_OK;
}

static int fig67(struct actx *c, const char *tmp)
{
	struct curves v;
	int err = curves_new(c, &v);

	for (int j = 0; j < v.m && !err; j++)
		for (int src = 0; src < 1 + (c->o->truth != NULL) && !err;
		     src++)
			err = curve_point(c, &v, j, src);
	if (!err)
		err = fig67_data(c, tmp, &v);
	if (!err)
		err = fig6_png(c, tmp, &v);
	if (!err)
		err = fig7_png(c, tmp, &v);
	curves_free(&v);
	return err;
}

/* ---- Fig. 3 ---- */

/* The N samples of pixel (px, py) of the input, rgb: N x 3. */
static int pixel_samples(struct actx *c, const char **paths, float *rgb)
{
	int n = dataset_count(c->ds), err;
	struct readpool *pool;

	for (int d = 0; d < n; d++)
		paths[d] = dataset_at(c->ds, d)->path;
	err = readpool_new(paths, c->checks, n, c->py, c->py + 1, c->o->threads,
	                   0, &pool, c->msg, c->len);
	if (err)
		return err;
	for (int d = 0; d < n && !err; d++) {
		struct ogm_exr *img = NULL;
		err = readpool_next(pool, &img, c->msg, c->len);
		if (!err)
			err = ogm_exr_check_layout(img, paths[d], c->w, 0,
			                           rgb_names, 3, c->msg,
			                           c->len);
		for (int k = 0; !err && k < 3; k++)
			rgb[3 * d + k] =
			        ogm_exr_plane(img, rgb_names[k])[c->px];
		ogm_exr_free(img);
	}
	readpool_free(pool);
	if (err)
		return err;
	for (int i = 0; i < 3 * n; i++)
		if (!isfinite(rgb[i]))
			return afail(c, OGM_ERR_RANGE,
			             "%s: NaN/Inf at pixel (%d, %d)",
			             paths[i / 3], c->px, c->py);
	return OGM_OK;
}

/* fig3.csv: every sample, its parts' channel sums sv and whether it was
 * classified specular. */
static int fig3_csv(struct actx *c, const char *tmp, const float *rgb,
                    double *const sv[2], const struct separate_pixel *px)
{
	int n = dataset_count(c->ds);
	char p[PATH_MAX];
	FILE *f;

	path_join(p, sizeof(p), tmp, "fig3.csv", NULL);
	f = fopen(p, "w");
	if (!f)
		return afail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno));
	fprintf(f, "theta_deg,phi_deg,R,G,B,s_light,s_body,light_specular,"
	           "body_specular\n");
	for (int d = 0; d < n; d++) {
		const struct ogm_direction *dir = dataset_at(c->ds, d);
		fprintf(f, "%g,%g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%d\n",
		        dir->theta_deg, dir->phi_deg, rgb[3 * d],
		        rgb[3 * d + 1], rgb[3 * d + 2], sv[0][d], sv[1][d],
		        !px->empty[0] && sv[0][d] >= px->thr[0],
		        !px->empty[1] && sv[1][d] >= px->thr[1]);
	}
	if (fclose(f))
		return afail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno));
	return OGM_OK;
}

/* One colour part (0 light, 1 body) of Fig. 3: the histogram of its n
 * values sv into j3 and fig3_{light,body}.png, with the centre and the
 * threshold of the separation. edges, counts: nb + 1 and nb of scratch. */
static int fig3_part(struct actx *c, const char *tmp, int part,
                     const double *sv, const struct separate_pixel *px,
                     double *edges, int *counts, json_t *j3)
{
	int n = dataset_count(c->ds), nb = c->o->bins, err;
	const int mean_sd = c->sep.threshold == SEPARATE_MEAN_SD;
	const int envelope = c->sep.method == SEPARATE_ENVELOPE;
	double lo = INFINITY, hi = -INFINITY;
	char title[160], lc[64], lt[64], p[PATH_MAX];
	json_t *jc = json_array();

	for (int d = 0; d < n; d++) {
		lo = fmin(lo, sv[d]);
		hi = fmax(hi, sv[d]);
	}
	if (!(hi > lo))
		hi = lo + (fabs(lo) > 0 ? 1e-3 * fabs(lo) : 1e-3);
	memset(counts, 0, (size_t)nb * sizeof(int));
	for (int b = 0; b <= nb; b++)
		edges[b] = lo + (hi - lo) * b / nb;
	for (int d = 0; d < n; d++) {
		int b = (int)((sv[d] - lo) / (hi - lo) * nb);
		counts[b < 0 ? 0 : b >= nb ? nb - 1 : b]++;
	}
	for (int b = 0; b < nb; b++)
		json_array_append_new(jc, json_integer(counts[b]));
	json_object_set_new(
	        j3, part ? "body" : "light",
	        json_pack("{s:f, s:f, s:f, s:f, s:i, s:f, s:f, s:o}", "center",
	                  px->center[part], "spread", px->spread[part],
	                  "threshold", px->thr[part], "diffuse",
	                  part ? (px->diffuse_b[0] + px->diffuse_b[1] +
	                          px->diffuse_b[2])
	                       : 3 * px->diffuse_l,
	                  "n_diffuse", px->ndiffuse[part], "bin_lo", lo,
	                  "bin_hi", hi, "counts", jc));
	snprintf(lc, sizeof(lc), "%s = %.4g",
	         envelope  ? "floor"
	         : mean_sd ? "µ"
	                   : "median",
	         px->center[part]);
	snprintf(lt, sizeof(lt), "%s = %.4g",
	         envelope  ? "floor + k noise"
	         : mean_sd ? (c->sep.k == 1 ? "µ + σ" : "µ + kσ")
	                   : "median + k MAD",
	         px->thr[part]);
	struct plot_marker mk[2] = {
	        {.x = px->center[part],
	         .rgba = {0.1, 0.6, 0.1, 1},
	         .label = lc},
	        {.x = px->thr[part], .rgba = {0.85, 0.1, 0.1, 1}, .label = lt},
	};
	struct plot_axes ax = {
	        .title = title,
	        .xlabel = part ? "body part: R+G+B (reflectance factor)"
	                       : "light part: 3 x grey (reflectance "
	                         "factor)",
	        .ylabel = "directions"};
	snprintf(title, sizeof(title),
	         "Fig. 3: the %d values of pixel (%d, %d), %s-colour "
	         "part",
	         n, c->px, c->py, part ? "body" : "light");
	path_join(p, sizeof(p), tmp, part ? "fig3_body.png" : "fig3_light.png",
	          NULL);
	err = plot_histogram(p, &ax, edges, counts, nb,
	                     (double[4]){0.5, 0.55, 0.7, 1}, mk, 2);
	if (err)
		afail(c, err, "%s: cannot draw", p);
	return err;
}

static int fig3(struct actx *c, const char *tmp)
{
	int n = dataset_count(c->ds), err = OGM_OK, nb = c->o->bins;
	const char **paths = calloc((size_t)n, sizeof(*paths));
	float *rgb = calloc((size_t)n * 3, sizeof(float));
	double *work = calloc((size_t)n * 4, sizeof(double));
	double *sv[2] = {calloc((size_t)n, sizeof(double)),
	                 calloc((size_t)n, sizeof(double))};
	double *edges = calloc((size_t)nb + 1, sizeof(double));
	int *counts = calloc((size_t)nb, sizeof(int));
	struct separate_pixel px;
	json_t *j3;

	if (!paths || !rgb || !work || !sv[0] || !sv[1] || !edges || !counts) {
		err = afail(c, OGM_ERR_NOMEM, "out of memory");
		goto out;
	}
	if ((err = pixel_samples(c, paths, rgb)))
		goto out;
	separate_pixel(&c->sep, rgb, n, work, &px);
	for (int d = 0; d < n; d++) {
		double v[3] = {rgb[3 * d], rgb[3 * d + 1], rgb[3 * d + 2]}, g,
		       b[3];
		separate_split(&c->sep, px.chroma, v, &g, b);
		sv[0][d] = 3 * g;
		sv[1][d] = b[0] + b[1] + b[2];
		/* the envelope classifies both parts on R+G+B */
		if (c->sep.method == SEPARATE_ENVELOPE)
			sv[0][d] = sv[1][d] = v[0] + v[1] + v[2];
	}
	if ((err = fig3_csv(c, tmp, rgb, sv, &px)))
		goto out;
	j3 = json_pack("{s:i, s:i, s:s, s:s, s:f}", "x", c->px, "y", c->py,
	               "color_split", separate_split_name(c->sep.split),
	               "threshold", separate_threshold_name(c->sep.threshold),
	               "k", c->sep.k);
	for (int part = 0; part < 2 && !err; part++)
		err = fig3_part(c, tmp, part, sv[part], &px, edges, counts, j3);
	json_object_set_new(c->root, "fig3", j3);
out:
	free(paths);
	free(rgb);
	free(work);
	free(sv[0]);
	free(sv[1]);
	free(edges);
	free(counts);
	return err;
}

int analyze_run(const struct analyze_opts *o, const char *out, char *msg,
                size_t len)
{
	char dummy[8], p[PATH_MAX];
	struct actx c = {.o = o,
	                 .msg = msg ? msg : dummy,
	                 .len = msg ? len : sizeof(dummy)};
	struct ogm_outdir od;
	struct ogm_exr *h = NULL;
	int err;

	c.msg[0] = 0;
	if (!o->input || !o->separated)
		return afail(&c, OGM_ERR_INVAL, "need IN and SEPARATED");
	if (o->bins < 2 || o->bins > 1000)
		return afail(&c, OGM_ERR_INVAL, "bad bin count %d", o->bins);
	const char *const inputs[] = {o->input, o->separated, o->truth};
	if ((err = ogm_outdir_check(&od, "analyze", out, inputs, 3,
	                            o->overwrite, c.msg, c.len)))
		return err;
	if ((err = dataset_open(o->input, o->pass, &c.ds, c.msg, c.len)))
		goto out;
	if (!o->no_verify &&
	    ((err = dataset_attach_manifest(c.ds, c.msg, c.len)) ||
	     (err = dataset_checks_new(c.ds, &c.checks, c.msg, c.len))))
		goto out;
	if ((err = read_params(&c)))
		goto out;
	path_join(p, sizeof(p), o->separated, "body_diffuse.exr", NULL);
	if ((err = ogm_exr_read_header(p, &h, c.msg, c.len)))
		goto out;
	c.w = ogm_exr_width(h);
	c.h = ogm_exr_height(h);
	ogm_exr_free(h);
	c.t2 = o->region;
	if (!c.t2.w)
		c.t2 = (struct analyze_region){0, 0, c.w, c.h};
	c.fr = o->fig_region;
	if (!c.fr.w) {
		int s = c.w < 15 || c.h < 15 ? (c.w < c.h ? c.w : c.h) : 15;
		c.fr = (struct analyze_region){(c.w - s) / 2, (c.h - s) / 2, s,
		                               s};
	}
	c.px = o->pixel_x >= 0 ? o->pixel_x : c.fr.x + c.fr.w / 2;
	c.py = o->pixel_y >= 0 ? o->pixel_y : c.fr.y + c.fr.h / 2;
	if (!region_ok(&c.t2, c.w, c.h) || !region_ok(&c.fr, c.w, c.h) ||
	    c.px >= c.w || c.py >= c.h) {
		err = afail(
		        &c, OGM_ERR_RANGE,
		        "a region or the pixel lies outside the %dx%d image",
		        c.w, c.h);
		goto out;
	}
	c.root = json_pack("{s:s, s:{s:s, s:s, s:s}, s:s, s:s}", "generator",
	                   "ogm analyze", "software", "name", "ogm", "version",
	                   OGM_VERSION, "build", OGM_VERSION_BUILD, "input",
	                   o->input, "separated", o->separated);
	if (!c.root) {
		err = afail(&c, OGM_ERR_NOMEM, "out of memory");
		goto out;
	}
	if ((err = ogm_outdir_create(&od, NULL, c.msg, c.len)) ||
	    (err = table2(&c, od.tmp)) || (err = fig67(&c, od.tmp)) ||
	    (err = fig3(&c, od.tmp)))
		goto out;
	path_join(p, sizeof(p), od.tmp, "analysis.json", NULL);
	if ((err = manifest_json_write(c.root, p, c.msg, c.len)) ||
	    (err = dataset_checks_finish(c.ds, c.checks, c.msg, c.len)))
		goto out;
	err = ogm_outdir_commit(&od, c.msg, c.len);
out:
	ogm_outdir_abort(&od);
	json_decref(c.root);
	dataset_checks_free(c.ds, c.checks);
	dataset_free(c.ds);
	plot_cleanup();
	return err;
}
