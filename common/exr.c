/* exr.c - float32 OpenEXR images on the OpenEXR 3.1 core C API
 *
 * We do our own file I/O (callbacks on a descriptor we own: pread, and
 * writes gathered in memory then written at once) so that errno reaches
 * the caller as a precise error, and so the write can be made atomic (temp
 * file + fsync + rename), which the library's own temp-file mode does not
 * fsync.
 */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openexr.h>

#include "common/digest.h" // ogm_digest_feed, _check_size
#include "common/exr.h"
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
#include "common/outdir.h"  // ogm_outdir_durable
#include "common/version.h" // OGM_VERSION, OGM_VERSION_BUILD

#define MAX_NAME 255 /* EXR long names */

struct attr {
	char *name;
	enum ogm_exr_attr_type type;
	union {
		char *s;
		float f;
		double d;
		int i;
		float v2[2];
		struct {
			float *v;
			int n;
		} vec;
		struct ogm_exr_chroma chroma;
	} u;
};

struct ogm_exr {
	int width, height;
	/* where the image sits in a larger frame (a camera ROI on its
	 * sensor): the data window's origin and the display window's size;
	 * full_w 0: none, the windows are the image */
	int ox, oy, full_w, full_h;
	int nch;
	char **names;   /* nch channel names */
	float **planes; /* nch planes of width*height, or all NULL (header) */
	int nattr;
	struct attr *attrs;
	enum ogm_exr_compression compression;
};

const struct ogm_exr_chroma ogm_exr_chroma_rec709 = {
        0.6400f, 0.3300f, 0.3000f, 0.6000f, 0.1500f, 0.0600f, 0.3127f, 0.3290f,
};

static int errno_to_err(int e)
{
	if (e == ENOENT || e == ENOTDIR)
		return OGM_ERR_NOT_FOUND;
	if (e == ENOMEM)
		return OGM_ERR_NOMEM;
	return OGM_ERR_IO;
}

/* ---- the image handle ---- */

static int valid_name(const char *name)
{
	size_t n = name ? strlen(name) : 0;
	return n > 0 && n <= MAX_NAME;
}

static int find_channel(const struct ogm_exr *img, const char *name)
{
	for (int i = 0; i < img->nch; i++)
		if (!strcmp(img->names[i], name))
			return i;
	return -1;
}

/* Empty image shell; planes are allocated by the caller as needed. */
static struct ogm_exr *shell(int width, int height, char *msg, size_t len)
{
	struct ogm_exr *img;

	if (width <= 0 || height <= 0 ||
	    (size_t)width * (size_t)height > SIZE_MAX / sizeof(float)) {
		ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		               "exr: bad image size %dx%d", width, height);
		return NULL;
	}
	img = calloc(1, sizeof(*img));
	if (!img) {
		ogm_errmsg_set(msg, len, OGM_ERR_NOMEM, "exr: out of memory");
		return NULL;
	}
	img->width = width;
	img->height = height;
	img->compression = OGM_EXR_ZIP;
	return img;
}

/* Appends a channel; alloc_plane=0 for header-only images. */
static int push_channel(struct ogm_exr *img, const char *name, int alloc_plane,
                        char *msg, size_t len)
{
	char **names;
	float **planes;
	char *copy;
	float *plane = NULL;

	if (!valid_name(name))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "exr: bad channel name");
	if (find_channel(img, name) >= 0)
		return ogm_errmsg_set(msg, len, OGM_ERR_EXISTS,
		                      "exr: duplicate channel '%s'", name);
	names = realloc(img->names, (size_t)(img->nch + 1) * sizeof(*names));
	if (!names)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "exr: out of memory");
	img->names = names;
	planes = realloc(img->planes, (size_t)(img->nch + 1) * sizeof(*planes));
	if (!planes)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "exr: out of memory");
	img->planes = planes;
	copy = strdup(name);
	if (alloc_plane)
		plane = calloc((size_t)img->width * (size_t)img->height,
		               sizeof(float));
	if (!copy || (alloc_plane && !plane)) {
		free(copy);
		free(plane);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "exr: out of memory");
	}
	img->names[img->nch] = copy;
	img->planes[img->nch] = plane;
	img->nch++;
	return OGM_OK;
}

struct ogm_exr *ogm_exr_new(int width, int height, const char *const *names,
                            int n, char *msg, size_t len)
{
	struct ogm_exr *img = shell(width, height, msg, len);

	if (!img)
		return NULL;
	for (int i = 0; i < n; i++) {
		if (push_channel(img, names[i], 1, msg, len) != OGM_OK) {
			ogm_exr_free(img);
			return NULL;
		}
	}
	return img;
}

struct ogm_exr *ogm_exr_new_rgb(int width, int height, char *msg, size_t len)
{
	static const char *const rgb[] = {"R", "G", "B"};
	return ogm_exr_new(width, height, rgb, 3, msg, len);
}

static void attr_clear(struct attr *a)
{
	free(a->name);
	if (a->type == OGM_EXR_TYPE_STRING)
		free(a->u.s);
	else if (a->type == OGM_EXR_TYPE_FLOATVEC)
		free(a->u.vec.v);
}

void ogm_exr_free(struct ogm_exr *img)
{
	if (!img)
		return;
	for (int i = 0; i < img->nch; i++) {
		free(img->names[i]);
		free(img->planes[i]);
	}
	free(img->names);
	free(img->planes);
	for (int i = 0; i < img->nattr; i++)
		attr_clear(&img->attrs[i]);
	free(img->attrs);
	free(img);
}

int ogm_exr_width(const struct ogm_exr *img)
{
	return img->width;
}

int ogm_exr_height(const struct ogm_exr *img)
{
	return img->height;
}

int ogm_exr_channel_count(const struct ogm_exr *img)
{
	return img->nch;
}

const char *ogm_exr_channel_name(const struct ogm_exr *img, int i)
{
	return (i >= 0 && i < img->nch) ? img->names[i] : NULL;
}

float *ogm_exr_plane(struct ogm_exr *img, const char *name)
{
	int i = find_channel(img, name);
	return i < 0 ? NULL : img->planes[i];
}

const float *ogm_exr_plane_const(const struct ogm_exr *img, const char *name)
{
	int i = find_channel(img, name);
	return i < 0 ? NULL : img->planes[i];
}

int ogm_exr_add_channel(struct ogm_exr *img, const char *name, char *msg,
                        size_t len)
{
	return push_channel(img, name, 1, msg, len);
}

static const char *const codec_names[] = {"none", "rle", "zips", "zip", "piz"};

const char *ogm_exr_compression_name(enum ogm_exr_compression c)
{
	return (unsigned)c < sizeof(codec_names) / sizeof(codec_names[0])
	               ? codec_names[c]
	               : "?";
}

int ogm_exr_compression_lines(enum ogm_exr_compression c)
{
	return c == OGM_EXR_ZIP ? 16 : c == OGM_EXR_PIZ ? 32 : 1;
}

int ogm_exr_compression_parse(const char *name, enum ogm_exr_compression *c,
                              char *msg, size_t len)
{
	for (unsigned i = 0; i < sizeof(codec_names) / sizeof(codec_names[0]);
	     i++)
		if (!strcmp(name, codec_names[i])) {
			*c = (enum ogm_exr_compression)i;
			return OGM_OK;
		}
	return ogm_errmsg_set(
	        msg, len, OGM_ERR_INVAL,
	        "unknown compression '%s' (lossless codecs: none, rle, "
	        "zips, zip, piz)",
	        name);
}

