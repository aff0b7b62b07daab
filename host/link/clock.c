/* clock.c - monotonic host clock, real (CLOCK_MONOTONIC) or the sim's */
#include "link/clock.h"

#include <errno.h>
#include <stdlib.h>
#include <time.h>

#include "ogm_err.h"
#include "link/simlink.h"

struct clock {
	struct simlink *sim; /* NULL: CLOCK_MONOTONIC */
};

static uint64_t mono_us(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

struct clock *clock_new_real(void)
{
	return calloc(1, sizeof(struct clock));
}

struct clock *clock_new_sim(struct simlink *sl)
{
	struct clock *c = calloc(1, sizeof *c);
	struct sim_endpoint_now now;

	if (!c)
		return NULL;
	c->sim = sl;
	/* WAIT{0} is answered at once with the current virtual time. */
	if (simlink_wait(sl, 0, &now)) {
		free(c);
		return NULL;
	}
	return c;
}

void clock_free(struct clock *c)
{
	free(c);
}

uint64_t clock_now_us(struct clock *c)
{
	return c && c->sim ? simlink_now_us(c->sim) : mono_us();
}

/* poll() without waiting, or with a timeout in wall milliseconds. */
static int poll_fds(struct pollfd *fds, unsigned n, int timeout_ms)
{
	int r;

	for (unsigned i = 0; i < n; i++)
		fds[i].revents = 0;
	r = poll(fds, n, timeout_ms);
	if (r < 0)
		return errno == EINTR ? OGM_ERR_INTERRUPTED : OGM_ERR_IO;
	return r;
}

int clock_wait(struct clock *c, struct pollfd *fds, unsigned n,
               uint64_t until_us)
{
	int r;

	if (c && c->sim) {
		struct sim_endpoint_now now;
		/* Something already readable: virtual time must not run
		 * past it. */
		r = poll_fds(fds, n, 0);
		if (r != 0 || until_us <= simlink_now_us(c->sim))
			return r;
		r = simlink_wait(c->sim, until_us, &now);
		if (r)
			return r;
		/* The sim wrote any data before NOW: it is visible now. */
		return poll_fds(fds, n, 0);
	}
	for (;;) {
		uint64_t t = mono_us();
		uint64_t left = until_us > t ? until_us - t : 0;
		/* Round up: never wake before until_us. */
		int ms = left > 86400000000ull ? 86400000
		                               : (int)((left + 999) / 1000);
		r = poll_fds(fds, n, ms);
		if (r != 0 || mono_us() >= until_us)
			return r;
	}
}

int clock_sleep_us(struct clock *c, uint64_t us)
{
	uint64_t until = clock_now_us(c) + us;

	while (clock_now_us(c) < until) {
		int r = clock_wait(c, NULL, 0, until);
		if (r < 0)
			return r;
	}
	return OGM_OK;
}
