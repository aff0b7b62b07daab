/* report_images.c - the report's image data (see report_images.h) */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/digest.h" // ogm_digest_*
#include "common/errmsg.h" // ogm_errmsg_set
#include "common/exr.h"    // ogm_exr_*
#include "files/dataset.h" // dataset_*
#include "ogm_err.h"
#include "process/report_data.h" // report_data_*
#include "process/report_images.h"
#include "util/path.h" // path_join

#define HEMI_GRID 16

/* One image's planes (R,G,B or Y three times) */
struct img {
	struct ogm_exr *exr;
	const float *pl[3];
	int grey;
};

/* Sums for one component's scores against truth (ours x, truth y). */
struct score {
	double n, sx, sy, se, sy2; /* count, Σx, Σy, Σ(x-y)², Σy² */
};

static const char *const comp_names[4] = {"body_diffuse", "light_diffuse",
                                          "body_specular", "light_specular"};

struct ictx {
	const struct report_images_in *in;
	const char *data;
	char *msg;
	size_t len;
	int w, h;
	int f, rw, rh; /* relighting block and size */
	int b, gw, gh; /* hemisphere block and grid */
	struct dataset *ds;
	float *relight; /* planes of one direction */
	float *hemi;    /* [dir][block][3] */
	/* ours vs truth: per component (COMPONENTS order), per channel */
	struct score sc[4][3];
};

/* Reads an EXR whole; with a check (a file of the capture dataset: its
 * manifest record) the bytes are checked as they are read. Consumes
 * check. */
static int load(struct ictx *c, const char *exr, struct ogm_digest *check,
                struct img *im)
{
	int err;

	memset(im, 0, sizeof(*im));
	err = ogm_exr_read_checked(exr, 0, -1, check, &im->exr, c->msg, c->len);
	ogm_digest_free(check);
	if (err)
		goto fail;
	im->grey = ogm_exr_plane(im->exr, "R") == NULL;
	for (int k = 0; k < 3; k++)
		im->pl[k] = ogm_exr_plane(im->exr, im->grey ? "Y"
		                                   : k == 0 ? "R"
		                                   : k == 1 ? "G"
		                                            : "B");
	if (!im->pl[0] || !im->pl[1] || !im->pl[2]) {
		err = ogm_errmsg_set(c->msg, c->len, OGM_ERR_FORMAT,
		                     "%s: neither RGB nor Y", exr);
		goto fail;
	}
	if (c->w && (ogm_exr_width(im->exr) != c->w ||
	             ogm_exr_height(im->exr) != c->h)) {
		err = ogm_errmsg_set(c->msg, c->len, OGM_ERR_FORMAT,
		                     "%s: %d x %d, the separation is %d x %d",
		                     exr, ogm_exr_width(im->exr),
		                     ogm_exr_height(im->exr), c->w, c->h);
		goto fail;
	}
	return OGM_OK;
fail:
	ogm_exr_free(im->exr);
	im->exr = NULL;
	return err;
}

/* Means of f x f blocks of src (w x h) into dst ((w+f-1)/f wide). */
static void block_mean(const float *src, int w, int h, int f, float *dst)
{
	int dw = (w + f - 1) / f, dh = (h + f - 1) / f;

	for (int by = 0; by < dh; by++)
		for (int bx = 0; bx < dw; bx++) {
			double s = 0;
			int n = 0;
			for (int y = by * f; y < h && y < (by + 1) * f; y++)
				for (int x = bx * f; x < w && x < (bx + 1) * f;
				     x++, n++)
					s += src[(size_t)y * w + x];
			dst[by * dw + bx] = (float)(s / n);
		}
}

/* Adds ours (a) against truth (t), all planes, to the scores of
 * component k. */
static void score_add(struct ictx *c, int k, const struct img *a,
                      const struct img *t)
{
	size_t np = (size_t)c->w * c->h;

	for (int ch = 0; ch < (a->grey ? 1 : 3); ch++) {
		struct score *s = &c->sc[k][ch];
		for (size_t i = 0; i < np; i++) {
			double x = a->pl[ch][i], y = t->pl[ch][i];
			s->n += 1;
			s->sx += x;
			s->sy += y;
			s->se += (x - y) * (x - y);
			s->sy2 += y * y;
		}
	}
}