int ogm_exr_set_compression(struct ogm_exr *img, enum ogm_exr_compression c,
                            char *msg, size_t len)
{
	switch (c) {
	case OGM_EXR_NONE:
	case OGM_EXR_RLE:
	case OGM_EXR_ZIPS:
	case OGM_EXR_ZIP:
	case OGM_EXR_PIZ:
		img->compression = c;
		return OGM_OK;
	}
	return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
	                      "exr: compression %d is not lossless", (int)c);
}

/* ---- attributes ---- */

static const char *const required_attrs[] = {
        "channels",
        "compression",
        "dataWindow",
        "displayWindow",
        "lineOrder",
        "pixelAspectRatio",
        "screenWindowCenter",
        "screenWindowWidth",
        "name",
        "type",
        "tiles",
        "chunkCount",
        "version",
};

static int is_required(const char *name)
{
	for (size_t i = 0; i < sizeof(required_attrs) / sizeof(*required_attrs);
	     i++)
		if (!strcmp(name, required_attrs[i]))
			return 1;
	return 0;
}

static struct attr *find_attr(const struct ogm_exr *img, const char *name)
{
	for (int i = 0; i < img->nattr; i++)
		if (!strcmp(img->attrs[i].name, name))
			return &img->attrs[i];
	return NULL;
}

/* Returns a cleared slot for NAME (replacing an existing one), or NULL. */
static struct attr *slot(struct ogm_exr *img, const char *name, int *err,
                         char *msg, size_t len)
{
	struct attr *a, *attrs;
	char *copy;

	if (!valid_name(name) || is_required(name)) {
		*err = ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "exr: attribute name '%s' not allowed",
		                      name ? name : "(null)");
		return NULL;
	}
	a = find_attr(img, name);
	if (a) {
		if (a->type == OGM_EXR_TYPE_STRING)
			free(a->u.s);
		else if (a->type == OGM_EXR_TYPE_FLOATVEC)
			free(a->u.vec.v);
		memset(&a->u, 0, sizeof(a->u));
		return a;
	}
	copy = strdup(name);
	attrs = realloc(img->attrs, (size_t)(img->nattr + 1) * sizeof(*attrs));
	if (!copy || !attrs) {
		free(copy);
		if (attrs)
			img->attrs = attrs;
		*err = ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "exr: out of memory");
		return NULL;
	}
	img->attrs = attrs;
	a = &attrs[img->nattr++];
	memset(a, 0, sizeof(*a));
	a->name = copy;
	a->type = OGM_EXR_TYPE_INT;
	return a;
}

int ogm_exr_set_string(struct ogm_exr *img, const char *name, const char *value,
                       char *msg, size_t len)
{
	int err = OGM_OK;
	char *copy = strdup(value ? value : "");
	struct attr *a;

	if (!copy)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "exr: out of memory");
	a = slot(img, name, &err, msg, len);
	if (!a) {
		free(copy);
		return err;
	}
	a->type = OGM_EXR_TYPE_STRING;
	a->u.s = copy;
	return OGM_OK;
}

int ogm_exr_set_float(struct ogm_exr *img, const char *name, float value,
                      char *msg, size_t len)
{
	int err = OGM_OK;
	struct attr *a = slot(img, name, &err, msg, len);

	if (!a)
		return err;
	a->type = OGM_EXR_TYPE_FLOAT;
	a->u.f = value;
	return OGM_OK;
}

int ogm_exr_set_int(struct ogm_exr *img, const char *name, int value, char *msg,
                    size_t len)
{
	int err = OGM_OK;
	struct attr *a = slot(img, name, &err, msg, len);

	if (!a)
		return err;
	a->type = OGM_EXR_TYPE_INT;
	a->u.i = value;
	return OGM_OK;
}

int ogm_exr_set_window(struct ogm_exr *img, int x, int y, int full_w,
                       int full_h, char *msg, size_t len)
{
	if (x < 0 || y < 0 || (int64_t)x + img->width > full_w ||
	    (int64_t)y + img->height > full_h)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_INVAL,
		        "exr: %dx%d at %d,%d does not fit a %dx%d "
		        "frame",
		        img->width, img->height, x, y, full_w, full_h);
	img->ox = x;
	img->oy = y;
	img->full_w = full_w;
	img->full_h = full_h;
	return OGM_OK;
}

void ogm_exr_window(const struct ogm_exr *img, int *x, int *y, int *full_w,
                    int *full_h)
{
	*x = img->ox;
	*y = img->oy;
	*full_w = img->full_w ? img->full_w : img->width;
	*full_h = img->full_h ? img->full_h : img->height;
}

int ogm_exr_set_double(struct ogm_exr *img, const char *name, double value,
                       char *msg, size_t len)
{
	int err = OGM_OK;
	struct attr *a = slot(img, name, &err, msg, len);

	if (!a)
		return err;
	a->type = OGM_EXR_TYPE_DOUBLE;
	a->u.d = value;
	return OGM_OK;
}

int ogm_exr_set_v2f(struct ogm_exr *img, const char *name, float x, float y,
                    char *msg, size_t len)
{
	int err = OGM_OK;
	struct attr *a = slot(img, name, &err, msg, len);

	if (!a)
		return err;
	a->type = OGM_EXR_TYPE_V2F;
	a->u.v2[0] = x;
	a->u.v2[1] = y;
	return OGM_OK;
}

int ogm_exr_set_floatvec(struct ogm_exr *img, const char *name, const float *v,
                         int n, char *msg, size_t len)
{
	int err = OGM_OK;
	float *copy;
	struct attr *a;

	if (n < 0 || (n > 0 && !v))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "exr: bad float vector");
	copy = malloc((size_t)(n ? n : 1) * sizeof(float));
	if (!copy)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "exr: out of memory");
	if (n)
		memcpy(copy, v, (size_t)n * sizeof(float));
	a = slot(img, name, &err, msg, len);
	if (!a) {
		free(copy);
		return err;
	}
	a->type = OGM_EXR_TYPE_FLOATVEC;
	a->u.vec.v = copy;
	a->u.vec.n = n;
	return OGM_OK;
}

int ogm_exr_set_chroma(struct ogm_exr *img, const struct ogm_exr_chroma *c,
                       char *msg, size_t len)
{
	int err = OGM_OK;
	struct attr *a = slot(img, OGM_EXR_ATTR_CHROMA, &err, msg, len);

	if (!a)
		return err;
	a->type = OGM_EXR_TYPE_CHROMA;
	a->u.chroma = *c;
	return OGM_OK;
}

int ogm_exr_set_standard(struct ogm_exr *img, double theta_deg, double phi_deg,
                         const char *units, char *msg, size_t len)
{
	int err = isnan(theta_deg)
	                  ? OGM_OK
	                  : ogm_exr_set_v2f(img, OGM_EXR_ATTR_LIGHT_DIR,
	                                    (float)theta_deg, (float)phi_deg,
	                                    msg, len);
	if (!err && units)
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_UNITS, units, msg,
		                         len);
	if (!err)
		err = ogm_exr_set_chroma(img, &ogm_exr_chroma_rec709, msg, len);
	if (!err)
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_SOFTWARE,
		                         "ogm " OGM_VERSION
		                         " (build " OGM_VERSION_BUILD ")",
		                         msg, len);
	return err;
}

