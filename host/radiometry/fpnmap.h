/* fpnmap.h - a camera's per-pixel fixed pattern: the dark-offset (DSNU)
 * and photo-response (PRNU) maps `ogm characterize --maps` measures, and
 * their use in a merge
 *
 * The dark map is each pixel's dark signal at t = 0 in DN, black level
 * included (the mean of the characterization's dark frames at t_d, less
 * the channel's dark current times t_d); the dark frame of an exposure t
 * is then dark + dark_current_dn_s * t (dark current as one number per
 * channel: the maps do not resolve it per pixel). The gain map is each
 * pixel's response relative to its channel's mean (mean 1): dark-
 * subtracted flat-field frames at half saturation, averaged, divided by
 * their mean. A merge with the maps (fpnmap_dark for frames without a
 * measured dark, fpnmap_flatten after) is flat-field corrected.
 *
 * On disk: two float32 EXR files (R, G, B or Y) of the profile's size,
 * attributes "ogm:map" ("dark" in DN at t = 0 / "prnu" as a gain) and
 * "ogm:frames" (frames averaged); the camera profile names them and
 * records their SHA-256 (profile.h), and a map whose file does not match
 * is refused.
 */
#ifndef OGM_FPNMAP_H
#define OGM_FPNMAP_H

#include <stddef.h>
#include <stdint.h>

struct fpnmap {
	uint32_t width, height;
	unsigned channels;           /* 1 or 3 */
	unsigned frames;             /* frames averaged into each map */
	double dark_current_dn_s[3]; /* per channel, DN/s */
	float *dark;                 /* width*height*channels, DN at t = 0 */
	float *gain;                 /* width*height*channels, mean 1 */
};

/* Allocate both maps (zero dark, unit gain). OGM_ERR_INVAL, NOMEM. */
int fpnmap_alloc(struct fpnmap *m, uint32_t width, uint32_t height,
                 unsigned channels);
void fpnmap_clear(struct fpnmap *m);

/* The dark frame of exposure t (width*height*channels DN) into out. */
void fpnmap_dark(const struct fpnmap *m, double t, float *out);
/* Divide a merged image (same layout) by the gain map. */
void fpnmap_flatten(const struct fpnmap *m, float *radiance);

/* Write the two files (each atomically); OGM_ERR_IO with the path. */
int fpnmap_save(const struct fpnmap *m, const char *dark_path,
                const char *gain_path, char *msg, size_t len);
/* Read them back, each checked against its SHA-256 (NULL: unchecked) and
 * the expected size: OGM_ERR_CRC for a file that is not the one recorded,
 * OGM_ERR_FORMAT for another size or a file that is not such a map,
 * OGM_ERR_NOT_FOUND, OGM_ERR_IO. dark_current_dn_s is left 0 (the
 * profile has it). */
int fpnmap_load(const char *dark_path, const char *dark_sha256,
                const char *gain_path, const char *gain_sha256, uint32_t width,
                uint32_t height, unsigned channels, struct fpnmap *m, char *msg,
                size_t len);

#endif /* OGM_FPNMAP_H */