/* {mean, mean_truth, bias, rmse, relative_rmse} of some channels' sums
 * pooled (relative_rmse null for a truth that is zero everywhere). */
static json_t *score_json(const struct score *s, int nch)
{
	struct score a = {0};

	for (int k = 0; k < nch; k++) {
		a.n += s[k].n;
		a.sx += s[k].sx;
		a.sy += s[k].sy;
		a.se += s[k].se;
		a.sy2 += s[k].sy2;
	}
	if (a.n <= 0)
		return json_null();
	double rmse = sqrt(a.se / a.n), rms = sqrt(a.sy2 / a.n);
	json_t *o = json_pack("{sfsfsfsf}", "mean", a.sx / a.n, "mean_truth",
	                      a.sy / a.n, "bias", (a.sx - a.sy) / a.n, "rmse",
	                      rmse);
	json_object_set_new(o, "relative_rmse",
	                    rms > 0 ? json_real(rmse / rms) : json_null());
	return o;
}

/* meta.truth.scores: per component "all" channels pooled, and per
 * channel for the RGB ones. */
static json_t *scores_json(const struct ictx *c)
{
	static const char *const ch[3] = {"R", "G", "B"};
	json_t *o = json_object();

	for (int k = 0; k < 4; k++) {
		int nch = k == 1 || k == 3 ? 1 : 3;
		json_t *e = json_object();
		json_object_set_new(e, "all", score_json(c->sc[k], nch));
		for (int j = 0; nch == 3 && j < 3; j++)
			json_object_set_new(e, ch[j],
			                    score_json(&c->sc[k][j], 1));
		json_object_set_new(o, comp_names[k], e);
	}
	return o;
}

/* DATA/NAME.js: the image's planes (1 or 3) at full resolution. */
static int write_full(struct ictx *c, const char *name, const struct img *im)
{
	size_t np = (size_t)c->w * c->h, nc = im->grey ? 1 : 3;
	char p[PATH_MAX], file[96], key[96];
	float *v = malloc(np * nc * sizeof(float));
	int err;

	if (!v)
		return ogm_errmsg_set(c->msg, c->len, OGM_ERR_NOMEM,
		                      "%s: %d x %d", name, c->w, c->h);
	for (size_t k = 0; k < nc; k++)
		memcpy(v + k * np, im->pl[k], np * sizeof(float));
	snprintf(file, sizeof(file), "full_%s.js", name);
	snprintf(key, sizeof(key), "full/%s", name);
	path_join(p, sizeof(p), c->data, file, NULL);
	err = report_data_floats(p, key, v, np * nc, REPORT_DATA_F32, c->msg,
	                         c->len);
	free(v);
	return err;
}

/* The mean of (R+G+B)/3 (or Y) over block b of the hemisphere grid. */
static float hemi_mean(const struct ictx *c, const struct img *im, int b)
{
	int bx = b % c->gw, by = b / c->gw, n = 0;
	double s = 0;

	for (int y = by * c->b; y < c->h && y < (by + 1) * c->b; y++)
		for (int x = bx * c->b; x < c->w && x < (bx + 1) * c->b;
		     x++, n++) {
			size_t i = (size_t)y * c->w + x;
			s += im->grey ? im->pl[0][i]
			              : (im->pl[0][i] + im->pl[1][i] +
			                 im->pl[2][i]) /
			                        3.0;
		}
	return (float)(s / n);
}

static const char *dir_file(const struct ictx *c, int d)
{
	json_t *dirs = json_object_get(c->in->summary, "directions");
	return json_string_value(
	        json_object_get(json_array_get(dirs, (size_t)d), "file"));
}

static double dir_angle(const struct ictx *c, int d, const char *k)
{
	json_t *dirs = json_object_get(c->in->summary, "directions");
	return json_number_value(
	        json_object_get(json_array_get(dirs, (size_t)d), k));
}

/* The specular pair of a direction's file in a separate-OUT layout
 * (ours or the truth) into im[0], im[1]. */
static int load_specular(struct ictx *c, const char *dir, const char *file,
                         struct img im[2])
{
	char p[PATH_MAX];
	int err;

	path_join(p, sizeof(p), dir, "body_specular", file);
	if ((err = load(c, p, NULL, &im[0])))
		return err;
	path_join(p, sizeof(p), dir, "light_specular", file);
	if ((err = load(c, p, NULL, &im[1])))
		return err;
	if (im[0].grey || !im[1].grey)
		return ogm_errmsg_set(
		        c->msg, c->len, OGM_ERR_FORMAT,
		        "%s/*/%s: want an RGB body specular and a "
		        "Y light specular",
		        dir, file);
	return OGM_OK;
}

