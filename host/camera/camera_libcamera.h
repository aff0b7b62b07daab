/* camera_libcamera.h - the libcamera adapter's C interface
 *
 * Library-internal: camera.c's libcamera backend calls these; the C++ is
 * all in camera_libcamera.cpp. One process-wide libcamera CameraManager is
 * started on first use and stopped when the last user is gone.
 */
#ifndef OGM_CAMERA_LIBCAMERA_H
#define OGM_CAMERA_LIBCAMERA_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#include "camera/camera.h"

struct camera_lc; /* one acquired libcamera camera */

/* The libcamera version built against ("0.0.3"), static storage. */
const char *camera_lc_version(void);

/* Cameras libcamera finds (see camera_list). With none, logs that clearly
 * and returns OGM_OK with *count 0; if the camera manager cannot start,
 * logs why and returns OGM_OK too (listing must not fail for it). */
int camera_lc_list(struct camera_info *out, size_t max, size_t *count);

/* Acquire camera `id` ("" = the first), configure its raw stream where it
 * has one (else a still-capture RGB/YUYV stream, marked non-linear) with
 * `buffers` buffers, and fill *info. OGM_ERR_NODEV if there is no such
 * camera, OGM_ERR_BUSY if another process holds it, OGM_ERR_NOT_SUPPORTED
 * if it has no manual exposure (unless allow_no_exposure_control) or no
 * convertible format. */
int camera_lc_open(const char *id, unsigned buffers,
                   int allow_no_exposure_control, struct camera_lc **out,
                   struct camera_info *info);
void camera_lc_free(struct camera_lc *c);

/* Reconfigure to a pixel format family; updates *info. */
int camera_lc_set_format(struct camera_lc *c, enum camera_pixfmt fmt,
                         struct camera_info *info);

/* Take one frame with manual exposure_us and analogue gain: each
 * completed request's metadata is checked, and a frame whose ExposureTime
 * (or AnalogueGain) differs from the request is dropped and retaken, up to
 * max_retakes times (st->discarded/retakes count them). roi (x, y, w, h in
 * output pixels, w 0 = full) is cut in software. OGM_ERR_TIMEOUT,
 * OGM_ERR_DROPPED (still wrong after the retakes), OGM_ERR_CAMERA. */
int camera_lc_capture(struct camera_lc *c, uint32_t exposure_us, double gain,
                      const uint32_t roi[4], int64_t timeout_us,
                      unsigned max_retakes, struct camera_frame *frame,
                      struct camera_stats *st);

#ifdef __cplusplus
}
#endif

#endif /* OGM_CAMERA_LIBCAMERA_H */
