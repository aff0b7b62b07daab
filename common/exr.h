/* exr.h - float32 OpenEXR images: read, write, attributes
 *
 * The one place the project touches OpenEXR (the 3.1 core C API). An image
 * is an opaque handle holding W x H float32 planes, one per named channel
 * ("R", "G", "B", "Y", "mask", ...), plus a list of header attributes
 * (string, float, int, v2f, float vector, chromaticities).
 *
 * Measurement data is never written lossy: the compression is ZIP by
 * default and only the lossless codecs (none, RLE, ZIPS, ZIP, PIZ) can be
 * chosen. Files are always written as float32 scanline images.
 *
 * Writes are atomic: the file is written under a temporary name in the
 * same directory, fsync'ed, then renamed over PATH, so a reader never sees
 * a half-written file and a crash leaves the old file (or none).
 *
 * Errors: every function that can fail takes `char *msg, size_t len` last
 * and returns OGM_OK (0) or a negative enum ogm_err (ogm_exr_new: NULL);
 * on failure it leaves a one-line message naming the file and the cause in
 * msg (len bytes, cut if longer; msg NULL or len 0: no text), with
 * OpenEXR's own explanation where the library gave one. The codes are:
 *   OGM_ERR_NOT_FOUND  file does not exist
 *   OGM_ERR_IO         cannot open/read/write (permission, disk full, ...)
 *   OGM_ERR_FORMAT     not an EXR, corrupt or truncated, unsupported layout
 *                      (tiled, deep, multi-part, subsampled), wrong size or
 *                      missing channel (ogm_exr_check_layout)
 *   OGM_ERR_RANGE      a NaN or infinite pixel (ogm_exr_check_finite)
 *   OGM_ERR_CRC        not the file a check expects (ogm_exr_read_checked)
 *   OGM_ERR_INVAL      bad argument (unknown channel, lossy compression)
 *   OGM_ERR_NOMEM      out of memory
 *
 * Thread safety: distinct handles may be used from distinct threads at
 * once (the reader pool of `ogm separate` does this); one handle is not
 * locked.
 */
#ifndef OGM_EXR_H
#define OGM_EXR_H

#include <stddef.h>

struct ogm_exr;
struct ogm_digest; /* common/digest.h */

/* Lossless codecs only; values are OpenEXR's. */
enum ogm_exr_compression {
	OGM_EXR_NONE = 0,
	OGM_EXR_RLE = 1,
	OGM_EXR_ZIPS = 2,
	OGM_EXR_ZIP = 3, /* default */
	OGM_EXR_PIZ = 4,
};

/* Attribute kinds an image carries (others in a file are skipped). */
enum ogm_exr_attr_type {
	OGM_EXR_TYPE_STRING,
	OGM_EXR_TYPE_FLOAT,
	OGM_EXR_TYPE_INT,
	OGM_EXR_TYPE_V2F,
	OGM_EXR_TYPE_FLOATVEC,
	OGM_EXR_TYPE_CHROMA,
	OGM_EXR_TYPE_DOUBLE,
};

/* CIE xy of the primaries and white point (the "chromaticities" attr). */
struct ogm_exr_chroma {
	float red_x, red_y;     /* red primary */
	float green_x, green_y; /* green primary */
	float blue_x, blue_y;   /* blue primary */
	float white_x, white_y; /* white point */
};

/* ITU-R BT.709 / sRGB primaries with D65 white: what the rig's cameras
 * are assumed to deliver after the camera's colour matrix. */
extern const struct ogm_exr_chroma ogm_exr_chroma_rec709;