/* Loads direction d's input (when given), body and light specular, and
 * with truth the truth's two. */
static int load_dir(struct ictx *c, int d, struct img im[5])
{
	const char *file = dir_file(c, d);
	int err;

	memset(im, 0, 5 * sizeof(*im));
	if (c->ds) {
		int k = dataset_find(c->ds, dir_angle(c, d, "theta_deg"),
		                     dir_angle(c, d, "phi_deg"));
		if (k < 0)
			return ogm_errmsg_set(c->msg, c->len, OGM_ERR_NOT_FOUND,
			                      "direction (%g, %g) not in %s",
			                      dir_angle(c, d, "theta_deg"),
			                      dir_angle(c, d, "phi_deg"),
			                      c->in->input);
		struct ogm_digest *check = NULL;
		if ((!c->in->no_verify &&
		     (err = dataset_check(c->ds, k, &check, c->msg, c->len))) ||
		    (err = load(c, dataset_at(c->ds, k)->path, check, &im[0])))
			return err;
	}
	if ((err = load_specular(c, c->in->separated, file, &im[1])))
		return err;
	return c->in->truth ? load_specular(c, c->in->truth, file, &im[3])
	                    : OGM_OK;
}

/* One direction: relight/dNNNN.js, its hemisphere row, and at the panel
 * direction the full-resolution files. */
static int one_dir(struct ictx *c, int d)
{
	struct img im[5];
	size_t rn = (size_t)c->rw * c->rh;
	int nb = c->gw * c->gh, np = 0, err;
	char p[PATH_MAX], file[64], key[64];

	if ((err = load_dir(c, d, im)))
		goto out;
	/* the page's planes: input and body specular RGB, light specular Y */
	if (im[0].exr && im[0].grey) {
		err = ogm_errmsg_set(c->msg, c->len, OGM_ERR_FORMAT,
		                     "%s: want an RGB input", dir_file(c, d));
		goto out;
	}
	if (c->in->truth) {
		score_add(c, 2, &im[1], &im[3]);
		score_add(c, 3, &im[2], &im[4]);
	}
	for (int i = c->ds ? 0 : 1; i < 3; i++)
		for (int k = 0; k < (im[i].grey ? 1 : 3); k++)
			block_mean(im[i].pl[k], c->w, c->h, c->f,
			           c->relight + rn * np++);
	snprintf(file, sizeof(file), "d%04d.js", d);
	snprintf(key, sizeof(key), "relight/%d", d);
	path_join(p, sizeof(p), c->data, "relight", file);
	if ((err = report_data_floats(p, key, c->relight, rn * np,
	                              REPORT_DATA_F16, c->msg, c->len)))
		goto out;
	for (int b = 0; b < nb; b++)
		for (int i = 0; i < 3; i++)
			c->hemi[((size_t)d * nb + b) * 3 + i] =
			        im[i].exr ? hemi_mean(c, &im[i], b) : NAN;
	if (d == c->in->panel &&
	    ((c->ds && (err = write_full(c, "input", &im[0]))) ||
	     (err = write_full(c, "body_specular", &im[1])) ||
	     (err = write_full(c, "light_specular", &im[2])) ||
	     (c->in->truth &&
	      ((err = write_full(c, "truth_body_specular", &im[3])) ||
	       (err = write_full(c, "truth_light_specular", &im[4]))))))
		goto out;
out:
	for (int i = 0; i < 5; i++)
		ogm_exr_free(im[i].exr);
	return err;
}

/* The diffuse pair of a separate-OUT layout (ours or the truth). */
static int load_diffuse(struct ictx *c, const char *dir, struct img im[2])
{
	char p[PATH_MAX];
	int err;

	path_join(p, sizeof(p), dir, "body_diffuse.exr", NULL);
	if ((err = load(c, p, NULL, &im[0])))
		return err;
	path_join(p, sizeof(p), dir, "light_diffuse.exr", NULL);
	if ((err = load(c, p, NULL, &im[1])))
		return err;
	if (im[0].grey || !im[1].grey)
		return ogm_errmsg_set(c->msg, c->len, OGM_ERR_FORMAT,
		                      "%s: body diffuse must be RGB, light "
		                      "diffuse Y",
		                      dir);
	return OGM_OK;
}

