/* test_exr.c - host/exr: round trip, attributes, atomic write, bad input,
 * the kept-open reader and the incremental writer (our code on OpenEXR) */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <dirent.h>

#include "common/exr.h"
#include "ogm_err.h"

static char msg[512]; /* the last failure's reason */
#define CHECK_DETAIL msg
#include "../check.h"

static char dir[256];

static const char *path_in(const char *name)
{
	static char p[512];
	snprintf(p, sizeof(p), "%s/%s", dir, name);
	return p;
}

static int count_files(void)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	int n = 0;

	while ((e = readdir(d)))
		if (e->d_name[0] != '.')
			n++;
	closedir(d);
	return n;
}

static void fill(struct ogm_exr *img, unsigned seed)
{
	int np = ogm_exr_width(img) * ogm_exr_height(img);
	for (int c = 0; c < ogm_exr_channel_count(img); c++) {
		float *p = ogm_exr_plane(img, ogm_exr_channel_name(img, c));
		for (int i = 0; i < np; i++) {
			seed = seed * 1103515245u + 12345u;
			/* spread over many magnitudes, incl. negatives */
			p[i] = ((float)(seed >> 8) / 16777216.0f - 0.25f) *
			       powf(10.0f, (float)(int)(seed % 7) - 3.0f);
		}
	}
}

/* Pixels and attributes survive a write + read bit-exactly, for every
 * lossless codec and a size that is not a multiple of the chunk height. */
