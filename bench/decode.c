/* decode.c - bench_decode: the decode floor of a separation
 *
 *   bench_decode DIR PASSES THREADS
 *
 * Decodes every EXR of DIR/directions.csv PASSES times with THREADS
 * threads straight through the OpenEXR core C API (the same library build
 * `ogm separate` links), into one reused float buffer per thread: no
 * per-file allocation, no conversion, no checks, no arithmetic on the
 * pixels. This is the least time any implementation that reads the
 * inputs PASSES times can take on this machine, with this library and
 * this page cache. Prints one JSON object: wall seconds, files, bytes.
 */
#include <openexr.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "files/dataset.h" // dataset_read_dir
#include "ogm_err.h"

struct job {
	const struct dataset *ds;
	int n, total;    /* files, files x passes */
	int next;        /* next item (under lock) */
	int err;         /* first failure (under lock) */
	double checksum; /* of one sample per chunk: keeps the work alive */
	pthread_mutex_t lock;
};

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Decodes one file into buf (grown as needed); returns 0 or -1. */
static int decode_one(const char *path, float **buf, size_t *cap, double *sum)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
	exr_context_t ctx = NULL;
	exr_attr_box2i_t dw;
	int32_t spc = 0;
	int inited = 0, rc = -1;
	size_t w, need;

	init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
	if (exr_start_read(&ctx, path, &init) != EXR_ERR_SUCCESS)
		return -1;
	if (exr_get_data_window(ctx, 0, &dw) != EXR_ERR_SUCCESS ||
	    exr_get_scanlines_per_chunk(ctx, 0, &spc) != EXR_ERR_SUCCESS ||
	    spc <= 0)
		goto out;
	w = (size_t)(dw.max.x - dw.min.x + 1);
	/* every channel's rows of one chunk */
	need = 8 * (size_t)spc * w;
	if (need > *cap) {
		float *nb = realloc(*buf, need * sizeof(float));
		if (!nb)
			goto out;
		*buf = nb;
		*cap = need;
	}
	for (int64_t y = dw.min.y; y <= dw.max.y; y += spc) {
		exr_chunk_info_t ci;
		if (exr_read_scanline_chunk_info(ctx, 0, (int)y, &ci) !=
		    EXR_ERR_SUCCESS)
			goto out;
		if ((inited ? exr_decoding_update(ctx, 0, &ci, &dec)
		            : exr_decoding_initialize(ctx, 0, &ci, &dec)) !=
		    EXR_ERR_SUCCESS)
			goto out;
		inited = 1;
		for (int c = 0; c < dec.channel_count && c < 8; c++) {
			exr_coding_channel_info_t *ch = &dec.channels[c];
			ch->decode_to_ptr =
			        (uint8_t *)(*buf + (size_t)c * (size_t)spc * w);
			ch->user_pixel_stride = (int32_t)sizeof(float);
			ch->user_line_stride = (int32_t)(sizeof(float) * w);
			ch->user_bytes_per_element = (int16_t)sizeof(float);
			ch->user_data_type = EXR_PIXEL_FLOAT;
		}
		if (exr_decoding_choose_default_routines(ctx, 0, &dec) !=
		            EXR_ERR_SUCCESS ||
		    exr_decoding_run(ctx, 0, &dec) != EXR_ERR_SUCCESS)
			goto out;
		*sum += (*buf)[0];
	}
	rc = 0;
out:
	if (inited)
		exr_decoding_destroy(ctx, &dec);
	exr_finish(&ctx);
	return rc;
}

static void *worker(void *arg)
{
	struct job *j = arg;
	float *buf = NULL;
	size_t cap = 0;
	double sum = 0;

	for (;;) {
		int k;
		pthread_mutex_lock(&j->lock);
		k = j->err ? j->total : j->next++;
		pthread_mutex_unlock(&j->lock);
		if (k >= j->total)
			break;
		if (decode_one(dataset_at(j->ds, k % j->n)->path, &buf, &cap,
		               &sum)) {
			pthread_mutex_lock(&j->lock);
			if (!j->err)
				j->err = k % j->n + 1;
			pthread_mutex_unlock(&j->lock);
		}
	}
	pthread_mutex_lock(&j->lock);
	j->checksum += sum;
	pthread_mutex_unlock(&j->lock);
	free(buf);
	return NULL;
}

int main(int argc, char **argv)
{
	struct dataset *ds = NULL;
	struct job j = {0};
	pthread_t th[64];
	int passes, nth, started = 0;
	double t0, t1;
	char msg[512];

	if (argc != 4 || (passes = atoi(argv[2])) < 1 ||
	    (nth = atoi(argv[3])) < 1 || nth > 64) {
		fprintf(stderr,
		        "usage: bench_decode DIR PASSES THREADS(1..64)\n");
		return 2;
	}
	if (dataset_read_dir(argv[1], &ds, msg, sizeof(msg))) {
		fprintf(stderr, "bench_decode: %s\n", msg);
		return 1;
	}
	j.ds = ds;
	j.n = dataset_count(ds);
	j.total = j.n * passes;
	pthread_mutex_init(&j.lock, NULL);
	t0 = now_s();
	for (; started < nth; started++)
		if (pthread_create(&th[started], NULL, worker, &j))
			break;
	if (!started)
		worker(&j);
	for (int t = 0; t < started; t++)
		pthread_join(th[t], NULL);
	t1 = now_s();
	pthread_mutex_destroy(&j.lock);
	if (j.err) {
		fprintf(stderr, "bench_decode: cannot decode %s\n",
		        dataset_at(ds, j.err - 1)->path);
		dataset_free(ds);
		return 1;
	}
	printf("{\"wall_s\": %.6f, \"files\": %d, \"passes\": %d, "
	       "\"threads\": %d, \"checksum\": %.9g}\n",
	       t1 - t0, j.n, passes, started ? started : 1, j.checksum);
	dataset_free(ds);
	return 0;
}
