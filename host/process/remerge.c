/* remerge.c - a dataset's kept brackets merged again (remerge.h) */
#include "process/remerge.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "common/exr.h"
#include "common/outdir.h"
#include "files/manifest.h"
#include "radiometry/bracketfile.h"
#include "radiometry/hdr.h"
#include "radiometry/hdrfile.h"
#include "radiometry/fpnmap.h" // fpnmap_flatten
#include "radiometry/profile.h"
#include "radiometry/rawfile.h"
#include "radiometry/response.h"
#include "ogm_err.h"

#define MAX_DARKS MANIFEST_MAX_EXPOSURES
#define MAX_PASSES 8

/* One run. */
struct job {
	const struct remerge_opts *o;
	const char *dataset;
	struct manifest *m;
	struct ogm_outdir od;
	struct profile prof; /* -p's, or the dataset's copy (response) */
	int have_prof;
	struct fpnmap maps;     /* the capture's flat field (dataset copy) */
	float *dark[MAX_DARKS]; /* dark frames read so far, by exposure */
	int dark_w[MAX_DARKS], dark_h[MAX_DARKS];
	long long dark_us[MAX_DARKS];
	int ndark;
	char *msg;
	size_t len;
};

void remerge_opts_default(struct remerge_opts *o)
{
	memset(o, 0, sizeof *o);
	o->margin = -1;
	o->min_snr = -1;
}

/* The entry's kept bracket, or NULL. */
static const struct manifest_file *raw_file(const struct manifest_entry *e)
{
	for (int k = 0; k < e->nfiles; k++)
		if (!strncmp(e->files[k].path, "raw/", 4))
			return &e->files[k];
	return NULL;
}

static int selected(const struct job *j, const struct manifest_entry *e)
{
	return raw_file(e) && (!j->o->pass || !strcmp(e->pass, j->o->pass));
}

/* A pass name is a folder name in OUT: only a capture's kind of name
 * ("white_crossed"), never a path. */
static int pass_ok(const char *pass)
{
	if (!pass[0])
		return 0;
	for (const char *c = pass; *c; c++)
		if (!((*c >= 'a' && *c <= 'z') || *c == '_'))
			return 0;
	return 1;
}

/* The dataset's file f, checked against its record: DATASET/PATH. */
static int checked_path(struct job *j, const struct manifest_file *f,
                        char *path, size_t n)
{
	snprintf(path, n, "%s/%s", j->dataset, f->path);
	return manifest_verify_file(f, j->dataset, j->msg, j->len);
}

/* The dark frame of exposure us (NULL: the dataset has none, and the
 * capture subtracted the black level as the merge does now). */
static int dark_for(struct job *j, uint32_t us, int w, int h, const float **out)
{
	char path[PATH_MAX + 300];
	struct rawfile r = {0};
	int err;

	*out = NULL;
	for (int i = 0; i < j->ndark; i++)
		if (j->dark_us[i] == us) {
			if (j->dark_w[i] != w || j->dark_h[i] != h)
				break;
			*out = j->dark[i];
			return OGM_OK;
		}
	for (int i = 0; i < manifest_dark_count(j->m); i++) {
		const struct manifest_dark *d = manifest_dark_at(j->m, i);
		if (llround(d->exposure_s * 1e6) != (long long)us)
			continue;
		if ((err = checked_path(j, &d->file, path, sizeof path)) ||
		    (err = rawfile_read(path, 1, &r, j->msg, j->len)))
			return err;
		if (r.width != w || r.height != h || r.channels != 3 ||
		    j->ndark == MAX_DARKS) {
			rawfile_clear(&r);
			return ogm_errmsg_set(j->msg, j->len, OGM_ERR_FORMAT,
			                      "%s is not %dx%d RGB like the "
			                      "dataset's brackets",
			                      path, w, h);
		}
		j->dark[j->ndark] = r.dark; /* the job's now */
		j->dark_w[j->ndark] = w;
		j->dark_h[j->ndark] = h;
		j->dark_us[j->ndark++] = us;
		*out = r.dark;
		return OGM_OK;
	}
	return OGM_OK;
}

/* The merge's model: the capture's, with the options over it. */
static void model(const struct job *j, const struct bracketfile *b,
                  struct hdr_params *hp, int *nonlinear)
{
	const struct remerge_opts *o = j->o;

