/* camera_v4l2.c - V4L2 capture backend (mmap streaming)
 *
 * Manual exposure the way UVC and sensor drivers expect it: switch
 * V4L2_CID_EXPOSURE_AUTO to V4L2_EXPOSURE_MANUAL first (an absolute value
 * written while auto is on is ignored or overwritten), then write
 * V4L2_CID_EXPOSURE_ABSOLUTE in 100 us units; controls are addressed by
 * their numeric ids. The frame interval is lengthened so the exposure fits
 * (VIDIOC_S_PARM) where the driver allows it. After an exposure change, or
 * an arm, frames that may still carry the old exposure or have started
 * before the arm are discarded (camera_v4l2_may_be_stale); gaps in the
 * driver's sequence numbers are counted as drops.
 *
 * Caveat on formats: raw Bayer/grey 8..16 bit are linear sensor data. RGB24
 * and YUYV come out of the camera's own processing (tone curve, maybe
 * auto white balance): they are converted to RGB codes (YUYV with BT.601
 * limited range) and marked CAMERA_ENC_NONLINEAR; merge them only through
 * a response curve from `ogm calibrate`. Packed raw formats (SRGGB10P
 * etc.) are not supported. The conversion is pixfmt.c's, shared with the
 * libcamera backend. The ROI is cut in software from the full frame.
 *
 * Generic V4L2 has no hardware trigger control (it is vendor-specific), so
 * camera_arm() supports only CAMERA_TRIGGER_NONE.
 */
#include <errno.h>
#include <fcntl.h>
#include <glob.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <linux/videodev2.h>

#include "camera/camera_v4l2.h"
#include "camera/internal.h"
#include "camera/v4l2ctl.h" // the controls of `ogm camera`
#include "camera/pixfmt.h"  // pixfmt_find, pixfmt_convert
#include "link/clock.h"     // clock_wait, clock_now_us
#include "util/log.h"
#include "ogm_err.h"

/* ---- device-free parts (camera_v4l2.h) ------------------------------ */

int32_t camera_v4l2_exposure_value(uint32_t exposure_us, int32_t min,
                                   int32_t max, int32_t step,
                                   uint32_t *actual_us)
{
	int64_t v = ((int64_t)exposure_us + 50) / 100;

	if (step < 1)
		step = 1;
	if (v < min)
		v = min;
	if (v > max)
		v = max;
	v = min + ((v - min + step / 2) / step) * step;
	if (v > max)
		v -= step;
	if (actual_us)
		*actual_us = (uint32_t)(v * 100);
	return (int32_t)v;
}

int camera_v4l2_exposure_policy(const struct camera_v4l2_expctl *c,
                                const char *device, int allow, char *msg,
                                size_t cap)
{
	const char *why = NULL;

	if (!c->has_absolute)
		why = "has no V4L2_CID_EXPOSURE_ABSOLUTE control";
	else if (c->has_auto && !c->auto_has_manual)
		why = "cannot switch V4L2_CID_EXPOSURE_AUTO to manual";
	if (!why) {
		if (cap)
			msg[0] = 0;
		return OGM_OK;
	}
	if (allow) {
		snprintf(msg, cap,
		         "%s %s: its exposure cannot be set, so frames are "
		         "taken at whatever the device does and the bracket's "
		         "exposure times are nominal only (the plan allows "
		         "this)",
		         device, why);
		return OGM_OK;
	}
	snprintf(msg, cap,
	         "%s %s: its exposure cannot be set manually, so an exposure "
	         "bracket (and the HDR merge) would be meaningless; refused. "
	         "Use a camera with manual exposure, or allow it in the plan "
	         "(camera: allow_no_exposure_control: true) for tests",
	         device, why);
	return OGM_ERR_NOT_SUPPORTED;
}

uint32_t camera_v4l2_seq_gap(uint32_t prev, uint32_t cur)
{
	return cur - prev - 1;
}

int camera_v4l2_may_be_stale(int64_t ts_us, int64_t change_us,
                             uint32_t frames_since_change, uint32_t exposure_us,
                             uint32_t period_us, unsigned pipeline,
                             unsigned min_frames)
{
	if (frames_since_change < min_frames)
		return 1;
	return ts_us <
	       change_us + (int64_t)exposure_us + (int64_t)pipeline * period_us;
}

uint32_t camera_v4l2_period_us(uint32_t exposure_us, uint32_t readout_us,
                               uint32_t min_period_us)
{
	uint64_t p = (uint64_t)exposure_us + readout_us;

	if (p < min_period_us)
		p = min_period_us;
	return p > UINT32_MAX ? UINT32_MAX : (uint32_t)p;
}

/* ---- the device ------------------------------------------------------ */

#define V4L2_MAX_BUFFERS 8

