/* v4l2ctl.h - a V4L2 device's controls for `ogm camera`
 *
 * Every control VIDIOC_QUERY_EXT_CTRL enumerates (control classes and
 * compound controls other than strings left out), named as v4l2-ctl names
 * them ("Exposure Time, Absolute" is exposure_time_absolute), values read
 * and written with VIDIOC_G/S_EXT_CTRLS, menus as ENUM choices (their
 * names; integer menus their values). Folder-private: camera_v4l2.c's
 * controls ops call these with its descriptor.
 */
#ifndef OGM_CAMERA_V4L2CTL_H
#define OGM_CAMERA_V4L2CTL_H

#include <stddef.h>

struct camera;
struct camera_control;

int v4l2ctl_list(struct camera *cam, int fd, struct camera_control *out,
                 size_t max, size_t *count);
int v4l2ctl_get(struct camera *cam, int fd, const char *name,
                struct camera_control *out);
/* value: a number, 0/1/true/false, a menu entry's name or index. */
int v4l2ctl_set(struct camera *cam, int fd, const char *name,
                const char *value);

#endif /* OGM_CAMERA_V4L2CTL_H */
