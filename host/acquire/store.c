/* store.c - the dataset's directories and EXR images
 *
 * The lowest file of acquire/ (internal.h): it knows nothing of the run,
 * only paths and pixels, and says why it failed in msg.
 */
#include <errno.h>
#include <string.h>
#include <sys/stat.h>

#include "acquire/internal.h"
#include "common/exr.h"
#include "ogm_err.h"
#include "radiometry/hdrfile.h" // hdrfile_tag

int store_mkdir(const char *path, char *msg, size_t len)
{
	char buf[CAP_PATH];
	size_t n = strlen(path);

	if (n >= sizeof buf)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "path too long: %s", path);
	memcpy(buf, path, n + 1);
	for (size_t i = 1; i <= n; i++) {
		if (buf[i] != '/' && buf[i] != 0)
			continue;
		char c = buf[i];
		buf[i] = 0;
		if (mkdir(buf, 0777) != 0 && errno != EEXIST)
			return ogm_errmsg_set(msg, len, OGM_ERR_IO,
			                      "cannot create %s: %s", buf,
			                      strerror(errno));
		buf[i] = c;
	}
	return OGM_OK;
}

int store_planes(const char *path, const float *inter, unsigned nch, uint32_t w,
                 uint32_t h, const struct store_tags *t, const uint8_t *mask,
                 double theta, double phi, const char *units,
                 struct ogm_exr **keep, char *msg, size_t len)
{
	static const char *const rgbm[] = {"R", "G", "B", "mask"};
	struct ogm_exr *img =
	        ogm_exr_new((int)w, (int)h, rgbm, mask ? 4 : 3, NULL, 0);
	size_t n = (size_t)w * h;
	int err;

	if (!img)
		return OGM_ERR_NOMEM;
	for (unsigned ch = 0; ch < 3; ch++) {
		float *pl = ogm_exr_plane(img, rgbm[ch]);
		for (size_t i = 0; i < n; i++)
			pl[i] = inter[i * nch + (nch == 3 ? ch : 0)];
	}
	if (mask) {
		float *pl = ogm_exr_plane(img, "mask");
		for (size_t i = 0; i < n; i++)
			pl[i] = mask[i];
	}
	err = ogm_exr_set_standard(img, theta, phi, units, msg, len);
	if (!err)
		err = hdrfile_tag(img, t->win, t->owner, t->comments, msg, len);
	if (!err && keep) {
		*keep = img;
		return OGM_OK;
	}
	if (!err)
		err = ogm_exr_write(img, path, msg, len);
	ogm_exr_free(img);
	return err;
}
