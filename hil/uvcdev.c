/* uvcdev.c - the rig camera as a UVC 1.10 camera over USB/IP (see uvcdev.h)
 *
 * The descriptors follow the UVC 1.10 specification's layouts byte by
 * byte, with what uvcvideo checks in mind: the processing unit carries
 * bmVideoStandards (10 + n bytes), probe/commit is the 34-byte 1.10 block
 * and answers GET_DEF/MIN/MAX/CUR, and every frame is exactly the size
 * bBitsPerPixel implies (uvcvideo silently drops any other).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/text.h" // ogm_text_fprintf
#include "ogm_err.h"
#include "sensor.h"
#include "simrig.h"
#include "usbip.h"
#include "uvcdev.h"

/* Entities and interfaces. */
#define IF_VC 0
#define IF_VS 1
#define ID_CT 1 /* camera terminal */
#define ID_PU 2 /* processing unit */
#define ID_OT 3 /* output terminal */
#define EP_VIDEO 0x81
#define MAX_PAYLOAD 16384

/* Class requests and control selectors (UVC 1.10, A.8 and A.9). */
#define SET_CUR 0x01
#define GET_CUR 0x81
#define GET_MIN 0x82
#define GET_MAX 0x83
#define GET_RES 0x84
#define GET_LEN 0x85
#define GET_INFO 0x86
#define GET_DEF 0x87
#define VC_REQUEST_ERROR_CODE 0x02
#define CT_AE_MODE 0x02
#define CT_EXPOSURE_ABS 0x04
#define PU_GAIN 0x04
#define VS_PROBE 0x01
#define VS_COMMIT 0x02
#define ERR_WRONG_STATE 0x02
#define ERR_OUT_OF_RANGE 0x04
#define ERR_INVALID_CONTROL 0x06
#define ERR_INVALID_REQUEST 0x07

#define AE_MANUAL 0x01
#define AE_APERTURE 0x08 /* "auto" exposure of most UVC cameras */
#define EXP_MIN 1
#define EXP_MAX 10000 /* 1 s in 100 us units */
#define EXP_DEF 100
#define EXP_AUTO 200 /* what auto exposure picks: 20 ms */
#define GAIN_MIN 16
#define GAIN_MAX 128
#define GAIN_UNITY 16

#define NFMT 3
#define NFRAME 2
#define NIVAL 3
static const uint32_t intervals[NIVAL] = {333333, 1000000, 10000000};

enum fmt { FMT_RG16 = 1, FMT_Y16, FMT_YUYV };

struct uvcdev {
	struct simrig *rig;
	struct uvcdev_opts o;
	struct usbip *ip;
	FILE *truth;
	uint32_t rw, rh; /* rig camera size: 2x2 cells of device pixels */
	struct sensor_model base;
	uint8_t dev_desc[18];
	uint8_t cfg[512];
	size_t cfg_len;
	uint8_t ae_mode;
	uint32_t exp_set;     /* exposure the host set (100 us) */
	uint32_t exp_eff;     /* exposure in effect for the next frame */
	uint32_t exp_pending; /* waiting for its latency to pass */
	uint64_t pending_at;  /* frame number from which it applies */
	int has_pending;
	uint16_t gain;
	uint8_t err_code;
	uint8_t probe[34], commit[34];
	int streaming;
	uint8_t fid;
	uint8_t *frame; /* the frame being sent */
	size_t frame_len, frame_off;
	uint64_t frames;  /* frames begun */
	uint64_t next_ns; /* no new frame before (CLOCK_MONOTONIC) */
	uint16_t *rgb[2]; /* two renders (the two greens) */
};

static uint64_t mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static void le16(uint8_t *p, uint32_t v)
{
	p[0] = (uint8_t)v;
	p[1] = (uint8_t)(v >> 8);
}

static void le32(uint8_t *p, uint32_t v)
{
	le16(p, v);
	le16(p + 2, v >> 16);
}

static uint32_t rd32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
	       (uint32_t)p[3] << 24;
}

/* ---- descriptors ------------------------------------------------------ */

