/* calib.c - the capture's camera profile: copied into the dataset,
 * recorded in the manifest and made the merge's sensor model
 *
 * The merge weights (hdr.h), the saturation threshold and the adaptive
 * bracket's choice (bracket.c) all read c->hp.sensor, so the profile's
 * measured gain, read noise, dark current, black and white level reach
 * every one of them from here; its colour matrix (`ogm characterize
 * --chart`) reaches the white normalization (reflectance.c). The dataset keeps the copy it was merged
 * with: a resume merges with that copy (not with a profile file that may
 * have been measured again since), and `ogm verify` checks it.
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "acquire/internal.h"
#include "files/manifest.h"     // manifest_set_profile
#include "radiometry/fpnmap.h"  // fpnmap_clear
#include "radiometry/profile.h" // profile_load, profile_sensor
#include "ogm_err.h"

#define CALIB_FILE "camera_profile.json"

/* src byte for byte into the new file dst (temporary name, fsync,
 * rename); never replaces an existing dst. */
static int copy_file(struct cap *c, const char *src, const char *dst)
{
	char tmp[CAP_PATH + 16], buf[65536];
	FILE *in = fopen(src, "rb");
	int ok = in != NULL, fd = -1;
	size_t n;

	snprintf(tmp, sizeof tmp, "%s.tmp.XXXXXX", dst);
	if (ok)
		ok = (fd = mkostemp(tmp, O_CLOEXEC)) >= 0 &&
		     fchmod(fd, 0644) == 0;
	while (ok && (n = fread(buf, 1, sizeof buf, in)) > 0)
		ok = write(fd, buf, n) == (ssize_t)n;
	ok = ok && !ferror(in) && fsync(fd) == 0;
	if (fd >= 0 && close(fd) != 0)
		ok = 0;
	/* link, not rename: fails instead of replacing a file */
	ok = ok && link(tmp, dst) == 0;
	int e = errno;
	if (fd >= 0)
		unlink(tmp);
	if (in)
		fclose(in);
	return ok ? OGM_OK
	          : cap_fail(c, OGM_ERR_IO,
	                     "cannot copy the camera profile %s "
	                     "to %s: %s",
	                     src, dst, strerror(e));
}

/* The profile's conditions must be the capture's: another gain (or bit
 * depth) has other noise and saturation. */
static int check_fit(struct cap *c, const struct profile *pr, const char *path)
{
	if (fabs(pr->gain / c->p->gain - 1) > 1e-6)
		return cap_fail(
		        c, OGM_ERR_INVAL,
		        "camera profile %s was measured at gain %g, the "
		        "plan's camera.gain is %g: characterize the "
		        "camera at this gain (ogm characterize --gain)",
		        path, pr->gain, c->p->gain);
	if (c->ci.sensor.bit_depth && pr->bit_depth != c->ci.sensor.bit_depth)
		return cap_fail(
		        c, OGM_ERR_INVAL,
		        "camera profile %s is of a %u-bit camera, camera "
		        "%s delivers %u bits",
		        path, pr->bit_depth, c->p->camera,
		        c->ci.sensor.bit_depth);
	return OGM_OK;
}

/* The profile's sensor model, or its response curve for a non-linear
 * camera. */
static int use_profile(struct cap *c, const struct profile *pr)
{
	if (pr->has_response) {
		if (pr->response.channels != 3)
			return cap_fail(
			        c, OGM_ERR_INVAL,
			        "camera profile %s: the capture needs a "
			        "3-channel response, it has %u",
			        c->p->profile, pr->response.channels);
		if (c->p->adaptive)
			return cap_fail(
			        c, OGM_ERR_NOT_SUPPORTED,
			        "adaptive bracketing needs a linear "
			        "camera's noise model; camera profile %s "
			        "is an 8-bit camera's response curve: "
			        "set adaptive.enabled: false",
			        c->p->profile);
		c->has_response = 1;
		c->resp = pr->response;
	}
	c->has_colour = pr->has_colour;
	memcpy(c->colour, pr->colour, sizeof c->colour);
	if (profile_has_sensor(pr)) {
		profile_sensor(pr, &c->ci.sensor);
		hdr_params_default(&c->hp, &c->ci.sensor);
	}
	return OGM_OK;
}

/* camera.flat_field: the profile's maps copied next to the dataset's
 * copy of it (under the names it gives them, so that copy resolves them),
 * read back checked against its SHA-256s into c->maps, and recorded. */