/* Standard attribute names used across the project (docs/formats.md). */
#define OGM_EXR_ATTR_LIGHT_DIR "ogm:lightDirection" /* v2f (theta,phi) deg */
#define OGM_EXR_ATTR_EXPOSURES "ogm:exposures"      /* floatvector, s */
#define OGM_EXR_ATTR_UNITS "ogm:units"              /* string */
#define OGM_EXR_ATTR_QUANTITY "ogm:quantity"        /* string */
#define OGM_EXR_ATTR_SOFTWARE "ogm:software"        /* string */
#define OGM_EXR_ATTR_CHROMA "chromaticities"        /* chromaticities */
/* Capture datasets' images (host/acquire/): */
#define OGM_EXR_ATTR_PASS "ogm:pass"         /* string */
#define OGM_EXR_ATTR_EXPOSURE "ogm:exposure" /* float, s (one frame) */
#define OGM_EXR_ATTR_POLARIZER "ogm:lightPolarizerDeg" /* float, deg */
#define OGM_EXR_ATTR_ANALYZER "ogm:analyzerIn"         /* int, 0 or 1 */
/* Kept brackets (raw/<pass>/, host/radiometry/bracketfile.h): the merge's
 * model as doubles, and one string of metadata per frame. */
#define OGM_EXR_ATTR_GAIN_E "ogm:gainEPerDn"             /* double */
#define OGM_EXR_ATTR_READ_NOISE "ogm:readNoiseDn"        /* double */
#define OGM_EXR_ATTR_BLACK "ogm:blackLevelDn"            /* double */
#define OGM_EXR_ATTR_WHITE "ogm:whiteLevelDn"            /* double */
#define OGM_EXR_ATTR_FULL_WELL "ogm:fullWellE"           /* double, 0 ? */
#define OGM_EXR_ATTR_DARK_CURRENT "ogm:darkCurrentEPerS" /* double */
#define OGM_EXR_ATTR_BIT_DEPTH "ogm:bitDepth"            /* int */
#define OGM_EXR_ATTR_MEASURED "ogm:sensorMeasured"       /* int, 0 or 1 */
#define OGM_EXR_ATTR_SAT_MARGIN "ogm:saturationMargin"   /* double */
#define OGM_EXR_ATTR_ITERATIONS "ogm:mergeIterations"    /* int */
#define OGM_EXR_ATTR_MIN_SNR "ogm:minSnr"                /* double, 0 off */
#define OGM_EXR_ATTR_DARK_FRAMES "ogm:darkFrames"        /* int */
#define OGM_EXR_ATTR_CAMERA_GAIN "ogm:cameraGain"        /* double */
#define OGM_EXR_ATTR_MERGE "ogm:merge"   /* string: linear, response */
#define OGM_EXR_ATTR_FRAMES "ogm:frames" /* int, frames (layers f00..) */
/* "ogm:frame00" .. : "exposure_us=2500 reported=1 seq=7 ..." */
/* `ogm snap`'s frame (besides ogm:exposure, expTime, the sensor model's
 * black and white level, ogm:bitDepth and ogm:cameraGain above): */
#define OGM_EXR_ATTR_EXPOSURE_REPORTED "ogm:exposureReported" /* int */
#define OGM_EXR_ATTR_ENCODING "ogm:encoding"        /* linear, nonlinear */
#define OGM_EXR_ATTR_CAMERA "ogm:camera"            /* string: its URI */
#define OGM_EXR_ATTR_CAMERA_MODEL "ogm:cameraModel" /* string */
#define OGM_EXR_ATTR_PIXEL_FORMAT "ogm:pixelFormat" /* string */
#define OGM_EXR_ATTR_TEMPERATURE "ogm:temperatureC" /* float */
#define OGM_EXR_ATTR_FRAME_PREFIX "ogm:frame"
/* OpenEXR's standard attributes, where they mean something. No capDate:
 * a measurement's image is a function of the measurement only (a resumed
 * dataset is bit-identical to an uninterrupted one); when it was taken is
 * the manifest's "utc". */
#define OGM_EXR_ATTR_EXPTIME "expTime"   /* float, s: a single exposure */
#define OGM_EXR_ATTR_OWNER "owner"       /* string: the plan's owner */
#define OGM_EXR_ATTR_COMMENTS "comments" /* string: the plan's comments */

