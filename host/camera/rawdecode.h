/* rawdecode.h - a camera RAW file (CR2, NEF, ARW, DNG, ...) to linear
 * frame data with LibRaw
 *
 * Library-internal to camera/ (and its unit tests). The CFA values are
 * taken as LibRaw unpacks them, before any of its processing: no gamma,
 * no white balance, no auto-brightness, no colour conversion, no
 * demosaicing. The per-position black level of the file's metadata is
 * subtracted and `pedestal` added back (so read noise below the black
 * level is not clipped to zero, which would bias dark frames; the HDR
 * merge subtracts the pedestal as the frame's black level). Then the 2x2
 * superpixels of pixfmt.c's V4L2 raw path: R, mean of the two greens, B,
 * at half resolution per axis, linear in light.
 */
#ifndef OGM_RAWDECODE_H
#define OGM_RAWDECODE_H

#include <stddef.h>
#include <stdint.h>

#include "camera/camera.h" // struct camera_frame

/* What to cut out and how to offset it. */
struct rawdecode_opts {
	/* ROI in superpixels (superpixel (x, y) = sensor sites (2x..2x+1,
	 * 2y..2y+1) of the visible area); roi_w 0 = the whole image */
	uint32_t roi_x, roi_y, roi_w, roi_h;
	uint32_t pedestal; /* DN added after the black subtraction */
};

/* What the file said. */
struct rawdecode_info {
	uint32_t sensor_width, sensor_height; /* visible CFA sites */
	unsigned order;  /* CFA: 0 RGGB, 1 GRBG, 2 GBRG, 3 BGGR */
	double black[4]; /* black level of the 2x2 positions */
	uint32_t white;  /* the file's white (saturation) level */
	/* Output DN at and above which a superpixel is saturated:
	 * min over positions of (white - black) + pedestal. A superpixel
	 * with any site at the white level is set to it in every channel. */
	uint32_t saturation;
	unsigned bits;    /* significant bits of the output */
	double shutter_s; /* exposure time from the metadata, 0 unknown */
	double iso;       /* ISO from the metadata, 0 unknown */
	char make[64], model[64];
};

/* Decode n bytes of a RAW file into frame (data allocated, width, height,
 * channels 3, bit_depth, encoding LINEAR; the caller owns it) and info
 * (may be NULL). Errors: OGM_ERR_FORMAT (not a RAW file — a JPEG is named
 * as such —, truncated or corrupt data), OGM_ERR_NOT_SUPPORTED (not a
 * 2x2 Bayer sensor), OGM_ERR_RANGE (ROI outside the image), OGM_ERR_NOMEM;
 * the reason in msg. */
int rawdecode_frame(const uint8_t *buf, size_t n,
                    const struct rawdecode_opts *opts,
                    struct camera_frame *frame, struct rawdecode_info *info,
                    char *msg, size_t len);

#endif /* OGM_RAWDECODE_H */
