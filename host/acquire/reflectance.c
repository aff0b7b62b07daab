/* reflectance.c - white normalization of the passes into reflectance/
 *
 * After the light passes: each measured pass's HDR images over its white
 * pass's (the plate in the same polarizer configuration), scaled by the
 * plate's reflectance, into reflectance/<pass>/ with directions.csv; the
 * manifest entry of each direction gets the file as its second.
 *
 * Every run does this step, a resume of a complete dataset too: a
 * reflectance file is kept only when the journal records it with its
 * checksum, made from the two HDR images the dataset holds now (their
 * checksums), so a damaged or deleted file and one made from an HDR image
 * measured again since are made again; directions.csv is always written.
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
	char name[64], path[CAP_PATH];
	int err;

	dataset_filename(name, sizeof name, d->theta_deg, d->phi_deg);
	snprintf(path, sizeof path, "%s/hdr/%s/%s", c->dir,
	         plan_pass_name(pass), name);
	err = ogm_exr_read(path, img, c->lib, sizeof c->lib);
	if (!err)
		err = ogm_exr_check_layout(*img, path, (int)c->p->roi_w,
		                           (int)c->p->roi_h, rgbm, 4, c->lib,
		                           sizeof c->lib);
	if (err) {
		cap_fail(c, err, "%s", c->lib);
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

/* The file of pass at d (rel) and the entries of its two HDR images. */
struct target {
	int pass, white_pass;
	size_t i; /* index into the plan's directions */
	const struct plan_dir *d;
	char rel[MANIFEST_PATH_LEN];
	const struct manifest_entry *me, *we;
};

/* 1 if the journal's record of t's file still holds: the file has the
 * recorded checksum (into f, with its size) and was made from the HDR
 * images the dataset has now. */
static int up_to_date(struct cap *c, const struct target *t,
                      struct manifest_file *f)
{
	const struct refl_rec *r =
	        &c->refl[(size_t)t->pass * c->p->ndirs + t->i];
	struct manifest_entry e;

	manifest_entry_init(&e);
	if (!r->sha[0] || strcmp(r->from, t->me->files[0].sha256) ||
	    strcmp(r->white, t->we->files[0].sha256) ||
	    manifest_entry_add_file(&e, c->dir, t->rel, c->lib,
	                            sizeof c->lib) ||
	    strcmp(e.files[0].sha256, r->sha))
		return 0;
	*f = e.files[0];
	return 1;
}

/* Normalize t into its file (f: path, checksum, size) and record it. */
static int make_file(struct cap *c, const struct normalize_params *np,
                     const struct target *t, struct images *im,
                     struct manifest_file *f)
{
	const struct plan *p = c->p;
	struct manifest_entry e;
	char path[CAP_PATH];
	int err = normalize_dir(c, np, t->pass, t->white_pass, t->d, im);

	snprintf(path, sizeof path, "%s/%s", c->dir, t->rel);
	if (!err)
		err = store_planes(path, im->out, 3, p->roi_w, p->roi_h,
		                   &c->tags, im->om, t->d->theta_deg,
		                   t->d->phi_deg, "reflectance factor", NULL,
		                   c->why, sizeof c->why);
	manifest_entry_init(&e);
	if (!err &&
	    manifest_entry_add_file(&e, c->dir, t->rel, c->lib, sizeof c->lib))
		err = cap_fail(c, OGM_ERR_IO, "%s", c->lib);
	if (err)
		return err;
	*f = e.files[0];
	return journal_reflectance(c, t->pass, t->d, f, t->me->files[0].sha256,
	                           t->we->files[0].sha256);
}

/* The manifest entry of the pass at d gets its reflectance file too. */
static int add_to_manifest(struct cap *c, const struct target *t,
                           const struct manifest_file *f)
{
	struct manifest_entry e = *t->me;
	int err;

	/* the hdr file and the kept bracket stay; this one is added, or
	 * replaces the reflectance file of an earlier normalization */
	if (e.nfiles > 1 &&
	    !strncmp(e.files[e.nfiles - 1].path, "reflectance/", 12))
		e.nfiles--;
	e.files[e.nfiles++] = *f;
	err = manifest_put(c->man, &e, c->lib, sizeof c->lib);
	if (err)
		cap_fail(c, err, "manifest: %s", c->lib);
	return err;
}

/* Direction i of pass over white_pass: kept or made, and manifested;
 * *made counts the files made. */