struct v4l2cam {
	int fd;
	char path[128];
	const struct pixfmt *fmt;
	uint32_t width, height, bytesperline, sizeimage; /* capture size */
	struct {
		void *p;
		size_t len;
	} buf[V4L2_MAX_BUFFERS];
	unsigned nbuf;
	int streaming;
	struct camera_v4l2_expctl expctl;
	int32_t exp_min, exp_max, exp_step;
	uint32_t gain_id; /* V4L2_CID_ANALOGUE_GAIN or V4L2_CID_GAIN, 0 none */
	int32_t gain_min, gain_max, gain_unity;
	int timeperframe;         /* driver supports V4L2_CAP_TIMEPERFRAME */
	uint32_t period_us;       /* current frame period */
	uint32_t stale_period_us; /* period the stale rule counts in: the
	                             longest of the frame period, the
	                             exposures before and after the change
	                             and the spacing of the last frames */
	int64_t last_ts;          /* driver stamp of the previous frame */
	uint32_t interval_us;     /* and the spacing to the one before */
	uint32_t exposure_us;     /* exposure applied to the device */
	int64_t change_us;        /* when exposure/arm last changed */
	unsigned pipeline;        /* frame periods to wait after change_us */
	uint32_t frames_since_change;
	int have_seq;
	uint32_t last_seq;
	uint32_t roi_x, roi_y, roi_w, roi_h; /* output pixels; w 0 = full */
	int armed;
	struct camera_arming arm;
	int warned_nominal;
	double last_mean; /* raw level of the last frame returned */
	int have_mean;    /* ... at the exposure and gain in effect */
	struct {
		int active;        /* the next frames must show the change */
		double ref, ratio; /* level before, expected signal ratio */
		uint32_t from_us;  /* exposure before the change */
		unsigned waited;   /* frames still at the old level */
	} lvl;
};

/* Frames a camera may take to show a new exposure in its image before
 * it counts as ignoring the change (real UVC sensors: 1-3). */
#define V4L2_LEVEL_FRAMES 8

/* V4L2 stamps buffers with CLOCK_MONOTONIC: exposure changes are timed on
 * it too, whatever clock the caller waits on. */
static int64_t mono_us(void)
{
	return (int64_t)clock_now_us(NULL);
}

static int xioctl(int fd, unsigned long req, void *arg)
{
	int r;

	do
		r = ioctl(fd, req, arg);
	while (r < 0 && errno == EINTR);
	return r;
}

static int errno_to_ogm(int e)
{
	switch (e) {
	case ENODEV:
	case ENXIO:
		return OGM_ERR_DISCONNECTED;
	case ENOENT:
		return OGM_ERR_NODEV;
	case EBUSY:
		return OGM_ERR_BUSY;
	case EINVAL:
		return OGM_ERR_NOT_SUPPORTED;
	case ENOMEM:
		return OGM_ERR_NOMEM;
	default:
		return OGM_ERR_IO;
	}
}

static int query_ctrl(int fd, uint32_t id, struct v4l2_queryctrl *q)
{
	memset(q, 0, sizeof(*q));
	q->id = id;
	if (xioctl(fd, VIDIOC_QUERYCTRL, q) < 0)
		return 0;
	return !(q->flags &
	         (V4L2_CTRL_FLAG_DISABLED | V4L2_CTRL_FLAG_READ_ONLY));
}

static int set_ctrl(int fd, uint32_t id, int32_t value)
{
	struct v4l2_control c = {.id = id, .value = value};
	return xioctl(fd, VIDIOC_S_CTRL, &c) < 0 ? errno_to_ogm(errno) : OGM_OK;
}

static void probe_exposure(int fd, struct v4l2cam *v)
{
	struct v4l2_queryctrl q;

	memset(&v->expctl, 0, sizeof(v->expctl));
	if (query_ctrl(fd, V4L2_CID_EXPOSURE_AUTO, &q)) {
		struct v4l2_querymenu m = {.id = V4L2_CID_EXPOSURE_AUTO,
		                           .index = V4L2_EXPOSURE_MANUAL};
		v->expctl.has_auto = 1;
		v->expctl.auto_has_manual =
		        q.type == V4L2_CTRL_TYPE_MENU
		                ? xioctl(fd, VIDIOC_QUERYMENU, &m) == 0
		                : (q.minimum <= V4L2_EXPOSURE_MANUAL &&
		                   q.maximum >= V4L2_EXPOSURE_MANUAL);
	}
	if (query_ctrl(fd, V4L2_CID_EXPOSURE_ABSOLUTE, &q)) {
		v->expctl.has_absolute = 1;
		v->exp_min = q.minimum;
		v->exp_max = q.maximum;
		v->exp_step = q.step;
	}
	v->gain_id = 0;
	if (query_ctrl(fd, V4L2_CID_ANALOGUE_GAIN, &q) ||
	    query_ctrl(fd, V4L2_CID_GAIN, &q)) {
		v->gain_id = q.id;
		v->gain_min = q.minimum;
		v->gain_max = q.maximum;
		/* The unit of these controls is driver-defined; take the
		 * default value as unity, the usual convention. */
		v->gain_unity = q.default_value > 0 ? q.default_value : 1;
	}
}

/* Best format of the wanted family the device can give, or NULL. */
static const struct pixfmt *choose_format(int fd, enum camera_pixfmt want)
{
	const struct pixfmt *best = NULL;
	struct v4l2_fmtdesc d;

	for (uint32_t i = 0;; i++) {
		const struct pixfmt *f;
		memset(&d, 0, sizeof(d));
		d.index = i;
		d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (xioctl(fd, VIDIOC_ENUM_FMT, &d) < 0)
			break;
		f = pixfmt_find(d.pixelformat);
		if (!f || (want != CAMERA_FMT_AUTO && f->family != want))
			continue;
		if (!best || f->rank > best->rank)
			best = f;
	}
	return best;
}

/* Largest frame size for the format (discrete or stepwise). */
static void max_size(int fd, uint32_t fourcc, uint32_t *w, uint32_t *h)
{
	struct v4l2_frmsizeenum s;

	*w = *h = 0;
	for (uint32_t i = 0;; i++) {
		memset(&s, 0, sizeof(s));
		s.index = i;
		s.pixel_format = fourcc;
		if (xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &s) < 0)
			break;
		if (s.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
			if ((uint64_t)s.discrete.width * s.discrete.height >
			    (uint64_t)*w * *h) {
				*w = s.discrete.width;
				*h = s.discrete.height;
			}
		} else {
			*w = s.stepwise.max_width;
			*h = s.stepwise.max_height;
			break;
		}
	}
}

