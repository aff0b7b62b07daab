/* v4l2ctl.c - a V4L2 device's controls for `ogm camera` (see v4l2ctl.h) */
#include "camera/v4l2ctl.h"

#include <ctype.h>
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <linux/videodev2.h>

#include "camera/camera.h"
#include "camera/internal.h"
#include "ogm_err.h"

static int xioctl(int fd, unsigned long req, void *arg)
{
	int r;

	do
		r = ioctl(fd, req, arg);
	while (r < 0 && errno == EINTR);
	return r;
}

/* v4l2-ctl's name: lower case, every run of other characters one '_'. */
static void ctl_name(const char *in, char *out, size_t n)
{
	size_t k = 0;
	int gap = 0;

	for (; *in && k + 1 < n; in++) {
		unsigned char ch = (unsigned char)*in;
		if (isalnum(ch)) {
			if (gap && k)
				out[k++] = '_';
			if (k + 1 < n)
				out[k++] = (char)tolower(ch);
			gap = 0;
		} else {
			gap = 1;
		}
	}
	out[k] = 0;
}

/* The menu entry of index i as text ("" when the driver skips it). */
static void menu_entry(int fd, const struct v4l2_query_ext_ctrl *q, int64_t i,
                       char *out, size_t n)
{
	struct v4l2_querymenu m = {.id = q->id, .index = (uint32_t)i};

	out[0] = 0;
	if (xioctl(fd, VIDIOC_QUERYMENU, &m) < 0)
		return;
	if (q->type == V4L2_CTRL_TYPE_MENU)
		snprintf(out, n, "%s", (const char *)m.name);
	else
		snprintf(out, n, "%" PRId64, (int64_t)m.value);
}

static void menu_choices(int fd, const struct v4l2_query_ext_ctrl *q,
                         struct camera_control *c)
{
	size_t used = 0;
	char e[64];

	for (int64_t i = q->minimum; i <= q->maximum && i - q->minimum < 64;
	     i++) {
		int w;
		menu_entry(fd, q, i, e, sizeof e);
		if (!e[0])
			continue;
		w = snprintf(c->choices + used, sizeof c->choices - used,
		             "%s%s", used ? "\n" : "", e);
		if (w < 0 || (size_t)w >= sizeof c->choices - used)
			break;
		used += (size_t)w;
	}
}

/* The current value as text; "" when it cannot be read. */
static void read_value(int fd, const struct v4l2_query_ext_ctrl *q,
                       struct camera_control *c)
{
	char str[256];
	struct v4l2_ext_control x = {.id = q->id};
	struct v4l2_ext_controls xs = {
	        .which = V4L2_CTRL_WHICH_CUR_VAL, .count = 1, .controls = &x};

	c->value[0] = 0;
	if (q->flags & V4L2_CTRL_FLAG_WRITE_ONLY ||
	    q->type == V4L2_CTRL_TYPE_BUTTON)
		return;
	if (q->type == V4L2_CTRL_TYPE_STRING) {
		if (q->maximum + 1 > (int64_t)sizeof str)
			return;
		x.size = (uint32_t)q->maximum + 1;
		x.string = str;
	}
	if (xioctl(fd, VIDIOC_G_EXT_CTRLS, &xs) < 0)
		return;
	if (q->type == V4L2_CTRL_TYPE_STRING)
		snprintf(c->value, sizeof c->value, "%.*s",
		         (int)sizeof c->value - 1, str);
	else if (q->type == V4L2_CTRL_TYPE_INTEGER64)
		snprintf(c->value, sizeof c->value, "%" PRId64,
		         (int64_t)x.value64);
	else if (q->type == V4L2_CTRL_TYPE_MENU ||
	         q->type == V4L2_CTRL_TYPE_INTEGER_MENU)
		menu_entry(fd, q, x.value, c->value, sizeof c->value);
	else
		snprintf(c->value, sizeof c->value, "%d", x.value);
}

