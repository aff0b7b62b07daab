/* encode.c - bench_encode: the encode floor of a separation's outputs
 *
 *   bench_encode OUT THREADS CODEC SCRATCH
 *
 * OUT is a directory `ogm separate` wrote. Its per-direction images
 * (body_specular/ and light_specular/, the 2N files that dominate its
 * writing) are read back in groups of GROUP files, untimed, and then
 * written again, timed, with THREADS threads, codec CODEC and the
 * project's writer without fsync (ogm_exr_write_unsynced: encode into
 * memory, one write to the page cache, rename) into SCRATCH, which must
 * exist and is left empty. This is the least time any implementation
 * that produces these files with this library needs to encode and write
 * them; with bench_decode's floor it gives the least time of the whole
 * separation, arithmetic and durability (syncfs) aside. Prints one JSON
 * object: wall seconds and CPU seconds (user + system, all threads) of
 * the timed writes only, files, raw and written
 * MB.
 */
#include <dirent.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "common/exr.h" // ogm_exr_*
#include "ogm_err.h"

#define GROUP 32

struct job {
	struct ogm_exr **imgs;
	int n, next, err;
	const char *scratch;
	pthread_mutex_t lock;
};

/* CPU seconds (user + system) of the whole process, every thread. */
static double cpu_s(void)
{
	struct rusage ru;

	getrusage(RUSAGE_SELF, &ru);
	return (double)(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
	       1e-6 * (double)(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void *writer(void *arg)
{
	struct job *j = arg;
	char path[4200], msg[512];

	for (;;) {
		int k;
		pthread_mutex_lock(&j->lock);
		k = j->err ? j->n : j->next++;
		pthread_mutex_unlock(&j->lock);
		if (k >= j->n)
			return NULL;
		snprintf(path, sizeof(path), "%s/%d.exr", j->scratch, k);
		if (ogm_exr_write_unsynced(j->imgs[k], path, msg,
		                           sizeof(msg))) {
			pthread_mutex_lock(&j->lock);
			if (!j->err) {
				j->err = 1;
				fprintf(stderr, "bench_encode: %s\n", msg);
			}
			pthread_mutex_unlock(&j->lock);
		}
	}
}

static int cmp_str(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

/* The .exr files of OUT/SUB, sorted, appended to *list. */
static int list_dir(const char *out, const char *sub, char ***list, int *n)
{
	char dir[4096];
	struct dirent *e;
	DIR *d;

	snprintf(dir, sizeof(dir), "%s/%s", out, sub);
	if (!(d = opendir(dir)))
		return -1;
	while ((e = readdir(d))) {
		size_t len = strlen(e->d_name);
		char **nl;
		if (len < 5 || strcmp(e->d_name + len - 4, ".exr"))
			continue;
		nl = realloc(*list, (size_t)(*n + 1) * sizeof(*nl));
		if (!nl)
			break;
		*list = nl;
		nl[*n] = malloc(strlen(dir) + len + 2);
		if (!nl[*n])
			break;
		sprintf(nl[*n], "%s/%s", dir, e->d_name);
		(*n)++;
	}
	closedir(d);
	return 0;
}

int main(int argc, char **argv)
{
	struct ogm_exr *imgs[GROUP];
	enum ogm_exr_compression codec;
	char **files = NULL;
	int nth, nfiles = 0, rc = 0;
	double timed = 0, cpu = 0, raw = 0, written = 0;
	char msg[512];

	if (argc != 5 || (nth = atoi(argv[2])) < 1 || nth > 64 ||
	    ogm_exr_compression_parse(argv[3], &codec, NULL, 0)) {
		fprintf(stderr, "usage: bench_encode OUT THREADS(1..64) "
		                "none|rle|zips|zip|piz SCRATCH\n");
		return 2;
	}
	if (list_dir(argv[1], "body_specular", &files, &nfiles) ||
	    list_dir(argv[1], "light_specular", &files, &nfiles) ||
	    nfiles == 0) {
		fprintf(stderr, "bench_encode: %s: no separate output\n",
		        argv[1]);
		return 1;
	}
	qsort(files, (size_t)nfiles, sizeof(*files), cmp_str);
	for (int g = 0; g < nfiles && !rc; g += GROUP) {
		struct job j = {.imgs = imgs, .scratch = argv[4]};
		pthread_t th[64];
		int started = 0;
		double t0, c0;

		j.n = nfiles - g < GROUP ? nfiles - g : GROUP;
		for (int k = 0; k < j.n; k++) {
			imgs[k] = NULL;
			if (ogm_exr_read(files[g + k], &imgs[k], msg,
			                 sizeof(msg)) ||
			    ogm_exr_set_compression(imgs[k], codec, msg,
			                            sizeof(msg))) {
				fprintf(stderr, "bench_encode: %s\n", msg);
				j.n = k + 1;
				rc = 1;
				break;
			}
			raw += 4.0 * ogm_exr_width(imgs[k]) *
			       ogm_exr_height(imgs[k]) *
			       ogm_exr_channel_count(imgs[k]);
		}
		pthread_mutex_init(&j.lock, NULL);
		t0 = now_s();
		c0 = cpu_s();
		for (; !rc && started < nth; started++)
			if (pthread_create(&th[started], NULL, writer, &j))
				break;
		if (!rc && !started)
			writer(&j);
		for (int t = 0; t < started; t++)
			pthread_join(th[t], NULL);
		timed += now_s() - t0;
		cpu += cpu_s() - c0;
		pthread_mutex_destroy(&j.lock);
		rc = rc || j.err;
		for (int k = 0; k < j.n; k++) {
			char path[4200];
			struct stat st;
			snprintf(path, sizeof(path), "%s/%d.exr", argv[4], k);
			if (!rc && !j.err && stat(path, &st) == 0)
				written += (double)st.st_size;
			unlink(path);
			ogm_exr_free(imgs[k]);
		}
	}
	for (int k = 0; k < nfiles; k++)
		free(files[k]);
	free(files);
	if (rc)
		return 1;
	printf("{\"wall_s\": %.6f, \"cpu_s\": %.6f, \"files\": %d, "
	       "\"threads\": %d, \"codec\": \"%s\", \"raw_mb\": %.3f, "
	       "\"written_mb\": %.6f}\n",
	       timed, cpu, nfiles, nth, argv[3], raw / 1e6, written / 1e6);
	return 0;
}
