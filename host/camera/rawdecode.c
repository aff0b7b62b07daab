/* rawdecode.c - camera RAW to linear superpixels with LibRaw (rawdecode.h)
 *
 * Only libraw_open_buffer and libraw_unpack run: rawdata.raw_image holds
 * the sensor's values exactly as stored, which for a Bayer sensor is
 * already the linear measurement (dcraw_process would scale, white-balance
 * and curve it). The black level comes from the metadata in LibRaw's
 * three layers (color.black, per colour cblack[0..3], and the repeat
 * pattern cblack[6..] of cblack[4] x cblack[5]); the result is laid out
 * as 16-bit Bayer so that pixfmt_convert() makes the superpixels.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <libraw.h>
#include <linux/videodev2.h>

#include "camera/pixfmt.h" // pixfmt_find, pixfmt_convert
#include "camera/rawdecode.h"
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"

static const uint32_t bayer_fourcc[4] = {
        V4L2_PIX_FMT_SRGGB16, V4L2_PIX_FMT_SGRBG16, V4L2_PIX_FMT_SGBRG16,
        V4L2_PIX_FMT_SBGGR16};

/* LibRaw colours (0 R, 1 G, 2 B, 3 G2) of sites (0,0) and (0,1) -> the
 * pixfmt order, or -1 for a pattern that is no 2x2 Bayer. */
static int bayer_order(libraw_data_t *lr)
{
	int c[4];

	if (!lr->idata.filters || lr->idata.filters < 1000 ||
	    lr->idata.colors != 3)
		return -1;
	for (int i = 0; i < 4; i++) {
		c[i] = libraw_COLOR(lr, i / 2, i % 2);
		if (c[i] == 3)
			c[i] = 1;
	}
	/* every 2x2 Bayer pattern has greens on one diagonal */
	if (c[0] == 0 && c[1] == 1 && c[2] == 1 && c[3] == 2)
		return 0;
	if (c[0] == 1 && c[1] == 0 && c[2] == 2 && c[3] == 1)
		return 1;
	if (c[0] == 1 && c[1] == 2 && c[2] == 0 && c[3] == 1)
		return 2;
	if (c[0] == 2 && c[1] == 1 && c[2] == 1 && c[3] == 0)
		return 3;
	return -1;
}

/* Black level of visible site (row, col), DN. */
static unsigned black_at(libraw_data_t *lr, int row, int col)
{
	const unsigned *cb = lr->color.cblack;
	unsigned b = lr->color.black + cb[libraw_COLOR(lr, row, col)];

	if (cb[4] && cb[5] && cb[4] * cb[5] <= LIBRAW_CBLACK_SIZE - 6)
		b += cb[6 + (unsigned)(row % (int)cb[4]) * cb[5] +
		        (unsigned)(col % (int)cb[5])];
	return b;
}

static int open_raw(libraw_data_t *lr, const uint8_t *buf, size_t n, char *msg,
                    size_t len)
{
	int r;

	if (n >= 3 && buf[0] == 0xff && buf[1] == 0xd8 && buf[2] == 0xff)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "raw: a JPEG image, not a RAW file (set "
		                      "the camera to RAW)");
	r = libraw_open_buffer(lr, (void *)buf, n);
	if (r != LIBRAW_SUCCESS)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "raw: not a RAW file LibRaw reads (%zu "
		                      "bytes): %s",
		                      n, libraw_strerror(r));
	r = libraw_unpack(lr);
	if (r != LIBRAW_SUCCESS)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "raw: corrupt or truncated RAW data: %s",
		                      libraw_strerror(r));
	if (!(lr->progress_flags & LIBRAW_PROGRESS_LOAD_RAW))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "raw: LibRaw loaded no raw data");
	if (!lr->rawdata.raw_image)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOT_SUPPORTED,
		                      "raw: %s %s: not a single-plane CFA "
		                      "sensor (colour or linear DNG)",
		                      lr->idata.make, lr->idata.model);
	return OGM_OK;
}

static void fill_info(libraw_data_t *lr, int order, uint32_t pedestal,
                      struct rawdecode_info *in)
{
	uint32_t hi = 0, lo = UINT32_MAX;

	memset(in, 0, sizeof(*in));
	in->sensor_width = lr->sizes.width & ~1u;
	in->sensor_height = lr->sizes.height & ~1u;
	in->order = (unsigned)order;
	in->white = lr->color.maximum;
	for (int i = 0; i < 4; i++) {
		unsigned b = black_at(lr, i / 2, i % 2);
		uint32_t top = in->white > b ? in->white - b : 0;
		in->black[i] = b;
		if (top < lo)
			lo = top;
		if (top > hi)
			hi = top;
	}
	in->saturation = lo + pedestal;
	in->bits = 8;
	while (in->bits < 16 && (uint64_t)hi + pedestal >= 1ull << in->bits)
		in->bits++;
	in->shutter_s = lr->other.shutter;
	in->iso = lr->other.iso_speed;
	snprintf(in->make, sizeof(in->make), "%s", lr->idata.make);
	snprintf(in->model, sizeof(in->model), "%s", lr->idata.model);
}