static const struct attr *get_typed(const struct ogm_exr *img, const char *name,
                                    enum ogm_exr_attr_type type, int *err,
                                    char *msg, size_t len)
{
	const struct attr *a = find_attr(img, name);

	if (!a) {
		*err = ogm_errmsg_set(msg, len, OGM_ERR_NOT_FOUND,
		                      "exr: no attribute '%s'", name);
		return NULL;
	}
	if (a->type != type) {
		*err = ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "exr: attribute '%s' has another type",
		                      name);
		return NULL;
	}
	return a;
}

int ogm_exr_get_string(const struct ogm_exr *img, const char *name,
                       const char **value, char *msg, size_t len)
{
	int err = OGM_OK;
	const struct attr *a =
	        get_typed(img, name, OGM_EXR_TYPE_STRING, &err, msg, len);

	if (a)
		*value = a->u.s;
	return err;
}

int ogm_exr_get_float(const struct ogm_exr *img, const char *name, float *value,
                      char *msg, size_t len)
{
	int err = OGM_OK;
	const struct attr *a =
	        get_typed(img, name, OGM_EXR_TYPE_FLOAT, &err, msg, len);

	if (a)
		*value = a->u.f;
	return err;
}

int ogm_exr_get_int(const struct ogm_exr *img, const char *name, int *value,
                    char *msg, size_t len)
{
	int err = OGM_OK;
	const struct attr *a =
	        get_typed(img, name, OGM_EXR_TYPE_INT, &err, msg, len);

	if (a)
		*value = a->u.i;
	return err;
}

int ogm_exr_get_double(const struct ogm_exr *img, const char *name,
                       double *value, char *msg, size_t len)
{
	int err = OGM_OK;
	const struct attr *a =
	        get_typed(img, name, OGM_EXR_TYPE_DOUBLE, &err, msg, len);

	if (a)
		*value = a->u.d;
	return err;
}

int ogm_exr_get_v2f(const struct ogm_exr *img, const char *name, float *x,
                    float *y, char *msg, size_t len)
{
	int err = OGM_OK;
	const struct attr *a =
	        get_typed(img, name, OGM_EXR_TYPE_V2F, &err, msg, len);

	if (a) {
		*x = a->u.v2[0];
		*y = a->u.v2[1];
	}
	return err;
}

int ogm_exr_get_floatvec(const struct ogm_exr *img, const char *name,
                         const float **v, int *n, char *msg, size_t len)
{
	int err = OGM_OK;
	const struct attr *a =
	        get_typed(img, name, OGM_EXR_TYPE_FLOATVEC, &err, msg, len);

	if (a) {
		*v = a->u.vec.v;
		*n = a->u.vec.n;
	}
	return err;
}

int ogm_exr_get_chroma(const struct ogm_exr *img, struct ogm_exr_chroma *c,
                       char *msg, size_t len)
{
	int err = OGM_OK;
	const struct attr *a = get_typed(img, OGM_EXR_ATTR_CHROMA,
	                                 OGM_EXR_TYPE_CHROMA, &err, msg, len);

	if (a)
		*c = a->u.chroma;
	return err;
}

/* ---- library glue: our fd, our error text ---- */

struct stream {
	int fd;
	int io_errno; /* errno of a failed read/write (or ENOMEM), 0 if none */
	/* Writes are gathered here and reach the file in one write at the
	 * end: the library writes every chunk (one scanline uncompressed, 16
	 * for ZIP) and the offset table separately, and a system call per
	 * chunk cost more than the encoding in ogm separate's output pass. */
	char *buf;
	size_t len, cap;
	/* The library's own text for the failure: the first message of this
	 * operation (later ones are usually consequences), "" if none. */
	char libmsg[256];
	struct ogm_digest *check; /* fed every block read; NULL: none */
	/* Incremental writers (ogm_exr_writer_*): buf holds the file's bytes
	 * [base, base + len), written out with pwrite at each flush, so a
	 * writer holds at most one batch of chunks in memory. */
	int incremental;
	uint64_t base;
};

/* The library reports through this, with our stream as the context's
 * user data. */
static void on_lib_error(exr_const_context_t ctxt, exr_result_t code,
                         const char *text)
{
	void *user = NULL;
	struct stream *s;

	if (exr_get_user_data(ctxt, &user) != EXR_ERR_SUCCESS || !user)
		return;
	s = user;
	if (!s->libmsg[0])
		snprintf(s->libmsg, sizeof(s->libmsg), "%s (%s)",
		         text ? text : "", exr_get_error_code_as_string(code));
}

static int64_t stream_read(exr_const_context_t ctxt, void *user, void *buf,
                           uint64_t sz, uint64_t off,
                           exr_stream_error_func_ptr_t error_cb)
{
	struct stream *s = user;
	uint64_t done = 0;

	(void)ctxt;
	(void)error_cb;
	while (done < sz) {
		ssize_t r = pread(s->fd, (char *)buf + done, sz - done,
		                  (off_t)(off + done));
		if (r < 0) {
			if (errno == EINTR)
				continue;
			s->io_errno = errno;
			return -1;
		}
		if (r == 0)
			break;
		done += (uint64_t)r;
	}
	if (s->check) {
		int e = ogm_digest_feed(s->check, s->fd, buf, off, done);
		if (e) {
			s->io_errno = e;
			return -1;
		}
	}
	return (int64_t)done;
}

static int64_t stream_size(exr_const_context_t ctxt, void *user)
{
	struct stream *s = user;
	struct stat st;

	(void)ctxt;
	return fstat(s->fd, &st) ? -1 : (int64_t)st.st_size;
}

/* Incremental mode: the batch [base, base + len) to the file; -1 (errno
 * in io_errno) on failure. */
static int stream_pflush(struct stream *s)
{
	size_t done = 0;

	while (done < s->len) {
		ssize_t w = pwrite(s->fd, s->buf + done, s->len - done,
		                   (off_t)(s->base + done));
		if (w < 0) {
			if (errno == EINTR)
				continue;
			s->io_errno = errno;
			return -1;
		}
		done += (size_t)w;
	}
	s->base += s->len;
	s->len = 0;
	return 0;
}

static int64_t stream_write(exr_const_context_t ctxt, void *user,
                            const void *buf, uint64_t sz, uint64_t off,
                            exr_stream_error_func_ptr_t error_cb)
{
	struct stream *s = user;
	size_t end;

	(void)ctxt;
	(void)error_cb;
	if (s->incremental) {
		/* a write elsewhere than the end of the batch (the offset
		 * table at the end) ends the batch */
		if (s->len && off != s->base + s->len && stream_pflush(s))
			return -1;
		if (!s->len)
			s->base = off;
		off -= s->base;
	}
	if (off > SIZE_MAX - sz) {
		s->io_errno = EFBIG;
		return -1;
	}
	end = (size_t)(off + sz);
	if (end > s->cap) {
		size_t cap = s->cap ? s->cap : 1 << 16;
		char *nb;
		while (cap < end)
			cap = cap > SIZE_MAX / 2 ? end : 2 * cap;
		nb = realloc(s->buf, cap);
		if (!nb) {
			s->io_errno = ENOMEM;
			return -1;
		}
		s->buf = nb;
		s->cap = cap;
	}
	if (off > s->len) /* a hole: never made by the library, but defined */
		memset(s->buf + s->len, 0, (size_t)off - s->len);
	memcpy(s->buf + off, buf, (size_t)sz);
	if (end > s->len)
		s->len = end;
	return (int64_t)sz;
}

/* The gathered bytes to the file, in as few writes as the kernel takes;
 * a failure is left in s->io_errno. */