/* "FOURCC:WxH" of every format the device offers, at its largest size,
 * for `ogm list` (as many as fit in info->formats). */
static void list_formats(int fd, struct camera_info *info)
{
	struct v4l2_fmtdesc d;
	size_t used = 0;

	info->formats[0] = 0;
	for (uint32_t i = 0;; i++) {
		char fcc[5], item[48];
		uint32_t w, h;
		memset(&d, 0, sizeof(d));
		d.index = i;
		d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (xioctl(fd, VIDIOC_ENUM_FMT, &d) < 0)
			break;
		for (int k = 0; k < 4;
		     k++) { /* printable, whatever the driver */
			char ch = (char)(d.pixelformat >> (8 * k));
			fcc[k] = ch >= ' ' && ch <= '~' ? ch : '?';
		}
		fcc[4] = 0;
		for (int k = 3; k > 0 && fcc[k] == ' '; k--)
			fcc[k] = 0;
		max_size(fd, d.pixelformat, &w, &h);
		int n = snprintf(item, sizeof item, "%s%s:%ux%u",
		                 used ? " " : "", fcc, w, h);
		if (n < 0 || used + (size_t)n >= sizeof info->formats)
			break;
		memcpy(info->formats + used, item, (size_t)n + 1);
		used += (size_t)n;
	}
}

static void stop_streaming(struct v4l2cam *v)
{
	enum v4l2_buf_type t = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	struct v4l2_requestbuffers rb;

	if (v->streaming)
		xioctl(v->fd, VIDIOC_STREAMOFF, &t);
	v->streaming = 0;
	for (unsigned i = 0; i < v->nbuf; i++)
		if (v->buf[i].p)
			munmap(v->buf[i].p, v->buf[i].len);
	if (v->nbuf) {
		memset(&rb, 0, sizeof(rb));
		rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		rb.memory = V4L2_MEMORY_MMAP;
		xioctl(v->fd, VIDIOC_REQBUFS, &rb);
	}
	memset(v->buf, 0, sizeof(v->buf));
	v->nbuf = 0;
	v->have_seq = 0;
	v->last_ts = 0;
}

static int set_format(struct camera *cam, struct v4l2cam *v,
                      const struct pixfmt *f)
{
	struct v4l2_format fmt;
	uint32_t w, h, ow, oh, nc;

	max_size(v->fd, f->fourcc, &w, &h);
	memset(&fmt, 0, sizeof(fmt));
	fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	if (xioctl(v->fd, VIDIOC_G_FMT, &fmt) < 0) {
		int e = errno;
		return camera_fail(cam, errno_to_ogm(e),
		                   "v4l2: %s: VIDIOC_G_FMT: %s", v->path,
		                   strerror(e));
	}
	fmt.fmt.pix.pixelformat = f->fourcc;
	if (w && h) {
		fmt.fmt.pix.width = w;
		fmt.fmt.pix.height = h;
	}
	fmt.fmt.pix.field = V4L2_FIELD_NONE;
	fmt.fmt.pix.bytesperline = 0;
	if (xioctl(v->fd, VIDIOC_S_FMT, &fmt) < 0) {
		int e = errno;
		return camera_fail(cam, errno_to_ogm(e),
		                   "v4l2: %s: VIDIOC_S_FMT: %s", v->path,
		                   strerror(e));
	}
	if (fmt.fmt.pix.pixelformat != f->fourcc)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "v4l2: %s: driver replaced the pixel format",
		                   v->path);
	v->fmt = f;
	v->width = fmt.fmt.pix.width;
	v->height = fmt.fmt.pix.height;
	v->bytesperline = fmt.fmt.pix.bytesperline;
	v->sizeimage = fmt.fmt.pix.sizeimage;
	pixfmt_out_size(f, v->width, v->height, &ow, &oh, &nc);
	cam->info.max_width = ow;
	cam->info.max_height = oh;
	cam->info.has_raw = f->encoding == CAMERA_ENC_LINEAR;
	pixfmt_sensor_default(&cam->info.sensor, f->bits);
	v->roi_x = v->roi_y = v->roi_w = v->roi_h = 0;
	log_debug("v4l2: %s: %.4s %ux%u (%u bytes/line), %u-bit", v->path,
	          (const char *)&f->fourcc, v->width, v->height,
	          v->bytesperline, f->bits);
	return OGM_OK;
}

