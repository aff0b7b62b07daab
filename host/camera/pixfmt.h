/* pixfmt.h - what a sensor's bytes mean, and how they become frames
 *
 * Library-internal to camera/ (and its unit tests): the pixel formats the
 * backends can convert, named by their V4L2 fourcc (libcamera's unpacked
 * raw formats have the same memory layout, camera_libcamera.cpp maps its
 * names onto these), the conversion of one captured buffer into a struct
 * camera_frame, and the sensor model a format implies when the device
 * reports none. Pure functions, so tests run without a device; the V4L2
 * and libcamera backends call exactly these.
 */
#ifndef OGM_PIXFMT_H
#define OGM_PIXFMT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#include "camera/camera.h" // enum camera_pixfmt, struct camera_frame

/* What a fourcc gives us; pixfmt_find() is NULL for formats we cannot
 * convert. */
struct pixfmt {
	uint32_t fourcc;
	enum camera_pixfmt family;     /* GREY, BAYER, RGB, YUYV */
	unsigned bits;                 /* significant bits per sample */
	unsigned bytes_per_sample;     /* 1 or 2 (little-endian container) */
	unsigned bayer;                /* BAYER: 0 RGGB, 1 GRBG, 2 GBRG,
	                                  3 BGGR (colour at (0,0),(1,0)) */
	enum camera_encoding encoding; /* raw = linear, processed = not */
	int rank;                      /* CAMERA_FMT_AUTO preference, higher
	                                  is better */
};
const struct pixfmt *pixfmt_find(uint32_t fourcc);

/* Output size of a w x h capture: Bayer halves both (2x2 superpixels). */
void pixfmt_out_size(const struct pixfmt *f, uint32_t w, uint32_t h,
                     uint32_t *ow, uint32_t *oh, uint32_t *channels);

/* Convert one captured buffer (bytesused bytes, stride bytesperline) into
 * frame->data (allocated) and width/height/channels/bit_depth/encoding.
 * Crops the output to (cx, cy, cw, ch) in OUTPUT pixels when cw != 0.
 * OGM_ERR_FORMAT if the buffer is shorter than the format needs, or a
 * sample exceeds its bit depth (a format mix-up, not light). On error
 * frame is left as it was. */
int pixfmt_convert(const struct pixfmt *f, const uint8_t *src, size_t bytesused,
                   uint32_t width, uint32_t height, uint32_t bytesperline,
                   uint32_t cx, uint32_t cy, uint32_t cw, uint32_t ch,
                   struct camera_frame *frame);

/* The sensor model of a format of bit_depth bits whose device reports
 * none (camera_sensor_default() in camera.h is this). */
void pixfmt_sensor_default(struct camera_sensor *s, unsigned bit_depth);

#ifdef __cplusplus
}
#endif

#endif /* OGM_PIXFMT_H */
