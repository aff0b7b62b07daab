/* sepref.c - bench_sepref: the straightforward in-memory separation
 *
 *   bench_sepref IN OUT            separate IN (import format) into OUT
 *   bench_sepref --compare A B     compare two separate-OUT directories
 *
 * The comparison implementation of the benchmark: every input is loaded into
 * one N x 3 x W x H float array, then a plain loop per pixel applies
 * docs/method.md steps 3-4 literally (min-RGB split; two-pass
 * mean and population sd of the channel sum; D = {s < mu + sd}, all if
 * empty; diffuse = mean over D; specular = max(0, v - diffuse) outside
 * D), single-threaded, and the same OUT layout is written with the
 * project's EXR writer (no summary.json). It is written from method.md,
 * not from separate.c, so agreement is a check of both.
 *
 * Memory grows with N (that is the point of the comparison). Prints one
 * JSON object with the load, compute and write times.
 *
 * --compare reads body_diffuse.exr, light_diffuse.exr and every file of
 * body_specular/ and light_specular/ named in A's directions (taken from
 * the file names present in B's body_specular/... via A's list) and prints
 * the largest absolute and relative differences and how many samples
 * differ by more than 1e-6 relative (classification disagreements show
 * up there).
 */
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "files/dataset.h" // dataset_read_dir
#include "common/exr.h"    // ogm_exr_*
#include "ogm_err.h"
#include "process/separate.h" // separate_opts_default

static const char *const rgb[] = {"R", "G", "B"};
static const char *const yname[] = {"Y"};

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int write_planes(const char *path, const char *const *names, int nch,
                        int w, int h, float *const *planes)
{
	struct ogm_exr *img = ogm_exr_new(w, h, names, nch, NULL, 0);
	struct separate_opts o;
	char msg[512];
	int err;

	if (!img)
		return OGM_ERR_NOMEM;
	for (int c = 0; c < nch; c++)
		memcpy(ogm_exr_plane(img, names[c]), planes[c],
		       (size_t)w * h * sizeof(float));
	/* the codec ogm separate writes by default, so the write times
	 * compare like with like */
	separate_opts_default(&o);
	err = ogm_exr_set_compression(img, o.compression, msg, sizeof(msg));
	if (!err)
		err = ogm_exr_write(img, path, msg, sizeof(msg));
	if (err)
		fprintf(stderr, "bench_sepref: %s\n", msg);
	ogm_exr_free(img);
	return err;
}