static int start_streaming(struct camera *cam, struct v4l2cam *v)
{
	struct v4l2_requestbuffers rb;
	enum v4l2_buf_type t = V4L2_BUF_TYPE_VIDEO_CAPTURE;

	memset(&rb, 0, sizeof(rb));
	rb.count = cam->opts.buffers > V4L2_MAX_BUFFERS ? V4L2_MAX_BUFFERS
	                                                : cam->opts.buffers;
	rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	rb.memory = V4L2_MEMORY_MMAP;
	if (xioctl(v->fd, VIDIOC_REQBUFS, &rb) < 0) {
		int e = errno;
		return camera_fail(cam, errno_to_ogm(e),
		                   "v4l2: %s: VIDIOC_REQBUFS: %s", v->path,
		                   strerror(e));
	}
	if (rb.count < 2 || rb.count > V4L2_MAX_BUFFERS) {
		camera_fail(cam, OGM_ERR_CAMERA,
		            "v4l2: %s: driver gave %u buffers", v->path,
		            rb.count);
		v->nbuf = rb.count > V4L2_MAX_BUFFERS ? 0 : rb.count;
		stop_streaming(v);
		return OGM_ERR_CAMERA;
	}
	v->nbuf = rb.count;
	for (unsigned i = 0; i < v->nbuf; i++) {
		struct v4l2_buffer b;
		memset(&b, 0, sizeof(b));
		b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b.memory = V4L2_MEMORY_MMAP;
		b.index = i;
		if (xioctl(v->fd, VIDIOC_QUERYBUF, &b) < 0)
			goto fail;
		v->buf[i].p = mmap(NULL, b.length, PROT_READ | PROT_WRITE,
		                   MAP_SHARED, v->fd, b.m.offset);
		if (v->buf[i].p == MAP_FAILED) {
			v->buf[i].p = NULL;
			goto fail;
		}
		v->buf[i].len = b.length;
		if (xioctl(v->fd, VIDIOC_QBUF, &b) < 0)
			goto fail;
	}
	if (xioctl(v->fd, VIDIOC_STREAMON, &t) < 0)
		goto fail;
	v->streaming = 1;
	v->have_seq = 0;
	v->last_ts = 0;
	return OGM_OK;
fail : {
	int e = errno;
	camera_fail(cam, errno_to_ogm(e), "v4l2: %s: starting the stream: %s",
	            v->path, strerror(e));
	stop_streaming(v);
	return errno_to_ogm(e);
}
}

/* Read the frame period back, or estimate it (30 fps) if unknown. */
static void read_period(struct v4l2cam *v)
{
	struct v4l2_streamparm p;

	memset(&p, 0, sizeof(p));
	p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	v->period_us = 33333;
	v->timeperframe = 0;
	if (xioctl(v->fd, VIDIOC_G_PARM, &p) == 0) {
		struct v4l2_fract *f = &p.parm.capture.timeperframe;
		v->timeperframe =
		        !!(p.parm.capture.capability & V4L2_CAP_TIMEPERFRAME);
		if (f->denominator && f->numerator)
			v->period_us = (uint32_t)((uint64_t)f->numerator *
			                          1000000 / f->denominator);
	}
}

/* Lengthen the frame interval so exposure_us fits. */
static void fit_period(struct v4l2cam *v, uint32_t exposure_us)
{
	struct v4l2_streamparm p;
	uint32_t want;

	if (!v->timeperframe || v->period_us >= exposure_us)
		return;
	want = camera_v4l2_period_us(exposure_us, 0, v->period_us);
	memset(&p, 0, sizeof(p));
	p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	p.parm.capture.timeperframe.numerator = want;
	p.parm.capture.timeperframe.denominator = 1000000;
	if (xioctl(v->fd, VIDIOC_S_PARM, &p) < 0)
		log_warn("v4l2: %s: cannot lengthen the frame interval to "
		         "%u us: %s",
		         v->path, want, strerror(errno));
	read_period(v);
	if (v->period_us < exposure_us)
		log_warn("v4l2: %s: frame interval %u us is shorter than the "
		         "exposure %u us (the driver limits it)",
		         v->path, v->period_us, exposure_us);
}

static int fill_info(struct camera *cam, struct v4l2cam *v,
                     const struct v4l2_capability *cap)
{
	struct camera_info *in = &cam->info;

	snprintf(in->uri, sizeof(in->uri), "v4l2:%s", v->path);
	snprintf(in->name, sizeof(in->name), "%s", (const char *)cap->card);
	snprintf(in->driver, sizeof(in->driver), "v4l2:%.26s",
	         (const char *)cap->driver);
	in->has_exposure_control =
	        v->expctl.has_absolute &&
	        (!v->expctl.has_auto || v->expctl.auto_has_manual);
	in->has_hw_trigger = 0;
	in->min_exposure_us =
	        v->expctl.has_absolute
	                ? (uint32_t)(v->exp_min > 0 ? v->exp_min : 1) * 100
	                : 0;
	in->max_exposure_us =
	        v->expctl.has_absolute ? (uint32_t)v->exp_max * 100 : 0;
	if (v->gain_id) { /* in multiples of the default, camera_set_gain's */
		in->min_gain = (double)v->gain_min / v->gain_unity;
		in->max_gain = (double)v->gain_max / v->gain_unity;
	}
	return OGM_OK;
}

/* Open the node and check it is a streaming capture device; the reason
 * of a refusal goes into msg. */
static int open_node(const char *path, int *fdp, struct v4l2_capability *cap,
                     char *msg, size_t len)
{
	int fd = open(path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
	uint32_t caps;

	if (fd < 0) {
		int e = errno;
		return ogm_errmsg_set(msg, len,
		                      e == ENOENT || e == ENODEV || e == ENXIO
		                              ? OGM_ERR_NODEV
		                              : OGM_ERR_IO,
		                      "v4l2: %s: %s", path, strerror(e));
	}
	memset(cap, 0, sizeof(*cap));
	if (xioctl(fd, VIDIOC_QUERYCAP, cap) < 0) {
		close(fd);
		return ogm_errmsg_set(msg, len, OGM_ERR_NODEV,
		                      "v4l2: %s: not a V4L2 device", path);
	}
	caps = cap->capabilities & V4L2_CAP_DEVICE_CAPS ? cap->device_caps
	                                                : cap->capabilities;
	if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
		close(fd);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOT_SUPPORTED,
		                      "v4l2: %s is not a streaming capture "
		                      "device",
		                      path);
	}
	*fdp = fd;
	return OGM_OK;
}