/* full_truth_body_diffuse.js, full_truth_light_diffuse.js and their
 * scores against ours (im). */
static int truth_diffuse(struct ictx *c, const struct img im[2])
{
	struct img t[2];
	int err;

	memset(t, 0, sizeof(t));
	if (!(err = load_diffuse(c, c->in->truth, t)) &&
	    !(err = write_full(c, "truth_body_diffuse", &t[0])))
		err = write_full(c, "truth_light_diffuse", &t[1]);
	if (!err) {
		score_add(c, 0, &im[0], &t[0]);
		score_add(c, 1, &im[1], &t[1]);
	}
	ogm_exr_free(t[0].exr);
	ogm_exr_free(t[1].exr);
	return err;
}

/* full_body_diffuse.js, full_light_diffuse.js, relight_diffuse.js,
 * hemi_diffuse.js (and the truth's diffuse files) */
static int diffuse(struct ictx *c)
{
	struct img im[2];
	size_t rn = (size_t)c->rw * c->rh;
	int nb = c->gw * c->gh, err;
	char p[PATH_MAX];
	float *rv = malloc(rn * 4 * sizeof(float)),
	      *hv = malloc((size_t)nb * 2 * sizeof(float));

	memset(im, 0, sizeof(im));
	err = !rv || !hv ? ogm_errmsg_set(c->msg, c->len, OGM_ERR_NOMEM,
	                                  "report: diffuse data")
	                 : OGM_OK;
	if (err || (err = load_diffuse(c, c->in->separated, im)) ||
	    (err = write_full(c, "body_diffuse", &im[0])) ||
	    (err = write_full(c, "light_diffuse", &im[1])) ||
	    (c->in->truth && (err = truth_diffuse(c, im))))
		goto out;
	for (int k = 0; k < 4; k++)
		block_mean(k < 3 ? im[0].pl[k] : im[1].pl[0], c->w, c->h, c->f,
		           rv + rn * k);
	for (int b = 0; b < nb; b++) {
		hv[b * 2] = hemi_mean(c, &im[0], b);
		hv[b * 2 + 1] = hemi_mean(c, &im[1], b);
	}
	path_join(p, sizeof(p), c->data, "relight_diffuse.js", NULL);
	if ((err = report_data_floats(p, "relight/diffuse", rv, rn * 4,
	                              REPORT_DATA_F32, c->msg, c->len)))
		goto out;
	path_join(p, sizeof(p), c->data, "hemi_diffuse.js", NULL);
	err = report_data_floats(p, "hemi/diffuse", hv, (size_t)nb * 2,
	                         REPORT_DATA_F32, c->msg, c->len);
out:
	ogm_exr_free(im[0].exr);
	ogm_exr_free(im[1].exr);
	free(rv);
	free(hv);
	return err;
}

static void describe(const struct ictx *c, json_t *meta, int ndir)
{
	json_t *dirs = json_array();

	for (int d = 0; d < ndir; d++)
		json_array_append_new(
		        dirs, json_pack("[ffs]", dir_angle(c, d, "theta_deg"),
		                        dir_angle(c, d, "phi_deg"),
		                        dir_file(c, d) ? dir_file(c, d) : ""));
	json_object_set_new(meta, "directions", dirs);
	json_object_set_new(meta, "panel", json_integer(c->in->panel));
	json_object_set_new(meta, "image",
	                    json_pack("{sisisb}", "w", c->w, "h", c->h, "input",
	                              c->ds != NULL));
	json_object_set_new(
	        meta, "relight",
	        json_pack("{sisisisbsisf}", "w", c->rw, "h", c->rh, "block",
	                  c->f, "input", c->ds != NULL, "max",
	                  c->in->relight_max, "mb",
	                  report_images_relight_bytes(c->w, c->h, c->f, ndir,
	                                              c->ds != NULL) /
	                          1e6));
	json_object_set_new(meta, "relight_budget_mb",
	                    json_integer(c->in->relight_budget_mb));
	json_object_set_new(
	        meta, "hemi",
	        json_pack("{sisisi}", "w", c->gw, "h", c->gh, "block", c->b));
	if (c->in->truth)
		json_object_set_new(meta, "truth",
		                    json_pack("{sssiso}", "dir", c->in->truth,
		                              "directions", ndir, "scores",
		                              scores_json(c)));
}