static void frame_size(const struct uvcdev *d, unsigned frame, uint32_t *w,
                       uint32_t *h)
{
	*w = 2 * d->rw;
	*h = 2 * d->rh;
	if (frame == 2) { /* centred crop of half the cells, whole cells */
		*w = 2 * ((d->rw + 1) / 2);
		*h = 2 * ((d->rh + 1) / 2);
	}
}

static unsigned fmt_bpp(unsigned fmt)
{
	(void)fmt;
	return 16; /* RG16, Y16 and YUYV all carry 16 bits per pixel */
}

static size_t frame_bytes(const struct uvcdev *d, unsigned fmt, unsigned frame)
{
	uint32_t w, h;
	frame_size(d, frame, &w, &h);
	return (size_t)w * h * fmt_bpp(fmt) / 8;
}

static uint8_t *put(struct uvcdev *d, size_t n)
{
	uint8_t *p = d->cfg + d->cfg_len;
	memset(p, 0, n);
	p[0] = (uint8_t)n;
	d->cfg_len += n;
	return p;
}

static void device_descriptor(struct uvcdev *d)
{
	static const uint8_t dd[18] = {18,   1,    0x00, 0x02, 0xef, 0x02,
	                               0x01, 64,   0x09, 0x12, 0x48, 0x4f,
	                               0x00, 0x01, 1,    2,    3,    1};
	/* USB 2.00, miscellaneous class with an interface association
	 * (UVC's rule), 1209:4f48 (the controller is 1209:4f47), 1.00 */
	memcpy(d->dev_desc, dd, sizeof dd);
}

static void vc_descriptors(struct uvcdev *d)
{
	uint8_t *p, *hdr;
	size_t start;

	p = put(d, 8); /* interface association */
	p[1] = 0x0b, p[2] = IF_VC, p[3] = 2, p[4] = 0x0e, p[5] = 0x03;
	p[7] = 2;
	p = put(d, 9); /* VideoControl interface */
	p[1] = 4, p[2] = IF_VC, p[5] = 0x0e, p[6] = 0x01;
	start = d->cfg_len;
	hdr = put(d, 13); /* VC header, one streaming interface */
	hdr[1] = 0x24, hdr[2] = 0x01;
	le16(hdr + 3, 0x0110);
	le32(hdr + 7, 48000000);
	hdr[11] = 1, hdr[12] = IF_VS;
	p = put(d, 18); /* camera terminal, bmControls 3 bytes */
	p[1] = 0x24, p[2] = 0x02, p[3] = ID_CT;
	le16(p + 4, 0x0201);
	p[14] = 3;
	p[15] = 0x0a;   /* auto-exposure mode, exposure time absolute */
	p = put(d, 12); /* processing unit: 10 + bControlSize */
	p[1] = 0x24, p[2] = 0x05, p[3] = ID_PU, p[4] = ID_CT;
	p[7] = 2;
	p[9] = 0x02;   /* bit 9: gain */
	p = put(d, 9); /* output terminal, USB streaming */
	p[1] = 0x24, p[2] = 0x03, p[3] = ID_OT;
	le16(p + 4, 0x0101);
	p[7] = ID_PU;
	le16(hdr + 5, (uint32_t)(d->cfg_len - start));
}

static void vs_format(struct uvcdev *d, unsigned fmt)
{
	static const char guid4[NFMT][4] = {"RG16", "Y16 ", "YUY2"};
	static const uint8_t tail[12] = {0x00, 0x00, 0x10, 0x00, 0x80, 0x00,
	                                 0x00, 0xaa, 0x00, 0x38, 0x9b, 0x71};
	uint8_t *p = put(d, 27);

	p[1] = 0x24, p[2] = 0x04, p[3] = (uint8_t)fmt, p[4] = NFRAME;
	memcpy(p + 5, guid4[fmt - 1], 4);
	memcpy(p + 9, tail, sizeof tail);
	p[21] = (uint8_t)fmt_bpp(fmt);
	p[22] = 1;
	for (unsigned f = 1; f <= NFRAME; f++) {
		uint32_t w, h, bytes = (uint32_t)frame_bytes(d, fmt, f);
		uint8_t *q = put(d, 26 + 4 * NIVAL);
		frame_size(d, f, &w, &h);
		q[1] = 0x24, q[2] = 0x05, q[3] = (uint8_t)f;
		le16(q + 5, w);
		le16(q + 7, h);
		le32(q + 9, bytes * 8);       /* at 1 fps */
		le32(q + 13, bytes * 8 * 30); /* at 30 fps */
		le32(q + 17, bytes);
		le32(q + 21, intervals[0]);
		q[25] = NIVAL;
		for (unsigned i = 0; i < NIVAL; i++)
			le32(q + 26 + 4 * i, intervals[i]);
	}
}