/* A new image with all-zero planes for the given channels (n names, each
 * 1..255 bytes, no duplicates), ZIP compression and no attributes; NULL if
 * out of memory or an argument is bad (the reason in msg). Free with
 * ogm_exr_free. */
struct ogm_exr *ogm_exr_new(int width, int height, const char *const *names,
                            int n, char *msg, size_t len);
/* Convenience: ogm_exr_new with channels R, G, B. */
struct ogm_exr *ogm_exr_new_rgb(int width, int height, char *msg, size_t len);
/* Frees the image, its planes and attributes; NULL is a no-op. */
void ogm_exr_free(struct ogm_exr *img);

int ogm_exr_width(const struct ogm_exr *img);
int ogm_exr_height(const struct ogm_exr *img);
int ogm_exr_channel_count(const struct ogm_exr *img);
/* Channel i's name (0 <= i < count), owned by the image. In a read image
 * the order is the file's (alphabetical); in a new one the given order. */
const char *ogm_exr_channel_name(const struct ogm_exr *img, int i);
/* The plane of a channel: width*height floats, row-major, owned by the
 * image and valid until ogm_exr_free; NULL if there is no such channel or
 * the image was opened header-only. */
float *ogm_exr_plane(struct ogm_exr *img, const char *name);
const float *ogm_exr_plane_const(const struct ogm_exr *img, const char *name);
/* Adds a zero-filled channel; OGM_ERR_EXISTS if it exists. */
int ogm_exr_add_channel(struct ogm_exr *img, const char *name, char *msg,
                        size_t len);

/* Compression used by ogm_exr_write; OGM_ERR_INVAL for anything lossy. */
int ogm_exr_set_compression(struct ogm_exr *img, enum ogm_exr_compression c,
                            char *msg, size_t len);

/* "none", "rle", "zips", "zip", "piz" <-> the codec; parse fails with
 * OGM_ERR_INVAL (the message lists the codecs) for any other name. */
const char *ogm_exr_compression_name(enum ogm_exr_compression c);
/* Scanlines per chunk of the codec: 1 (none, RLE, ZIPS), 16 (ZIP), 32
 * (PIZ). */
int ogm_exr_compression_lines(enum ogm_exr_compression c);
int ogm_exr_compression_parse(const char *name, enum ogm_exr_compression *c,
                              char *msg, size_t len);

/* Attributes: setting an existing name replaces it. Names must not be one
 * of EXR's required header attributes (channels, compression, dataWindow,
 * displayWindow, lineOrder, pixelAspectRatio, screenWindowCenter,
 * screenWindowWidth) -> OGM_ERR_INVAL. Strings are copied. */
int ogm_exr_set_string(struct ogm_exr *img, const char *name, const char *value,
                       char *msg, size_t len);
int ogm_exr_set_float(struct ogm_exr *img, const char *name, float value,
                      char *msg, size_t len);
int ogm_exr_set_int(struct ogm_exr *img, const char *name, int value, char *msg,
                    size_t len);
/* Where the image sits in a larger frame (a camera ROI on its sensor):
 * written as the data window (x, y)-(x + w - 1, y + h - 1) inside a
 * display window (0, 0)-(full_w - 1, full_h - 1), EXR's own way; read
 * back from a file whose data window does not start at 0, 0. Pixels are
 * addressed from the image's corner either way. OGM_ERR_INVAL when it
 * does not fit. ogm_exr_window: x, y 0 and the image's size for an
 * image without one. */
int ogm_exr_set_window(struct ogm_exr *img, int x, int y, int full_w,
                       int full_h, char *msg, size_t len);
void ogm_exr_window(const struct ogm_exr *img, int *x, int *y, int *full_w,
                    int *full_h);
/* A double: for values a float would round (a sensor model that must
 * give a re-merge the very numbers of the first). */
int ogm_exr_set_double(struct ogm_exr *img, const char *name, double value,
                       char *msg, size_t len);