/* Auto exposure must read back as manual: a camera that keeps its own
 * exposure would make the bracket meaningless. */
static int check_manual(struct camera *cam, int fd, const char *path)
{
	struct v4l2_control c = {.id = V4L2_CID_EXPOSURE_AUTO};

	if (xioctl(fd, VIDIOC_G_CTRL, &c) < 0) {
		int e = errno;
		return camera_fail(cam, errno_to_ogm(e),
		                   "v4l2: %s: reading auto exposure back: %s",
		                   path, strerror(e));
	}
	if (c.value != V4L2_EXPOSURE_MANUAL)
		return camera_fail(cam, OGM_ERR_CAMERA,
		                   "v4l2: %s: auto exposure set to manual, but "
		                   "the camera reads back mode %d",
		                   path, (int)c.value);
	return OGM_OK;
}

static int v4l2_open(struct camera *cam, const char *path)
{
	struct v4l2_capability cap;
	struct v4l2cam *v;
	const struct pixfmt *f;
	char msg[400];
	int err, fd;

	if (!path[0])
		return camera_fail(
		        cam, OGM_ERR_INVAL,
		        "v4l2: need a device, e.g. v4l2:/dev/video0");
	err = open_node(path, &fd, &cap, cam->errmsg, sizeof cam->errmsg);
	if (err)
		return err;
	v = calloc(1, sizeof(*v));
	if (!v) {
		close(fd);
		return camera_fail(cam, OGM_ERR_NOMEM, "v4l2: out of memory");
	}
	v->fd = fd;
	snprintf(v->path, sizeof(v->path), "%s", path);
	probe_exposure(fd, v);
	err = camera_v4l2_exposure_policy(&v->expctl, path,
	                                  cam->opts.allow_no_exposure_control,
	                                  msg, sizeof(msg));
	if (err) {
		camera_fail(cam, err, "v4l2: %s", msg);
		goto fail;
	}
	if (msg[0])
		log_warn("v4l2: %s", msg);
	if (v->expctl.has_auto && v->expctl.auto_has_manual) {
		err = set_ctrl(fd, V4L2_CID_EXPOSURE_AUTO,
		               V4L2_EXPOSURE_MANUAL);
		if (err) {
			camera_fail(cam, err,
			            "v4l2: %s: setting manual exposure: %s",
			            path, ogm_strerror(err));
			goto fail;
		}
		err = check_manual(cam, fd, path);
		if (err)
			goto fail;
		/* Keep the frame rate fixed while exposing (UVC). */
		set_ctrl(fd, V4L2_CID_EXPOSURE_AUTO_PRIORITY, 0);
	}
	f = choose_format(fd, CAMERA_FMT_AUTO);
	if (!f) {
		err = camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                  "v4l2: %s offers no format we can convert "
		                  "(raw Bayer/grey 8-16 bit unpacked, RGB24 or "
		                  "YUYV)",
		                  path);
		goto fail;
	}
	cam->priv = v;
	fill_info(cam, v, &cap);
	err = set_format(cam, v, f);
	if (err)
		goto fail;
	read_period(v);
	return OGM_OK;
fail:
	cam->priv = NULL;
	close(fd);
	free(v);
	return err;
}

static void v4l2_close(struct camera *cam)
{
	struct v4l2cam *v = cam->priv;

	if (!v)
		return;
	stop_streaming(v);
	close(v->fd);
	free(v);
}

static int v4l2_set_roi(struct camera *cam, uint32_t x, uint32_t y, uint32_t w,
                        uint32_t h)
{
	struct v4l2cam *v = cam->priv;

	v->roi_x = x;
	v->roi_y = y;
	v->roi_w = w;
	v->roi_h = h;
	return OGM_OK;
}

static int v4l2_set_format(struct camera *cam, enum camera_pixfmt want)
{
	struct v4l2cam *v = cam->priv;
	const struct pixfmt *f = choose_format(v->fd, want);

	if (!f)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "v4l2: %s has no format of that kind",
		                   v->path);
	stop_streaming(v);
	return set_format(cam, v, f);
}

static int v4l2_set_gain(struct camera *cam, double gain)
{
	struct v4l2cam *v = cam->priv;
	struct v4l2_control c;
	double val;
	int err;

	if (!v->gain_id) {
		if (gain == 1.0)
			return OGM_OK;
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "v4l2: %s has no gain control", v->path);
	}
	val = gain * v->gain_unity;
	if (val < v->gain_min || val > v->gain_max)
		return camera_fail(cam, OGM_ERR_RANGE,
		                   "v4l2: gain %g outside %g..%g", gain,
		                   (double)v->gain_min / v->gain_unity,
		                   (double)v->gain_max / v->gain_unity);
	err = set_ctrl(v->fd, v->gain_id, (int32_t)(val + 0.5));
	if (err)
		return camera_fail(cam, err, "v4l2: %s: setting gain %g: %s",
		                   v->path, gain, ogm_strerror(err));
	c.id = v->gain_id;
	if (xioctl(v->fd, VIDIOC_G_CTRL, &c) == 0 &&
	    c.value != (int32_t)(val + 0.5))
		return camera_fail(cam, OGM_ERR_CAMERA,
		                   "v4l2: %s: gain set to %d, the camera reads "
		                   "back %d",
		                   v->path, (int)(val + 0.5), (int)c.value);
	v->have_mean = 0; /* levels before are of another gain */
	v->lvl.active = 0;
	v->change_us = mono_us();
	v->frames_since_change = 0;
	v->pipeline = 2;
	return OGM_OK;
}