static int separate(const char *in, const char *out)
{
	struct dataset *ds = NULL;
	int n, w = 0, h = 0, err;
	size_t np = 0;
	float *all = NULL, *dl, *db;
	unsigned char *spec_l, *spec_b; /* d not in D, per pixel and d */
	double t0, t1, t2, t3;
	char path[4096], msg[512];

	if (dataset_read_dir(in, &ds, msg, sizeof(msg))) {
		fprintf(stderr, "bench_sepref: %s\n", msg);
		return 1;
	}
	n = dataset_count(ds);
	t0 = now_s();
	for (int d = 0; d < n; d++) {
		struct ogm_exr *img;
		if (ogm_exr_read(dataset_at(ds, d)->path, &img, msg,
		                 sizeof(msg))) {
			fprintf(stderr, "bench_sepref: %s\n", msg);
			return 1;
		}
		if (!d) {
			w = ogm_exr_width(img);
			h = ogm_exr_height(img);
			np = (size_t)w * h;
			all = malloc((size_t)n * 3 * np * sizeof(float));
			if (!all) {
				fprintf(stderr,
				        "bench_sepref: out of memory\n");
				return 1;
			}
		}
		if (ogm_exr_check_layout(img, "input", w, h, rgb, 3, msg,
		                         sizeof(msg))) {
			fprintf(stderr, "bench_sepref: %s\n", msg);
			return 1;
		}
		for (int c = 0; c < 3; c++)
			memcpy(all + ((size_t)d * 3 + c) * np,
			       ogm_exr_plane(img, rgb[c]), np * sizeof(float));
		ogm_exr_free(img);
	}
	t1 = now_s();
	dl = calloc(np, sizeof(float));
	db = calloc(3 * np, sizeof(float));
	spec_l = calloc((size_t)n * np, 1);
	spec_b = calloc((size_t)n * np, 1);
	if (!dl || !db || !spec_l || !spec_b) {
		fprintf(stderr, "bench_sepref: out of memory\n");
		return 1;
	}
	for (size_t i = 0; i < np; i++) {
		/* part 0: light (grey) g = min(R,G,B), s = 3 g; part 1: body
		 * b = v - g, s = sum of b */
		for (int part = 0; part < 2; part++) {
			double sum = 0, sq = 0, mu, sd, acc[3] = {0, 0, 0};
			int nd = 0;
			for (int d = 0; d < n; d++) {
				const float *v = all + (size_t)d * 3 * np + i;
				double r = v[0], g = v[np], b = v[2 * np];
				double m = fmin(r, fmin(g, b));
				double s = part ? r + g + b - 3 * m : 3 * m;
				sum += s;
			}
			mu = sum / n;
			for (int d = 0; d < n; d++) {
				const float *v = all + (size_t)d * 3 * np + i;
				double r = v[0], g = v[np], b = v[2 * np];
				double m = fmin(r, fmin(g, b));
				double s = part ? r + g + b - 3 * m : 3 * m;
				sq += (s - mu) * (s - mu);
			}
			sd = sqrt(sq / n);
			for (int d = 0; d < n; d++) {
				const float *v = all + (size_t)d * 3 * np + i;
				double c3[3] = {v[0], v[np], v[2 * np]};
				double m = fmin(c3[0], fmin(c3[1], c3[2]));
				double s = part ? c3[0] + c3[1] + c3[2] - 3 * m
				                : 3 * m;
				if (s < mu + sd) {
					nd++;
					for (int c = 0; c < 3; c++)
						acc[c] += part ? c3[c] - m : m;
				} else {
					(part ? spec_b
					      : spec_l)[(size_t)d * np + i] = 1;
				}
			}
			if (!nd) { /* D empty: D = all, no specular */
				for (int d = 0; d < n; d++) {
					const float *v =
					        all + (size_t)d * 3 * np + i;
					double c3[3] = {v[0], v[np], v[2 * np]};
					double m =
					        fmin(c3[0], fmin(c3[1], c3[2]));
					for (int c = 0; c < 3; c++)
						acc[c] += part ? c3[c] - m : m;
					(part ? spec_b
					      : spec_l)[(size_t)d * np + i] = 0;
				}
				nd = n;
			}
			if (part)
				for (int c = 0; c < 3; c++)
					db[c * np + i] = (float)(acc[c] / nd);
			else
				dl[i] = (float)(acc[0] / nd);
		}
	}
	t2 = now_s();
	if (mkdir(out, 0777) && errno != EEXIST) {
		fprintf(stderr, "bench_sepref: %s: %s\n", out, strerror(errno));
		return 1;
	}
	snprintf(path, sizeof path, "%s/body_specular", out);
	mkdir(path, 0777);
	snprintf(path, sizeof path, "%s/light_specular", out);
	mkdir(path, 0777);
	{
		float *bdp[3] = {db, db + np, db + 2 * np};
		snprintf(path, sizeof path, "%s/body_diffuse.exr", out);
		if ((err = write_planes(path, rgb, 3, w, h, bdp)))
			return 1;
		snprintf(path, sizeof path, "%s/light_diffuse.exr", out);
		if ((err = write_planes(path, yname, 1, w, h, &dl)))
			return 1;
	}
	{
		float *ls = malloc(np * sizeof(float));
		float *bs = malloc(3 * np * sizeof(float));
		float *bsp[3] = {bs, bs + np, bs + 2 * np};
		if (!ls || !bs)
			return 1;
		for (int d = 0; d < n; d++) {
			const float *v = all + (size_t)d * 3 * np;
			for (size_t i = 0; i < np; i++) {
				double c3[3] = {v[i], v[np + i], v[2 * np + i]};
				double m = fmin(c3[0], fmin(c3[1], c3[2]));
				double x = m - dl[i];
				ls[i] = spec_l[(size_t)d * np + i] && x > 0
				                ? (float)x
				                : 0.0f;
				for (int c = 0; c < 3; c++) {
					x = c3[c] - m - db[c * np + i];
					bs[c * np + i] =
					        spec_b[(size_t)d * np + i] &&
					                        x > 0
					                ? (float)x
					                : 0.0f;
				}
			}
			snprintf(path, sizeof path, "%s/body_specular/%s", out,
			         dataset_at(ds, d)->base);
			if (write_planes(path, rgb, 3, w, h, bsp))
				return 1;
			snprintf(path, sizeof path, "%s/light_specular/%s", out,
			         dataset_at(ds, d)->base);
			if (write_planes(path, yname, 1, w, h, &ls))
				return 1;
		}
		free(ls);
		free(bs);
	}
	t3 = now_s();
	printf("{\"load_s\": %.6f, \"compute_s\": %.6f, \"write_s\": %.6f, "
	       "\"total_s\": %.6f, \"directions\": %d, \"width\": %d, "
	       "\"height\": %d}\n",
	       t1 - t0, t2 - t1, t3 - t2, t3 - t0, n, w, h);
	free(all);
	free(dl);
	free(db);
	free(spec_l);
	free(spec_b);
	dataset_free(ds);
	return 0;
}

