/* dng.c - a minimal Bayer DNG writer on libtiff (dng.h)
 *
 * Written through TIFFClientOpen into memory, because the simulated camera
 * serves its objects from RAM (a PTP GetObject) and never needs a file.
 */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <tiffio.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "dng.h"
#include "ogm_err.h"

/* The growable buffer libtiff writes into. */
struct membuf {
	uint8_t *data;
	size_t len, cap, pos;
	int failed; /* out of memory */
};

static tmsize_t mem_read(thandle_t h, void *buf, tmsize_t n)
{
	struct membuf *m = h;
	size_t k = m->pos < m->len ? m->len - m->pos : 0;

	if ((size_t)n < k)
		k = (size_t)n;
	memcpy(buf, m->data + m->pos, k);
	m->pos += k;
	return (tmsize_t)k;
}

static tmsize_t mem_write(thandle_t h, void *buf, tmsize_t n)
{
	struct membuf *m = h;
	size_t end = m->pos + (size_t)n;

	if (end > m->cap) {
		size_t cap = m->cap ? m->cap : 65536;
		while (cap < end)
			cap *= 2;
		uint8_t *d = realloc(m->data, cap);
		if (!d) {
			m->failed = 1;
			return -1;
		}
		m->data = d;
		m->cap = cap;
	}
	if (m->pos > m->len) /* a seek past the end leaves a hole: zero it */
		memset(m->data + m->len, 0, m->pos - m->len);
	memcpy(m->data + m->pos, buf, (size_t)n);
	m->pos = end;
	if (end > m->len)
		m->len = end;
	return n;
}

static toff_t mem_seek(thandle_t h, toff_t off, int whence)
{
	struct membuf *m = h;
	int64_t base = whence == SEEK_CUR   ? (int64_t)m->pos
	               : whence == SEEK_END ? (int64_t)m->len
	                                    : 0;
	int64_t p = base + (int64_t)off;

	if (p < 0)
		return (toff_t)-1;
	m->pos = (size_t)p;
	return (toff_t)p;
}

static int mem_close(thandle_t h)
{
	(void)h;
	return 0;
}

static toff_t mem_size(thandle_t h)
{
	return ((struct membuf *)h)->len;
}

static int mem_map(thandle_t h, void **base, toff_t *size)
{
	(void)h, (void)base, (void)size;
	return 0;
}

static void mem_unmap(thandle_t h, void *base, toff_t size)
{
	(void)h, (void)base, (void)size;
}

static int check_image(const struct dng_image *im, char *msg, size_t len)
{
	if (!im || !im->cfa || !im->width || !im->height ||
	    ((im->width | im->height) & 1) || im->order > 3 || im->bits < 8 ||
	    im->bits > 16)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "dng: bad image (needs even, non-zero "
		                      "sizes, a CFA order 0..3, 8..16 bits)");
	return OGM_OK;
}