static void stream_flush(struct stream *s)
{
	size_t done = 0;

	while (done < s->len) {
		ssize_t w = write(s->fd, s->buf + done, s->len - done);
		if (w < 0) {
			if (errno == EINTR)
				continue;
			s->io_errno = errno;
			return;
		}
		done += (size_t)w;
	}
}

/* Maps a library failure to our code and message. */
static int lib_fail(const char *path, const struct stream *s, exr_result_t rv,
                    const char *what, char *msg, size_t len)
{
	if (s->io_errno)
		return ogm_errmsg_set(msg, len, errno_to_err(s->io_errno),
		                      "%s: %s: %s", path, what,
		                      strerror(s->io_errno));
	if (rv == EXR_ERR_OUT_OF_MEMORY)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "%s: out of memory", path);
	return ogm_errmsg_set(
	        msg, len, OGM_ERR_FORMAT, "%s: %s: %s", path, what,
	        s->libmsg[0] ? s->libmsg : exr_get_default_error_message(rv));
}

/* ---- reading ---- */

/* Reads the header of an opened context into a new image shell. */
static int header_to_image(exr_context_t ctx, const char *path,
                           const struct stream *s, struct ogm_exr **out,
                           char *msg, size_t len)
{
	exr_attr_box2i_t dw;
	const exr_attr_chlist_t *chl;
	exr_storage_t storage;
	struct ogm_exr *img;
	int parts = 0, err;
	int32_t nattr = 0;
	char why[256];
	exr_result_t rv;

	if ((rv = exr_get_count(ctx, &parts)) != EXR_ERR_SUCCESS)
		return lib_fail(path, s, rv, "cannot read header", msg, len);
	if (parts != 1)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_FORMAT,
		        "%s: %d parts (only single-part EXR is supported)",
		        path, parts);
	if ((rv = exr_get_storage(ctx, 0, &storage)) != EXR_ERR_SUCCESS)
		return lib_fail(path, s, rv, "cannot read header", msg, len);
	if (storage != EXR_STORAGE_SCANLINE)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_FORMAT,
		        "%s: tiled or deep EXR is not supported (write "
		        "scanline images)",
		        path);
	if ((rv = exr_get_data_window(ctx, 0, &dw)) != EXR_ERR_SUCCESS ||
	    (rv = exr_get_channels(ctx, 0, &chl)) != EXR_ERR_SUCCESS)
		return lib_fail(path, s, rv, "cannot read header", msg, len);
	{
		int64_t w = (int64_t)dw.max.x - dw.min.x + 1;
		int64_t h = (int64_t)dw.max.y - dw.min.y + 1;
		if (w <= 0 || h <= 0 || w > INT_MAX || h > INT_MAX)
			return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                      "%s: bad data window", path);
		img = shell((int)w, (int)h, msg, len);
	}
	if (img && (dw.min.x || dw.min.y)) {
		exr_attr_box2i_t disp;
		img->ox = dw.min.x;
		img->oy = dw.min.y;
		if (exr_get_display_window(ctx, 0, &disp) == EXR_ERR_SUCCESS) {
			img->full_w = disp.max.x - disp.min.x + 1;
			img->full_h = disp.max.y - disp.min.y + 1;
		}
	}
	if (!img)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "%s: out of memory", path);
	for (int i = 0; i < chl->num_channels; i++) {
		const exr_attr_chlist_entry_t *e = &chl->entries[i];
		if (e->x_sampling != 1 || e->y_sampling != 1) {
			ogm_exr_free(img);
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_FORMAT,
			        "%s: channel '%s' is subsampled (not "
			        "supported)",
			        path, e->name.str);
		}
		err = push_channel(img, e->name.str, 0, why, sizeof(why));
		if (err) {
			ogm_exr_free(img);
			return ogm_errmsg_set(msg, len, err,
			                      "%s: channel '%s': %s", path,
			                      e->name.str, why);
		}
	}
	exr_get_attribute_count(ctx, 0, &nattr);
	for (int32_t i = 0; i < nattr; i++) {
		const exr_attribute_t *a = NULL;
		err = OGM_OK;
		if (exr_get_attribute_by_index(ctx, 0, EXR_ATTR_LIST_FILE_ORDER,
		                               i, &a) != EXR_ERR_SUCCESS ||
		    !a || is_required(a->name))
			continue;
		switch (a->type) {
		case EXR_ATTR_STRING:
			err = ogm_exr_set_string(
			        img, a->name,
			        a->string->str ? a->string->str : "", NULL, 0);
			break;
		case EXR_ATTR_FLOAT:
			err = ogm_exr_set_float(img, a->name, a->f, NULL, 0);
			break;
		case EXR_ATTR_INT:
			err = ogm_exr_set_int(img, a->name, a->i, NULL, 0);
			break;
		case EXR_ATTR_DOUBLE:
			err = ogm_exr_set_double(img, a->name, a->d, NULL, 0);
			break;
		case EXR_ATTR_V2F:
			err = ogm_exr_set_v2f(img, a->name, a->v2f->x,
			                      a->v2f->y, NULL, 0);
			break;
		case EXR_ATTR_FLOAT_VECTOR:
			err = ogm_exr_set_floatvec(
			        img, a->name, a->floatvector->arr,
			        a->floatvector->length, NULL, 0);
			break;
		case EXR_ATTR_CHROMATICITIES: {
			struct ogm_exr_chroma c;
			memcpy(&c, a->chromaticities, sizeof(c));
			if (!strcmp(a->name, OGM_EXR_ATTR_CHROMA))
				err = ogm_exr_set_chroma(img, &c, NULL, 0);
			break;
		}
		default: /* other types: not ours, skipped */
			break;
		}
		if (err == OGM_ERR_NOMEM) {
			ogm_exr_free(img);
			return ogm_errmsg_set(msg, len, err,
			                      "%s: out of memory", path);
		}
	}
	*out = img;
	return OGM_OK;
}

/* Decodes the rows [y0, y0 + img->height) (relative to the data window) of
 * part 0 into the image's planes. Chunks wholly inside the window decode
 * straight into the planes; the (at most two) chunks cut by its edges go
 * through a scratch buffer. LS: floats from one row of a plane to the
 * next (the width for an image's own planes). */
