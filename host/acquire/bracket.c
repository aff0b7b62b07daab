/* bracket.c - one direction's exposures and their HDR merge
 *
 * Which exposures (the fixed bracket, or the adaptive choice from a
 * metering shot), taking them, and merging them with the dark frames into
 * hdr/<pass>/tTTT_pPPP.exr, recorded in journal and manifest.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "acquire/internal.h"
#include "common/exr.h"
#include "files/dataset.h" // dataset_filename
#include "files/manifest.h"
#include "link/clock.h"
#include "link/session.h"
#include "ogm_err.h"
#include "radiometry/bracketfile.h"

#define MANIFEST_EVERY 64 /* directions between manifest writes */

void bracket_clear(struct bracket *b)
{
	for (unsigned i = 0; i < b->n; i++)
		camera_frame_clear(&b->fr[i]);
	b->n = 0;
}

/* Which exposures a direction needs (adaptive bracketing), from a fast
 * metering shot. What the measurement needs is each pixel's colour to the
 * target SNR, not each channel's: the paper's samples are primary-coloured
 * (red: 0.90, 0.12, 0.004), and asking the near-black blue of a red sample
 * for SNR 100 on its own signal needs 200x the red's exposure and keeps
 * the 15 s shot in every direction. So channel c of a pixel is good
 * enough at an exposure when it does not saturate and its noise (shot +
 * read, in DN/s) is
 *     sigma_c <= max(rate_c, floor * rate_max) / target_snr,
 * rate_max the pixel's brightest channel, floor the plan's
 * adaptive.floor (default 1: every channel known to 1/target_snr of the
 * pixel's brightness; 0: each channel on its own signal, the strict
 * rule). The floor is relative to the pixel and not to the white plate
 * because the white passes run after the sample's (one plate swap), so
 * the white is not known when the sample is metered.
 *
 * Each channel of each pixel accepts the exposures from the shortest one
 * that is good enough to the longest one that does not saturate (noise
 * falls with the exposure time, so that is an interval of the sorted
 * list); where none is good enough only the longest unsaturated, where
 * even the metering shot saturates only the shortest. The bracket is the
 * subset of least total time holding one exposure of every interval
 * (weighted interval stabbing, a DP over the sorted list): exposures
 * that are only saturated or dominated by a longer one never enter it. */
static void stab_intervals(const unsigned char iv[][PLAN_MAX_EXPOSURES],
                           const double *t, unsigned n, unsigned *pick)
{
	double f[PLAN_MAX_EXPOSURES];
	int from[PLAN_MAX_EXPOSURES], end = -1;
	double best = INFINITY;

	/* f[i]: least time of a set whose longest member is i and that
	 * stabs every interval ending before i; from[i] its previous member
	 * (-1: none). k can precede i when no interval lies strictly
	 * between them. */
	for (unsigned i = 0; i < n; i++) {
		f[i] = INFINITY;
		from[i] = -1;
		for (int k = (int)i - 1; k >= -1; k--) {
			int gap = 0;
			for (unsigned lo = (unsigned)(k + 1); lo < i && !gap;
			     lo++)
				for (unsigned hi = lo; hi < i && !gap; hi++)
					gap = iv[lo][hi];
			if (gap)
				break; /* and for every smaller k too */
			double v = (k < 0 ? 0 : f[k]) + t[i];
			if (v < f[i]) {
				f[i] = v;
				from[i] = k;
			}
		}
	}
	for (unsigned i = 0; i < n; i++) {
		int gap = 0;
		for (unsigned lo = i + 1; lo < n && !gap; lo++)
			for (unsigned hi = lo; hi < n && !gap; hi++)
				gap = iv[lo][hi];
		if (!gap && f[i] < best) {
			best = f[i];
			end = (int)i;
		}
	}
	for (unsigned i = 0; i < n; i++)
		pick[i] = 0;
	for (int i = end; i >= 0; i = from[i])
		pick[i] = 1;
}

/* The interval of sorted exposures t[0..n) each channel of each pixel of
 * the metering frame accepts, marked in iv[lo][hi] (stab_intervals). */
