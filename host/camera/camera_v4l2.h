/* camera_v4l2.h - the V4L2 backend's device-free parts, for unit tests
 *
 * Library-internal (like internal.h): exposure unit conversion, the
 * exposure-control policy and the discard/drop rules, as pure functions
 * so tests run without a device. The device code in camera_v4l2.c calls
 * exactly these; its pixel formats are pixfmt.h's. The backend itself is
 * camera_v4l2_ops (internal.h).
 */
#ifndef OGM_CAMERA_V4L2_H
#define OGM_CAMERA_V4L2_H

#include <stddef.h>
#include <stdint.h>

/* V4L2_CID_EXPOSURE_ABSOLUTE is in 100 us units: the control value for
 * exposure_us, rounded to nearest, clamped to [min, max] and snapped to
 * the control's step from min; *actual_us = value * 100. */
int32_t camera_v4l2_exposure_value(uint32_t exposure_us, int32_t min,
                                   int32_t max, int32_t step,
                                   uint32_t *actual_us);

/* What the device offers for exposure, from VIDIOC_QUERYCTRL/QUERYMENU. */
struct camera_v4l2_expctl {
	int has_auto;        /* V4L2_CID_EXPOSURE_AUTO exists */
	int auto_has_manual; /* ... and its menu has V4L2_EXPOSURE_MANUAL */
	int has_absolute;    /* V4L2_CID_EXPOSURE_ABSOLUTE exists, writable */
};

/* The refusal rule: OGM_OK when exposure can be set manually (absolute
 * control present and, if there is an auto control, a MANUAL mode);
 * otherwise OGM_ERR_NOT_SUPPORTED with the reason in msg, unless allow
 * (the plan accepts it): then OGM_OK with a warning text in msg. msg is
 * "" when there is nothing to say. */
int camera_v4l2_exposure_policy(const struct camera_v4l2_expctl *c,
                                const char *device, int allow, char *msg,
                                size_t cap);

/* Driver sequence numbers lost between two dequeued frames (u32 wrap
 * safe): cur - prev - 1, 0 for consecutive. */
uint32_t camera_v4l2_seq_gap(uint32_t prev, uint32_t cur);

/* May a frame completed at ts_us still carry an exposure older than the
 * change made at change_us? Sensors latch a new exposure at the next
 * frame start, and up to `pipeline` frames may already be exposing, so a
 * frame is trusted only if it completed at least exposure + pipeline
 * frame periods after the change, and it is not among the first
 * `min_frames` after the change. */
int camera_v4l2_may_be_stale(int64_t ts_us, int64_t change_us,
                             uint32_t frames_since_change, uint32_t exposure_us,
                             uint32_t period_us, unsigned pipeline,
                             unsigned min_frames);

/* Frame period to ask for (VIDIOC_S_PARM) so the exposure fits: the
 * exposure plus the readout, at least the device's minimum period. */
uint32_t camera_v4l2_period_us(uint32_t exposure_us, uint32_t readout_us,
                               uint32_t min_period_us);

#endif /* OGM_CAMERA_V4L2_H */
