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
 *
 * The directions are rendered and written by one thread per CPU (at most
 * 8; OGM_BENCH_THREADS=N sets it), each with its own sample model: the
 * ZIP encoding of the files is most of the time, and every file depends
 * only on its own direction, so the bytes do not depend on the threads.
 */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "files/dataset.h"  // dataset_filename, dataset_write_csv
#include "common/exr.h"     // ogm_exr_*
#include "files/readpool.h" // readpool_threads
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

/* What every thread shares; directions are taken in turn from next. */
struct gen {
	const char *dir, *name;
	int size, n, next, failed;
	uint64_t seed;
	double noise;
	const double *th, *ph;
	char **files;
	pthread_mutex_t lock;
};

/* Renders direction n into img (t: the sample's components there). */
static void fill(const struct gen *G, int n, const struct sample_truth *t,
                 struct ogm_exr *img)
{
	static const char *const rgb[] = {"R", "G", "B"};
	size_t np = (size_t)G->size * (size_t)G->size;

	for (int c = 0; c < 3; c++) {
		float *p = ogm_exr_plane(img, rgb[c]);
		for (size_t i = 0; i < np; i++) {
			double r = (double)t->light_diffuse[i] +
			           t->light_specular[i] +
			           t->body_diffuse[c][i] +
			           t->body_specular[c][i];
			uint64_t key = ((G->seed * 1000003u + (uint64_t)n) * 3 +
			                (uint64_t)c) *
			                       (uint64_t)np +
			               i;
			r *= 1.0 + G->noise * gauss(key);
			p[i] = (float)r;
		}
	}
}

/* One direction's file; 0 or 1 (the reason printed). */
static int gen_one(struct gen *G, int n, struct sample *s,
                   struct sample_truth *t)
{
	struct sample_geometry g = {G->th[n], G->ph[n], 15, 0, 0};
	struct ogm_exr *img = ogm_exr_new_rgb(G->size, G->size, NULL, 0);
	char path[4096], msg[512];
	int err;

	if (!img || sample_eval(s, &g, t)) {
		fprintf(stderr, "bench_gen: render failed\n");
		ogm_exr_free(img);
		return 1;
	}
	fill(G, n, t, img);
	snprintf(path, sizeof path, "%s/%s", G->dir, G->files[n]);
	if ((err = ogm_exr_set_standard(img, G->th[n], G->ph[n],
	                                "reflectance factor", msg,
	                                sizeof(msg))) ||
	    (err = ogm_exr_write(img, path, msg, sizeof(msg))))
		fprintf(stderr, "bench_gen: %s\n", msg);
	ogm_exr_free(img);
	return err ? 1 : 0;
}

static void *gen_thread(void *arg)
{
	struct gen *G = arg;
	struct sample *s = sample_new(G->name, G->seed);
	struct sample_truth t;
	int ok = s && !sample_truth_init(&t, G->size, G->size);

	if (!ok)
		fprintf(stderr, "bench_gen: out of memory\n");
	for (;;) {
		int n;
		pthread_mutex_lock(&G->lock);
		if (!ok)
			G->failed = 1;
		n = G->failed ? G->n : G->next++;
		pthread_mutex_unlock(&G->lock);
		if (n >= G->n)
			break;
		if (gen_one(G, n, s, &t)) {
			pthread_mutex_lock(&G->lock);
			G->failed = 1;
			pthread_mutex_unlock(&G->lock);
		}
	}
	if (ok)
		sample_truth_clear(&t);
	sample_free(s);
	return NULL;
}

/* Every file by nth threads; 0 or 1. */
static int gen_all(struct gen *G, int nth)
{
	pthread_t th[8];
	int started = 0;

	pthread_mutex_init(&G->lock, NULL);
	for (; started < nth && started < 8; started++)
		if (pthread_create(&th[started], NULL, gen_thread, G))
			break;
	if (!started)
		gen_thread(G);
	for (int i = 0; i < started; i++)
		pthread_join(th[i], NULL);
	pthread_mutex_destroy(&G->lock);
	return G->failed;
}

int main(int argc, char **argv)
{
	struct gen G = {.name = "silk-red", .seed = 1, .noise = 0.01};
	const char *env = getenv("OGM_BENCH_THREADS");
	int phin, nth, n = 0, err;
	double tstep, *th, *ph;
	char **files, msg[512];
	struct sample *s;

	if (argc < 5 || argc > 8) {
		fprintf(stderr,
		        "usage: bench_gen DIR SIZE THETA_STEP PHI_COUNT "
		        "[SAMPLE [SEED [NOISE]]]\n");
		return 2;
	}
	G.dir = argv[1];
	G.size = atoi(argv[2]);
	tstep = atof(argv[3]);
	phin = atoi(argv[4]);
	if (argc > 5)
		G.name = argv[5];
	if (argc > 6)
		G.seed = strtoull(argv[6], NULL, 10);
	if (argc > 7)
		G.noise = atof(argv[7]);
	if (G.size < 1 || G.size > 8192 || !(tstep >= 1) || phin < 1 ||
	    phin > 360 || !(G.noise >= 0 && G.noise < 1)) {
		fprintf(stderr, "bench_gen: bad SIZE, THETA_STEP (>= 1), "
		                "PHI_COUNT (1..360) or NOISE\n");
		return 2;
	}
	nth = (int)floor(80.0 / tstep + 1e-9) + 1;
	if (mkdir(G.dir, 0777) && errno != EEXIST) {
		fprintf(stderr, "bench_gen: %s: %s\n", G.dir, strerror(errno));
		return 1;
	}
	if (!(s = sample_new(G.name, G.seed))) {
		fprintf(stderr, "bench_gen: unknown sample %s\n", G.name);
		return 1;
	}
	sample_free(s);
	th = calloc((size_t)nth * phin, sizeof(double));
	ph = calloc((size_t)nth * phin, sizeof(double));
	files = calloc((size_t)nth * phin, sizeof(char *));
	if (!th || !ph || !files) {
		fprintf(stderr, "bench_gen: out of memory\n");
		return 1;
	}
	for (int pj = 0; pj < phin; pj++)
		for (int ti = 0; ti < nth; ti++, n++) {
			th[n] = ti * tstep;
			ph[n] = pj * 360.0 / phin;
			if (!(files[n] = malloc(32))) {
				fprintf(stderr, "bench_gen: out of memory\n");
				return 1;
			}
			dataset_filename(files[n], 32, th[n], ph[n]);
		}
	G.n = n;
	G.th = th;
	G.ph = ph;
	G.files = files;
	if (gen_all(&G, readpool_threads(env ? atoi(env) : 0)))
		return 1;
	err = dataset_write_csv(G.dir, th, ph, (const char *const *)files, n,
	                        msg, sizeof(msg));
	if (err) {
		fprintf(stderr, "bench_gen: %s\n", msg);
		return 1;
	}
	printf("{\"dir\": \"%s\", \"directions\": %d, \"size\": %d}\n", G.dir,
	       n, G.size);
	for (int i = 0; i < n; i++)
		free(files[i]);
	free(files);
	free(th);
	free(ph);
	return 0;
}