static void mark_intervals(const struct cap *c, const uint16_t *data,
                           const double *t, unsigned n,
                           unsigned char iv[][PLAN_MAX_EXPOSURES])
{
	const struct camera_sensor *se = &c->hp.sensor;
	double white = se->white_level_dn, black = se->black_level_dn;
	double lim = black + (white - black) * 0.9, g = se->gain_e_per_dn;
	double rn = se->read_noise_dn, tm = c->p->metering_us / 1e6;

	for (size_t px = 0; px < c->npix; px++) {
		double rmax = 0;
		/* A channel saturated in the metering shot is at least this
		 * bright: a lower bound keeps the floor conservative. */
		for (int k = 0; k < 3; k++) {
			double r = (data[px * 3 + (size_t)k] - black) / tm;
			if (r > rmax)
				rmax = r;
		}
		for (int k = 0; k < 3; k++) {
			double d = data[px * 3 + (size_t)k];
			double rate = fmax((d - black) / tm, 0);
			double need = fmax(rate, c->p->adaptive_floor * rmax);
			int lo = -1, hi = -1;
			if (d >= lim) { /* brighter than we can meter */
				iv[0][0] = 1;
				continue;
			}
			for (unsigned i = 0; i < n; i++) {
				double s = rate * t[i];
				if (black + s >= lim)
					break; /* this and longer saturate */
				hi = (int)i;
				/* noise of the rate estimate, DN/s */
				double sig = sqrt(s / g + rn * rn) / t[i];
				if (lo < 0 && sig * c->p->target_snr <= need)
					lo = (int)i;
			}
			if (hi < 0)
				lo = hi = 0; /* saturates everywhere */
			else if (lo < 0)
				lo = hi; /* target out of reach */
			iv[lo][hi] = 1;
		}
	}
}

static int choose_exposures(struct cap *c, unsigned *use)
{
	struct camera_frame fr = {0};
	unsigned n = c->p->nexposures, ord[PLAN_MAX_EXPOSURES];
	unsigned pick[PLAN_MAX_EXPOSURES];
	double t[PLAN_MAX_EXPOSURES];
	unsigned char iv[PLAN_MAX_EXPOSURES][PLAN_MAX_EXPOSURES] = {{0}};
	int err = expose_frame(
	        c, c->p->metering_us, 0,
	        expose_slot(c->pass_now, c->dir_now, PLAN_MAX_EXPOSURES), &fr);

	if (err)
		return err;
	/* ord: the plan's exposures by time (insertion sort, n <= 16). */
	for (unsigned j = 0; j < n; j++) {
		unsigned i = j;
		for (; i > 0 &&
		       c->p->exposure_us[ord[i - 1]] > c->p->exposure_us[j];
		     i--)
			ord[i] = ord[i - 1];
		ord[i] = j;
	}
	for (unsigned i = 0; i < n; i++)
		t[i] = c->p->exposure_us[ord[i]] / 1e6;
	mark_intervals(c, fr.data, t, n, iv);
	camera_frame_clear(&fr);
	stab_intervals((const unsigned char(*)[PLAN_MAX_EXPOSURES])iv, t, n,
	               pick);
	for (unsigned i = 0; i < n; i++)
		use[ord[i]] = pick[i];
	return OGM_OK;
}

int bracket_take(struct cap *c, struct bracket *b)
{
	unsigned use[PLAN_MAX_EXPOSURES];
	time_t now = time(NULL);
	struct tm tm;
	int err;

	gmtime_r(&now, &tm);
	strftime(b->utc, sizeof b->utc, "%Y-%m-%dT%H:%M:%SZ", &tm);
	b->t_start = clock_now_us(c->s->clk);
	for (unsigned j = 0; j < c->p->nexposures; j++)
		use[j] = 1;
	if (c->p->adaptive) {
		err = choose_exposures(c, use);
		if (err)
			return err;
	}
	for (unsigned j = 0; j < c->p->nexposures; j++) {
		c->st->exposure_fixed_s += c->p->exposure_us[j] / 1e6;
		if (!use[j])
			continue;
		err = expose_frame(c, c->p->exposure_us[j], 0,
		                   expose_slot(c->pass_now, c->dir_now, j),
		                   &b->fr[b->n]);
		if (err)
			return err;
		b->idx[b->n++] = j;
	}
	b->t_end = clock_now_us(c->s->clk);
	return OGM_OK;
}

