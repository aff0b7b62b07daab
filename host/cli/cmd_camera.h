/* cmd_camera.h - what `ogm camera`, `ogm snap` and `ogm list` share: a
 * camera's description as JSON and as text
 */
#ifndef OGM_CMD_CAMERA_H
#define OGM_CMD_CAMERA_H

#include <jansson.h>
#include <stdio.h>

#include "camera/camera.h" // struct camera_info

/* A string for JSON: s itself when it is UTF-8, else its terminal
 * encoding (device strings may hold any bytes). */
json_t *cmd_camera_jstr(const char *s);
/* uri, model, driver, serial, formats, exposure/gain ranges, trigger. */
json_t *cmd_camera_info_json(const struct camera_info *ci);
/* The same as indented lines for a terminal. */
void cmd_camera_info_print(FILE *f, const struct camera_info *ci);

#endif /* OGM_CMD_CAMERA_H */