/* Mean raw sample of a frame (every 7th sample: enough for a level, cheap
 * at any size), or -1 for a non-linear format, whose codes do not scale
 * with the exposure. */
static double frame_level(const struct v4l2cam *v, const uint8_t *p,
                          size_t used)
{
	unsigned bps = v->fmt->bytes_per_sample;
	size_t n = used / bps, k = 0;
	double sum = 0;

	if (v->fmt->encoding != CAMERA_ENC_LINEAR || !n)
		return -1;
	for (size_t i = 0; i < n; i += 7, k++)
		sum += bps == 1 ? p[i] : (double)(p[2 * i] | p[2 * i + 1] << 8);
	return sum / (double)k;
}

/* After an exposure change from from_us to to_us: expect the image level
 * to follow, where it can be seen (the last frame lit, 2-80 % of the
 * range, and a change of at least 1.5x left before saturation). It has
 * followed once it moved 30 % of the way (in log): the black level may be
 * unknown (0 for V4L2), which shrinks the apparent ratio. Else the
 * time and frame-count rule alone decides (camera_v4l2_may_be_stale). */
static void level_expect(struct camera *cam, struct v4l2cam *v,
                         uint32_t from_us, uint32_t to_us)
{
	double b = cam->info.sensor.black_level_dn;
	double w = cam->info.sensor.white_level_dn;
	double sig = v->last_mean - b, r, room;

	v->lvl.active = 0;
	if (!v->have_mean || !from_us || !to_us || w <= b || sig <= 0)
		return;
	v->have_mean = 0; /* the reference is of the old exposure */
	if (sig < 0.02 * (w - b) || sig > 0.8 * (w - b))
		return;
	r = (double)to_us / from_us;
	room = (0.95 * w - b) / sig;
	if (r > room)
		r = room;
	if (r < 1.5 && r > 1 / 1.5)
		return;
	v->lvl.active = 1;
	v->lvl.ref = v->last_mean;
	v->lvl.ratio = r;
	v->lvl.from_us = from_us;
	v->lvl.waited = 0;
}

/* A frame that passed the time rule: 0 to take it, 1 to discard it (it
 * still shows the old exposure's level), or an error once the camera has
 * shown the old level for V4L2_LEVEL_FRAMES frames: it ignored the
 * change (it may still report the new value: the image is the truth). */
static int level_check(struct camera *cam, struct v4l2cam *v, double level)
{
	double b = cam->info.sensor.black_level_dn, sig = level - b, moved;

	if (!v->lvl.active || level < 0)
		return 0;
	if (sig < 1)
		sig = 1;
	moved = log(sig / (v->lvl.ref - b)) / log(v->lvl.ratio);
	if (moved >= 0.3) {
		v->lvl.active = 0;
		return 0;
	}
	if (++v->lvl.waited < V4L2_LEVEL_FRAMES) {
		log_debug("v4l2: %s: frame still at the old exposure's level "
		          "(%.0f, before %.0f)",
		          v->path, level, v->lvl.ref);
		return 1;
	}
	v->lvl.active = 0;
	return camera_fail(cam, OGM_ERR_CAMERA,
	                   "v4l2: %s: the camera ignored the exposure change "
	                   "from %u us to %u us: it reports %u us, but %u "
	                   "frames later the image level is still the old "
	                   "exposure's (mean %.0f DN, before %.0f DN, expected "
	                   "x%.2f); its exposure control does not work",
	                   v->path, v->lvl.from_us, v->exposure_us,
	                   v->exposure_us, V4L2_LEVEL_FRAMES, level, v->lvl.ref,
	                   v->lvl.ratio);
}

static int apply_exposure(struct camera *cam, struct v4l2cam *v, uint32_t us,
                          uint32_t *actual)
{
	struct v4l2_control c;
	int32_t val;
	int err;

	if (!cam->info.has_exposure_control) {
		if (!v->warned_nominal)
			log_warn("v4l2: %s: exposure %u us is nominal only "
			         "(no exposure control)",
			         v->path, us);
		v->warned_nominal = 1;
		*actual = us;
		v->exposure_us = us;
		return OGM_OK;
	}
	val = camera_v4l2_exposure_value(us, v->exp_min, v->exp_max,
	                                 v->exp_step, actual);
	err = set_ctrl(v->fd, V4L2_CID_EXPOSURE_ABSOLUTE, val);
	if (err)
		return camera_fail(cam, err,
		                   "v4l2: %s: setting exposure %u us: %s",
		                   v->path, us, ogm_strerror(err));
	memset(&c, 0, sizeof(c));
	c.id = V4L2_CID_EXPOSURE_ABSOLUTE;
	if (xioctl(v->fd, VIDIOC_G_CTRL, &c) == 0)
		*actual = (uint32_t)c.value * 100;
	if (*actual != us)
		log_debug("v4l2: exposure %u us -> %u us (100 us units)", us,
		          *actual);
	fit_period(v, *actual);
	level_expect(cam, v, v->exposure_us, *actual);
	/* A camera stretches its frames to the exposure: the frames still in
	 * its pipeline come at the old exposure's pace, not the nominal. */
	v->stale_period_us = v->period_us;
	if (v->exposure_us > v->stale_period_us)
		v->stale_period_us = v->exposure_us;
	if (*actual > v->stale_period_us)
		v->stale_period_us = *actual;
	if (v->interval_us > v->stale_period_us)
		v->stale_period_us = v->interval_us;
	v->exposure_us = *actual;
	v->change_us = mono_us();
	v->frames_since_change = 0;
	v->pipeline = 2;
	return OGM_OK;
}