size_t report_images_relight_bytes(int w, int h, int f, int ndir, int input)
{
	size_t n = (size_t)((w + f - 1) / f) * (size_t)((h + f - 1) / f);
	size_t raw = n * (size_t)(input ? 7 : 4) * 2; /* float16 planes */

	/* base64 (4 per 3 bytes) and the ogmData(...) wrapper */
	return (size_t)ndir * ((raw + 2) / 3 * 4 + 80);
}

/* The block factor of the relighting images: 1 for full resolution,
 * the smallest that keeps the long side at most relight_max, or (auto)
 * the smallest whose files fit the budget. */
static int relight_block(const struct report_images_in *in, int w, int h,
                         int ndir)
{
	int m = w > h ? w : h, f = 1;

	if (in->relight_max < 0)
		return 1;
	if (in->relight_max > 0)
		return (m + in->relight_max - 1) / in->relight_max;
	while (f < m &&
	       report_images_relight_bytes(w, h, f, ndir, in->input != NULL) >
	               (size_t)in->relight_budget_mb * 1000000)
		f++;
	return f;
}

int report_images_write(const struct report_images_in *in, const char *datadir,
                        json_t *meta, char *msg, size_t len)
{
	json_t *sin = json_object_get(in->summary, "input");
	int ndir = (int)json_array_size(
	        json_object_get(in->summary, "directions"));
	struct ictx c = {.in = in, .data = datadir, .msg = msg, .len = len};
	int err = OGM_OK, m;
	char p[PATH_MAX];

	c.w = (int)json_integer_value(json_object_get(sin, "width"));
	c.h = (int)json_integer_value(json_object_get(sin, "height"));
	if (c.w <= 0 || c.h <= 0 || ndir <= 0)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s/summary.json: no image size or no "
		                      "directions",
		                      in->separated);
	m = c.w > c.h ? c.w : c.h;
	c.f = relight_block(in, c.w, c.h, ndir);
	c.rw = (c.w + c.f - 1) / c.f;
	c.rh = (c.h + c.f - 1) / c.f;
	c.b = (m + HEMI_GRID - 1) / HEMI_GRID;
	c.gw = (c.w + c.b - 1) / c.b;
	c.gh = (c.h + c.b - 1) / c.b;
	if (in->input &&
	    ((err = dataset_open(in->input, in->pass, &c.ds, msg, len)) ||
	     (!in->no_verify &&
	      (err = dataset_attach_manifest(c.ds, msg, len))))) {
		dataset_free(c.ds);
		return err;
	}
	c.relight = malloc((size_t)c.rw * c.rh * 7 * sizeof(float));
	c.hemi = malloc((size_t)ndir * c.gw * c.gh * 3 * sizeof(float));
	if (!c.relight || !c.hemi)
		err = ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                     "report: %d directions", ndir);
	if (!err)
		err = diffuse(&c);
	for (int d = 0; d < ndir && !err; d++)
		err = one_dir(&c, d);
	path_join(p, sizeof(p), datadir, "hemi.js", NULL);
	if (!err)
		err = report_data_floats(p, "hemi", c.hemi,
		                         (size_t)ndir * c.gw * c.gh * 3,
		                         REPORT_DATA_F32, msg, len);
	if (!err)
		describe(&c, meta, ndir);
	free(c.relight);
	free(c.hemi);
	dataset_free(c.ds);
	return err;
}

int report_images_map(const char *exr, const char *datadir, const char *name,
                      json_t *maps, char *msg, size_t len)
{
	struct report_images_in in = {.no_verify = 1};
	struct ictx c = {.in = &in, .data = datadir, .msg = msg, .len = len};
	struct img im;
	char file[96];
	int err;

	if ((err = load(&c, exr, NULL, &im)))
		return err;
	c.w = ogm_exr_width(im.exr);
	c.h = ogm_exr_height(im.exr);
	snprintf(file, sizeof(file), "map_%s", name);
	err = write_full(&c, file, &im);
	if (!err)
		json_array_append_new(
		        maps, json_pack("{sssisisi}", "name", name, "w", c.w,
		                        "h", c.h, "channels", im.grey ? 1 : 3));
	ogm_exr_free(im.exr);
	return err;
}