/* The light polarizer's angle the controller reported at the end of the
 * direction's move (the plan's angle is only what was asked for). */
static double polarizer_deg(const struct cap *c, const struct bracket *b)
{
	return rig_steps_to_deg(&c->s->rig, OGM_AXIS_POLARIZER,
	                        b->pos.pos[OGM_AXIS_POLARIZER]);
}

/* The bracket's merge: linear frames by hdr_merge (divided by the PRNU
 * map with camera.flat_field: the capture's own dark frames stay the
 * dark, they are measured per exposure), a non-linear camera's
 * through the profile's response curve (its dark frames are not used: the
 * curve maps codes to exposure, black included). */
static int merge(struct cap *c, const struct hdr_frame *hf, unsigned n,
                 float *rad, uint8_t *mask)
{
	struct response_frame rf[PLAN_MAX_EXPOSURES];

	if (!c->has_response) {
		int err = hdr_merge(&c->hp, hf, n, c->p->roi_w, c->p->roi_h, 3,
		                    rad, mask, NULL, c->why, sizeof c->why);
		if (!err && c->maps.gain) /* camera.flat_field */
			fpnmap_flatten(&c->maps, rad);
		return err;
	}
	for (unsigned i = 0; i < n; i++)
		rf[i] = (struct response_frame){hf[i].data, hf[i].exposure_s};
	return response_merge(&c->resp, rf, n, c->p->roi_w, c->p->roi_h, 3, rad,
	                      mask, c->why, sizeof c->why);
}

/* The merged radiance and mask as hdr/<pass>/<name> (rel), with the
 * bracket's attributes. */
static int write_hdr(struct cap *c, int pass, const struct plan_dir *d,
                     const struct bracket *b, const char *rel)
{
	struct hdr_frame hf[PLAN_MAX_EXPOSURES];
	char path[CAP_PATH];
	float *rad = malloc(c->npix * 3 * sizeof(float));
	uint8_t *mask = malloc(c->npix);
	struct ogm_exr *img = NULL;
	float ex[PLAN_MAX_EXPOSURES];
	int err;

	if (!rad || !mask) {
		free(rad);
		free(mask);
		return OGM_ERR_NOMEM;
	}
	for (unsigned i = 0; i < b->n; i++) {
		hf[i].data = b->fr[i].data;
		hf[i].dark = c->dark[b->idx[i]];
		hf[i].dark_frames = c->p->dark_frames;
		hf[i].exposure_s = b->fr[i].exposure_us / 1e6;
		ex[i] = (float)hf[i].exposure_s;
	}
	err = merge(c, hf, b->n, rad, mask);
	snprintf(path, sizeof path, "%s/%s", c->dir, rel);
	if (!err)
		err = store_planes(path, rad, 3, c->p->roi_w, c->p->roi_h,
		                   &c->tags, mask, d->theta_deg, d->phi_deg,
		                   c->has_response ? "relative radiance"
		                                   : "DN/s",
		                   &img, c->why, sizeof c->why);
	if (!err) {
		ogm_exr_set_floatvec(img, OGM_EXR_ATTR_EXPOSURES, ex, (int)b->n,
		                     c->lib, sizeof c->lib);
		ogm_exr_set_string(img, OGM_EXR_ATTR_PASS, plan_pass_name(pass),
		                   c->lib, sizeof c->lib);
		ogm_exr_set_float(img, OGM_EXR_ATTR_POLARIZER,
		                  (float)polarizer_deg(c, b), c->lib,
		                  sizeof c->lib);
		ogm_exr_set_int(img, OGM_EXR_ATTR_ANALYZER, c->analyzer == 1,
		                c->lib, sizeof c->lib);
		err = ogm_exr_write(img, path, c->lib, sizeof c->lib);
		if (err)
			cap_fail(c, err, "%s", c->lib);
	}
	ogm_exr_free(img);
	free(rad);
	free(mask);
	return err;
}

/* The bracket's raw frames as raw/<pass>/<name> (rel), with everything
 * the merge used (plan key keep_brackets; `ogm remerge` reads them). */