static void vs_descriptors(struct uvcdev *d)
{
	uint8_t *p, *hdr;
	size_t start;

	p = put(d, 9); /* VideoStreaming interface, alt 0 holds the bulk ep */
	p[1] = 4, p[2] = IF_VS, p[4] = 1, p[5] = 0x0e, p[6] = 0x02;
	start = d->cfg_len;
	hdr = put(d, 13 + NFMT); /* input header, bControlSize 1 */
	hdr[1] = 0x24, hdr[2] = 0x01, hdr[3] = NFMT, hdr[6] = EP_VIDEO;
	hdr[8] = ID_OT, hdr[12] = 1;
	for (unsigned f = 1; f <= NFMT; f++)
		vs_format(d, f);
	le16(hdr + 4, (uint32_t)(d->cfg_len - start));
	p = put(d, 7); /* the bulk endpoint */
	p[1] = 5, p[2] = EP_VIDEO, p[3] = 2;
	le16(p + 4, 512);
}

static void build_descriptors(struct uvcdev *d)
{
	uint8_t *c;

	device_descriptor(d);
	d->cfg_len = 0;
	c = put(d, 9);
	c[1] = 2, c[4] = 2, c[5] = 1, c[7] = 0x80, c[8] = 250;
	vc_descriptors(d);
	vs_descriptors(d);
	le16(c + 2, (uint32_t)d->cfg_len);
}

/* ---- probe / commit ----------------------------------------------------- */

/* Make a probe block valid: format, frame and interval of ours. */
static void fix_probe(const struct uvcdev *d, uint8_t *p)
{
	unsigned fmt = p[2], frame = p[3];
	uint32_t ival = rd32(p + 4), best = intervals[0];

	if (fmt < 1 || fmt > NFMT)
		fmt = 1;
	if (frame < 1 || frame > NFRAME)
		frame = 1;
	for (unsigned i = 0; i < NIVAL; i++)
		if (ival >= intervals[i])
			best = intervals[i];
	memset(p + 8, 0, 26);
	le16(p, 1);
	p[2] = (uint8_t)fmt;
	p[3] = (uint8_t)frame;
	le32(p + 4, best);
	le32(p + 18, (uint32_t)frame_bytes(d, fmt, frame));
	le32(p + 22, MAX_PAYLOAD);
	le32(p + 26, 48000000);
	p[30] = 0x03; /* FID required, EOF present */
}

static int vs_request(struct uvcdev *d, uint8_t req, unsigned cs,
                      const uint8_t *out, size_t out_len, uint8_t *in,
                      size_t max)
{
	uint8_t blk[34];

	if (cs != VS_PROBE && cs != VS_COMMIT)
		return USBIP_STALL;
	if (req == SET_CUR) {
		if (out_len < 26)
			return USBIP_STALL;
		memset(blk, 0, sizeof blk);
		memcpy(blk, out, out_len < 34 ? out_len : 34);
		fix_probe(d, blk);
		memcpy(cs == VS_PROBE ? d->probe : d->commit, blk, 34);
		if (cs == VS_COMMIT) {
			d->streaming = 1;
			free(d->frame);
			d->frame = NULL;
		}
		return 0;
	}
	if (req == GET_LEN) {
		le16(blk, 34);
		memcpy(in, blk, max < 2 ? max : 2);
		return (int)(max < 2 ? max : 2);
	}
	if (req == GET_INFO) {
		in[0] = 0x03;
		return max ? 1 : 0;
	}
	memcpy(blk, cs == VS_PROBE ? d->probe : d->commit, 34);
	if (req == GET_DEF || req == GET_MIN) {
		memset(blk, 0, sizeof blk);
		fix_probe(d, blk);
	} else if (req == GET_MAX) {
		memset(blk, 0, sizeof blk);
		blk[2] = 1, blk[3] = 1;
		le32(blk + 4, intervals[NIVAL - 1]);
		fix_probe(d, blk);
	} else if (req != GET_CUR) {
		return USBIP_STALL;
	}
	memcpy(in, blk, max < 34 ? max : 34);
	return (int)(max < 34 ? max : 34);
}