static int one_direction(struct cap *c, const struct normalize_params *np,
                         int pass, int white_pass, size_t i, struct images *im,
                         unsigned *made)
{
	const struct plan_dir *d = &c->p->dirs[i];
	struct target t = {
	        .pass = pass, .white_pass = white_pass, .i = i, .d = d};
	struct manifest_file f;
	char name[64];
	int err;

	dataset_filename(name, sizeof name, d->theta_deg, d->phi_deg);
	snprintf(t.rel, sizeof t.rel, "reflectance/%s/%s", plan_pass_name(pass),
	         name);
	t.me = manifest_find(c->man, plan_pass_name(pass), d->theta_deg,
	                     d->phi_deg);
	t.we = manifest_find(c->man, plan_pass_name(white_pass), d->theta_deg,
	                     d->phi_deg);
	if (!t.me || !t.we)
		return cap_fail(c, OGM_ERR_STATE,
		                "white normalization of %s at theta %g phi %g: "
		                "the HDR images are not all recorded",
		                plan_pass_name(pass), d->theta_deg, d->phi_deg);
	/* The entry pointers stay valid: put replaces in place. */
	if (up_to_date(c, &t, &f)) {
		err = OGM_OK;
	} else {
		err = make_file(c, np, &t, im, &f);
		++*made;
	}
	if (!err)
		err = add_to_manifest(c, &t, &f);
	return err;
}

static int alloc_images(struct images *im, size_t npix)
{
	im->s = malloc(npix * 3 * sizeof(float));
	im->w = malloc(npix * 3 * sizeof(float));
	im->out = malloc(npix * 3 * sizeof(float));
	im->sm = malloc(npix);
	im->wm = malloc(npix);
	im->om = malloc(npix);
	return im->s && im->w && im->out && im->sm && im->wm && im->om
	               ? OGM_OK
	               : OGM_ERR_NOMEM;
}

static void free_images(struct images *im)
{
	free(im->s);
	free(im->w);
	free(im->out);
	free(im->sm);
	free(im->wm);
	free(im->om);
}

/* directions.csv of a pass: every direction's file. */
static int write_csv(struct cap *c, const char *dir)
{
	const struct plan *p = c->p;
	double *th = calloc(p->ndirs, sizeof *th);
	double *ph = calloc(p->ndirs, sizeof *ph);
	char **files = calloc(p->ndirs, sizeof *files);
	int err = th && ph && files ? OGM_OK : OGM_ERR_NOMEM;
	size_t n = 0;

	for (; !err && n < p->ndirs; n++) {
		char name[64];
		dataset_filename(name, sizeof name, p->dirs[n].theta_deg,
		                 p->dirs[n].phi_deg);
		th[n] = p->dirs[n].theta_deg;
		ph[n] = p->dirs[n].phi_deg;
		if (!(files[n] = strdup(name)))
			err = OGM_ERR_NOMEM;
	}
	if (!err) {
		err = dataset_write_csv(dir, th, ph, (const char *const *)files,
		                        (int)n, c->lib, sizeof c->lib);
		if (err)
			cap_fail(c, err, "%s", c->lib);
	}
	for (size_t i = 0; files && i < n; i++)
		free(files[i]);
	free(files);
	free(th);
	free(ph);
	return err;
}

static int normalize_pass(struct cap *c, int pass, int white_pass,
                          unsigned *made)
{
	const struct plan *p = c->p;
	struct normalize_params np;
	struct images im = {0};
	char dir[CAP_PATH];
	int err = alloc_images(&im, c->npix);

	snprintf(dir, sizeof dir, "%s/reflectance/%s", c->dir,
	         plan_pass_name(pass));
	if (!err)
		err = store_mkdir(dir, c->why, sizeof c->why);
	normalize_params_default(&np);
	for (int i = 0; i < 3; i++)
		np.plate_reflectance[i] = p->plate_reflectance[i];
	np.min_white = 1e-3; /* DN/s: the plate must be lit at all */
	np.has_colour = c->has_colour;
	memcpy(np.colour, c->colour, sizeof np.colour);
	for (size_t i = 0; i < p->ndirs && !err; i++)
		err = one_direction(c, &np, pass, white_pass, i, &im, made);
	if (!err)
		err = write_csv(c, dir);
	free_images(&im);
	return err;
}

int reflectance_all(struct cap *c)
{
	static const int pairs[][2] = {
	        {PLAN_PASS_SAMPLE, PLAN_PASS_WHITE},
	        {PLAN_PASS_CROSSED, PLAN_PASS_WHITE_CROSSED},
	        {PLAN_PASS_PARALLEL, PLAN_PASS_WHITE_PARALLEL}};
	unsigned made = 0;
	int err = OGM_OK;

	for (size_t i = 0; i < 3 && !err; i++)
		if (c->p->passes & (1u << pairs[i][0])) {
			log_info("white normalization: %s / %s",
			         plan_pass_name(pairs[i][0]),
			         plan_pass_name(pairs[i][1]));
			err = normalize_pass(c, pairs[i][0], pairs[i][1],
			                     &made);
		}
	if (!err && c->normalized)
		log_info("white normalization: %u file%s made again, the "
		         "others intact",
		         made, made == 1 ? "" : "s");
	if (!err)
		err = journal_write_manifest(c);
	if (!err && (made || !c->normalized))
		err = journal_record(c, "normalized");
	if (!err)
		c->normalized = 1;
	return err;
}