static int v4l2_set_exposure(struct camera *cam, uint32_t us, uint32_t *actual)
{
	return apply_exposure(cam, cam->priv, us, actual);
}

static int v4l2_arm(struct camera *cam, const struct camera_arming *arm)
{
	struct v4l2cam *v = cam->priv;
	uint32_t actual;
	int err, changed;

	if (arm->mode != CAMERA_TRIGGER_NONE)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "v4l2: %s: generic V4L2 has no hardware "
		                   "trigger input; use software capture "
		                   "(trigger: none)",
		                   v->path);
	/* The exposure first: set before STREAMON, a camera configures its
	 * sensor with it and the first frames carry it already. */
	changed = arm->exposure_us != v->exposure_us;
	if (changed) {
		err = apply_exposure(cam, v, arm->exposure_us, &actual);
		if (err)
			return err;
	}
	if (!v->streaming) {
		err = start_streaming(cam, v);
		if (err)
			return err;
	} else if (!changed) {
		/* Same exposure: only frames started after the arm count. An
		 * exposure set just before (camera_set_exposure, then the arm
		 * of camera_capture) keeps its longer wait for the frames in
		 * the sensor's pipeline. */
		int64_t now = mono_us();
		int64_t p = v->stale_period_us > v->period_us
		                    ? v->stale_period_us
		                    : v->period_us;
		if (now + p >= v->change_us + (int64_t)v->pipeline * p) {
			v->change_us = now;
			v->frames_since_change = 0;
			v->pipeline = 1;
		}
	}
	v->arm = *arm;
	v->armed = 1;
	return OGM_OK;
}

static int requeue(struct camera *cam, struct v4l2cam *v, struct v4l2_buffer *b)
{
	if (xioctl(v->fd, VIDIOC_QBUF, b) < 0) {
		int e = errno;
		return camera_fail(cam, errno_to_ogm(e),
		                   "v4l2: %s: VIDIOC_QBUF: %s", v->path,
		                   strerror(e));
	}
	return OGM_OK;
}

/* Count the dequeued frame and say (1) whether it may have been exposed
 * before the last change; its end-of-frame time goes to *ts. */
static int frame_stale(struct camera *cam, struct v4l2cam *v,
                       const struct v4l2_buffer *b, int64_t *ts)
{
	unsigned min_frames = 1;
	uint32_t period;

	if (v->have_seq)
		cam->stats.drops +=
		        camera_v4l2_seq_gap(v->last_seq, b->sequence);
	v->have_seq = 1;
	v->last_seq = b->sequence;
	v->frames_since_change++;
	*ts = (int64_t)b->timestamp.tv_sec * 1000000 + b->timestamp.tv_usec;
	/* Drivers stamp the end of the frame, or (uvcvideo and others) its
	 * start of exposure: make it the end, which the stale rule and
	 * frame->timestamp_us mean. A stamp not from CLOCK_MONOTONIC cannot
	 * be compared with the change time, and the dequeue time would make
	 * a frame that waited in the queue look new: then every buffer that
	 * may have been filled before the change, and the frames in the
	 * sensor's pipeline, are let pass by count. */
	if ((b->flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) !=
	    V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
		*ts = mono_us();
		min_frames = v->nbuf + v->pipeline + 1;
	} else {
		int64_t raw = *ts;
		if (v->last_ts && raw > v->last_ts &&
		    raw - v->last_ts < 60000000)
			v->interval_us = (uint32_t)(raw - v->last_ts);
		v->last_ts = raw;
		if ((b->flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) ==
		    V4L2_BUF_FLAG_TSTAMP_SRC_SOE)
			*ts += v->exposure_us;
	}
	period = v->stale_period_us > v->period_us ? v->stale_period_us
	                                           : v->period_us;
	/* half a period more: frame starts drift late on a loaded host */
	return (b->flags & V4L2_BUF_FLAG_ERROR) ||
	       camera_v4l2_may_be_stale(*ts, v->change_us,
	                                v->frames_since_change,
	                                v->exposure_us + period / 2, period,
	                                v->pipeline, min_frames);
}

static int v4l2_wait(struct camera *cam, int64_t timeout_us,
                     struct camera_frame *frame)
{
	struct v4l2cam *v = cam->priv;
	uint64_t deadline = clock_now_us(cam->opts.clock) + timeout_us;