static int decode_pixels(exr_context_t ctx, const char *path,
                         const struct stream *s, struct ogm_exr *img, int y0,
                         size_t ls, char *msg, size_t len)
{
	exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
	exr_attr_box2i_t dw;
	int32_t spc = 0;
	int inited = 0, err = OGM_OK;
	float *scratch = NULL;
	size_t w = (size_t)img->width;
	exr_result_t rv;

	exr_get_data_window(ctx, 0, &dw);
	if ((rv = exr_get_scanlines_per_chunk(ctx, 0, &spc)) !=
	            EXR_ERR_SUCCESS ||
	    spc <= 0)
		return lib_fail(path, s, rv, "cannot read chunk layout", msg,
		                len);
	/* first chunk touching row y0: chunks start at dw.min.y + k*spc */
	for (int64_t y = dw.min.y + (int64_t)(y0 / spc) * spc;
	     y < (int64_t)dw.min.y + y0 + img->height; y += spc) {
		exr_chunk_info_t ci;
		int64_t row, direct;
		rv = exr_read_scanline_chunk_info(ctx, 0, (int)y, &ci);
		if (rv != EXR_ERR_SUCCESS) {
			err = lib_fail(path, s, rv, "corrupt or truncated", msg,
			               len);
			break;
		}
		rv = inited ? exr_decoding_update(ctx, 0, &ci, &dec)
		            : exr_decoding_initialize(ctx, 0, &ci, &dec);
		if (rv != EXR_ERR_SUCCESS) {
			err = lib_fail(path, s, rv, "cannot decode", msg, len);
			break;
		}
		inited = 1;
		row = ci.start_y - dw.min.y - y0; /* chunk's first row in img */
		direct = row >= 0 && row + ci.height <= img->height;
		if (!direct && !scratch) {
			scratch = malloc((size_t)img->nch * (size_t)spc * w *
			                 sizeof(float));
			if (!scratch) {
				err = ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
				                     "%s: out of memory", path);
				break;
			}
		}
		for (int c = 0; c < dec.channel_count; c++) {
			exr_coding_channel_info_t *ch = &dec.channels[c];
			int k = find_channel(img, ch->channel_name);
			if (k < 0 || ci.height > spc) {
				ch->decode_to_ptr = NULL;
				continue;
			}
			ch->decode_to_ptr =
			        direct ? (uint8_t *)(img->planes[k] +
			                             (size_t)row * ls)
			               : (uint8_t *)(scratch +
			                             (size_t)k * (size_t)spc *
			                                     w);
			ch->user_pixel_stride = (int32_t)sizeof(float);
			ch->user_line_stride =
			        (int32_t)(sizeof(float) * (direct ? ls : w));
			ch->user_bytes_per_element = (int16_t)sizeof(float);
			ch->user_data_type = EXR_PIXEL_FLOAT;
		}
		rv = exr_decoding_choose_default_routines(ctx, 0, &dec);
		if (rv == EXR_ERR_SUCCESS)
			rv = exr_decoding_run(ctx, 0, &dec);
		if (rv != EXR_ERR_SUCCESS) {
			err = lib_fail(path, s, rv, "corrupt or truncated", msg,
			               len);
			break;
		}
		if (!direct) {
			for (int64_t r = 0; r < ci.height; r++) {
				int64_t dst = row + r;
				if (dst < 0 || dst >= img->height)
					continue;
				for (int k = 0; k < img->nch; k++)
					memcpy(img->planes[k] +
					               (size_t)dst * ls,
					       scratch + ((size_t)k *
					                          (size_t)spc +
					                  (size_t)r) *
					                         w,
					       w * sizeof(float));
			}
		}
	}
	free(scratch);
	if (inited)
		exr_decoding_destroy(ctx, &dec);
	return err;
}

/* Opens PATH for reading into *s and *ctx and reads its header into a
 * new shell *img. On failure everything is closed again. */
static int open_read(const char *path, struct ogm_digest *check,
                     struct stream *s, exr_context_t *ctx, struct ogm_exr **img,
                     char *msg, size_t len)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	struct stat st;
	exr_result_t rv;
	int err;

	memset(s, 0, sizeof(*s));
	s->check = check;
	*ctx = NULL;
	*img = NULL;
	s->fd = open(path, O_RDONLY | O_CLOEXEC);
	if (s->fd < 0)
		return ogm_errmsg_set(msg, len, errno_to_err(errno), "%s: %s",
		                      path, strerror(errno));
	if (fstat(s->fd, &st) == 0 && !S_ISREG(st.st_mode)) {
		close(s->fd);
		return ogm_errmsg_set(msg, len, OGM_ERR_IO,
		                      "%s: not a regular file", path);
	}
	/* A file of another size is refused before it is decoded. */
	if (check && (err = ogm_digest_check_size(
	                      check, path, (int64_t)st.st_size, msg, len))) {
		close(s->fd);
		return err;
	}
	init.error_handler_fn = on_lib_error;
	init.user_data = s;
	init.read_fn = stream_read;
	init.size_fn = stream_size;
	/* A truncated measurement must be an error, never patched up. */
	init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
	rv = exr_start_read(ctx, path, &init);
	if (rv != EXR_ERR_SUCCESS) {
		err = lib_fail(path, s, rv, "not a readable OpenEXR file", msg,
		               len);
		*ctx = NULL;
	} else {
		err = header_to_image(*ctx, path, s, img, msg, len);
	}
	if (err) {
		if (*ctx)
			exr_finish(ctx);
		close(s->fd);
	}
	return err;
}

static int read_common(const char *path, struct ogm_exr **out, int pixels,
                       int y0, int y1, struct ogm_digest *check, char *msg,
                       size_t len)
{
	struct stream s;
	exr_context_t ctx = NULL;
	struct ogm_exr *img = NULL;
	int err;

	*out = NULL;
	err = open_read(path, check, &s, &ctx, &img, msg, len);
	if (err)
		return err;
	if (!pixels)
		goto out;
	if (y1 >= 0) {
		if (y0 < 0 || y1 <= y0 || y1 > img->height) {
			err = ogm_errmsg_set(
			        msg, len, OGM_ERR_RANGE,
			        "%s: rows %d..%d outside the image (height "
			        "%d)",
			        path, y0, y1, img->height);
			goto out;
		}
		img->height = y1 - y0;
	} else {
		y0 = 0;
	}
	for (int i = 0; i < img->nch; i++) {
		img->planes[i] =
		        calloc((size_t)img->width * (size_t)img->height,
		               sizeof(float));
		if (!img->planes[i]) {
			err = ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
			                     "%s: out of memory", path);
			goto out;
		}
	}
	err = decode_pixels(ctx, path, &s, img, y0, (size_t)img->width, msg,
	                    len);
out:
	exr_finish(&ctx);
	close(s.fd);
	if (err) {
		ogm_exr_free(img);
		return err;
	}
	*out = img;
	return OGM_OK;
}

int ogm_exr_read(const char *path, struct ogm_exr **out, char *msg, size_t len)
{
	return read_common(path, out, 1, 0, -1, NULL, msg, len);
}

int ogm_exr_read_rows(const char *path, int y0, int y1, struct ogm_exr **out,
                      char *msg, size_t len)
{
	if (y1 < 0)
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "%s: bad row range", path);
	return read_common(path, out, 1, y0, y1, NULL, msg, len);
}

/* A file that is not the recorded one is told as such, not as the
 * decoding error its damage caused. */
static int as_mismatch(int err, const char *path, struct ogm_digest *check,
                       char *msg, size_t len)
{
	if (err && err != OGM_ERR_CRC && check) {
		char why[PATH_MAX + 128];
		if (ogm_digest_finish(check, path, why, sizeof(why)) ==
		    OGM_ERR_CRC)
			err = ogm_errmsg_set(msg, len, OGM_ERR_CRC, "%s", why);
	}
	return err;
}

int ogm_exr_read_checked(const char *path, int y0, int y1,
                         struct ogm_digest *check, struct ogm_exr **out,
                         char *msg, size_t len)
{
	int err;

	if (y1 < 0 && y0 != 0)
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "%s: bad row range", path);
	err = as_mismatch(read_common(path, out, 1, y0, y1, check, msg, len),
	                  path, check, msg, len);
	/* the whole file was read: the check is complete now */
	if (!err && check && y1 < 0 &&
	    (err = ogm_digest_finish(check, path, msg, len))) {
		ogm_exr_free(*out);
		*out = NULL;
	}
	return err;
}

int ogm_exr_read_header(const char *path, struct ogm_exr **out, char *msg,
                        size_t len)
{
	return read_common(path, out, 0, 0, -1, NULL, msg, len);
}

/* ---- a reader kept open across row ranges ---- */

struct ogm_exr_reader {
	struct stream s;
	exr_context_t ctx;
	struct ogm_exr *hdr;
	char *path;
};

