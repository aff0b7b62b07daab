/* hdrfile.h - HDR and reflectance images on disk, with their mask
 *
 * What `ogm merge` and `ogm normalize` write and `ogm normalize` reads:
 * a float32 EXR with R, G, B (or Y) and a "mask" channel (hdr.h's or
 * normalize.h's bits), the standard attributes with the units, and the
 * light direction of the image it came from.
 *
 * Both return OGM_OK or an enum ogm_err and, on error, leave the EXR
 * layer's message in msg (len bytes, may be NULL); "" for OGM_ERR_NOMEM.
 */
#ifndef OGM_HDRFILE_H
#define OGM_HDRFILE_H

#include <stddef.h>
#include <stdint.h>

struct ogm_digest;
struct ogm_exr;

/* Read path: *img (the caller's: ogm_exr_free), its R, G, B or Y
 * interleaved into *values (*channels of them per pixel) and its mask
 * channel as 0/1 into *mask (0 without one); both malloc'ed, the caller
 * frees them, also on error. width and height 0 accept any size, else the
 * image must have it. CHECK (common/digest.h; NULL: none) is fed and
 * finished: the file must be the recorded one. OGM_ERR_FORMAT (channels,
 * size), OGM_ERR_RANGE (a value not finite), OGM_ERR_CRC, the reader's
 * errors. */
int hdrfile_read(const char *path, int width, int height,
                 struct ogm_digest *check, struct ogm_exr **img, float **values,
                 uint8_t **mask, unsigned *channels, char *msg, size_t len);

/* Write values (w x h x ch, ch 3 or 1) and mask as path, with units and,
 * when not NULL, the nexp exposures (OGM_EXR_ATTR_EXPOSURES) and the
 * light direction and the place on the sensor (data window) of `from`. */
int hdrfile_write(const char *path, const float *values, const uint8_t *mask,
                  int w, int h, unsigned ch, const char *units,
                  const float *exposures, int nexp, const struct ogm_exr *from,
                  char *msg, size_t len);

/* The tags a capture's images carry besides their pixels: where the ROI
 * sits on the sensor (win: x, y, sensor width and height; NULL or width
 * 0: none) as the data window, and EXR's owner and comments (NULL or "":
 * none). */
int hdrfile_tag(struct ogm_exr *img, const int *win, const char *owner,
                const char *comments, char *msg, size_t len);

#endif /* OGM_HDRFILE_H */