/* q into c. 0, or 1 for a control `ogm camera` does not show. */
static int describe(int fd, const struct v4l2_query_ext_ctrl *q,
                    struct camera_control *c)
{
	memset(c, 0, sizeof *c);
	switch (q->type) {
	case V4L2_CTRL_TYPE_INTEGER:
	case V4L2_CTRL_TYPE_INTEGER64:
		c->type = CAMERA_CTRL_INT;
		break;
	case V4L2_CTRL_TYPE_BOOLEAN:
		c->type = CAMERA_CTRL_BOOL;
		break;
	case V4L2_CTRL_TYPE_MENU:
	case V4L2_CTRL_TYPE_INTEGER_MENU:
		c->type = CAMERA_CTRL_ENUM;
		menu_choices(fd, q, c);
		break;
	case V4L2_CTRL_TYPE_BUTTON:
		c->type = CAMERA_CTRL_COMMAND;
		break;
	case V4L2_CTRL_TYPE_STRING:
		c->type = CAMERA_CTRL_STRING;
		break;
	default:
		return 1; /* a class heading, or a compound control */
	}
	if (q->flags & V4L2_CTRL_FLAG_DISABLED)
		return 1;
	ctl_name(q->name, c->name, sizeof c->name);
	if (c->type == CAMERA_CTRL_INT) {
		snprintf(c->min, sizeof c->min, "%" PRId64,
		         (int64_t)q->minimum);
		snprintf(c->max, sizeof c->max, "%" PRId64,
		         (int64_t)q->maximum);
		snprintf(c->step, sizeof c->step, "%" PRIu64,
		         (uint64_t)q->step);
	}
	if (q->id == V4L2_CID_EXPOSURE_ABSOLUTE)
		snprintf(c->unit, sizeof c->unit, "100 us");
	c->writable = !(q->flags &
	                (V4L2_CTRL_FLAG_READ_ONLY | V4L2_CTRL_FLAG_GRABBED));
	read_value(fd, q, c);
	return 0;
}

/* Walk every control; stop at the one named name (if given) with *q. */
static int walk(int fd, const char *name, struct v4l2_query_ext_ctrl *q,
                struct camera_control *out, size_t max, size_t *count)
{
	struct camera_control c;

	memset(q, 0, sizeof *q);
	q->id = V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
	while (xioctl(fd, VIDIOC_QUERY_EXT_CTRL, q) == 0) {
		uint32_t id = q->id;
		if (!describe(fd, q, &c)) {
			if (name && !strcmp(c.name, name)) {
				if (out)
					*out = c;
				return OGM_OK;
			}
			if (!name && count) {
				if (*count < max)
					out[*count] = c;
				(*count)++;
			}
		}
		memset(q, 0, sizeof *q);
		q->id = id | V4L2_CTRL_FLAG_NEXT_CTRL |
		        V4L2_CTRL_FLAG_NEXT_COMPOUND;
	}
	return name ? OGM_ERR_NOT_FOUND : OGM_OK;
}

int v4l2ctl_list(struct camera *cam, int fd, struct camera_control *out,
                 size_t max, size_t *count)
{
	struct v4l2_query_ext_ctrl q;

	(void)cam;
	*count = 0;
	return walk(fd, NULL, &q, out, max, count);
}

int v4l2ctl_get(struct camera *cam, int fd, const char *name,
                struct camera_control *out)
{
	struct v4l2_query_ext_ctrl q;

	if (walk(fd, name, &q, out, 0, NULL))
		return camera_fail(cam, OGM_ERR_NOT_FOUND,
		                   "v4l2: %s has no control '%s'",
		                   cam->info.uri, name);
	return OGM_OK;
}

/* value into x for q's type; the choice of a menu by name or index. */
static int parse_value(struct camera *cam, int fd,
                       const struct v4l2_query_ext_ctrl *q, const char *value,
                       struct v4l2_ext_control *x)
{
	char *end = NULL, e[64];
	long long v;