int ogm_exr_reader_open(const char *path, struct ogm_digest *check,
                        struct ogm_exr_reader **out, char *msg, size_t len)
{
	struct ogm_exr_reader *r = calloc(1, sizeof(*r));
	int err;

	*out = NULL;
	if (!r || !(r->path = strdup(path))) {
		free(r);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "%s: out of memory", path);
	}
	err = as_mismatch(
	        open_read(path, check, &r->s, &r->ctx, &r->hdr, msg, len), path,
	        check, msg, len);
	if (err) {
		free(r->path);
		free(r);
		return err;
	}
	*out = r;
	return OGM_OK;
}

const struct ogm_exr *ogm_exr_reader_header(const struct ogm_exr_reader *r)
{
	return r->hdr;
}

int ogm_exr_reader_rows(struct ogm_exr_reader *r, int y0, int y1,
                        const char *const *names, int n, float *const *planes,
                        size_t line_stride, char *msg, size_t len)
{
	/* a view of the caller's planes: decode_pixels fills exactly the
	 * channels it names */
	struct ogm_exr view = {.width = r->hdr->width, .height = y1 - y0};
	int err;

	if (y0 < 0 || y1 <= y0 || y1 > r->hdr->height)
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "%s: rows %d..%d outside the image "
		                      "(height %d)",
		                      r->path, y0, y1, r->hdr->height);
	for (int i = 0; i < n; i++)
		if (find_channel(r->hdr, names[i]) < 0)
			return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                      "%s: no channel '%s'", r->path,
			                      names[i]);
	view.nch = n;
	view.names = (char **)names;
	view.planes = (float **)planes;
	r->s.libmsg[0] = 0;
	if (line_stride < (size_t)view.width)
		line_stride = (size_t)view.width;
	if (line_stride > INT32_MAX / sizeof(float))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: line stride too large", r->path);
	err = decode_pixels(r->ctx, r->path, &r->s, &view, y0, line_stride, msg,
	                    len);
	return as_mismatch(err, r->path, r->s.check, msg, len);
}

int ogm_exr_reader_lines_per_chunk(const struct ogm_exr_reader *r)
{
	int32_t spc = 0;

	if (exr_get_scanlines_per_chunk(r->ctx, 0, &spc) != EXR_ERR_SUCCESS ||
	    spc < 1)
		return 1;
	return spc;
}

void ogm_exr_reader_close(struct ogm_exr_reader *r)
{
	if (!r)
		return;
	exr_finish(&r->ctx);
	close(r->s.fd);
	ogm_exr_free(r->hdr);
	free(r->path);
	free(r);
}

/* ---- writing ---- */

static exr_result_t write_attrs(exr_context_t ctx, const struct ogm_exr *img)
{
	exr_result_t rv = EXR_ERR_SUCCESS;

	for (int i = 0; i < img->nattr && rv == EXR_ERR_SUCCESS; i++) {
		const struct attr *a = &img->attrs[i];
		switch (a->type) {
		case OGM_EXR_TYPE_STRING:
			rv = exr_attr_set_string(ctx, 0, a->name, a->u.s);
			break;
		case OGM_EXR_TYPE_FLOAT:
			rv = exr_attr_set_float(ctx, 0, a->name, a->u.f);
			break;
		case OGM_EXR_TYPE_INT:
			rv = exr_attr_set_int(ctx, 0, a->name, a->u.i);
			break;
		case OGM_EXR_TYPE_DOUBLE:
			rv = exr_attr_set_double(ctx, 0, a->name, a->u.d);
			break;
		case OGM_EXR_TYPE_V2F: {
			exr_attr_v2f_t v = {.x = a->u.v2[0], .y = a->u.v2[1]};
			rv = exr_attr_set_v2f(ctx, 0, a->name, &v);
			break;
		}
		case OGM_EXR_TYPE_FLOATVEC:
			rv = exr_attr_set_float_vector(ctx, 0, a->name,
			                               a->u.vec.n, a->u.vec.v);
			break;
		case OGM_EXR_TYPE_CHROMA: {
			exr_attr_chromaticities_t c;
			memcpy(&c, &a->u.chroma, sizeof(c));
			rv = exr_attr_set_chromaticities(ctx, 0, a->name, &c);
			break;
		}
		}
	}
	return rv;
}

/* OpenEXR's ZIP/ZIPS encoder (core library up to at least 3.4.7, upstream
 * issue #2306) writes the zlib stream when it is exactly as long as the raw
 * data; a reader then takes it for raw data and decodes garbage (NaNs in
 * our tests). The format rule is: if compression does not make a chunk
 * smaller, store it raw. We wrap the chosen compressor and enforce that
 * rule for every codec. */
struct compress_guard {
	exr_result_t (*orig)(exr_encode_pipeline_t *enc);
};

static exr_result_t guarded_compress(exr_encode_pipeline_t *enc)
{
	const struct compress_guard *g = enc->encoding_user_data;
	exr_result_t rv = g->orig(enc);

	if (rv != EXR_ERR_SUCCESS || enc->compressed_bytes < enc->packed_bytes)
		return rv;
	if (enc->compressed_buffer != enc->packed_buffer) {
		if (!enc->compressed_buffer ||
		    enc->compressed_alloc_size < enc->packed_bytes)
			return EXR_ERR_CORRUPT_CHUNK; /* refuse, never corrupt */
		memcpy(enc->compressed_buffer, enc->packed_buffer,
		       enc->packed_bytes);
	}
	enc->compressed_bytes = enc->packed_bytes;
	return EXR_ERR_SUCCESS;
}

/* Part 0's header (channels, attributes and codec of LIKE, size W x H)
 * into an opened write context. */
static exr_result_t put_header(exr_context_t ctx, const struct ogm_exr *like,
                               int w, int h)
{
	exr_result_t rv = exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, NULL);

	if (rv == EXR_ERR_SUCCESS)
		rv = exr_initialize_required_attr_simple(
		        ctx, 0, w, h, (exr_compression_t)like->compression);
	if (rv == EXR_ERR_SUCCESS && like->full_w) {
		exr_attr_box2i_t dw, disp;
		dw.min.x = like->ox;
		dw.min.y = like->oy;
		dw.max.x = like->ox + w - 1;
		dw.max.y = like->oy + h - 1;
		disp.min.x = disp.min.y = 0;
		disp.max.x = like->full_w - 1;
		disp.max.y = like->full_h - 1;
		rv = exr_set_data_window(ctx, 0, &dw);
		if (rv == EXR_ERR_SUCCESS)
			rv = exr_set_display_window(ctx, 0, &disp);
	}
	if (rv == EXR_ERR_SUCCESS)
		rv = exr_set_longname_support(ctx, 1);
	for (int i = 0; i < like->nch && rv == EXR_ERR_SUCCESS; i++)
		rv = exr_add_channel(ctx, 0, like->names[i], EXR_PIXEL_FLOAT,
		                     EXR_PERCEPTUALLY_LINEAR, 1, 1);
	if (rv == EXR_ERR_SUCCESS)
		rv = write_attrs(ctx, like);
	if (rv == EXR_ERR_SUCCESS)
		rv = exr_write_header(ctx);
	return rv;
}

/* Encodes the chunks starting at rows ya, ya + spc, ... < yb (ya a chunk
 * start) from PLANES (one per channel of LIKE, of width W; their row 0 is
 * file row y0). */