static int use_maps(struct cap *c, const struct profile *pr, const char *copy)
{
	const char *name[2] = {pr->dark_file, pr->prnu_file};
	char src[CAP_PATH], dst[CAP_PATH];
	const char *slash = strrchr(c->p->profile, '/');
	int err;

	if (!pr->has_maps || pr->has_response)
		return cap_fail(c, OGM_ERR_INVAL,
		                "camera.flat_field: camera profile %s has no "
		                "per-pixel maps (ogm characterize writes "
		                "them; not for an 8-bit camera's curve)",
		                c->p->profile);
	for (int i = 0; i < 2; i++) {
		snprintf(dst, sizeof dst, "%s/%s", c->dir, name[i]);
		if (access(dst, F_OK) == 0 && c->o->resume)
			continue; /* the resume merges with the copy */
		snprintf(src, sizeof src, "%.*s%s%s",
		         slash ? (int)(slash - c->p->profile) : 0,
		         c->p->profile, slash ? "/" : "", name[i]);
		if ((err = copy_file(c, src, dst)))
			return err;
	}
	err = profile_maps_load(pr, copy, &c->maps, c->lib, sizeof c->lib);
	if (!err && (c->maps.width != c->p->roi_w ||
	             c->maps.height != c->p->roi_h || c->maps.channels != 3))
		err = ogm_errmsg_set(c->lib, sizeof c->lib, OGM_ERR_INVAL,
		                     "camera.flat_field: the maps of %s are "
		                     "%ux%u x %u, the capture's ROI %ux%u x 3 "
		                     "(characterize with the plan's roi)",
		                     c->p->profile, c->maps.width,
		                     c->maps.height, c->maps.channels,
		                     c->p->roi_w, c->p->roi_h);
	if (!err)
		err = manifest_set_flat_field(c->man, c->dir, name[0], name[1],
		                              c->lib, sizeof c->lib);
	if (err) {
		fpnmap_clear(&c->maps);
		return cap_fail(c, err, "%s", c->lib);
	}
	log_info("flat field: HDR images divided by %s's PRNU map",
	         c->p->profile);
	return OGM_OK;
}

int calib_open(struct cap *c)
{
	char path[CAP_PATH];
	struct profile pr;
	int err;

	if (!c->p->profile[0]) {
		log_warn("no camera profile (plan key camera.profile): the "
		         "merge weights are uncalibrated, from %s (gain %g "
		         "e-/DN, read noise %g DN); measure the camera with "
		         "ogm characterize",
		         c->ci.sensor.measured ? "what the camera reports"
		                               : "assumed values",
		         c->ci.sensor.gain_e_per_dn,
		         c->ci.sensor.read_noise_dn);
		return OGM_OK;
	}
	snprintf(path, sizeof path, "%s/" CALIB_FILE, c->dir);
	if (access(path, F_OK) != 0) {
		/* a profile that does not read is refused before the copy */
		err = profile_load(c->p->profile, &pr, c->lib, sizeof c->lib);
		if (!err)
			err = copy_file(c, c->p->profile, path);
		else
			cap_fail(c, err, "%s", c->lib);
		if (err)
			return err;
	} else if (!c->o->resume) {
		return cap_fail(c, OGM_ERR_EXISTS,
		                "%s exists and was not written by this capture",
		                path);
	} else {
		log_info("resume: merging with the dataset's own copy of the "
		         "camera profile, %s",
		         path);
	}
	err = profile_load(path, &pr, c->lib, sizeof c->lib);
	if (err)
		return cap_fail(c, err, "%s", c->lib);
	err = check_fit(c, &pr, c->p->profile);
	if (err)
		return err;
	err = use_profile(c, &pr);
	if (err)
		return err;
	err = manifest_set_profile(c->man, c->dir, CALIB_FILE, c->lib,
	                           sizeof c->lib);
	if (err)
		return cap_fail(c, err, "%s", c->lib);
	if (c->p->flat_field && (err = use_maps(c, &pr, path)))
		return err;
	if (c->has_response)
		log_info("camera profile %s (%s, %s): an 8-bit camera's "
		         "response curve; HDR images in relative radiance",
		         c->p->profile, pr.name[0] ? pr.name : "camera",
		         pr.date[0] ? pr.date : "undated");
	else
		log_info("camera profile %s (%s, %s): K %.4g DN/e-, read noise "
		         "%.3g e-, black %.1f DN",
		         c->p->profile, pr.name[0] ? pr.name : "camera",
		         pr.date[0] ? pr.date : "undated", pr.ch[0].k_dn_per_e,
		         pr.ch[0].read_noise_e, pr.ch[0].black_dn);
	return OGM_OK;
}
