/* bench_separate.c - data for measuring `ogm separate` against pure decode
 *
 *   bench_separate gen DIR W H N     write an import dataset: N directions
 *                                    (theta 0..80 x phi steps of 45 like
 *                                    the paper's plan), W x H RGB float
 *                                    ZIP EXRs of reflectance-like data
 *   bench_separate decode DIR [T]    decode every image of DIR once with
 *                                    T threads (readpool, in order, as a
 *                                    pass of `ogm separate` does) and
 *                                    print the time: the floor for a pass
 *
 * tests/host/bench_separate.sh runs both around `/usr/bin/time -v ogm
 * separate`; docs/separation.md quotes its numbers.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "files/dataset.h"
#include "common/exr.h"
#include "ogm_err.h"
#include "files/readpool.h"

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int gen(const char *dir, int w, int h, int n)
{
	double *th = calloc((size_t)n, sizeof(double));
	double *ph = calloc((size_t)n, sizeof(double));
	char(*names)[32] = calloc((size_t)n, 32);
	const char **files = calloc((size_t)n, sizeof(*files));
	struct ogm_exr *img = ogm_exr_new_rgb(w, h, NULL, 0);
	unsigned long long r = 88172645463325252ULL;
	char p[4096], why[512];
	int err = OGM_OK;

	if (!th || !ph || !names || !files || !img)
		return OGM_ERR_NOMEM;
	mkdir(dir, 0755);
	for (int d = 0; d < n && !err; d++) {
		th[d] = d % 81;
		ph[d] = 45.0 * (d / 81);
		dataset_filename(names[d], 32, th[d], ph[d]);
		files[d] = names[d];
		for (int c = 0; c < 3; c++) {
			float *pl = ogm_exr_plane(img, c == 0   ? "R"
			                               : c == 1 ? "G"
			                                        : "B");
			for (int i = 0; i < w * h; i++) {
				/* smooth diffuse + a moving highlight +
				 * noise: compresses like real data */
				double x = (double)(i % w) / w,
				       y = (double)(i / w) / h;
				double hl = exp(
				        -((x - th[d] / 81) * (x - th[d] / 81) +
				          (y - 0.5) * (y - 0.5)) *
				        40);
				r ^= r << 13;
				r ^= r >> 7;
				r ^= r << 17;
				pl[i] = (float)(0.1 + 0.05 * c * x + 2 * hl +
				                0.002 * ((double)(r >> 40) /
				                                 16777216.0 -
				                         0.5));
			}
		}
		snprintf(p, sizeof(p), "%s/%s", dir, names[d]);
		err = ogm_exr_write(img, p, why, sizeof(why));
		if (err)
			fprintf(stderr, "%s\n", why);
	}
	if (!err)
		err = dataset_write_csv(dir, th, ph, files, n, NULL, 0);
	ogm_exr_free(img);
	free(th);
	free(ph);
	free(names);
	free(files);
	return err;
}

static int decode(const char *dir, int threads)
{
	struct dataset *ds;
	struct readpool *pool;
	const char **paths;
	double t0, sum = 0;
	char why[512];
	int n, err = dataset_read_dir(dir, &ds, why, sizeof(why));

	if (err) {
		fprintf(stderr, "%s\n", why);
		return err;
	}
	n = dataset_count(ds);
	paths = calloc((size_t)n, sizeof(*paths));
	for (int d = 0; d < n; d++)
		paths[d] = dataset_at(ds, d)->path;
	t0 = now_s();
	err = readpool_new(paths, NULL, n, 0, -1, threads, 0, &pool, NULL, 0);
	for (int d = 0; d < n && !err; d++) {
		struct ogm_exr *img;
		char msg[256];
		err = readpool_next(pool, &img, msg, sizeof(msg));
		if (!err)
			sum += ogm_exr_plane(img, "G")[0]; /* touch it */
		ogm_exr_free(img);
	}
	readpool_free(pool);
	printf("decode: %d images in %.3f s with %d threads (%.2f ms each, "
	       "check %g)\n",
	       n, now_s() - t0, readpool_threads(threads),
	       1e3 * (now_s() - t0) / n, sum);
	free(paths);
	dataset_free(ds);
	return err;
}

int main(int argc, char **argv)
{
	if (argc == 6 && !strcmp(argv[1], "gen"))
		return gen(argv[2], atoi(argv[3]), atoi(argv[4]),
		           atoi(argv[5])) != OGM_OK;
	if ((argc == 3 || argc == 4) && !strcmp(argv[1], "decode"))
		return decode(argv[2], argc == 4 ? atoi(argv[3]) : 0) != OGM_OK;
	fprintf(stderr, "usage: bench_separate gen DIR W H N | decode DIR "
	                "[THREADS]\n");
	return 2;
}