static int encode_chunks(exr_context_t ctx, const char *path,
                         const struct stream *s, const struct ogm_exr *like,
                         int w, const float *const *planes, int y0, int ya,
                         int yb, char *msg, size_t len)
{
	exr_encode_pipeline_t enc = {0};
	struct compress_guard guard = {NULL};
	int32_t spc = 0;
	int inited = 0, err = OGM_OK;
	exr_result_t rv = exr_get_scanlines_per_chunk(ctx, 0, &spc);

	if (rv != EXR_ERR_SUCCESS || spc <= 0)
		return lib_fail(path, s, rv, "cannot write header", msg, len);
	for (int y = ya; y < yb; y += spc) {
		exr_chunk_info_t ci;
		/* chunks are addressed in data window rows */
		rv = exr_write_scanline_chunk_info(ctx, 0, y + like->oy, &ci);
		if (rv == EXR_ERR_SUCCESS)
			rv = inited ? exr_encoding_update(ctx, 0, &ci, &enc)
			            : exr_encoding_initialize(ctx, 0, &ci,
			                                      &enc);
		if (rv != EXR_ERR_SUCCESS) {
			err = lib_fail(path, s, rv, "cannot encode", msg, len);
			break;
		}
		inited = 1;
		for (int c = 0; c < enc.channel_count; c++) {
			exr_coding_channel_info_t *ch = &enc.channels[c];
			int k = find_channel(like, ch->channel_name);
			ch->encode_from_ptr =
			        (const uint8_t *)(planes[k] +
			                          (size_t)(y - y0) * (size_t)w);
			ch->user_pixel_stride = (int32_t)sizeof(float);
			ch->user_line_stride = (int32_t)sizeof(float) * w;
			ch->user_bytes_per_element = (int16_t)sizeof(float);
			ch->user_data_type = EXR_PIXEL_FLOAT;
		}
		rv = exr_encoding_choose_default_routines(ctx, 0, &enc);
		if (rv == EXR_ERR_SUCCESS && enc.compress_fn &&
		    enc.compress_fn != guarded_compress) {
			guard.orig = enc.compress_fn;
			enc.compress_fn = guarded_compress;
			enc.encoding_user_data = &guard;
		}
		if (rv == EXR_ERR_SUCCESS)
			rv = exr_encoding_run(ctx, 0, &enc);
		if (rv != EXR_ERR_SUCCESS) {
			err = lib_fail(path, s, rv, "cannot encode", msg, len);
			break;
		}
	}
	if (inited)
		exr_encoding_destroy(ctx, &enc);
	return err;
}

/* Encodes the image into an opened write context. */
static int encode_image(exr_context_t ctx, const char *path,
                        const struct stream *s, const struct ogm_exr *img,
                        char *msg, size_t len)
{
	exr_result_t rv = put_header(ctx, img, img->width, img->height);

	if (rv != EXR_ERR_SUCCESS)
		return lib_fail(path, s, rv, "cannot write header", msg, len);
	return encode_chunks(ctx, path, s, img, img->width,
	                     (const float *const *)img->planes, 0, 0,
	                     img->height, msg, len);
}

/* fsync of the directory holding PATH, so the rename itself is durable. */
static void sync_dir(const char *path)
{
	char dir[PATH_MAX];
	const char *slash = strrchr(path, '/');
	int fd;

	if (!slash)
		snprintf(dir, sizeof(dir), ".");
	else if (slash == path)
		snprintf(dir, sizeof(dir), "/");
	else
		snprintf(dir, sizeof(dir), "%.*s", (int)(slash - path), path);
	if (!ogm_outdir_durable())
		return;
	fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (fd >= 0) {
		fsync(fd);
		close(fd);
	}
}

static int write_impl(const struct ogm_exr *img, const char *path, int sync,
                      char *msg, size_t len);

int ogm_exr_write(const struct ogm_exr *img, const char *path, char *msg,
                  size_t len)
{
	return write_impl(img, path, ogm_outdir_durable(), msg, len);
}

int ogm_exr_write_unsynced(const struct ogm_exr *img, const char *path,
                           char *msg, size_t len)
{
	return write_impl(img, path, 0, msg, len);
}

static int write_impl(const struct ogm_exr *img, const char *path, int sync,
                      char *msg, size_t len)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	struct stream s = {.fd = -1};
	exr_context_t ctx = NULL;
	char tmp[PATH_MAX];
	exr_result_t rv;
	int err;

	for (int i = 0; i < img->nch; i++)
		if (!img->planes[i])
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_INVAL,
			        "%s: image has no pixel data (header only)",
			        path);
	if (snprintf(tmp, sizeof(tmp), "%s.tmp.XXXXXX", path) >=
	    (int)sizeof(tmp))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: path too long", path);
	s.fd = mkostemp(tmp, O_CLOEXEC);
	if (s.fd < 0)
		return ogm_errmsg_set(msg, len, errno_to_err(errno),
		                      "%s: cannot create: %s", path,
		                      strerror(errno));
	fchmod(s.fd, 0644);
	init.error_handler_fn = on_lib_error;
	init.user_data = &s;
	init.write_fn = stream_write;
	rv = exr_start_write(&ctx, path, EXR_WRITE_FILE_DIRECTLY, &init);
	if (rv != EXR_ERR_SUCCESS) {
		err = lib_fail(path, &s, rv, "cannot start writing", msg, len);
		ctx = NULL;
	} else {
		err = encode_image(ctx, path, &s, img, msg, len);
	}
	if (ctx) {
		/* finish writes the chunk offset table */
		rv = exr_finish(&ctx);
		if (!err && rv != EXR_ERR_SUCCESS)
			err = lib_fail(path, &s, rv, "cannot finish", msg, len);
	}
	if (!err && !s.io_errno)
		stream_flush(&s);
	free(s.buf);
	if (!err && s.io_errno)
		err = ogm_errmsg_set(msg, len, errno_to_err(s.io_errno),
		                     "%s: %s", path, strerror(s.io_errno));
	if (!err && sync && fsync(s.fd) != 0)
		err = ogm_errmsg_set(msg, len, errno_to_err(errno),
		                     "%s: fsync: %s", path, strerror(errno));
	if (close(s.fd) != 0 && !err)
		err = ogm_errmsg_set(msg, len, errno_to_err(errno),
		                     "%s: close: %s", path, strerror(errno));
	if (!err && rename(tmp, path) != 0)
		err = ogm_errmsg_set(msg, len, errno_to_err(errno),
		                     "%s: rename: %s", path, strerror(errno));
	if (err) {
		unlink(tmp);
		return err;
	}
	if (sync)
		sync_dir(path);
	return OGM_OK;
}

/* ---- a writer that appends chunks in increasing y ---- */

struct ogm_exr_writer {
	struct stream s;
	exr_context_t ctx;
	struct ogm_exr *names; /* header-only: the channels, in LIKE's order */
	int w, h, y, spc;
	/* one allocation holds both (thousands of writers are open at a
	 * time: two PATH_MAX arrays were 8 KiB of each one's 14) */
	char *path, *tmp;
};

static void writer_free(struct ogm_exr_writer *wr, int unlink_tmp)
{
	if (wr->ctx)
		exr_finish(&wr->ctx);
	if (wr->s.fd >= 0)
		close(wr->s.fd);
	if (unlink_tmp)
		unlink(wr->tmp);
	free(wr->s.buf);
	ogm_exr_free(wr->names);
	free(wr->path);
	free(wr);
}

