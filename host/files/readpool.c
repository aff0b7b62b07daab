/* readpool.c - parallel in-order EXR decoding (pthreads)
 *
 * Workers claim the next file index under the lock, but only while it is
 * less than delivered + depth, so slot index % depth is always free when
 * claimed. The consumer waits for its slot to be filled.
 */
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "common/exr.h"
#include "ogm_err.h"
#include "files/readpool.h"

struct slot {
	int index; /* file index held, -1 if empty */
	int err;
	struct ogm_exr *img;
	char msg[512];
};

struct readpool {
	const char *const *paths;
	struct ogm_digest *const *checks; /* per path, may be NULL */
	int n, y0, y1, depth, nthreads;
	pthread_mutex_t lock;
	pthread_cond_t space; /* a slot was freed / stop */
	pthread_cond_t ready; /* a slot was filled */
	int next;             /* next index to claim */
	int delivered;        /* images handed to the consumer */
	int stop;             /* workers must quit */
	int done;             /* consumer saw an error or the end */
	struct slot *slots;
	pthread_t *threads;
};

int readpool_threads(int threads)
{
	long cpus;

	if (threads > 0)
		return threads > 64 ? 64 : threads;
	cpus = sysconf(_SC_NPROCESSORS_ONLN);
	if (cpus < 1)
		cpus = 1;
	return cpus > 8 ? 8 : (int)cpus;
}

/* Decodes file i; a whole-image read also completes its check here (in
 * ogm_exr_read_checked, in the worker), so the consumer gets a verified
 * image or the mismatch. */
static int read_one(struct readpool *p, int i, struct ogm_exr **img, char *msg,
                    size_t len)
{
	struct ogm_digest *check = p->checks ? p->checks[i] : NULL;

	return ogm_exr_read_checked(p->paths[i], p->y1 >= 0 ? p->y0 : 0, p->y1,
	                            check, img, msg, len);
}

static void *worker(void *arg)
{
	struct readpool *p = arg;

	for (;;) {
		struct ogm_exr *img = NULL;
		int i, err;
		char msg[512] = "";

		pthread_mutex_lock(&p->lock);
		while (!p->stop && p->next < p->n &&
		       p->next >= p->delivered + p->depth)
			pthread_cond_wait(&p->space, &p->lock);
		if (p->stop || p->next >= p->n) {
			pthread_mutex_unlock(&p->lock);
			return NULL;
		}
		i = p->next++;
		pthread_mutex_unlock(&p->lock);

		err = read_one(p, i, &img, msg, sizeof(msg));

		pthread_mutex_lock(&p->lock);
		struct slot *s = &p->slots[i % p->depth];
		s->index = i;
		s->err = err;
		s->img = img;
		memcpy(s->msg, msg, sizeof(msg));
		pthread_cond_broadcast(&p->ready);
		pthread_mutex_unlock(&p->lock);
	}
}

int readpool_new(const char *const *paths, struct ogm_digest *const *checks,
                 int n, int y0, int y1, int threads, int depth,
                 struct readpool **out, char *msg, size_t len)
{
	struct readpool *p = calloc(1, sizeof(*p));
	int started = 0;

	*out = NULL;
	if (!p)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "cannot start decoder threads");
	p->paths = paths;
	p->checks = checks;
	p->n = n;
	p->y0 = y0;
	p->y1 = y1;
	p->nthreads = readpool_threads(threads);
	if (p->nthreads > n)
		p->nthreads = n > 0 ? n : 1;
	p->depth = depth > 0 ? depth : 2 * p->nthreads;
	p->slots = calloc((size_t)p->depth, sizeof(*p->slots));
	p->threads = calloc((size_t)p->nthreads, sizeof(*p->threads));
	if (!p->slots || !p->threads) {
		free(p->slots);
		free(p->threads);
		free(p);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "cannot start decoder threads");
	}
	for (int i = 0; i < p->depth; i++)
		p->slots[i].index = -1;
	pthread_mutex_init(&p->lock, NULL);
	pthread_cond_init(&p->space, NULL);
	pthread_cond_init(&p->ready, NULL);
	for (; started < p->nthreads; started++)
		if (pthread_create(&p->threads[started], NULL, worker, p))
			break;
	p->nthreads = started;
	if (!started) {
		readpool_free(p);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "cannot start decoder threads");
	}
	*out = p;
	return OGM_OK;
}

int readpool_next(struct readpool *p, struct ogm_exr **img, char *msg,
                  size_t len)
{
	struct slot *s;
	int i, err;

	*img = NULL;
	pthread_mutex_lock(&p->lock);
	if (p->done || p->delivered >= p->n) {
		p->done = 1;
		pthread_mutex_unlock(&p->lock);
		return ogm_errmsg_set(msg, len, OGM_ERR_STATE,
		                      "no more images");
	}
	i = p->delivered;
	s = &p->slots[i % p->depth];
	while (s->index != i)
		pthread_cond_wait(&p->ready, &p->lock);
	err = s->err;
	*img = s->img;
	if (err)
		ogm_errmsg_set(msg, len, err, "%s", s->msg);
	s->index = -1;
	s->img = NULL;
	p->delivered++;
	if (err) {
		p->done = 1;
		p->stop = 1;
	}
	pthread_cond_broadcast(&p->space);
	pthread_mutex_unlock(&p->lock);
	return err;
}

void readpool_free(struct readpool *p)
{
	if (!p)
		return;
	pthread_mutex_lock(&p->lock);
	p->stop = 1;
	pthread_cond_broadcast(&p->space);
	pthread_mutex_unlock(&p->lock);
	for (int i = 0; i < p->nthreads; i++)
		pthread_join(p->threads[i], NULL);
	for (int i = 0; i < p->depth; i++)
		ogm_exr_free(p->slots[i].img);
	pthread_cond_destroy(&p->space);
	pthread_cond_destroy(&p->ready);
	pthread_mutex_destroy(&p->lock);
	free(p->slots);
	free(p->threads);
	free(p);
}