struct diff {
	double max_abs, max_rel;
	long long samples, over; /* compared; differing > 1e-6 relative */
	int files;
};

static int compare_file(const char *a, const char *b, const char *const *names,
                        int nch, struct diff *df)
{
	struct ogm_exr *ia = NULL, *ib = NULL;
	char msg[512];
	int err = ogm_exr_read(a, &ia, msg, sizeof(msg));

	if (!err)
		err = ogm_exr_read(b, &ib, msg, sizeof(msg));
	if (!err)
		err = ogm_exr_check_layout(ib, b, ogm_exr_width(ia),
		                           ogm_exr_height(ia), names, nch, msg,
		                           sizeof(msg));
	if (!err)
		err = ogm_exr_check_layout(ia, a, 0, 0, names, nch, msg,
		                           sizeof(msg));
	if (err) {
		fprintf(stderr, "bench_sepref: %s\n", msg);
		ogm_exr_free(ia);
		ogm_exr_free(ib);
		return err;
	}
	for (int c = 0; c < nch; c++) {
		const float *pa = ogm_exr_plane_const(ia, names[c]);
		const float *pb = ogm_exr_plane_const(ib, names[c]);
		size_t np = (size_t)ogm_exr_width(ia) * ogm_exr_height(ia);
		for (size_t i = 0; i < np; i++) {
			double d = fabs((double)pa[i] - pb[i]);
			double m = fmax(fabs(pa[i]), fabs(pb[i]));
			double rel = m > 0 ? d / m : 0;
			df->samples++;
			if (d > df->max_abs)
				df->max_abs = d;
			if (m > 1e-6 && rel > df->max_rel)
				df->max_rel = rel;
			/* tiny values: absolute, else relative */
			if (d > 1e-6 * fmax(m, 1e-3))
				df->over++;
		}
	}
	df->files++;
	ogm_exr_free(ia);
	ogm_exr_free(ib);
	return OGM_OK;
}

static int compare(const char *a, const char *b)
{
	struct diff df = {0};
	char pa[4096], pb[4096];
	const char *sub[2] = {"body_specular", "light_specular"};
	const char *top[2] = {"body_diffuse.exr", "light_diffuse.exr"};

	for (int k = 0; k < 2; k++) {
		snprintf(pa, sizeof pa, "%s/%s", a, top[k]);
		snprintf(pb, sizeof pb, "%s/%s", b, top[k]);
		if (compare_file(pa, pb, k ? yname : rgb, k ? 1 : 3, &df))
			return 1;
	}
	for (int k = 0; k < 2; k++) {
		DIR *dir;
		struct dirent *e;
		int count = 0;
		snprintf(pa, sizeof pa, "%s/%s", a, sub[k]);
		dir = opendir(pa);
		if (!dir) {
			fprintf(stderr, "bench_sepref: %s: %s\n", pa,
			        strerror(errno));
			return 1;
		}
		while ((e = readdir(dir))) {
			size_t l = strlen(e->d_name);
			if (l < 5 || strcmp(e->d_name + l - 4, ".exr"))
				continue;
			snprintf(pa, sizeof pa, "%s/%s/%s", a, sub[k],
			         e->d_name);
			snprintf(pb, sizeof pb, "%s/%s/%s", b, sub[k],
			         e->d_name);
			if (compare_file(pa, pb, k ? yname : rgb, k ? 1 : 3,
			                 &df)) {
				closedir(dir);
				return 1;
			}
			count++;
		}
		closedir(dir);
		if (!count) {
			fprintf(stderr, "bench_sepref: no files in %s/%s\n", a,
			        sub[k]);
			return 1;
		}
	}
	printf("{\"files\": %d, \"samples\": %lld, \"max_abs\": %.9g, "
	       "\"max_rel\": %.9g, \"differing\": %lld}\n",
	       df.files, df.samples, df.max_abs, df.max_rel, df.over);
	return 0;
}

int main(int argc, char **argv)
{
	if (argc == 4 && !strcmp(argv[1], "--compare"))
		return compare(argv[2], argv[3]);
	if (argc == 3 && argv[1][0] != '-')
		return separate(argv[1], argv[2]);
	fprintf(stderr, "usage: bench_sepref IN OUT\n"
	                "       bench_sepref --compare A B\n");
	return 2;
}