static int writer_start(struct ogm_exr_writer *wr, const struct ogm_exr *like,
                        char *msg, size_t len)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	exr_result_t rv;
	int32_t spc = 0;

	wr->s.fd = mkostemp(wr->tmp, O_CLOEXEC);
	if (wr->s.fd < 0)
		return ogm_errmsg_set(msg, len, errno_to_err(errno),
		                      "%s: cannot create: %s", wr->path,
		                      strerror(errno));
	fchmod(wr->s.fd, 0644);
	wr->s.incremental = 1;
	init.error_handler_fn = on_lib_error;
	init.user_data = &wr->s;
	init.write_fn = stream_write;
	rv = exr_start_write(&wr->ctx, wr->path, EXR_WRITE_FILE_DIRECTLY,
	                     &init);
	if (rv != EXR_ERR_SUCCESS) {
		wr->ctx = NULL;
		return lib_fail(wr->path, &wr->s, rv, "cannot start writing",
		                msg, len);
	}
	rv = put_header(wr->ctx, like, wr->w, wr->h);
	if (rv == EXR_ERR_SUCCESS)
		rv = exr_get_scanlines_per_chunk(wr->ctx, 0, &spc);
	if (rv != EXR_ERR_SUCCESS || spc <= 0 || stream_pflush(&wr->s))
		return lib_fail(wr->path, &wr->s, rv, "cannot write header",
		                msg, len);
	/* the header's batch buffer (64 KiB, a few hundred bytes used)
	 * goes back now, not at the first rows: held by every open writer
	 * it was most of their memory */
	free(wr->s.buf);
	wr->s.buf = NULL;
	wr->s.cap = 0;
	wr->spc = spc;
	return OGM_OK;
}

int ogm_exr_writer_open(const char *path, int width, int height,
                        const struct ogm_exr *like, struct ogm_exr_writer **out,
                        char *msg, size_t len)
{
	struct ogm_exr_writer *wr = calloc(1, sizeof(*wr));
	int err = OGM_OK;
	size_t plen;

	*out = NULL;
	if (!wr)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "%s: out of memory", path);
	wr->s.fd = -1;
	wr->w = width;
	wr->h = height;
	plen = strlen(path);
	if (plen + sizeof(".tmp.XXXXXX") > PATH_MAX) {
		free(wr);
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: path too long", path);
	}
	if (!(wr->path = malloc(2 * plen + sizeof(".tmp.XXXXXX") + 1))) {
		free(wr);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "%s: out of memory", path);
	}
	wr->tmp = wr->path + plen + 1;
	memcpy(wr->path, path, plen + 1);
	memcpy(wr->tmp, path, plen);
	memcpy(wr->tmp + plen, ".tmp.XXXXXX", sizeof(".tmp.XXXXXX"));
	if (width <= 0 || height <= 0)
		err = ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                     "%s: bad size %dx%d", path, width, height);
	if (!err && !(wr->names = shell(1, 1, msg, len)))
		err = OGM_ERR_NOMEM;
	for (int i = 0; !err && i < like->nch; i++)
		err = push_channel(wr->names, like->names[i], 0, msg, len);
	if (err) {
		writer_free(wr, 0);
		return err;
	}
	err = writer_start(wr, like, msg, len);
	if (err) {
		writer_free(wr, wr->s.fd >= 0);
		return err;
	}
	*out = wr;
	return OGM_OK;
}

int ogm_exr_writer_lines_per_chunk(const struct ogm_exr_writer *wr)
{
	return wr->spc;
}

int ogm_exr_writer_rows(struct ogm_exr_writer *wr, int n,
                        const float *const *planes, char *msg, size_t len)
{
	int err;

	if (n <= 0 || n > wr->h - wr->y || (n % wr->spc && wr->y + n != wr->h))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: %d rows at row %d (height %d, %d "
		                      "rows per chunk)",
		                      wr->path, n, wr->y, wr->h, wr->spc);
	wr->s.libmsg[0] = 0;
	/* room for the batch at its raw size (what guarded_compress allows
	 * at most) and the chunk headers: no realloc copies */
	wr->s.cap = (size_t)n * (size_t)wr->w * (size_t)wr->names->nch *
	                    sizeof(float) +
	            ((size_t)n / (size_t)wr->spc + 2) * 16;
	free(wr->s.buf); /* the header's, empty since flushed */
	if (!(wr->s.buf = malloc(wr->s.cap)))
		wr->s.cap = 0;
	err = encode_chunks(wr->ctx, wr->path, &wr->s, wr->names, wr->w, planes,
	                    wr->y, wr->y, wr->y + n, msg, len);
	if (!err && stream_pflush(&wr->s))
		err = lib_fail(wr->path, &wr->s, EXR_ERR_WRITE_IO, "write", msg,
		               len);
	/* the batch's memory goes back: thousands of writers are open */
	free(wr->s.buf);
	wr->s.buf = NULL;
	wr->s.cap = 0;
	if (!err)
		wr->y += n;
	return err;
}

int ogm_exr_writer_close(struct ogm_exr_writer *wr, char *msg, size_t len)
{
	exr_result_t rv;
	int err = OGM_OK;

	if (wr->y != wr->h)
		err = ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                     "%s: %d of %d rows written", wr->path,
		                     wr->y, wr->h);
	/* finish writes the chunk offset table */
	rv = exr_finish(&wr->ctx);
	wr->ctx = NULL;
	if (!err && (rv != EXR_ERR_SUCCESS || stream_pflush(&wr->s)))
		err = lib_fail(wr->path, &wr->s, rv, "cannot finish", msg, len);
	if (close(wr->s.fd) != 0 && !err)
		err = ogm_errmsg_set(msg, len, errno_to_err(errno),
		                     "%s: close: %s", wr->path,
		                     strerror(errno));
	wr->s.fd = -1;
	if (!err && rename(wr->tmp, wr->path) != 0)
		err = ogm_errmsg_set(msg, len, errno_to_err(errno),
		                     "%s: rename: %s", wr->path,
		                     strerror(errno));
	writer_free(wr, err != OGM_OK);
	return err;
}

void ogm_exr_writer_abort(struct ogm_exr_writer *wr)
{
	if (wr)
		writer_free(wr, 1);
}

/* ---- checks ---- */

int ogm_exr_check_layout(const struct ogm_exr *img, const char *what, int width,
                         int height, const char *const *names, int n, char *msg,
                         size_t len)
{
	if ((width > 0 && img->width != width) ||
	    (height > 0 && img->height != height))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: image is %dx%d, expected %dx%d",
		                      what, img->width, img->height,
		                      width > 0 ? width : img->width,
		                      height > 0 ? height : img->height);
	for (int i = 0; i < n; i++)
		if (find_channel(img, names[i]) < 0)
			return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                      "%s: no channel '%s'", what,
			                      names[i]);
	return OGM_OK;
}

int ogm_exr_check_finite(const struct ogm_exr *img, const char *what, char *msg,
                         size_t len)
{
	size_t np = (size_t)img->width * (size_t)img->height;

	for (int c = 0; c < img->nch; c++) {
		const float *p = img->planes[c];
		if (!p)
			continue;
		for (size_t i = 0; i < np; i++)
			if (!isfinite(p[i]))
				return ogm_errmsg_set(
				        msg, len, OGM_ERR_RANGE,
				        "%s: %s pixel in channel '%s' at "
				        "x=%zu y=%zu",
				        what, isnan(p[i]) ? "NaN" : "infinite",
				        img->names[c], i % (size_t)img->width,
				        i / (size_t)img->width);
	}
	return OGM_OK;
}