int ogm_exr_set_v2f(struct ogm_exr *img, const char *name, float x, float y,
                    char *msg, size_t len);
int ogm_exr_set_floatvec(struct ogm_exr *img, const char *name, const float *v,
                         int n, char *msg, size_t len);
int ogm_exr_set_chroma(struct ogm_exr *img, const struct ogm_exr_chroma *c,
                       char *msg, size_t len);
/* Sets the project's standard attributes in one go: light direction (none
 * when theta_deg is NaN: an image of no one direction), units (e.g.
 * "reflectance factor"), the Rec.709 chromaticities and the software
 * version string. */
int ogm_exr_set_standard(struct ogm_exr *img, double theta_deg, double phi_deg,
                         const char *units, char *msg, size_t len);

/* Getters: OGM_ERR_NOT_FOUND if absent, OGM_ERR_FORMAT if present with
 * another type. Returned pointers are owned by the image. */
int ogm_exr_get_string(const struct ogm_exr *img, const char *name,
                       const char **value, char *msg, size_t len);
int ogm_exr_get_float(const struct ogm_exr *img, const char *name, float *value,
                      char *msg, size_t len);
int ogm_exr_get_int(const struct ogm_exr *img, const char *name, int *value,
                    char *msg, size_t len);
int ogm_exr_get_double(const struct ogm_exr *img, const char *name,
                       double *value, char *msg, size_t len);
int ogm_exr_get_v2f(const struct ogm_exr *img, const char *name, float *x,
                    float *y, char *msg, size_t len);
int ogm_exr_get_floatvec(const struct ogm_exr *img, const char *name,
                         const float **v, int *n, char *msg, size_t len);
int ogm_exr_get_chroma(const struct ogm_exr *img, struct ogm_exr_chroma *c,
                       char *msg, size_t len);

/* Reads PATH (a single-part scanline EXR; half, float and uint channels
 * are converted to float32) into a new image in *out (caller frees). */
int ogm_exr_read(const char *path, struct ogm_exr **out, char *msg, size_t len);
/* Reads only the rows y0 <= y < y1 (0 = the data window's top): decodes
 * just the chunks holding them. The image is width x (y1 - y0); its row 0
 * is file row y0. OGM_ERR_RANGE if the range is empty or outside. */
int ogm_exr_read_rows(const char *path, int y0, int y1, struct ogm_exr **out,
                      char *msg, size_t len);
/* Reads rows [y0, y1) like ogm_exr_read_rows (y0 = 0, y1 < 0: the whole
 * image, like ogm_exr_read) while CHECK (common/digest.h; NULL: none) is
 * fed every byte the decoder reads. A file whose size is not CHECK's is
 * refused before decoding (OGM_ERR_CRC). A whole-image read finishes the
 * check itself: an image is returned only if the file matched. After a
 * read of rows the SHA-256 is known only after ogm_digest_finish, which
 * the caller calls once it has read what it needs (only the bytes not
 * read yet are then read). */
int ogm_exr_read_checked(const char *path, int y0, int y1,
                         struct ogm_digest *check, struct ogm_exr **out,
                         char *msg, size_t len);
/* Reads only the header (size, channel names, attributes): the planes are
 * NULL. Cheap; used to validate a whole dataset before any work. */
int ogm_exr_read_header(const char *path, struct ogm_exr **out, char *msg,
                        size_t len);
/* Writes the image atomically to PATH as float32 (see top). */
int ogm_exr_write(const struct ogm_exr *img, const char *path, char *msg,
                  size_t len);
/* The same without the fsyncs (still temp + rename): for files inside a
 * directory that is itself synced and renamed into place afterwards
 * (ogm_outdir_commit), where one syncfs replaces thousands of fsyncs. */
int ogm_exr_write_unsynced(const struct ogm_exr *img, const char *path,
                           char *msg, size_t len);

