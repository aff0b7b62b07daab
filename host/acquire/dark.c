/* dark.c - the mean dark frame of every exposure time, shutter closed
 *
 * Taken once per dataset (dark/e<us>.exr, journalled "dark <us> <sha256>")
 * and loaded again on --resume; the HDR merge subtracts them. A dark file
 * that no longer has its checksum is taken again (docs/formats.md
 * "Guarantees": the HDR images already merged keep the dark they were
 * merged with).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "acquire/internal.h"
#include "common/exr.h"
#include "common/digest.h"  // ogm_digest_file
#include "files/manifest.h" // manifest_put_dark
#include "ogm_err.h"

/* The mean dark frame j as an image of DN: its exposure (ogm:exposure and
 * OpenEXR's expTime), no light direction (the shutter was closed). */
static int store_dark(struct cap *c, const char *path, unsigned j)
{
	float s = (float)(c->p->exposure_us[j] / 1e6);
	struct ogm_exr *img = NULL;
	int err = store_planes(path, c->dark[j], 3, c->p->roi_w, c->p->roi_h,
	                       &c->tags, NULL, NAN, NAN, "DN", &img, c->why,
	                       sizeof c->why);

	if (!err && ((err = ogm_exr_set_float(img, OGM_EXR_ATTR_EXPOSURE, s,
	                                      c->why, sizeof c->why)) ||
	             (err = ogm_exr_set_float(img, OGM_EXR_ATTR_EXPTIME, s,
	                                      c->why, sizeof c->why)) ||
	             (err = ogm_exr_set_string(img, OGM_EXR_ATTR_PASS, "dark",
	                                       c->why, sizeof c->why))))
		cap_fail(c, err, "%s", c->why);
	if (!err)
		err = ogm_exr_write(img, path, c->why, sizeof c->why);
	ogm_exr_free(img);
	return err;
}

/* Dark frame j into the manifest, with the checksum it was journalled
 * with (checked by the caller) and its size now. */
static int record_dark(struct cap *c, unsigned j, const char *sha)
{
	struct manifest_dark d = {.exposure_s = c->p->exposure_us[j] / 1e6};
	char path[CAP_PATH];
	struct stat st;

	snprintf(d.file.path, sizeof d.file.path, "dark/e%u.exr",
	         c->p->exposure_us[j]);
	snprintf(path, sizeof path, "%s/%s", c->dir, d.file.path);
	memcpy(d.file.sha256, sha, sizeof d.file.sha256);
	d.file.size = stat(path, &st) == 0 ? (int64_t)st.st_size : -1;
	if (manifest_put_dark(c->man, &d, c->lib, sizeof c->lib))
		return cap_fail(c, OGM_ERR_FORMAT, "manifest: %s", c->lib);
	return OGM_OK;
}

static int load_dark(struct cap *c, unsigned j)
{
	char path[CAP_PATH];
	struct ogm_exr *img = NULL;
	static const char *const rgb[] = {"R", "G", "B"};
	int err;

	snprintf(path, sizeof path, "%s/dark/e%u.exr", c->dir,
	         c->p->exposure_us[j]);
	err = ogm_exr_read(path, &img, c->why, sizeof c->why);
	if (!err)
		err = ogm_exr_check_layout(img, path, (int)c->p->roi_w,
		                           (int)c->p->roi_h, rgb, 3, c->why,
		                           sizeof c->why);
	if (err) {
		ogm_exr_free(img); /* the layout was wrong */
		return err;
	}
	c->dark[j] = malloc(c->npix * 3 * sizeof(float));
	if (!c->dark[j]) {
		ogm_exr_free(img);
		return OGM_ERR_NOMEM;
	}
	for (unsigned ch = 0; ch < 3; ch++) {
		const float *pl = ogm_exr_plane_const(img, rgb[ch]);
		for (size_t i = 0; i < c->npix; i++)
			c->dark[j][i * 3 + ch] = pl[i];
	}
	ogm_exr_free(img);
	return OGM_OK;
}

static int take_dark(struct cap *c, unsigned j)
{
	uint32_t e = c->p->exposure_us[j];
	char path[CAP_PATH], sha[65];
	double *acc = calloc(c->npix * 3, sizeof *acc);
	int err = OGM_OK;

	if (!acc)
		return OGM_ERR_NOMEM;
	for (unsigned k = 0; k < c->p->dark_frames && !err; k++) {
		struct camera_frame fr = {0};
		for (int attempt = 1;; attempt++) {
			err = expose_frame(c, e, 1, expose_slot(0, k, j), &fr);
			if (!err || attempt == ATTEMPTS_MAX)
				break;
			err = expose_recover(c, err, PLAN_PASS_DARK);
			if (err)
				break;
		}
		if (err)
			break;
		for (size_t i = 0; i < c->npix * 3; i++)
			acc[i] += fr.data[i];
		camera_frame_clear(&fr);
	}
	if (!err) {
		c->dark[j] = malloc(c->npix * 3 * sizeof(float));
		if (!c->dark[j])
			err = OGM_ERR_NOMEM;
	}
	if (!err) {
		for (size_t i = 0; i < c->npix * 3; i++)
			c->dark[j][i] = (float)(acc[i] / c->p->dark_frames);
		snprintf(path, sizeof path, "%s/dark/e%u.exr", c->dir, e);
		err = store_dark(c, path, j);
	}
	free(acc);
	if (!err && ogm_digest_file(path, sha, c->lib, sizeof c->lib))
		err = cap_fail(c, OGM_ERR_IO, "%s", c->lib);
	if (!err)
		err = journal_dark(c, j, sha);
	if (!err)
		err = record_dark(c, j, sha);
	return err;
}

/* The recorded dark frame j, if it is still what was recorded: its
 * checksum (a journal of an earlier ogm has none: then it must read). */
static int intact_dark(struct cap *c, unsigned j)
{
	char path[CAP_PATH], sha[65];
	int err;

	snprintf(path, sizeof path, "%s/dark/e%u.exr", c->dir,
	         c->p->exposure_us[j]);
	if (c->dark_sha[j][0] &&
	    (ogm_digest_file(path, sha, c->lib, sizeof c->lib) ||
	     strcmp(sha, c->dark_sha[j])))
		err = OGM_ERR_CRC;
	else
		err = load_dark(c, j);
	/* a journal of an earlier ogm has no checksum to record */
	if (!err && c->dark_sha[j][0])
		err = record_dark(c, j, c->dark_sha[j]);
	if (err) {
		c->why[0] = 0;
		log_warn("%s is missing or damaged (checksum): taking it "
		         "again",
		         path);
	}
	return err;
}

int dark_all(struct cap *c)
{
	int err = expose_prepare(c, PLAN_PASS_DARK);

	for (unsigned j = 0; !err && j < c->p->nexposures; j++) {
		if (*c->stop) {
			err = OGM_ERR_INTERRUPTED;
		} else if (c->dark_done[j] && intact_dark(c, j) == OGM_OK) {
			continue;
		} else {
			log_info("dark frames at %.4g s",
			         c->p->exposure_us[j] / 1e6);
			err = take_dark(c, j);
		}
	}
	return err;
}