/* The ROI's sites with the black level replaced by the pedestal, as
 * little-endian 16-bit Bayer; a superpixel with a site at the white level
 * becomes saturated as a whole (a clipped green would otherwise be
 * averaged with an unclipped one into a plausible value). */
static uint8_t *cut(libraw_data_t *lr, const struct rawdecode_info *in,
                    uint32_t pedestal, uint32_t sx, uint32_t sy, uint32_t w,
                    uint32_t h)
{
	const uint16_t *raw = lr->rawdata.raw_image;
	size_t pitch = lr->sizes.raw_pitch / 2;
	unsigned top = lr->sizes.top_margin, left = lr->sizes.left_margin;
	uint8_t *out = malloc((size_t)w * h * 2);
	unsigned blk[4];

	if (!out)
		return NULL;
	for (int i = 0; i < 4; i++)
		blk[i] = black_at(lr, (int)(sy + i / 2), (int)(sx + i % 2));
	for (uint32_t y = 0; y < h; y += 2) {
		for (uint32_t x = 0; x < w; x += 2) {
			uint32_t v[4];
			int sat = 0;
			for (int i = 0; i < 4; i++) {
				uint32_t r =
				        raw[(top + sy + y + i / 2) * pitch +
				            left + sx + x + i % 2];
				sat |= r >= in->white;
				/* below the black level too: read noise
				 * clipped at the black level would raise every
				 * dark frame's mean */
				v[i] = r + pedestal > blk[i]
				               ? r + pedestal - blk[i]
				               : 0;
			}
			for (int i = 0; i < 4; i++) {
				uint32_t o = sat ? in->saturation : v[i];
				size_t k = ((size_t)(y + i / 2) * w + x +
				            (size_t)(i % 2)) *
				           2;
				out[k] = (uint8_t)o;
				out[k + 1] = (uint8_t)(o >> 8);
			}
		}
	}
	return out;
}

int rawdecode_frame(const uint8_t *buf, size_t n,
                    const struct rawdecode_opts *opts,
                    struct camera_frame *frame, struct rawdecode_info *info,
                    char *msg, size_t len)
{
	struct rawdecode_opts o = {0};
	struct rawdecode_info in;
	libraw_data_t *lr;
	uint8_t *sites = NULL;
	int order, err;

	if (!buf || !frame)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "raw: nothing to decode");
	if (opts)
		o = *opts;
	lr = libraw_init(0);
	if (!lr)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "raw: LibRaw cannot start");
	err = open_raw(lr, buf, n, msg, len);
	if (err)
		goto out;
	order = bayer_order(lr);
	if (order < 0) {
		err = ogm_errmsg_set(msg, len, OGM_ERR_NOT_SUPPORTED,
		                     "raw: %s %s: not a 2x2 Bayer sensor",
		                     lr->idata.make, lr->idata.model);
		goto out;
	}
	fill_info(lr, order, o.pedestal, &in);
	if (!o.roi_w) {
		o.roi_x = o.roi_y = 0;
		o.roi_w = in.sensor_width / 2;
		o.roi_h = in.sensor_height / 2;
	}
	if (!o.roi_h || (uint64_t)o.roi_x + o.roi_w > in.sensor_width / 2 ||
	    (uint64_t)o.roi_y + o.roi_h > in.sensor_height / 2) {
		err = ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                     "raw: ROI %ux%u+%u+%u outside the %ux%u "
		                     "superpixels",
		                     o.roi_w, o.roi_h, o.roi_x, o.roi_y,
		                     in.sensor_width / 2, in.sensor_height / 2);
		goto out;
	}
	sites = cut(lr, &in, o.pedestal, 2 * o.roi_x, 2 * o.roi_y, 2 * o.roi_w,
	            2 * o.roi_h);
	if (!sites) {
		err = ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                     "raw: out of memory");
		goto out;
	}
	err = pixfmt_convert(pixfmt_find(bayer_fourcc[order]), sites,
	                     (size_t)o.roi_w * o.roi_h * 8, 2 * o.roi_w,
	                     2 * o.roi_h, 0, 0, 0, 0, 0, frame);
	if (err) {
		ogm_errmsg_set(msg, len, err, "raw: superpixels: %s",
		               ogm_strerror(err));
		goto out;
	}
	frame->bit_depth = in.bits;
	if (info)
		*info = in;
out:
	free(sites);
	libraw_close(lr);
	return err;
}