	if (!v->armed || !v->streaming)
		return camera_fail(cam, OGM_ERR_STATE,
		                   "v4l2: wait without an arm");
	for (;;) {
		struct pollfd pfd = {.fd = v->fd, .events = POLLIN};
		struct v4l2_buffer b;
		int64_t ts;
		double lv;
		int r, err;

		memset(&b, 0, sizeof(b));
		b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b.memory = V4L2_MEMORY_MMAP;
		if (xioctl(v->fd, VIDIOC_DQBUF, &b) < 0) {
			int e = errno;
			if (e != EAGAIN)
				return camera_fail(cam, errno_to_ogm(e),
				                   "v4l2: %s: VIDIOC_DQBUF: %s",
				                   v->path, strerror(e));
			uint64_t now = clock_now_us(cam->opts.clock);
			if (now >= deadline)
				break;
			if ((r = camera_keepalive(cam)))
				return r;
			r = clock_wait(cam->opts.clock, &pfd, 1,
			               camera_wait_step(cam, now, deadline));
			if (r < 0)
				return r;
			if (r > 0 && (pfd.revents & (POLLERR | POLLHUP)) &&
			    !(pfd.revents & POLLIN))
				return camera_fail(
				        cam, OGM_ERR_DISCONNECTED,
				        "v4l2: %s: device error or gone",
				        v->path);
			continue;
		}
		if (b.index >= v->nbuf)
			return camera_fail(
			        cam, OGM_ERR_CAMERA,
			        "v4l2: %s: driver returned buffer %u "
			        "of %u",
			        v->path, b.index, v->nbuf);
		r = frame_stale(cam, v, &b, &ts);
		lv = frame_level(v, v->buf[b.index].p, b.bytesused);
		if (!r)
			r = level_check(cam, v, lv);
		if (r) {
			cam->stats.discarded++;
			err = requeue(cam, v, &b);
			if (r < 0 || err)
				return r < 0 ? r : err;
			continue;
		}
		v->last_mean = lv;
		v->have_mean = lv >= 0;
		err = pixfmt_convert(v->fmt, v->buf[b.index].p, b.bytesused,
		                     v->width, v->height, v->bytesperline,
		                     v->roi_x, v->roi_y, v->roi_w, v->roi_h,
		                     frame);
		r = requeue(cam, v, &b);
		/* On error the converter left frame untouched, and
		 * camera_wait_frame() releases a converted one. */
		if (err) {
			cam->stats.discarded++;
			if (err == OGM_ERR_FORMAT)
				continue;
			return err;
		}
		if (r)
			return r;
		frame->seq = v->arm.seq;
		frame->driver_seq = v->last_seq; /* b was rewritten by QBUF */
		frame->exposure_us = v->exposure_us;
		frame->exposure_reported = 0; /* V4L2 has no per-frame
		                                 exposure metadata */
		frame->timestamp_us = ts;
		v->armed = 0;
		return OGM_OK;
	}
	return camera_fail(cam, OGM_ERR_TIMEOUT,
	                   "v4l2: %s: no frame within %lld us", v->path,
	                   (long long)timeout_us);
}

static int64_t v4l2_overhead(const struct camera *cam, uint32_t exposure_us)
{
	const struct v4l2cam *v = cam->priv;
	(void)exposure_us;
	/* Up to `pipeline` frames to let pass after a change, plus one to
	 * read out. */
	return (int64_t)(v->period_us ? v->period_us : 33333) * 3;
}

static int v4l2_list(struct camera_info *out, size_t max, size_t *count)
{
	glob_t g;
	size_t n = 0;

	*count = 0;
	if (glob("/dev/video*", 0, NULL, &g) != 0) {
		log_info("v4l2: no /dev/video* devices");
		return OGM_OK;
	}
	for (size_t i = 0; i < g.gl_pathc; i++) {
		struct v4l2_capability cap;
		struct v4l2cam v;
		struct camera cam;
		int fd;

		char why[300];
		int err = open_node(g.gl_pathv[i], &fd, &cap, why, sizeof why);
		/* Listing goes on past a node it cannot use: say which (a
		 * permission problem is worth a warning, an output or
		 * metadata node of a capture device is not). */
		if (err == OGM_ERR_NOT_SUPPORTED) {
			log_debug("%s", why);
			continue;
		}
		if (err) {
			log_warn("%s", why);
			continue;
		}
		memset(&v, 0, sizeof(v));
		memset(&cam, 0, sizeof(cam));
		v.fd = fd;
		snprintf(v.path, sizeof(v.path), "%s", g.gl_pathv[i]);
		probe_exposure(fd, &v);
		fill_info(&cam, &v, &cap);
		{
			const struct pixfmt *f =
			        choose_format(fd, CAMERA_FMT_AUTO);
			if (f) {
				uint32_t w, h, nc;
				max_size(fd, f->fourcc, &w, &h);
				pixfmt_out_size(f, w, h, &cam.info.max_width,
				                &cam.info.max_height, &nc);
				cam.info.has_raw =
				        f->encoding == CAMERA_ENC_LINEAR;
				pixfmt_sensor_default(&cam.info.sensor,
				                      f->bits);
			}
		}
		list_formats(fd, &cam.info);
		close(fd);
		if (n < max)
			out[n] = cam.info;
		n++;
	}
	globfree(&g);
	if (!n)
		log_info("v4l2: no video capture devices");
	*count = n;
	return OGM_OK;
}

/* ---- controls (`ogm camera`, v4l2ctl.c) ------------------------------ */

static int v4l2_controls(struct camera *cam, struct camera_control *out,
                         size_t max, size_t *count)
{
	struct v4l2cam *v = cam->priv;
	return v4l2ctl_list(cam, v->fd, out, max, count);
}

static int v4l2_get_control(struct camera *cam, const char *name,
                            struct camera_control *out)
{
	struct v4l2cam *v = cam->priv;
	return v4l2ctl_get(cam, v->fd, name, out);
}

static int v4l2_set_control(struct camera *cam, const char *name,
                            const char *value)
{
	struct v4l2cam *v = cam->priv;
	return v4l2ctl_set(cam, v->fd, name, value);
}

const struct camera_ops camera_v4l2_ops = {
        .scheme = "v4l2",
        .list = v4l2_list,
        .open = v4l2_open,
        .close = v4l2_close,
        .set_roi = v4l2_set_roi,
        .set_format = v4l2_set_format,
        .set_gain = v4l2_set_gain,
        .set_exposure = v4l2_set_exposure,
        .arm = v4l2_arm,
        .wait = v4l2_wait,
        .overhead_us = v4l2_overhead,
        .controls = v4l2_controls,
        .get_control = v4l2_get_control,
        .set_control = v4l2_set_control,
};