/* A reader kept open across row ranges: the header and offset table are
 * read once, and rows [y0, y1) of successive calls decode only the chunks
 * holding them, so reading a file band by band in increasing y reads each
 * byte once. CHECK (NULL: none) is fed every byte read, as by
 * ogm_exr_read_checked (size checked at open; the caller finishes it after
 * the last band). A decoding failure of a file that is not CHECK's is
 * reported as OGM_ERR_CRC. One reader is used by one thread at a time. */
struct ogm_exr_reader;
int ogm_exr_reader_open(const char *path, struct ogm_digest *check,
                        struct ogm_exr_reader **out, char *msg, size_t len);
/* The file's header (size, channels, attributes; planes NULL), owned by
 * the reader. */
const struct ogm_exr *ogm_exr_reader_header(const struct ogm_exr_reader *r);
/* Decodes rows [y0, y1) of the channels names[0..n-1] (converted to
 * float32) into planes[i]: row y0 + r at planes[i] + r * line_stride
 * (0 or less than the width: the width, i.e. contiguous planes).
 * OGM_ERR_RANGE for rows outside the image, OGM_ERR_FORMAT for a missing
 * channel or a corrupt chunk. */
int ogm_exr_reader_rows(struct ogm_exr_reader *r, int y0, int y1,
                        const char *const *names, int n, float *const *planes,
                        size_t line_stride, char *msg, size_t len);
/* Rows per chunk of the file (a band of a multiple of it, starting at
 * one, decodes no chunk twice). */
int ogm_exr_reader_lines_per_chunk(const struct ogm_exr_reader *r);
/* Closes the file; NULL is a no-op. */
void ogm_exr_reader_close(struct ogm_exr_reader *r);

/* A writer that appends scanline chunks in increasing y, so an image is
 * written band by band without being held whole. The file has LIKE's
 * channels (in LIKE's order), attributes and codec and is WIDTH x HEIGHT;
 * it is written as PATH.tmp.XXXXXX, renamed to PATH by a successful
 * ogm_exr_writer_close (without fsync: for files inside a directory that
 * ogm_outdir_commit syncs) and removed by ogm_exr_writer_abort or a failed
 * close. A writer holds one batch of encoded chunks at a time. */
struct ogm_exr_writer;
int ogm_exr_writer_open(const char *path, int width, int height,
                        const struct ogm_exr *like, struct ogm_exr_writer **out,
                        char *msg, size_t len);
/* Rows per chunk of the codec (1 none/RLE/ZIPS, 16 ZIP, 32 PIZ): every
 * batch but the last must be a multiple of it. */
int ogm_exr_writer_lines_per_chunk(const struct ogm_exr_writer *w);
/* Appends the next N rows: planes[i] (channel i of LIKE's order) holds
 * width x N floats. OGM_ERR_INVAL for a batch that is not whole chunks
 * (the last excepted) or goes past the height. */
int ogm_exr_writer_rows(struct ogm_exr_writer *w, int n,
                        const float *const *planes, char *msg, size_t len);
/* OGM_ERR_INVAL unless every row was written; writes the offset table,
 * closes and renames; frees W in any case. */
int ogm_exr_writer_close(struct ogm_exr_writer *w, char *msg, size_t len);
/* Closes and removes the partial file; NULL is a no-op. */
void ogm_exr_writer_abort(struct ogm_exr_writer *w);

/* OGM_ERR_FORMAT unless the image is width x height (either <= 0 means
 * "any") and has every channel in names[0..n-1]; the message says what
 * differs. WHAT names the file in the message. */
int ogm_exr_check_layout(const struct ogm_exr *img, const char *what, int width,
                         int height, const char *const *names, int n, char *msg,
                         size_t len);
/* OGM_ERR_RANGE at the first NaN or infinite value (the message gives the
 * channel and pixel x, y). WHAT names the file in the message. */
int ogm_exr_check_finite(const struct ogm_exr *img, const char *what, char *msg,
                         size_t len);

#endif /* OGM_EXR_H */
