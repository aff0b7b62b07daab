/* pixfmt.c - pixel formats and their conversion to frames (pixfmt.h)
 *
 * Raw Bayer/grey 8..16 bit are linear sensor data. RGB24 and YUYV come
 * out of the camera's own processing (tone curve, maybe auto white
 * balance): they are converted to RGB codes (YUYV with BT.601 limited
 * range) and marked CAMERA_ENC_NONLINEAR. Packed raw formats (SRGGB10P
 * etc.) are not supported.
 */
#include <stdlib.h>
#include <string.h>

#include <linux/videodev2.h>

#include "camera/pixfmt.h"
#include "util/log.h"
#include "ogm_err.h"

static const struct pixfmt formats[] = {
        {V4L2_PIX_FMT_SRGGB16, CAMERA_FMT_BAYER, 16, 2, 0, CAMERA_ENC_LINEAR,
         40},
        {V4L2_PIX_FMT_SGRBG16, CAMERA_FMT_BAYER, 16, 2, 1, CAMERA_ENC_LINEAR,
         40},
        {V4L2_PIX_FMT_SGBRG16, CAMERA_FMT_BAYER, 16, 2, 2, CAMERA_ENC_LINEAR,
         40},
        {V4L2_PIX_FMT_SBGGR16, CAMERA_FMT_BAYER, 16, 2, 3, CAMERA_ENC_LINEAR,
         40},
        {V4L2_PIX_FMT_SRGGB12, CAMERA_FMT_BAYER, 12, 2, 0, CAMERA_ENC_LINEAR,
         30},
        {V4L2_PIX_FMT_SGRBG12, CAMERA_FMT_BAYER, 12, 2, 1, CAMERA_ENC_LINEAR,
         30},
        {V4L2_PIX_FMT_SGBRG12, CAMERA_FMT_BAYER, 12, 2, 2, CAMERA_ENC_LINEAR,
         30},
        {V4L2_PIX_FMT_SBGGR12, CAMERA_FMT_BAYER, 12, 2, 3, CAMERA_ENC_LINEAR,
         30},
        {V4L2_PIX_FMT_SRGGB10, CAMERA_FMT_BAYER, 10, 2, 0, CAMERA_ENC_LINEAR,
         20},
        {V4L2_PIX_FMT_SGRBG10, CAMERA_FMT_BAYER, 10, 2, 1, CAMERA_ENC_LINEAR,
         20},
        {V4L2_PIX_FMT_SGBRG10, CAMERA_FMT_BAYER, 10, 2, 2, CAMERA_ENC_LINEAR,
         20},
        {V4L2_PIX_FMT_SBGGR10, CAMERA_FMT_BAYER, 10, 2, 3, CAMERA_ENC_LINEAR,
         20},
        {V4L2_PIX_FMT_SRGGB8, CAMERA_FMT_BAYER, 8, 1, 0, CAMERA_ENC_LINEAR, 10},
        {V4L2_PIX_FMT_SGRBG8, CAMERA_FMT_BAYER, 8, 1, 1, CAMERA_ENC_LINEAR, 10},
        {V4L2_PIX_FMT_SGBRG8, CAMERA_FMT_BAYER, 8, 1, 2, CAMERA_ENC_LINEAR, 10},
        {V4L2_PIX_FMT_SBGGR8, CAMERA_FMT_BAYER, 8, 1, 3, CAMERA_ENC_LINEAR, 10},
        {V4L2_PIX_FMT_Y16, CAMERA_FMT_GREY, 16, 2, 0, CAMERA_ENC_LINEAR, 39},
        {V4L2_PIX_FMT_Y12, CAMERA_FMT_GREY, 12, 2, 0, CAMERA_ENC_LINEAR, 29},
        {V4L2_PIX_FMT_Y10, CAMERA_FMT_GREY, 10, 2, 0, CAMERA_ENC_LINEAR, 19},
        {V4L2_PIX_FMT_GREY, CAMERA_FMT_GREY, 8, 1, 0, CAMERA_ENC_LINEAR, 9},
        {V4L2_PIX_FMT_RGB24, CAMERA_FMT_RGB, 8, 1, 0, CAMERA_ENC_NONLINEAR, 2},
        {V4L2_PIX_FMT_YUYV, CAMERA_FMT_YUYV, 8, 1, 0, CAMERA_ENC_NONLINEAR, 1},
};