/* The tags of the one IFD. */
static void set_tags(TIFF *t, const struct dng_image *im)
{
	static const uint8_t version[4] = {1, 4, 0, 0};
	static const uint8_t patterns[4][4] = {
	        {0, 1, 1, 2}, {1, 0, 2, 1}, {1, 2, 0, 1}, {2, 1, 1, 0}};
	static const uint16_t dim[2] = {2, 2};
	/* sRGB-D65 XYZ->camera for a neutral sensor: only so that decoders
	 * that insist on a colour matrix accept the file */
	static const float cm[9] = {3.2406f,  -1.5372f, -0.4986f,
	                            -0.9689f, 1.8758f,  0.0415f,
	                            0.0557f,  -0.2040f, 1.0570f};
	float black[4];
	uint32_t white =
	        im->white_level ? im->white_level : (1u << im->bits) - 1;
	char desc[64];

	for (int i = 0; i < 4; i++)
		black[i] = (float)im->black[i];
	TIFFSetField(t, TIFFTAG_SUBFILETYPE, 0);
	TIFFSetField(t, TIFFTAG_IMAGEWIDTH, im->width);
	TIFFSetField(t, TIFFTAG_IMAGELENGTH, im->height);
	TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 16);
	TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
	TIFFSetField(t, TIFFTAG_COMPRESSION, COMPRESSION_NONE);
	TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_CFA);
	TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
	TIFFSetField(t, TIFFTAG_ORIENTATION, ORIENTATION_TOPLEFT);
	TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, im->height);
	TIFFSetField(t, TIFFTAG_MAKE, "OGM");
	TIFFSetField(t, TIFFTAG_MODEL, im->model ? im->model : "ogm-sim");
	TIFFSetField(t, TIFFTAG_UNIQUECAMERAMODEL,
	             im->model ? im->model : "ogm-sim");
	if (im->exposure_s > 0) {
		snprintf(desc, sizeof(desc), "exposure %.9g s", im->exposure_s);
		TIFFSetField(t, TIFFTAG_IMAGEDESCRIPTION, desc);
	}
	TIFFSetField(t, TIFFTAG_DNGVERSION, version);
	TIFFSetField(t, TIFFTAG_DNGBACKWARDVERSION, version);
	TIFFSetField(t, TIFFTAG_CFAREPEATPATTERNDIM, dim);
	TIFFSetField(t, TIFFTAG_CFAPATTERN, 4, patterns[im->order]);
	TIFFSetField(t, TIFFTAG_BLACKLEVELREPEATDIM, dim);
	TIFFSetField(t, TIFFTAG_BLACKLEVEL, 4, black);
	TIFFSetField(t, TIFFTAG_WHITELEVEL, 1, &white);
	TIFFSetField(t, TIFFTAG_COLORMATRIX1, 9, cm);
	TIFFSetField(t, TIFFTAG_CALIBRATIONILLUMINANT1, 21); /* D65 */
}

static void quiet(const char *module, const char *fmt, va_list ap)
{
	(void)module, (void)fmt, (void)ap;
}

int dng_encode(const struct dng_image *im, uint8_t **out, size_t *out_len,
               char *msg, size_t len)
{
	struct membuf m = {0};
	TIFFErrorHandler old_w;
	TIFF *t;
	int err = check_image(im, msg, len);

	if (err)
		return err;
	/* libtiff warns on stderr about DNG tags it knows only by number */
	old_w = TIFFSetWarningHandler(quiet);
	t = TIFFClientOpen("dng", "w", &m, mem_read, mem_write, mem_seek,
	                   mem_close, mem_size, mem_map, mem_unmap);
	if (!t) {
		TIFFSetWarningHandler(old_w);
		free(m.data);
		return ogm_errmsg_set(msg, len, OGM_ERR_IO,
		                      "dng: libtiff cannot open a stream");
	}
	set_tags(t, im);
	for (uint32_t y = 0; y < im->height && !err; y++)
		if (TIFFWriteScanline(t,
		                      (void *)(im->cfa + (size_t)y * im->width),
		                      y, 0) < 0)
			err = OGM_ERR_IO;
	if (!err && !TIFFWriteDirectory(t))
		err = OGM_ERR_IO;
	TIFFClose(t);
	TIFFSetWarningHandler(old_w);
	if (err || m.failed) {
		free(m.data);
		return ogm_errmsg_set(msg, len,
		                      m.failed ? OGM_ERR_NOMEM : OGM_ERR_IO,
		                      "dng: writing a %ux%u image failed",
		                      im->width, im->height);
	}
	*out = m.data;
	*out_len = m.len;
	return OGM_OK;
}

int dng_write(const char *path, const struct dng_image *im, char *msg,
              size_t len)
{
	uint8_t *buf;
	size_t n, off = 0;
	int fd, err = dng_encode(im, &buf, &n, msg, len);

	if (err)
		return err;
	fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
	if (fd < 0) {
		err = errno == EEXIST ? OGM_ERR_EXISTS : OGM_ERR_IO;
		free(buf);
		return ogm_errmsg_set(msg, len, err, "dng: %s: %s", path,
		                      strerror(errno));
	}
	while (off < n) {
		ssize_t k = write(fd, buf + off, n - off);
		if (k < 0 && errno == EINTR)
			continue;
		if (k <= 0)
			break;
		off += (size_t)k;
	}
	free(buf);
	if (off < n || close(fd)) {
		unlink(path); /* ours: created above */
		return ogm_errmsg_set(msg, len, OGM_ERR_IO,
		                      "dng: %s: write failed", path);
	}
	return OGM_OK;
}
