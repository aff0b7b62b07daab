/* reflectance.c - white normalization of the passes into reflectance/
 *
 * After the light passes: each measured pass's HDR images over its white
 * pass's (the plate in the same polarizer configuration), scaled by the
 * plate's reflectance, into reflectance/<pass>/ with directions.csv; the
 * manifest entry of each direction gets the file as its second.
 */
#include <stdlib.h>
#include <string.h>

#include "acquire/internal.h"
#include "common/exr.h"
#include "files/dataset.h" // dataset_filename, dataset_write_csv
#include "files/manifest.h"
#include "ogm_err.h"
#include "radiometry/normalize.h"

static int read_hdr(struct cap *c, int pass, const struct plan_dir *d,
                    struct ogm_exr **img)
{
	static const char *const rgbm[] = {"R", "G", "B", "mask"};
	char name[64], path[1400];
	int err;

	dataset_filename(name, sizeof name, d->theta_deg, d->phi_deg);
	snprintf(path, sizeof path, "%s/hdr/%s/%s", c->dir,
	         plan_pass_name(pass), name);
	err = ogm_exr_read(path, img, c->why, sizeof c->why);
	if (!err)
		err = ogm_exr_check_layout(*img, path, (int)c->p->roi_w,
		                           (int)c->p->roi_h, rgbm, 4, c->why,
		                           sizeof c->why);
	if (err) {
		ogm_exr_free(*img);
		*img = NULL;
	}
	return err;
}

static void interleave(const struct ogm_exr *img, float *out, uint8_t *mask,
                       size_t n)
{
	static const char *const rgb[] = {"R", "G", "B"};
	const float *m = ogm_exr_plane_const(img, "mask");

	for (unsigned ch = 0; ch < 3; ch++) {
		const float *pl = ogm_exr_plane_const(img, rgb[ch]);
		for (size_t i = 0; i < n; i++)
			out[i * 3 + ch] = pl[i];
	}
	for (size_t i = 0; i < n; i++)
		mask[i] = m[i] != 0;
}

/* The working images of one pass's normalization. */
struct images {
	float *s, *w, *out; /* sample, white, reflectance: npix * 3 */
	uint8_t *sm, *wm, *om;
};

/* One direction: sample over white into out/om. */
static int normalize_dir(struct cap *c, const struct normalize_params *np,
                         int pass, int white_pass, const struct plan_dir *d,
                         struct images *im)
{
	struct ogm_exr *si = NULL, *wi = NULL;
	int err = read_hdr(c, pass, d, &si);

	if (!err)
		err = read_hdr(c, white_pass, d, &wi);
	if (!err) {
		interleave(si, im->s, im->sm, c->npix);
		interleave(wi, im->w, im->wm, c->npix);
		char m[256] = "";
		err = normalize_reflectance(np, im->s, im->w, NULL, im->sm,
		                            im->wm, c->npix, 3, im->out, im->om,
		                            NULL, m, sizeof m);
		if (err)
			cap_fail(c, err,
			         "white normalization of %s at theta %g phi %g "
			         "failed: %s",
			         plan_pass_name(pass), d->theta_deg, d->phi_deg,
			         m[0] ? m : ogm_strerror(err));
	}
	ogm_exr_free(si);
	ogm_exr_free(wi);
	return err;
}

/* The manifest entry of the pass at d gets its reflectance file too. */
static int add_to_manifest(struct cap *c, const char *pname,
                           const struct plan_dir *d, const char *name)
{
	const struct manifest_entry *me =
	        manifest_find(c->man, pname, d->theta_deg, d->phi_deg);
	struct manifest_entry e;
	char rel[300], why[512];
	int err;

	if (!me)
		return OGM_OK;
	e = *me;
	snprintf(rel, sizeof rel, "reflectance/%s/%s", pname, name);
	e.nfiles = 1; /* the hdr file; this is the second */
	err = manifest_entry_add_file(&e, c->dir, rel, why, sizeof why);
	if (!err)
		err = manifest_put(c->man, &e, why, sizeof why);
	if (err)
		cap_fail(c, err, "manifest: %s", why);
	return err;
}

static int normalize_pass(struct cap *c, int pass, int white_pass)
{
	const struct plan *p = c->p;
	const char *pname = plan_pass_name(pass);
	struct normalize_params np;
	struct images im = {
	        .s = malloc(c->npix * 3 * sizeof(float)),
	        .w = malloc(c->npix * 3 * sizeof(float)),
	        .out = malloc(c->npix * 3 * sizeof(float)),
	        .sm = malloc(c->npix),
	        .wm = malloc(c->npix),
	        .om = malloc(c->npix),
	};
	double *th = calloc(p->ndirs, sizeof *th);
	double *ph = calloc(p->ndirs, sizeof *ph);
	char **files = calloc(p->ndirs, sizeof *files);
	char dir[1200];
	int err = OGM_OK, nrows = 0;

	snprintf(dir, sizeof dir, "%s/reflectance/%s", c->dir, pname);
	if (!im.s || !im.w || !im.out || !im.sm || !im.wm || !im.om || !th ||
	    !ph || !files)
		err = OGM_ERR_NOMEM;
	if (!err)
		err = store_mkdir(dir, c->why, sizeof c->why);
	normalize_params_default(&np);
	for (int i = 0; i < 3; i++)
		np.plate_reflectance[i] = p->plate_reflectance[i];
	np.min_white = 1e-3; /* DN/s: the plate must be lit at all */
	for (size_t i = 0; i < p->ndirs && !err; i++) {
		const struct plan_dir *d = &p->dirs[i];
		char name[64], path[1400];
		err = normalize_dir(c, &np, pass, white_pass, d, &im);
		dataset_filename(name, sizeof name, d->theta_deg, d->phi_deg);
		snprintf(path, sizeof path, "%s/%s", dir, name);
		if (!err)
			err = store_planes(path, im.out, 3, p->roi_w, p->roi_h,
			                   im.om, d->theta_deg, d->phi_deg,
			                   "reflectance factor", NULL, c->why,
			                   sizeof c->why);
		if (!err)
			err = add_to_manifest(c, pname, d, name);
		th[nrows] = d->theta_deg;
		ph[nrows] = d->phi_deg;
		files[nrows] = strdup(name);
		if (!files[nrows++] && !err)
			err = OGM_ERR_NOMEM;
	}
	if (!err) {
		err = dataset_write_csv(dir, th, ph, (const char *const *)files,
		                        nrows, c->why, sizeof c->why);
	}
	for (int i = 0; files && i < nrows; i++)
		free(files[i]);
	free(files);
	free(th);
	free(ph);
	free(im.s);
	free(im.w);
	free(im.out);
	free(im.sm);
	free(im.wm);
	free(im.om);
	return err;
}

int reflectance_all(struct cap *c)
{
	static const int pairs[][2] = {
	        {PLAN_PASS_SAMPLE, PLAN_PASS_WHITE},
	        {PLAN_PASS_CROSSED, PLAN_PASS_WHITE_CROSSED},
	        {PLAN_PASS_PARALLEL, PLAN_PASS_WHITE_PARALLEL}};
	int err = OGM_OK;

	for (size_t i = 0; i < 3 && !err; i++)
		if (c->p->passes & (1u << pairs[i][0])) {
			log_info("white normalization: %s / %s",
			         plan_pass_name(pairs[i][0]),
			         plan_pass_name(pairs[i][1]));
			err = normalize_pass(c, pairs[i][0], pairs[i][1]);
		}
	if (!err)
		err = journal_write_manifest(c);
	if (!err)
		err = journal_record(c, "normalized");
	return err;
}