	*hp = b->hp;
	*nonlinear = b->nonlinear;
	if (o->profile) {
		*nonlinear = j->prof.has_response;
		if (!*nonlinear && profile_has_sensor(&j->prof))
			profile_sensor(&j->prof, &hp->sensor);
	}
	if (o->have_sensor) {
		hp->sensor.gain_e_per_dn = o->sensor[0];
		hp->sensor.read_noise_dn = o->sensor[1];
		hp->sensor.black_level_dn = o->sensor[2];
		hp->sensor.white_level_dn = o->sensor[3];
	}
	if (o->margin >= 0)
		hp->saturation_margin = o->margin;
	if (o->min_snr >= 0)
		hp->min_snr = o->min_snr;
}

static int merge(struct job *j, const struct bracketfile *b, float *rad,
                 uint8_t *mask)
{
	struct hdr_frame hf[HDR_MAX_FRAMES];
	struct response_frame rf[HDR_MAX_FRAMES];
	struct hdr_params hp;
	int nonlinear, err;

	model(j, b, &hp, &nonlinear);
	for (unsigned i = 0; i < b->n; i++) {
		hf[i] = (struct hdr_frame){b->fr[i].data, NULL, b->dark_frames,
		                           b->fr[i].exposure_us / 1e6};
		rf[i] = (struct response_frame){hf[i].data, hf[i].exposure_s};
		if (nonlinear)
			continue;
		err = dark_for(j, b->fr[i].exposure_us, b->width, b->height,
		               &hf[i].dark);
		if (err)
			return err;
	}
	if (nonlinear) {
		if (!j->have_prof)
			return ogm_errmsg_set(
			        j->msg, j->len, OGM_ERR_NOT_FOUND,
			        "%s: the capture merged through a camera "
			        "profile's response curve and the dataset "
			        "records no profile: give --profile",
			        j->dataset);
		return response_merge(&j->prof.response, rf, b->n,
		                      (uint32_t)b->width, (uint32_t)b->height,
		                      b->channels, rad, mask, j->msg, j->len);
	}
	err = hdr_merge(&hp, hf, b->n, (uint32_t)b->width, (uint32_t)b->height,
	                b->channels, rad, mask, NULL, j->msg, j->len);
	if (!err && j->maps.gain) {
		if (j->maps.width != (uint32_t)b->width ||
		    j->maps.height != (uint32_t)b->height ||
		    j->maps.channels != b->channels)
			return ogm_errmsg_set(j->msg, j->len, OGM_ERR_FORMAT,
			                      "%s: the flat-field maps are not "
			                      "the brackets' size",
			                      j->dataset);
		fpnmap_flatten(&j->maps, rad);
	}
	return err;
}

/* One kept bracket into OUT.tmp/hdr/<pass>/<name>. */
static int one(struct job *j, const struct manifest_entry *e)
{
	const struct manifest_file *f = raw_file(e);
	const char *name = strrchr(f->path, '/') + 1;
	char path[PATH_MAX + 300], dst[PATH_MAX + 300];
	struct bracketfile *b = calloc(1, sizeof *b);
	struct ogm_exr *hdr = NULL;
	float *rad = NULL, ex[HDR_MAX_FRAMES];
	uint8_t *mask = NULL;
	int err;

	if (!b)
		return OGM_ERR_NOMEM;
	if (!(err = checked_path(j, f, path, sizeof path)))
		err = bracketfile_read(path, b, j->msg, j->len);
	if (!err) {
		size_t npix = (size_t)b->width * (size_t)b->height;
		rad = malloc(npix * b->channels * sizeof *rad);
		mask = malloc(npix);
		if (!rad || !mask)
			err = ogm_errmsg_set(j->msg, j->len, OGM_ERR_NOMEM,
			                     "out of memory");
	}
	if (!err)
		err = merge(j, b, rad, mask);
	if (!err)
		err = ogm_exr_read_header(path, &hdr, j->msg, j->len);
	if (!err) {
		int nl;
		struct hdr_params hp;
		model(j, b, &hp, &nl);
		for (unsigned i = 0; i < b->n; i++)
			ex[i] = (float)(b->fr[i].exposure_us / 1e6);
		snprintf(dst, sizeof dst, "%s/hdr/%s/%s", j->od.tmp, e->pass,
		         name);
		err = hdrfile_write(dst, rad, mask, b->width, b->height,
		                    b->channels,
		                    nl ? "relative radiance" : "DN/s", ex,
		                    (int)b->n, hdr, j->msg, j->len);
	}
	ogm_exr_free(hdr);
	bracketfile_clear(b);
	free(b);
	free(rad);
	free(mask);
	return err;
}

