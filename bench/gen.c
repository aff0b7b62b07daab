/* gen.c - bench_gen: deterministic benchmark data from the camera model
 *
 *   bench_gen DIR SIZE THETA_STEP PHI_COUNT [SAMPLE [SEED [NOISE]]]
 *
 * Writes an import-format directory (docs/formats.md): DIR/directions.csv
 * and one RGB float EXR (ZIP, the project's writer) per light direction
 * phi = j * 360 / PHI_COUNT (j < PHI_COUNT) x theta = 0, THETA_STEP, ...
 * <= 80 deg, named t%03d_p%03d.exr: the paper's grid at THETA_STEP 1,
 * PHI_COUNT 8 (648 directions, the pole once per azimuth as the rig
 * measures it). Each holds the white-normalized reflectance factor of
 * SAMPLE (default silk-red; texture SEED, default 1) as the simulator's
 * camera model defines it: the sum of the four components of
 * sample_eval() at that geometry (camera at the rig's 15, 0) — which is
 * exactly what simcam renders for the sample divided by the white plate,
 * times the plate's reflectance — with relative Gaussian noise of
 * standard deviation NOISE (default 0.01, i.e. SNR 100, the capture's
 * default target) so that the files compress like measured data rather
 * than like a smooth synthetic image. Same arguments, same bytes.
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "files/dataset.h" // dataset_filename, dataset_write_csv
#include "common/exr.h"    // ogm_exr_*
#include "ogm_err.h"
#include "sample.h" // sample_new, sample_eval

/* splitmix64: a counter-based generator, so pixel noise depends only on
 * (seed, direction, pixel, channel). */
static uint64_t mix(uint64_t x)
{
	x += 0x9e3779b97f4a7c15ull;
	x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
	x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
	return x ^ (x >> 31);
}

static double unit(uint64_t x)
{
	return ((double)(mix(x) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/* Standard normal from two uniforms of the counter (Box-Muller). */
static double gauss(uint64_t key)
{
	double u = unit(key * 2), v = unit(key * 2 + 1);
	return sqrt(-2.0 * log(u)) * cos(6.283185307179586 * v);
}

int main(int argc, char **argv)
{
	const char *dir, *name = "silk-red";
	int size, phin, nth, n = 0, err;
	double tstep, noise = 0.01;
	uint64_t seed = 1;
	struct sample *s;
	struct sample_truth t;
	double *th, *ph;
	char **files, msg[512];
	const char *const rgb[] = {"R", "G", "B"};

	if (argc < 5 || argc > 8) {
		fprintf(stderr,
		        "usage: bench_gen DIR SIZE THETA_STEP PHI_COUNT "
		        "[SAMPLE [SEED [NOISE]]]\n");
		return 2;
	}
	dir = argv[1];
	size = atoi(argv[2]);
	tstep = atof(argv[3]);
	phin = atoi(argv[4]);
	if (argc > 5)
		name = argv[5];
	if (argc > 6)
		seed = strtoull(argv[6], NULL, 10);
	if (argc > 7)
		noise = atof(argv[7]);
	if (size < 1 || size > 8192 || !(tstep >= 1) || phin < 1 ||
	    phin > 360 || !(noise >= 0 && noise < 1)) {
		fprintf(stderr, "bench_gen: bad SIZE, THETA_STEP (>= 1), "
		                "PHI_COUNT (1..360) or NOISE\n");
		return 2;
	}
	nth = (int)floor(80.0 / tstep + 1e-9) + 1;
	if (mkdir(dir, 0777) && errno != EEXIST) {
		fprintf(stderr, "bench_gen: %s: %s\n", dir, strerror(errno));
		return 1;
	}
	s = sample_new(name, seed);
	if (!s) {
		fprintf(stderr, "bench_gen: unknown sample %s\n", name);
		return 1;
	}
	th = calloc((size_t)nth * phin, sizeof(double));
	ph = calloc((size_t)nth * phin, sizeof(double));
	files = calloc((size_t)nth * phin, sizeof(char *));
	if (!th || !ph || !files || sample_truth_init(&t, size, size)) {
		fprintf(stderr, "bench_gen: out of memory\n");
		return 1;
	}
	for (int pj = 0; pj < phin; pj++)
		for (int ti = 0; ti < nth; ti++, n++) {
			struct sample_geometry g = {
			        ti * tstep, pj * 360.0 / phin, 15, 0, 0};
			struct ogm_exr *img =
			        ogm_exr_new_rgb(size, size, NULL, 0);
			char path[4096];
			size_t np = (size_t)size * size;

			th[n] = g.theta_i_deg;
			ph[n] = g.phi_i_deg;
			files[n] = malloc(32);
			if (!img || !files[n] || sample_eval(s, &g, &t)) {
				fprintf(stderr, "bench_gen: render failed\n");
				return 1;
			}
			dataset_filename(files[n], 32, th[n], ph[n]);
			for (int c = 0; c < 3; c++) {
				float *p = ogm_exr_plane(img, rgb[c]);
				for (size_t i = 0; i < np; i++) {
					double r = (double)t.light_diffuse[i] +
					           t.light_specular[i] +
					           t.body_diffuse[c][i] +
					           t.body_specular[c][i];
					uint64_t key = ((seed * 1000003u +
					                 (uint64_t)n) *
					                        3 +
					                (uint64_t)c) *
					                       (uint64_t)np +
					               i;
					r *= 1.0 + noise * gauss(key);
					p[i] = (float)r;
				}
			}
			snprintf(path, sizeof path, "%s/%s", dir, files[n]);
			if ((err = ogm_exr_set_standard(img, th[n], ph[n],
			                                "reflectance factor",
			                                msg, sizeof(msg))) ||
			    (err = ogm_exr_write(img, path, msg,
			                         sizeof(msg)))) {
				fprintf(stderr, "bench_gen: %s\n", msg);
				return 1;
			}
			ogm_exr_free(img);
		}
	err = dataset_write_csv(dir, th, ph, (const char *const *)files, n, msg,
	                        sizeof(msg));
	if (err) {
		fprintf(stderr, "bench_gen: %s\n", msg);
		return 1;
	}
	printf("{\"dir\": \"%s\", \"directions\": %d, \"size\": %d}\n", dir, n,
	       size);
	for (int i = 0; i < n; i++)
		free(files[i]);
	free(files);
	free(th);
	free(ph);
	sample_truth_clear(&t);
	sample_free(s);
	return 0;
}