/* ---- controls ----------------------------------------------------------- */

struct ctl {
	unsigned len;
	uint32_t min, max, res, def;
};

/* Set a control's value; an error code for the request error control. */
static uint8_t set_control(struct uvcdev *d, unsigned id, unsigned cs,
                           uint32_t v)
{
	if (id == ID_CT && cs == CT_AE_MODE) {
		if (v != AE_MANUAL && v != AE_APERTURE)
			return ERR_OUT_OF_RANGE;
		d->ae_mode = (uint8_t)v;
		return 0;
	}
	if (id == ID_CT && cs == CT_EXPOSURE_ABS) {
		if (d->ae_mode != AE_MANUAL)
			return ERR_WRONG_STATE; /* a real camera's answer */
		if (v < EXP_MIN || v > EXP_MAX)
			return ERR_OUT_OF_RANGE;
		d->exp_set = v;
		if (d->o.ignore_exposure)
			return 0;
		d->exp_pending = v;
		d->has_pending = 1;
		/* frames already begun keep theirs: the sensor's pipeline */
		d->pending_at = d->frames + (d->streaming ? d->o.latency : 0);
		return 0;
	}
	if (id == ID_PU && cs == PU_GAIN) {
		if (v < GAIN_MIN || v > GAIN_MAX)
			return ERR_OUT_OF_RANGE;
		d->gain = (uint16_t)v;
		return 0;
	}
	return ERR_INVALID_CONTROL;
}

static int control_info(const struct uvcdev *d, unsigned id, unsigned cs,
                        struct ctl *c, uint32_t *cur)
{
	if (id == ID_CT && cs == CT_AE_MODE) {
		/* GET_RES of the mode is the bitmap of modes supported */
		*c = (struct ctl){1, 0, 0, AE_MANUAL | AE_APERTURE,
		                  AE_APERTURE};
		*cur = d->ae_mode;
	} else if (id == ID_CT && cs == CT_EXPOSURE_ABS) {
		*c = (struct ctl){4, EXP_MIN, EXP_MAX, 1, EXP_DEF};
		*cur = d->ae_mode == AE_MANUAL ? d->exp_set : EXP_AUTO;
	} else if (id == ID_PU && cs == PU_GAIN) {
		*c = (struct ctl){2, GAIN_MIN, GAIN_MAX, 1, GAIN_UNITY};
		*cur = d->gain;
	} else if (id == 0 && cs == VC_REQUEST_ERROR_CODE) {
		*c = (struct ctl){1, 0, 0, 0, 0};
		*cur = d->err_code;
	} else {
		return -1;
	}
	return 0;
}