	if (q->type == V4L2_CTRL_TYPE_BUTTON)
		return OGM_OK;
	if (q->type == V4L2_CTRL_TYPE_MENU ||
	    q->type == V4L2_CTRL_TYPE_INTEGER_MENU)
		for (int64_t i = q->minimum; i <= q->maximum; i++) {
			menu_entry(fd, q, i, e, sizeof e);
			if (e[0] && !strcmp(e, value)) {
				x->value = (int32_t)i;
				return OGM_OK;
			}
		}
	if (q->type == V4L2_CTRL_TYPE_BOOLEAN &&
	    (!strcmp(value, "true") || !strcmp(value, "false"))) {
		x->value = value[0] == 't';
		return OGM_OK;
	}
	errno = 0;
	v = strtoll(value, &end, 0);
	if (errno || end == value || *end || v < q->minimum || v > q->maximum)
		return camera_fail(
		        cam, OGM_ERR_RANGE,
		        "v4l2: '%s' is not a value of %s (%" PRId64 "..%" PRId64
		        "%s)",
		        value, q->name, (int64_t)q->minimum,
		        (int64_t)q->maximum,
		        q->type == V4L2_CTRL_TYPE_MENU ||
		                        q->type == V4L2_CTRL_TYPE_INTEGER_MENU
		                ? ", or a choice's name"
		                : "");
	if (q->type == V4L2_CTRL_TYPE_MENU ||
	    q->type == V4L2_CTRL_TYPE_INTEGER_MENU) {
		menu_entry(fd, q, v, e, sizeof e);
		if (!e[0])
			return camera_fail(cam, OGM_ERR_RANGE,
			                   "v4l2: %s has no choice %lld",
			                   q->name, v);
	}
	if (q->type == V4L2_CTRL_TYPE_INTEGER64)
		x->value64 = v;
	else
		x->value = (int32_t)v;
	return OGM_OK;
}

int v4l2ctl_set(struct camera *cam, int fd, const char *name, const char *value)
{
	struct v4l2_query_ext_ctrl q;
	struct camera_control c;
	struct v4l2_ext_control x = {0};
	struct v4l2_ext_controls xs = {
	        .which = V4L2_CTRL_WHICH_CUR_VAL, .count = 1, .controls = &x};
	char str[256];
	int err;

	if (walk(fd, name, &q, &c, 0, NULL))
		return camera_fail(cam, OGM_ERR_NOT_FOUND,
		                   "v4l2: %s has no control '%s'",
		                   cam->info.uri, name);
	if (!c.writable)
		return camera_fail(cam, OGM_ERR_STATE,
		                   "v4l2: '%s' is read-only or in use", name);
	x.id = q.id;
	if (q.type == V4L2_CTRL_TYPE_STRING) {
		if ((int64_t)strlen(value) > q.maximum ||
		    (int64_t)strlen(value) < q.minimum)
			return camera_fail(cam, OGM_ERR_RANGE,
			                   "v4l2: %s takes %" PRId64
			                   "..%" PRId64 " characters",
			                   name, (int64_t)q.minimum,
			                   (int64_t)q.maximum);
		snprintf(str, sizeof str, "%s", value);
		x.size = (uint32_t)strlen(str) + 1;
		x.string = str;
	} else if ((err = parse_value(cam, fd, &q, value, &x))) {
		return err;
	}
	if (xioctl(fd, VIDIOC_S_EXT_CTRLS, &xs) < 0) {
		int e = errno;
		/* EACCES: inactive in this mode (e.g. exposure with auto
		 * exposure on), as uvcvideo reports a camera's refusal */
		return camera_fail(cam,
		                   e == EACCES || e == EBUSY ? OGM_ERR_STATE
		                                             : OGM_ERR_RANGE,
		                   "v4l2: setting %s=%s: %s", name, value,
		                   strerror(e));
	}
	return OGM_OK;
}
