/* dng.h - a minimal Bayer DNG writer (libtiff), for the simulated DSLR and
 * the tests of the RAW decoder
 *
 * One IFD holding the uncompressed CFA image as a raw camera would: 16-bit
 * samples of `bits` significant bits, a 2x2 CFA pattern, per-position
 * BlackLevel (BlackLevelRepeatDim 2x2) and WhiteLevel, so that a RAW
 * decoder (LibRaw) finds every number it needs in the file's metadata.
 * No preview, no EXIF IFD, no compression.
 */
#ifndef HIL_DNG_H
#define HIL_DNG_H

#include <stddef.h>
#include <stdint.h>

struct dng_image {
	uint32_t width, height; /* sensor sites; both even */
	const uint16_t *cfa;    /* width * height samples, row-major */
	unsigned order;         /* colour of (0,0),(0,1),(1,0),(1,1): 0 RGGB,
	                           1 GRBG, 2 GBRG, 3 BGGR (as pixfmt.h) */
	unsigned bits;          /* significant bits, 8..16 */
	uint32_t white_level;   /* saturation; 0 = 2^bits - 1 */
	double black[4];        /* BlackLevel of the 2x2 positions, row-major */
	const char *model;      /* UniqueCameraModel; NULL = "ogm-sim" */
	double exposure_s;      /* written into ImageDescription (0: none) */
};

/* Encode im as a DNG into a malloc'ed buffer (*out, *out_len; the caller
 * frees it). OGM_OK, OGM_ERR_INVAL (bad image), OGM_ERR_NOMEM, OGM_ERR_IO
 * (libtiff refused), with the reason in msg. */
int dng_encode(const struct dng_image *im, uint8_t **out, size_t *out_len,
               char *msg, size_t len);

/* dng_encode() into a new file at path (created exclusively: an existing
 * file is OGM_ERR_EXISTS, never overwritten). */
int dng_write(const char *path, const struct dng_image *im, char *msg,
              size_t len);

#endif /* HIL_DNG_H */