static int write_raw(struct cap *c, int pass, const struct plan_dir *d,
                     const struct bracket *b, const char *rel)
{
	struct bracketfile *bf = calloc(1, sizeof *bf);
	char path[CAP_PATH];
	int err;

	if (!bf)
		return OGM_ERR_NOMEM;
	bf->width = (int)c->p->roi_w;
	bf->height = (int)c->p->roi_h;
	bf->channels = 3;
	bf->n = b->n;
	for (unsigned i = 0; i < b->n; i++) {
		const struct camera_frame *f = &b->fr[i];
		bf->fr[i] = (struct bracketfile_frame){f->data,
		                                       f->exposure_us,
		                                       f->exposure_reported,
		                                       f->seq,
		                                       f->driver_seq,
		                                       f->timestamp_us,
		                                       f->trigger_start_us,
		                                       f->trigger_end_us};
	}
	bf->hp = c->hp;
	bf->dark_frames = c->p->dark_frames;
	bf->camera_gain = c->p->gain;
	bf->nonlinear = c->has_response;
	bf->theta_deg = d->theta_deg;
	bf->phi_deg = d->phi_deg;
	snprintf(bf->pass, sizeof bf->pass, "%s", plan_pass_name(pass));
	bf->polarizer_deg = polarizer_deg(c, b);
	bf->analyzer_in = c->analyzer == 1;
	memcpy(bf->win, c->tags.win, sizeof bf->win);
	bf->owner = c->p->owner;
	bf->comments = c->p->comments;
	snprintf(path, sizeof path, "%s/%s", c->dir, rel);
	err = bracketfile_write(path, bf, c->lib, sizeof c->lib);
	free(bf); /* the frames' data is the bracket's */
	if (err)
		cap_fail(c, err, "%s", c->lib);
	return err;
}

/* Merge and write one direction's HDR image (and with keep_brackets its
 * raw frames); record them. */
int bracket_store(struct cap *c, int pass, const struct plan_dir *d,
                  struct bracket *b)
{
	struct manifest_entry e;
	char name[64], rel[MANIFEST_PATH_LEN], raw[MANIFEST_PATH_LEN];
	int err;

	dataset_filename(name, sizeof name, d->theta_deg, d->phi_deg);
	snprintf(rel, sizeof rel, "hdr/%s/%s", plan_pass_name(pass), name);
	snprintf(raw, sizeof raw, "raw/%s/%s", plan_pass_name(pass), name);
	err = write_hdr(c, pass, d, b, rel);
	if (!err && c->p->keep_brackets)
		err = write_raw(c, pass, d, b, raw);
	if (err)
		return err;
	manifest_entry_init(&e);
	snprintf(e.pass, sizeof e.pass, "%s", plan_pass_name(pass));
	e.theta_deg = d->theta_deg;
	e.phi_deg = d->phi_deg;
	e.has_positions = 1;
	memcpy(e.position_steps, b->pos.pos, sizeof e.position_steps);
	e.nexposures = (int)b->n;
	for (unsigned i = 0; i < b->n; i++)
		e.exposure_s[i] = b->fr[i].exposure_us / 1e6;
	e.rig_time_us_start = (int64_t)b->t_start;
	e.rig_time_us_end = (int64_t)b->t_end;
	snprintf(e.utc, sizeof e.utc, "%s", b->utc);
	e.light_polarizer_deg = polarizer_deg(c, b);
	e.analyzer_in = c->analyzer == 1;
	e.analyzer_deg = c->p->analyzer_deg;
	err = manifest_entry_add_file(&e, c->dir, rel, c->lib, sizeof c->lib);
	if (!err && c->p->keep_brackets)
		err = manifest_entry_add_file(&e, c->dir, raw, c->lib,
		                              sizeof c->lib);
	if (!err)
		err = manifest_put(c->man, &e, c->lib, sizeof c->lib);
	if (err)
		return cap_fail(c, err, "manifest: %s", c->lib);
	/* The journal line is the durable record; manifest.json grows with
	 * the capture, so it is rewritten now and then and at pass ends. */
	err = journal_entry(c, &e);
	if (!err && ++c->since_manifest >= MANIFEST_EVERY) {
		c->since_manifest = 0;
		err = journal_write_manifest(c);
	}
	return err;
}
