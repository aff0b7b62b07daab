/* camera_libcamera.h - the libcamera backend's one export beside its ops
 *
 * Library-internal (like internal.h, where camera_libcamera_ops is): the
 * backend is camera_libcamera.cpp; one process-wide libcamera
 * CameraManager is started on first use and stopped when the last user
 * is gone.
 */
#ifndef OGM_CAMERA_LIBCAMERA_H
#define OGM_CAMERA_LIBCAMERA_H

#ifdef __cplusplus
extern "C" {
#endif

/* The libcamera version built against ("0.0.3"), static storage. */
const char *camera_libcamera_version(void);

#ifdef __cplusplus
}
#endif

#endif /* OGM_CAMERA_LIBCAMERA_H */