/* OUT's hdr/<pass>/ folders for the passes with kept brackets. */
static int create_out(struct job *j, unsigned *total)
{
	char names[MAX_PASSES][MANIFEST_PASS_LEN + 8];
	const char *sub[MAX_PASSES + 2] = {"hdr"};
	size_t ns = 1;

	*total = 0;
	for (int i = 0; i < manifest_count(j->m); i++) {
		const struct manifest_entry *e = manifest_at(j->m, i);
		size_t k = 1;
		if (!selected(j, e))
			continue;
		if (!pass_ok(e->pass))
			return ogm_errmsg_set(j->msg, j->len, OGM_ERR_FORMAT,
			                      "%s/manifest.json: captures[%d]: "
			                      "pass is not a pass name",
			                      j->dataset, i);
		++*total;
		for (; k < ns && strcmp(sub[k] + 4, e->pass); k++)
			;
		if (k < ns || ns == MAX_PASSES + 1)
			continue;
		snprintf(names[ns - 1], sizeof names[0], "hdr/%s", e->pass);
		sub[ns] = names[ns - 1];
		ns++;
	}
	sub[ns] = NULL;
	if (!*total)
		return ogm_errmsg_set(
		        j->msg, j->len, OGM_ERR_NOT_FOUND,
		        "%s keeps no brackets%s%s (capture it with the plan "
		        "key keep_brackets: true)",
		        j->dataset, j->o->pass ? " of pass " : "",
		        j->o->pass ? j->o->pass : "");
	return ogm_outdir_create(&j->od, sub, j->msg, j->len);
}

/* The capture's flat field (manifest: camera.flat_field): the maps of
 * the dataset's profile copy, checked against it, whatever -p says. */
static int load_maps(struct job *j, const struct manifest_file *pf)
{
	struct profile copy;
	char path[PATH_MAX + 300];
	int err;

	if (!pf || !manifest_flat_field(j->m))
		return OGM_OK;
	if ((err = checked_path(j, pf, path, sizeof path)) ||
	    (err = profile_load(path, &copy, j->msg, j->len)))
		return err;
	return profile_maps_load(&copy, path, &j->maps, j->msg, j->len);
}

static int load_profile(struct job *j)
{
	const struct manifest_file *pf = manifest_profile(j->m);
	char path[PATH_MAX + 300];
	int err;

	if ((err = load_maps(j, pf)))
		return err;
	if (j->o->profile) {
		err = profile_load(j->o->profile, &j->prof, j->msg, j->len);
		j->have_prof = !err;
		return err;
	}
	if (!pf)
		return OGM_OK;
	if ((err = checked_path(j, pf, path, sizeof path)) ||
	    (err = profile_load(path, &j->prof, j->msg, j->len)))
		return err;
	j->have_prof = j->prof.has_response;
	return OGM_OK;
}

int remerge_run(const char *dataset, const char *out,
                const struct remerge_opts *o, struct remerge_stats *st,
                char *msg, size_t len)
{
	struct job j = {.o = o, .dataset = dataset, .msg = msg, .len = len};
	const char *in[2] = {dataset, o->profile};
	char path[PATH_MAX + 32];
	unsigned total = 0, done = 0;
	int err;

	memset(st, 0, sizeof *st);
	snprintf(path, sizeof path, "%s/manifest.json", dataset);
	err = ogm_outdir_check(&j.od, "remerge", out, in, 2, 0, msg, len);
	if (!err)
		err = manifest_read(path, &j.m, msg, len);
	if (!err)
		err = load_profile(&j);
	if (!err)
		err = create_out(&j, &total);
	for (int i = 0; !err && i < manifest_count(j.m); i++) {
		const struct manifest_entry *e = manifest_at(j.m, i);
		if (!selected(&j, e))
			continue;
		err = one(&j, e);
		if (!err && o->progress)
			o->progress(o->progress_ctx, ++done, total);
	}
	if (!err)
		err = ogm_outdir_commit(&j.od, msg, len);
	if (!err)
		st->brackets = done;
	ogm_outdir_abort(&j.od);
	for (int i = 0; i < j.ndark; i++)
		free(j.dark[i]);
	fpnmap_clear(&j.maps);
	manifest_free(j.m);
	return err;
}
