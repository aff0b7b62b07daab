/* filecost.c - bench_filecost: what an open EXR reader and writer cost
 *
 *   bench_filecost EXR COUNT OUTDIR
 *
 * `ogm separate` keeps N readers and 2N + 3 writers open for its whole
 * pass; their memory is part of the budget its band height is planned
 * from. This opens COUNT readers of EXR (the same file each time, every
 * reader with its own descriptor and library context), decodes one
 * chunk of rows through each, then opens COUNT writers in OUTDIR (which
 * must exist) with EXR's size, channels and attributes and RLE (as the
 * outputs of `ogm separate`, which are a few attributes more or less),
 * appends one chunk of rows to each and aborts them (the temporary files
 * are removed). After each step it takes the heap in use (mallinfo2:
 * arena bytes in use plus mmap'ed blocks) and the resident set
 * (/proc/self/statm), and prints one JSON object with the per-file
 * differences in bytes.
 */
#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/exr.h"
#include "ogm_err.h"

struct snap {
	double heap, rss;
};

static struct snap take(void)
{
	struct mallinfo2 mi = mallinfo2();
	struct snap s = {(double)(mi.uordblks + mi.hblkhd), 0};
	FILE *f = fopen("/proc/self/statm", "r");
	long pages = 0, res = 0;

	if (f) {
		if (fscanf(f, "%ld %ld", &pages, &res) != 2)
			res = 0;
		fclose(f);
	}
	s.rss = (double)res * (double)sysconf(_SC_PAGESIZE);
	return s;
}

static void put(const char *name, struct snap a, struct snap b, int count,
                int last)
{
	printf("  \"%s_heap\": %.0f,\n  \"%s_rss\": %.0f%s\n", name,
	       (b.heap - a.heap) / count, name, (b.rss - a.rss) / count,
	       last ? "" : ",");
}

static const char *const rgb[] = {"R", "G", "B"};

/* COUNT readers: opened, then one chunk each decoded into PLANES. */
static int readers(const char *exr, int count, struct ogm_exr_reader **rd,
                   float *const *planes, int rows, struct snap *s)
{
	char msg[1024];

	s[0] = take();
	for (int i = 0; i < count; i++)
		if (ogm_exr_reader_open(exr, NULL, &rd[i], msg, sizeof(msg))) {
			fprintf(stderr, "bench_filecost: %s\n", msg);
			return 1;
		}
	s[1] = take();
	if (rows > ogm_exr_reader_lines_per_chunk(rd[0]))
		rows = ogm_exr_reader_lines_per_chunk(rd[0]);
	for (int i = 0; i < count; i++)
		if (ogm_exr_reader_rows(rd[i], 0, rows, rgb, 3, planes, 0, msg,
		                        sizeof(msg))) {
			fprintf(stderr, "bench_filecost: %s\n", msg);
			return 1;
		}
	s[2] = take();
	return 0;
}

/* COUNT writers: opened, then one chunk of PLANES appended to each. */
static int writers(const char *dir, struct ogm_exr *like, int count,
                   struct ogm_exr_writer **wr, float *const *planes,
                   struct snap *s)
{
	char msg[1024], path[4096];
	int w = ogm_exr_width(like), h = ogm_exr_height(like);
	int err = ogm_exr_set_compression(like, OGM_EXR_RLE, msg, sizeof(msg));

	s[0] = take();
	for (int i = 0; !err && i < count; i++) {
		snprintf(path, sizeof(path), "%s/w%05d.exr", dir, i);
		err = ogm_exr_writer_open(path, w, h, like, &wr[i], msg,
		                          sizeof(msg));
	}
	s[1] = take();
	for (int i = 0; !err && i < count; i++)
		err = ogm_exr_writer_rows(
		        wr[i], ogm_exr_writer_lines_per_chunk(wr[i]),
		        (const float *const *)planes, msg, sizeof(msg));
	s[2] = take();
	if (err)
		fprintf(stderr, "bench_filecost: %s\n", msg);
	return err;
}

int main(int argc, char **argv)
{
	struct ogm_exr_reader **rd;
	struct ogm_exr_writer **wr;
	struct ogm_exr *hdr;
	struct snap r[3], w[3];
	float *planes[3];
	char msg[1024];
	int count, width, height, rows, err;

	if (argc != 4 || (count = atoi(argv[2])) < 1) {
		fprintf(stderr, "usage: bench_filecost EXR COUNT OUTDIR\n");
		return 2;
	}
	if (ogm_exr_read_header(argv[1], &hdr, msg, sizeof(msg))) {
		fprintf(stderr, "bench_filecost: %s\n", msg);
		return 1;
	}
	width = ogm_exr_width(hdr);
	height = ogm_exr_height(hdr);
	rows = height < 32 ? height : 32;
	rd = calloc((size_t)count, sizeof(*rd));
	wr = calloc((size_t)count, sizeof(*wr));
	for (int k = 0; k < 3; k++)
		planes[k] = calloc((size_t)width * (size_t)rows, sizeof(float));
	if (!rd || !wr || !planes[0] || !planes[1] || !planes[2])
		return 1;
	err = readers(argv[1], count, rd, planes, rows, r) ||
	      writers(argv[3], hdr, count, wr, planes, w);
	ogm_exr_free(hdr);
	for (int i = 0; i < count; i++) {
		ogm_exr_reader_close(rd[i]);
		ogm_exr_writer_abort(wr[i]);
	}
	if (err)
		return 1;
	printf("{\n  \"files\": %d,\n  \"width\": %d,\n  \"height\": %d,\n",
	       count, width, height);
	put("reader_open", r[0], r[1], count, 0);
	put("reader_rows", r[1], r[2], count, 0);
	put("writer_open", w[0], w[1], count, 0);
	put("writer_rows", w[1], w[2], count, 1);
	printf("}\n");
	for (int k = 0; k < 3; k++)
		free(planes[k]);
	free(rd);
	free(wr);
	return 0;
}