static int vc_request(struct uvcdev *d, uint8_t req, unsigned id, unsigned cs,
                      const uint8_t *out, size_t out_len, uint8_t *in,
                      size_t max)
{
	struct ctl c;
	uint32_t cur, v = 0;
	uint8_t b[4];
	int is_err = id == 0 && cs == VC_REQUEST_ERROR_CODE;

	if (control_info(d, id, cs, &c, &cur)) {
		d->err_code = ERR_INVALID_CONTROL;
		return USBIP_STALL;
	}
	if (req == SET_CUR) {
		for (size_t i = 0; i < c.len && i < out_len; i++)
			v |= (uint32_t)out[i] << (8 * i);
		d->err_code = is_err ? ERR_INVALID_REQUEST
		                     : set_control(d, id, cs, v);
		return d->err_code ? USBIP_STALL : 0;
	}
	switch (req) {
	case GET_CUR:
		v = cur;
		break;
	case GET_MIN:
		v = c.min;
		break;
	case GET_MAX:
		v = c.max;
		break;
	case GET_RES:
		v = c.res;
		break;
	case GET_DEF:
		v = c.def;
		break;
	case GET_INFO: /* GET and SET; the exposure updates itself in auto */
		v = is_err ? 0x01
		           : 0x03 | (id == ID_CT && cs == CT_EXPOSURE_ABS ? 0x08
		                                                          : 0);
		c.len = 1;
		break;
	case GET_LEN:
		v = c.len;
		c.len = 2;
		break;
	default:
		d->err_code = ERR_INVALID_REQUEST;
		return USBIP_STALL;
	}
	if (!is_err)
		d->err_code = 0;
	le32(b, v);
	if (c.len > max)
		c.len = (unsigned)max;
	memcpy(in, b, c.len);
	return (int)c.len;
}

/* ---- endpoint 0 --------------------------------------------------------- */

static int standard_request(struct uvcdev *d, const uint8_t *s, uint8_t *in,
                            size_t max)
{
	static const uint8_t qualifier[10] = {10,   6,    0x00, 0x02, 0xef,
	                                      0x02, 0x01, 64,   0,    0};
	static const char *const strings[] = {NULL, "OGM project",
	                                      "ogm-sim UVC camera", "SIMUVC01"};
	const struct usbip_descriptors desc = {.device = d->dev_desc,
	                                       .config = d->cfg,
	                                       .config_len = d->cfg_len,
	                                       .qualifier = qualifier,
	                                       .strings = strings,
	                                       .nstrings = sizeof strings /
	                                                   sizeof strings[0]};

	/* CLEAR_FEATURE(ENDPOINT_HALT) on the video endpoint ends a bulk
	 * stream */
	if (s[1] == 0x01 && (s[0] & 0x1f) == 2 && s[4] == EP_VIDEO) {
		d->streaming = 0;
		free(d->frame);
		d->frame = NULL;
	}
	return usbip_standard_request(&desc, s, in, max);
}

static int on_control(void *ctx, const uint8_t s[8], const uint8_t *out,
                      size_t out_len, uint8_t *in, size_t max)
{
	struct uvcdev *d = ctx;
	unsigned iface = s[4], id = s[5], cs = s[3];

	if (d->o.verbose > 1)
		fprintf(stderr,
		        "ogm-sim: uvc: control %02x %02x value %04x index %04x "
		        "length %u\n",
		        s[0], s[1], s[2] | s[3] << 8, s[4] | s[5] << 8,
		        s[6] | s[7] << 8);

	if ((s[0] & 0x60) == 0)
		return standard_request(d, s, in, max);
	if ((s[0] & 0x60) != 0x20 || (s[0] & 0x1f) != 1)
		return USBIP_STALL;
	if (iface == IF_VS)
		return vs_request(d, s[1], cs, out, out_len, in, max);
	if (iface == IF_VC)
		return vc_request(d, s[1], id, cs, out, out_len, in, max);
	return USBIP_STALL;
}

/* ---- frames ------------------------------------------------------------- */

static uint16_t clamp16(uint32_t v)
{
	return (uint16_t)(v > 65535 ? 65535 : v);
}

static uint8_t clamp8(double v)
{
	return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : (int)(v + 0.5));
}