const struct pixfmt *pixfmt_find(uint32_t fourcc)
{
	for (size_t i = 0; i < sizeof(formats) / sizeof(formats[0]); i++)
		if (formats[i].fourcc == fourcc)
			return &formats[i];
	return NULL;
}

void pixfmt_out_size(const struct pixfmt *f, uint32_t w, uint32_t h,
                     uint32_t *ow, uint32_t *oh, uint32_t *channels)
{
	if (f->family == CAMERA_FMT_BAYER) {
		*ow = w / 2;
		*oh = h / 2;
	} else {
		*ow = w;
		*oh = h;
	}
	*channels = f->family == CAMERA_FMT_GREY ? 1 : 3;
}

void pixfmt_sensor_default(struct camera_sensor *s, unsigned bit_depth)
{
	memset(s, 0, sizeof(*s));
	if (bit_depth < 8 || bit_depth > 16)
		bit_depth = 16;
	s->bit_depth = bit_depth;
	s->white_level_dn = (double)((1u << bit_depth) - 1);
	s->black_level_dn = 0;
	s->read_noise_dn = 1.0;
	s->gain_e_per_dn = 1.0;
	s->measured = 0;
}

static inline uint32_t sample_at(const uint8_t *row, size_t i, unsigned bps)
{
	return bps == 1 ? row[i] : (uint32_t)row[2 * i] | row[2 * i + 1] << 8;
}

static inline uint16_t clamp8(double v)
{
	return (uint16_t)(v < 0 ? 0 : v > 255 ? 255 : (int)(v + 0.5));
}

/* Round (a + b) / 2 half to even, so the mean of the two greens is not
 * biased upwards by rounding. */
static inline uint32_t mean2(uint32_t a, uint32_t b)
{
	uint32_t s = a + b;
	return (s >> 1) + ((s & 1) & ((s >> 1) & 1));
}

/* One output row of each family: cw pixels from source column cx of the
 * source row(s) at r (stride bpl). The raw ones return nonzero when a
 * sample is not below limit. */
static int grey_row(const struct pixfmt *f, const uint8_t *r, uint32_t cx,
                    uint32_t cw, uint32_t limit, uint16_t *o)
{
	int bad = 0;

	for (uint32_t x = 0; x < cw; x++) {
		uint32_t v = sample_at(r, x + cx, f->bytes_per_sample);
		bad |= v >= limit;
		o[x] = (uint16_t)v;
	}
	return bad;
}

/* 2x2 superpixels: r0 and the row below it; colour of (0,0) row0 col0. */
static int bayer_row(const struct pixfmt *f, const uint8_t *r0, size_t bpl,
                     uint32_t cx, uint32_t cw, uint32_t limit, uint16_t *o)
{
	const uint8_t *r1 = r0 + bpl;
	unsigned bps = f->bytes_per_sample;
	int bad = 0;

	for (uint32_t x = 0; x < cw; x++) {
		size_t i = 2 * (size_t)(x + cx);
		uint32_t a = sample_at(r0, i, bps);
		uint32_t b = sample_at(r0, i + 1, bps);
		uint32_t c = sample_at(r1, i, bps);
		uint32_t d = sample_at(r1, i + 1, bps);
		uint32_t R, G, B;
		switch (f->bayer) {
		case 0: /* RGGB */
			R = a, G = mean2(b, c), B = d;
			break;
		case 1: /* GRBG */
			R = b, G = mean2(a, d), B = c;
			break;
		case 2: /* GBRG */
			R = c, G = mean2(a, d), B = b;
			break;
		default: /* BGGR */
			R = d, G = mean2(b, c), B = a;
			break;
		}
		bad |= (a | b | c | d) >= limit;
		o[3 * x] = (uint16_t)R;
		o[3 * x + 1] = (uint16_t)G;
		o[3 * x + 2] = (uint16_t)B;
	}
	return bad;
}

static void rgb_row(const uint8_t *r, uint32_t cx, uint32_t cw, uint16_t *o)
{
	r += (size_t)cx * 3;
	for (uint32_t x = 0; x < cw * 3; x++)
		o[x] = r[x];
}