static void test_round_trip(void)
{
	static const char *const names[] = {"R", "G", "B", "mask"};
	static const enum ogm_exr_compression codecs[] = {
	        OGM_EXR_NONE, OGM_EXR_RLE, OGM_EXR_ZIPS, OGM_EXR_ZIP,
	        OGM_EXR_PIZ};
	const float exps[3] = {0.0025f, 0.02f, 0.125f};

	for (size_t k = 0; k < sizeof(codecs) / sizeof(*codecs); k++) {
		struct ogm_exr *img = ogm_exr_new(37, 21, names, 4, msg,
		                                  sizeof(msg)),
		               *back;
		const char *s;
		float x, y, f;
		const float *v;
		int n, iv;
		struct ogm_exr_chroma ch;

		CHECK(img != NULL);
		fill(img, (unsigned)k + 1);
		CHECK_EQ(ogm_exr_set_compression(img, codecs[k], msg,
		                                 sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(ogm_exr_set_standard(img, 15, 180,
		                              "reflectance factor", msg,
		                              sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(ogm_exr_set_floatvec(img, OGM_EXR_ATTR_EXPOSURES, exps,
		                              3, msg, sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(ogm_exr_set_float(img, "ogm:gain", 1.5f, msg,
		                           sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(
		        ogm_exr_set_int(img, "ogm:index", 42, msg, sizeof(msg)),
		        OGM_OK);
		CHECK_EQ(ogm_exr_set_string(img, "ogm:pass", "crossed", msg,
		                            sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(ogm_exr_set_string(img, "ogm:pass", "parallel", msg,
		                            sizeof(msg)),
		         OGM_OK); /* replaces */
		CHECK_EQ(
		        ogm_exr_write(img, path_in("rt.exr"), msg, sizeof(msg)),
		        OGM_OK);

		CHECK_EQ(ogm_exr_read(path_in("rt.exr"), &back, msg,
		                      sizeof(msg)),
		         OGM_OK);
		if (!back) {
			ogm_exr_free(img);
			continue;
		}
		CHECK_EQ(ogm_exr_width(back), 37);
		CHECK_EQ(ogm_exr_height(back), 21);
		CHECK_EQ(ogm_exr_channel_count(back), 4);
		for (int c = 0; c < 4; c++) {
			const float *a = ogm_exr_plane(img, names[c]);
			const float *b = ogm_exr_plane(back, names[c]);
			CHECK(b != NULL);
			if (b)
				CHECK(memcmp(a, b, 37 * 21 * sizeof(float)) ==
				      0);
		}
		CHECK_EQ(ogm_exr_get_v2f(back, OGM_EXR_ATTR_LIGHT_DIR, &x, &y,
		                         msg, sizeof(msg)),
		         OGM_OK);
		CHECK(x == 15.0f && y == 180.0f);
		CHECK_EQ(ogm_exr_get_string(back, OGM_EXR_ATTR_UNITS, &s, msg,
		                            sizeof(msg)),
		         OGM_OK);
		CHECK(!strcmp(s, "reflectance factor"));
		CHECK_EQ(ogm_exr_get_string(back, "ogm:pass", &s, msg,
		                            sizeof(msg)),
		         OGM_OK);
		CHECK(!strcmp(s, "parallel"));
		CHECK_EQ(ogm_exr_get_floatvec(back, OGM_EXR_ATTR_EXPOSURES, &v,
		                              &n, msg, sizeof(msg)),
		         OGM_OK);
		CHECK(n == 3 && v[0] == exps[0] && v[2] == exps[2]);
		CHECK_EQ(ogm_exr_get_float(back, "ogm:gain", &f, msg,
		                           sizeof(msg)),
		         OGM_OK);
		CHECK(f == 1.5f);
		CHECK_EQ(ogm_exr_get_int(back, "ogm:index", &iv, msg,
		                         sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(iv, 42);
		CHECK_EQ(ogm_exr_get_chroma(back, &ch, msg, sizeof(msg)),
		         OGM_OK);
		CHECK(ch.white_x == ogm_exr_chroma_rec709.white_x &&
		      ch.red_y == ogm_exr_chroma_rec709.red_y);
		CHECK_EQ(ogm_exr_get_float(back, "ogm:pass", &f, msg,
		                           sizeof(msg)),
		         OGM_ERR_FORMAT);
		CHECK_EQ(ogm_exr_get_float(back, "nope", &f, msg, sizeof(msg)),
		         OGM_ERR_NOT_FOUND);
		ogm_exr_free(back);
		ogm_exr_free(img);
	}
	CHECK_EQ(count_files(), 1); /* no temp files left behind */
}

static void test_header_and_checks(void)
{
	static const char *const rgb[] = {"R", "G", "B"};
	static const char *const y[] = {"Y"};
	struct ogm_exr *img = ogm_exr_new_rgb(8, 4, msg, sizeof(msg)), *h;

	CHECK_EQ(ogm_exr_write(img, path_in("h.exr"), msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(ogm_exr_read_header(path_in("h.exr"), &h, msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(ogm_exr_width(h), 8);
	CHECK(ogm_exr_plane(h, "R") == NULL); /* header only */
	CHECK_EQ(ogm_exr_check_layout(h, "h", 8, 4, rgb, 3, msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(ogm_exr_check_layout(h, "h", 8, 5, rgb, 3, msg, sizeof(msg)),
	         OGM_ERR_FORMAT);
	CHECK(strstr(msg, "8x4") != NULL);
	CHECK_EQ(ogm_exr_check_layout(h, "h", 0, 0, y, 1, msg, sizeof(msg)),
	         OGM_ERR_FORMAT);
	CHECK(strstr(msg, "'Y'") != NULL);
	CHECK_EQ(ogm_exr_write(h, path_in("h2.exr"), msg, sizeof(msg)),
	         OGM_ERR_INVAL);
	ogm_exr_free(h);

	/* NaN and Inf are found, with their position */
	CHECK_EQ(ogm_exr_check_finite(img, "img", msg, sizeof(msg)), OGM_OK);
	ogm_exr_plane(img, "G")[2 * 8 + 5] = NAN;
	CHECK_EQ(ogm_exr_check_finite(img, "img", msg, sizeof(msg)),
	         OGM_ERR_RANGE);
	CHECK(strstr(msg, "x=5 y=2") != NULL);
	ogm_exr_plane(img, "G")[2 * 8 + 5] = 0;
	ogm_exr_plane(img, "B")[0] = -INFINITY;
	CHECK_EQ(ogm_exr_check_finite(img, "img", msg, sizeof(msg)),
	         OGM_ERR_RANGE);
	/* ...and survive the file (the check is on read data) */
	CHECK_EQ(ogm_exr_write(img, path_in("inf.exr"), msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(ogm_exr_read(path_in("inf.exr"), &h, msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(ogm_exr_check_finite(h, "inf.exr", msg, sizeof(msg)),
	         OGM_ERR_RANGE);
	ogm_exr_free(h);

	/* arguments */
	CHECK_EQ(ogm_exr_set_compression(img, (enum ogm_exr_compression)8, msg,
	                                 sizeof(msg)),
	         OGM_ERR_INVAL); /* DWAA: lossy */
	CHECK_EQ(ogm_exr_set_string(img, "dataWindow", "x", msg, sizeof(msg)),
	         OGM_ERR_INVAL);
	CHECK_EQ(ogm_exr_add_channel(img, "R", msg, sizeof(msg)),
	         OGM_ERR_EXISTS);
	CHECK_EQ(ogm_exr_add_channel(img, "A", msg, sizeof(msg)), OGM_OK);
	CHECK(ogm_exr_new(0, 4, rgb, 3, msg, sizeof(msg)) == NULL);
	ogm_exr_free(img);
}

static void write_bytes(const char *p, const void *b, size_t n)
{
	FILE *f = fopen(p, "wb");
	fwrite(b, 1, n, f);
	fclose(f);
}

static void test_bad_files(void)
{
	struct ogm_exr *img = NULL,
	               *big = ogm_exr_new_rgb(64, 64, msg, sizeof(msg));
	char *buf;
	long n;
	FILE *f;

	CHECK_EQ(ogm_exr_read(path_in("missing.exr"), &img, msg, sizeof(msg)),
	         OGM_ERR_NOT_FOUND);
	CHECK(img == NULL);
	CHECK(strstr(msg, "missing.exr") != NULL);
	write_bytes(path_in("text.exr"), "theta_deg,phi_deg\n", 18);
	CHECK_EQ(ogm_exr_read(path_in("text.exr"), &img, msg, sizeof(msg)),
	         OGM_ERR_FORMAT);
	CHECK_EQ(ogm_exr_read(dir, &img, msg, sizeof(msg)),
	         OGM_ERR_IO); /* a directory */

	/* truncated: header intact, pixel data cut */
	fill(big, 7);
	CHECK_EQ(ogm_exr_write(big, path_in("full.exr"), msg, sizeof(msg)),
	         OGM_OK);
	f = fopen(path_in("full.exr"), "rb");
	fseek(f, 0, SEEK_END);
	n = ftell(f);
	fseek(f, 0, SEEK_SET);
	buf = malloc((size_t)n);
	CHECK(fread(buf, 1, (size_t)n, f) == (size_t)n);
	fclose(f);
	write_bytes(path_in("cut.exr"), buf, (size_t)n - 200);
	CHECK_EQ(
	        ogm_exr_read_header(path_in("cut.exr"), &img, msg, sizeof(msg)),
	        OGM_OK);
	ogm_exr_free(img);
	img = NULL;
	CHECK_EQ(ogm_exr_read(path_in("cut.exr"), &img, msg, sizeof(msg)),
	         OGM_ERR_FORMAT);
	CHECK(img == NULL);
	free(buf);
	/* corrupted compressed data in the middle. EXR has no checksum:
	 * incompressible chunks are stored raw and their corruption cannot
	 * be seen, so this uses smooth (compressible) data, where zlib's
	 * own check fails. */
	for (int i = 0; i < 64 * 64; i++)
		ogm_exr_plane(big, "G")[i] = (float)(i % 64) * 0.01f;
	memset(ogm_exr_plane(big, "R"), 0, 64 * 64 * sizeof(float));
	memset(ogm_exr_plane(big, "B"), 0, 64 * 64 * sizeof(float));
	CHECK_EQ(ogm_exr_write(big, path_in("smooth.exr"), msg, sizeof(msg)),
	         OGM_OK);
	f = fopen(path_in("smooth.exr"), "rb");
	fseek(f, 0, SEEK_END);
	n = ftell(f);
	/* Lossless, but compressed: a fraction of the 48 KiB of floats. */
	CHECK(n < 64 * 64 * 3 * 4 / 4, "smooth 64x64 RGB took %ld bytes", n);
	fseek(f, 0, SEEK_SET);
	buf = malloc((size_t)n);
	CHECK(fread(buf, 1, (size_t)n, f) == (size_t)n);
	fclose(f);
	memset(buf + n * 3 / 4, 0x5a, 16);
	write_bytes(path_in("bad.exr"), buf, (size_t)n);
	CHECK_EQ(ogm_exr_read(path_in("bad.exr"), &img, msg, sizeof(msg)),
	         OGM_ERR_FORMAT);
	free(buf);

	/* unwritable destination: error, nothing created */
	CHECK_EQ(ogm_exr_write(big, path_in("nodir/x.exr"), msg, sizeof(msg)),
	         OGM_ERR_NOT_FOUND);
	ogm_exr_free(big);
}

/* An existing file is replaced only when the new one is complete: a write
 * that fails leaves the old content. */
static void test_atomic(void)
{
	struct ogm_exr *a = ogm_exr_new_rgb(4, 4, msg, sizeof(msg)), *back;
	int before;

	ogm_exr_plane(a, "R")[0] = 1.25f;
	CHECK_EQ(ogm_exr_write(a, path_in("atomic.exr"), msg, sizeof(msg)),
	         OGM_OK);
	before = count_files();
	ogm_exr_plane(a, "R")[0] = 2.5f;
	CHECK_EQ(ogm_exr_write(a, path_in("atomic.exr"), msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(count_files(), before);
	CHECK_EQ(ogm_exr_read(path_in("atomic.exr"), &back, msg, sizeof(msg)),
	         OGM_OK);
	CHECK(ogm_exr_plane(back, "R")[0] == 2.5f);
	ogm_exr_free(back);
	ogm_exr_free(a);
}

/* Codec names round-trip; anything else is refused with the name. A file
 * much larger than the write buffer's first allocation (4 MB raw, one
 * write at the end) comes back exactly, and its size is the library's
 * layout: header + offset table + chunks, no gaps or tail. */
static void test_codec_names_and_big(void)
{
	static const enum ogm_exr_compression all[] = {
	        OGM_EXR_NONE, OGM_EXR_RLE, OGM_EXR_ZIPS, OGM_EXR_ZIP,
	        OGM_EXR_PIZ};
	enum ogm_exr_compression c;
	struct ogm_exr *img, *back;
	struct stat st;
	size_t np = 700 * 501;

	for (size_t k = 0; k < sizeof(all) / sizeof(*all); k++) {
		c = (enum ogm_exr_compression)99;
		CHECK_EQ(ogm_exr_compression_parse(
		                 ogm_exr_compression_name(all[k]), &c, msg,
		                 sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(c, all[k]);
	}
	CHECK_EQ(ogm_exr_compression_parse("ZIP", &c, msg, sizeof(msg)),
	         OGM_ERR_INVAL);
	CHECK(strstr(msg, "'ZIP'") != NULL);
	CHECK_EQ(ogm_exr_compression_parse("", &c, msg, sizeof(msg)),
	         OGM_ERR_INVAL);

	img = ogm_exr_new_rgb(700, 501, msg, sizeof(msg));
	fill(img, 7);
	CHECK_EQ(ogm_exr_set_compression(img, OGM_EXR_NONE, msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(ogm_exr_write(img, path_in("big.exr"), msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(stat(path_in("big.exr"), &st), 0);
	/* 501 one-line chunks: 8-byte offset + 8-byte chunk header each */
	CHECK(st.st_size > (off_t)(np * 12 + 501 * 16));
	CHECK(st.st_size < (off_t)(np * 12 + 501 * 16 + 1024));
	CHECK_EQ(ogm_exr_read(path_in("big.exr"), &back, msg, sizeof(msg)),
	         OGM_OK);
	for (int k = 0; k < 3; k++) {
		const char *n = ogm_exr_channel_name(img, k);
		CHECK(!memcmp(ogm_exr_plane(img, n), ogm_exr_plane(back, n),
		              np * sizeof(float)));
	}
	ogm_exr_free(back);
	ogm_exr_free(img);
}

/* Reading a band of rows gives exactly those rows, for windows cut at
 * chunk edges or not, and for codecs with 1, 16 and 32 rows per chunk. */
static void test_rows(void)
{
	static const enum ogm_exr_compression codecs[] = {
	        OGM_EXR_NONE, OGM_EXR_ZIP, OGM_EXR_PIZ};
	static const int win[][2] = {{5, 40},  {16, 32}, {0, 1},
	                             {52, 53}, {0, 53},  {31, 33}};
	struct ogm_exr *img = ogm_exr_new_rgb(37, 53, msg, sizeof(msg)),
	               *part = NULL;

	fill(img, 99);
	for (size_t k = 0; k < sizeof(codecs) / sizeof(*codecs); k++) {
		ogm_exr_set_compression(img, codecs[k], msg, sizeof(msg));
		CHECK_EQ(ogm_exr_write(img, path_in("rows.exr"), msg,
		                       sizeof(msg)),
		         OGM_OK);
		for (size_t w = 0; w < sizeof(win) / sizeof(*win); w++) {
			int y0 = win[w][0], y1 = win[w][1];
			CHECK_EQ(ogm_exr_read_rows(path_in("rows.exr"), y0, y1,
			                           &part, msg, sizeof(msg)),
			         OGM_OK);
			if (!part)
				continue;
			CHECK_EQ(ogm_exr_height(part), y1 - y0);
			for (int c = 0; c < 3; c++) {
				const char *n = ogm_exr_channel_name(img, c);
				CHECK(!memcmp(ogm_exr_plane(part, n),
				              ogm_exr_plane(img, n) + y0 * 37,
				              (size_t)(y1 - y0) * 37 *
				                      sizeof(float)));
			}
			ogm_exr_free(part);
			part = NULL;
		}
	}
	CHECK_EQ(ogm_exr_read_rows(path_in("rows.exr"), 50, 54, &part, msg,
	                           sizeof(msg)),
	         OGM_ERR_RANGE);
	CHECK_EQ(ogm_exr_read_rows(path_in("rows.exr"), 5, 5, &part, msg,
	                           sizeof(msg)),
	         OGM_ERR_RANGE);
	CHECK(part == NULL);
	ogm_exr_free(img);
}

/* 1 if the two files hold the same bytes. */
static int same_file(const char *a, const char *b)
{
	FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
	int ca = 0, cb = 0;

	while (fa && fb && ca == cb && ca != EOF) {
		ca = getc(fa);
		cb = getc(fb);
	}
	if (fa)
		fclose(fa);
	if (fb)
		fclose(fb);
	return fa && fb && ca == EOF && cb == EOF;
}

/* The incremental writer gives the same bytes as the whole-image writer
 * (batches of whole chunks, the last one short), refuses a batch that is
 * not whole chunks and an unfinished file; the kept-open reader gives
 * the same rows as ogm_exr_read_rows, also into a strided buffer. */
static void test_reader_writer(void)
{
	static const enum ogm_exr_compression codecs[] = {
	        OGM_EXR_RLE, OGM_EXR_ZIP, OGM_EXR_PIZ};
	struct ogm_exr *img = ogm_exr_new_rgb(37, 53, msg, sizeof(msg));
	struct ogm_exr_writer *w = NULL;
	struct ogm_exr_reader *r = NULL;
	float *buf = calloc(3 * 37 * 53, sizeof(float));

	fill(img, 7);
	ogm_exr_set_string(img, "ogm:component", "test", msg, sizeof(msg));
	for (size_t k = 0; k < sizeof(codecs) / sizeof(*codecs); k++) {
		int spc = ogm_exr_compression_lines(codecs[k]), y = 0;
		ogm_exr_set_compression(img, codecs[k], msg, sizeof(msg));
		CHECK_EQ(ogm_exr_write_unsynced(img, path_in("whole.exr"), msg,
		                                sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(ogm_exr_writer_open(path_in("inc.exr"), 37, 53, img,
		                             &w, msg, sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(ogm_exr_writer_lines_per_chunk(w), spc);
		if (spc > 1)
			CHECK_EQ(ogm_exr_writer_rows(
			                 w, 1,
			                 (const float *const[]){buf, buf, buf},
			                 msg, sizeof(msg)),
			         OGM_ERR_INVAL);
		while (y < 53) {
			int n = y + 2 * spc <= 53 ? 2 * spc : 53 - y;
			const float *p[3];
			for (int c = 0; c < 3; c++)
				p[c] = ogm_exr_plane(img, ogm_exr_channel_name(
				                                  img, c)) +
				       y * 37;
			CHECK_EQ(ogm_exr_writer_rows(w, n, p, msg, sizeof(msg)),
			         OGM_OK);
			y += n;
		}
		CHECK(access(path_in("inc.exr"), F_OK) != 0); /* not yet */
		CHECK_EQ(ogm_exr_writer_close(w, msg, sizeof(msg)), OGM_OK);
		CHECK(same_file(path_in("whole.exr"), path_in("inc.exr")));
		/* read back in bands into a buffer of 3 interleaved lines */
		CHECK_EQ(ogm_exr_reader_open(path_in("inc.exr"), NULL, &r, msg,
		                             sizeof(msg)),
		         OGM_OK);
		for (int y0 = 0; r && y0 < 53; y0 += 20) {
			int y1 = y0 + 20 < 53 ? y0 + 20 : 53;
			static const char *const names[] = {"R", "G", "B"};
			float *planes[3] = {buf, buf + 37, buf + 74};
			CHECK_EQ(ogm_exr_reader_rows(r, y0, y1, names, 3,
			                             planes, 3 * 37, msg,
			                             sizeof(msg)),
			         OGM_OK);
			for (int c = 0; c < 3; c++)
				for (int yy = y0; yy < y1; yy++)
					CHECK(!memcmp(
					        buf + ((yy - y0) * 3 + c) * 37,
					        ogm_exr_plane(img, names[c]) +
					                yy * 37,
					        37 * sizeof(float)));
		}
		ogm_exr_reader_close(r);
		r = NULL;
		unlink(path_in("inc.exr"));
	}
	/* an unfinished file is refused and removed */
	CHECK_EQ(ogm_exr_writer_open(path_in("unfinished.exr"), 37, 53, img, &w,
	                             msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(ogm_exr_writer_close(w, msg, sizeof(msg)), OGM_ERR_INVAL);
	CHECK(access(path_in("unfinished.exr"), F_OK) != 0);
	free(buf);
	ogm_exr_free(img);
}

/* Regression: OpenEXR's ZIP encoder stores the zlib stream when it is
 * exactly as long as the raw chunk, which readers take for raw data
 * (upstream issue #2306; exr.c works around it). Thousands of one-line
 * ZIPS chunks of graded compressibility hit that size many times; every
 * pixel must survive bit-exactly. */
static void test_zip_equal_size(void)
{
	static const enum ogm_exr_compression codecs[] = {OGM_EXR_ZIPS,
	                                                  OGM_EXR_ZIP};
	const int w = 16, h = 3000;
	struct ogm_exr *img = ogm_exr_new_rgb(w, h, msg, sizeof(msg)),
	               *back = NULL;
	unsigned seed = 12345;

	for (int c = 0; c < 3; c++) {
		unsigned char *b = (unsigned char *)ogm_exr_plane(
		        img, ogm_exr_channel_name(img, c));
		for (int y = 0; y < h; y++) {
			/* fraction of random bytes in this row: 0.3 .. 1 */
			unsigned keep = 77 + (unsigned)(y % 180);
			for (int i = 0; i < w * 4; i++) {
				seed = seed * 1103515245u + 12345u;
				b[y * w * 4 + i] =
				        ((seed >> 16) & 255) < keep
				                ? (unsigned char)(seed >> 24)
				                : 0;
			}
		}
	}
	/* no NaN bit patterns in the source: exponent bits never all 1 */
	for (int c = 0; c < 3; c++) {
		float *p = ogm_exr_plane(img, ogm_exr_channel_name(img, c));
		for (int i = 0; i < w * h; i++)
			if (!isfinite(p[i]))
				p[i] = 0.5f;
	}
	for (size_t k = 0; k < sizeof(codecs) / sizeof(*codecs); k++) {
		ogm_exr_set_compression(img, codecs[k], msg, sizeof(msg));
		CHECK_EQ(ogm_exr_write(img, path_in("zipeq.exr"), msg,
		                       sizeof(msg)),
		         OGM_OK);
		CHECK_EQ(ogm_exr_read(path_in("zipeq.exr"), &back, msg,
		                      sizeof(msg)),
		         OGM_OK);
		for (int c = 0; back && c < 3; c++) {
			const char *n = ogm_exr_channel_name(img, c);
			CHECK(!memcmp(ogm_exr_plane(img, n),
			              ogm_exr_plane(back, n),
			              (size_t)w * h * sizeof(float)));
		}
		ogm_exr_free(back);
		back = NULL;
	}
	ogm_exr_free(img);
}

int main(void)
{
	if (check_tmpdir(dir, sizeof(dir), "test_exr"))
		return check_report();
	test_round_trip();
	test_header_and_checks();
	test_bad_files();
	test_atomic();
	test_codec_names_and_big();
	test_rows();
	test_reader_writer();
	test_zip_equal_size();
	if (!check_failures)
		check_rmtree(dir);
	return check_report();
}