/* Device pixels from the two renders of w/2 x h/2 cells. */
static void pack(struct uvcdev *d, unsigned fmt, uint32_t w, uint32_t h)
{
	uint32_t cw = w / 2;

	for (uint32_t y = 0; y < h; y++)
		for (uint32_t x = 0; x < w; x++) {
			size_t c = ((size_t)(y / 2) * cw + x / 2) * 3;
			size_t i = 2 * ((size_t)y * w + x);
			unsigned k = (y & 1) * 2 + (x & 1); /* RGGB */
			uint16_t v;
			if (fmt == FMT_YUYV) {
				const uint16_t *p = d->rgb[0] + c;
				double yy = 16 + 0.257 * p[0] + 0.504 * p[1] +
				            0.098 * p[2];
				double uv = x & 1 ? 128 + 0.439 * p[0] -
				                            0.368 * p[1] -
				                            0.071 * p[2]
				                  : 128 - 0.148 * p[0] -
				                            0.291 * p[1] +
				                            0.439 * p[2];
				/* a pixel pair shares one cell: U, V exact */
				d->frame[i] = clamp8(yy);
				d->frame[i + 1] = clamp8(uv);
				continue;
			}
			if (fmt == FMT_Y16)
				v = d->rgb[(x ^ y) & 1][c + 1];
			else
				v = k == 0   ? d->rgb[0][c]
				    : k == 1 ? d->rgb[0][c + 1]
				    : k == 2 ? d->rgb[1][c + 1]
				             : d->rgb[0][c + 2];
			v = clamp16(v);
			d->frame[i] = (uint8_t)v;
			d->frame[i + 1] = (uint8_t)(v >> 8);
		}
}

static uint32_t period_us(const struct uvcdev *d)
{
	uint32_t p = rd32(d->commit + 4) / 10;
	uint32_t e = d->exp_eff * 100;
	return e > p ? e : p;
}

/* Begin the next frame: the exposure in effect, render, pack. */
static int begin_frame(struct uvcdev *d)
{
	unsigned fmt = d->commit[2], fr = d->commit[3];
	uint32_t w, h, exp_us;
	struct sensor_model m;
	int e;

	if (d->has_pending && d->frames >= d->pending_at) {
		d->exp_eff = d->exp_pending;
		d->has_pending = 0;
	}
	exp_us = (d->ae_mode == AE_MANUAL ? d->exp_eff : EXP_AUTO) * 100;
	frame_size(d, fr, &w, &h);
	d->frame_len = frame_bytes(d, fmt, fr);
	d->frame = malloc(d->frame_len);
	if (!d->frame)
		return OGM_ERR_NOMEM;
	sensor_model_default(&m, 16);
	m.full_well_e = d->base.full_well_e;
	m.read_noise_e = d->base.read_noise_e;
	m.dark_e_per_s = d->base.dark_e_per_s;
	m.gain_e_per_dn = m.full_well_e / (65536 * 0.97) * GAIN_UNITY / d->gain;
	m.response_8bit = fmt == FMT_YUYV;
	e = simrig_render_now(d->rig, &m, exp_us / 1e6, 2 * d->frames,
	                      (int)w / 2, (int)h / 2, d->rgb[0]);
	if (!e)
		e = simrig_render_now(d->rig, &m, exp_us / 1e6,
		                      2 * d->frames + 1, (int)w / 2, (int)h / 2,
		                      d->rgb[1]);
	if (e) {
		free(d->frame);
		d->frame = NULL;
		return e;
	}
	pack(d, fmt, w, h);
	if (d->truth)
		fprintf(d->truth, "%llu,%s,%u,%u,%u,%.4f,%u\n",
		        (unsigned long long)d->frames,
		        fmt == FMT_RG16  ? "RG16"
		        : fmt == FMT_Y16 ? "Y16"
		                         : "YUYV",
		        w, h, exp_us, (double)d->gain / GAIN_UNITY,
		        d->exp_set * 100);
	d->frames++;
	d->frame_off = 0;
	d->fid ^= 1;
	d->next_ns = mono_ns() + (uint64_t)period_us(d) * 1000;
	return OGM_OK;
}

static int on_bulk_in(void *ctx, unsigned ep, uint8_t *buf, size_t max)
{
	struct uvcdev *d = ctx;
	size_t n;

	if (ep != EP_VIDEO || max < 3)
		return USBIP_STALL;
	if (!d->streaming)
		return USBIP_NOT_READY;
	if (!d->frame) {
		if (mono_ns() < d->next_ns)
			return USBIP_NOT_READY;
		if (begin_frame(d)) {
			fprintf(stderr,
			        "ogm-sim: uvc: cannot render a frame\n");
			return USBIP_STALL;
		}
	}
	if (max > MAX_PAYLOAD)
		max = MAX_PAYLOAD;
	n = d->frame_len - d->frame_off;
	if (n > max - 2)
		n = max - 2;
	buf[0] = 2;
	buf[1] = (uint8_t)(0x80 | d->fid);
	memcpy(buf + 2, d->frame + d->frame_off, n);
	d->frame_off += n;
	if (d->frame_off == d->frame_len) {
		buf[1] |= 0x02; /* EOF */
		free(d->frame);
		d->frame = NULL;
		if (d->truth)
			fflush(d->truth);
	}
	return (int)(n + 2);
}