/* Y0 U Y1 V per two pixels; BT.601 limited range. */
static void yuyv_row(const uint8_t *r, uint32_t cx, uint32_t cw, uint16_t *o)
{
	for (uint32_t x = 0; x < cw; x++) {
		uint32_t sx = x + cx;
		const uint8_t *q = r + (size_t)(sx & ~1u) * 2;
		double Y = 1.164 * (q[(sx & 1) ? 2 : 0] - 16);
		double U = q[1] - 128.0, V = q[3] - 128.0;
		o[3 * x] = clamp8(Y + 1.596 * V);
		o[3 * x + 1] = clamp8(Y - 0.392 * U - 0.813 * V);
		o[3 * x + 2] = clamp8(Y + 2.017 * U);
	}
}

/* Convert the crop (cx, cy, cw, ch) of the buffer into out; nonzero when
 * a raw sample exceeds the format's bit depth. */
static int convert_rows(const struct pixfmt *f, const uint8_t *src,
                        uint32_t bytesperline, uint32_t cx, uint32_t cy,
                        uint32_t cw, uint32_t ch, uint32_t nc, uint16_t *out)
{
	uint32_t limit = 1u << f->bits;
	int bad = 0;

	for (uint32_t y = 0; y < ch; y++) {
		uint16_t *o = out + (size_t)y * cw * nc;
		uint32_t sy = y + cy;
		const uint8_t *r = src + (size_t)sy * bytesperline;

		switch (f->family) {
		case CAMERA_FMT_GREY:
			bad |= grey_row(f, r, cx, cw, limit, o);
			break;
		case CAMERA_FMT_BAYER:
			bad |= bayer_row(f,
			                 src + (size_t)(2 * sy) * bytesperline,
			                 bytesperline, cx, cw, limit, o);
			break;
		case CAMERA_FMT_RGB:
			rgb_row(r, cx, cw, o);
			break;
		default: /* CAMERA_FMT_YUYV */
			yuyv_row(r, cx, cw, o);
			break;
		}
	}
	return bad;
}

int pixfmt_convert(const struct pixfmt *f, const uint8_t *src, size_t bytesused,
                   uint32_t width, uint32_t height, uint32_t bytesperline,
                   uint32_t cx, uint32_t cy, uint32_t cw, uint32_t ch,
                   struct camera_frame *frame)
{
	uint32_t ow, oh, nc;
	size_t row_bytes, need;
	uint16_t *out;

	if (!f || !src || !frame || !width || !height)
		return OGM_ERR_INVAL;
	if (f->family != CAMERA_FMT_GREY && f->family != CAMERA_FMT_BAYER &&
	    f->family != CAMERA_FMT_RGB && f->family != CAMERA_FMT_YUYV)
		return OGM_ERR_NOT_SUPPORTED;
	row_bytes = (size_t)width * f->bytes_per_sample *
	            (f->family == CAMERA_FMT_RGB    ? 3
	             : f->family == CAMERA_FMT_YUYV ? 2
	                                            : 1);
	if (!bytesperline)
		bytesperline = (uint32_t)row_bytes;
	if (bytesperline < row_bytes ||
	    (f->family == CAMERA_FMT_YUYV && (width & 1)) ||
	    (f->family == CAMERA_FMT_BAYER && ((width | height) & 1)))
		return OGM_ERR_FORMAT;
	need = (size_t)bytesperline * (height - 1) + row_bytes;
	if (bytesused < need) {
		log_warn("v4l2: short buffer: %zu bytes, need %zu", bytesused,
		         need);
		return OGM_ERR_FORMAT;
	}
	pixfmt_out_size(f, width, height, &ow, &oh, &nc);
	if (!cw) {
		cx = cy = 0;
		cw = ow;
		ch = oh;
	}
	if ((uint64_t)cx + cw > ow || (uint64_t)cy + ch > oh || !ch)
		return OGM_ERR_RANGE;
	out = malloc((size_t)cw * ch * nc * sizeof(uint16_t));
	if (!out)
		return OGM_ERR_NOMEM;
	if (convert_rows(f, src, bytesperline, cx, cy, cw, ch, nc, out)) {
		free(out);
		log_warn("v4l2: sample above %u bits: wrong format?", f->bits);
		return OGM_ERR_FORMAT;
	}
	frame->data = out;
	frame->width = cw;
	frame->height = ch;
	frame->channels = nc;
	frame->bit_depth = f->bits;
	frame->encoding = f->encoding;
	return OGM_OK;
}