static int on_next_ms(void *ctx)
{
	struct uvcdev *d = ctx;
	uint64_t now = mono_ns();

	if (!d->streaming)
		return -1;
	if (d->frame || now >= d->next_ns)
		return 0;
	return (int)((d->next_ns - now + 999999) / 1000000);
}

static void on_detached(void *ctx)
{
	struct uvcdev *d = ctx;

	d->streaming = 0;
	free(d->frame);
	d->frame = NULL;
	ogm_text_fprintf(stderr,
	                 "ogm-sim: uvc: USB/IP client left (detached)\n");
}

/* ---- life --------------------------------------------------------------- */

int uvcdev_new(struct simrig *rig, const struct uvcdev_opts *o,
               struct uvcdev **out, char *err, size_t errlen)
{
	struct uvcdev *d = calloc(1, sizeof *d);
	struct usbip_export ex = {.busid = "1-1",
	                          .busnum = 1,
	                          .devnum = 2,
	                          .speed = 3,
	                          .config_value = 1,
	                          .num_interfaces = 2,
	                          .iface_class = {{0x0e, 1, 0}, {0x0e, 2, 0}}};
	struct usbip_device dev = {.control = on_control,
	                           .bulk_in = on_bulk_in,
	                           .next_ms = on_next_ms,
	                           .detached = on_detached};
	int e;

	if (!d) {
		snprintf(err, errlen, "out of memory");
		return OGM_ERR_NOMEM;
	}
	d->rig = rig;
	d->o = *o;
	simrig_camera_params(rig, &d->base, &d->rw, &d->rh);
	d->rgb[0] = malloc((size_t)d->rw * d->rh * 3 * sizeof(uint16_t));
	d->rgb[1] = malloc((size_t)d->rw * d->rh * 3 * sizeof(uint16_t));
	if (!d->rgb[0] || !d->rgb[1]) {
		snprintf(err, errlen, "out of memory");
		uvcdev_free(d);
		return OGM_ERR_NOMEM;
	}
	if (o->truth && !(d->truth = fopen(o->truth, "w"))) {
		snprintf(err, errlen, "cannot write %s", o->truth);
		uvcdev_free(d);
		return OGM_ERR_IO;
	}
	if (d->truth)
		fprintf(d->truth, "frame,format,width,height,exposure_us,gain,"
		                  "requested_us\n");
	d->ae_mode = AE_APERTURE; /* as shipped */
	d->exp_set = d->exp_eff = EXP_DEF;
	d->gain = GAIN_UNITY;
	fix_probe(d, d->probe);
	memcpy(d->commit, d->probe, sizeof d->commit);
	build_descriptors(d);
	ex.device_desc = d->dev_desc;
	dev.ctx = d;
	e = usbip_new((uint16_t)o->port, &ex, &dev, &d->ip, err, errlen);
	if (e) {
		uvcdev_free(d);
		return e;
	}
	*out = d;
	return OGM_OK;
}

void uvcdev_free(struct uvcdev *d)
{
	if (!d)
		return;
	usbip_free(d->ip);
	if (d->truth)
		fclose(d->truth);
	free(d->frame);
	free(d->rgb[0]);
	free(d->rgb[1]);
	free(d);
}

int uvcdev_pollfds(struct uvcdev *d, struct pollfd *fds, int max)
{
	return usbip_pollfds(d->ip, fds, max);
}

void uvcdev_handle(struct uvcdev *d, const struct pollfd *fds, int n)
{
	usbip_handle(d->ip, fds, n);
}

int uvcdev_timeout_ms(const struct uvcdev *d)
{
	return usbip_timeout_ms(d->ip);
}
