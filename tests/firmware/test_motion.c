/* test_motion.c - the profile math of profile.c, exhaustively per step:
 * exact step counts, every axis's last step at the same instant, step times
 * within 2 us of the exact (double precision) trapezoid, no interval shorter
 * than max speed allows, no step earlier than max acceleration allows, a
 * time-optimal duration, and stops that decelerate within the limits. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "ogm_err.h"
#include "profile.h"

/* Exact time (us) of step k of axis i for the plan's phase durations. */
static double exact_time(const struct profile *p, int i, double k)
{
	double ta = p->ta0, tc = p->tc0, n = p->n[i];
	double tot = ta + tc;
	double a = n / (ta * tot); /* steps/us^2 */
	double x1 = 0.5 * a * ta * ta;
	if (k <= x1)
		return sqrt(2.0 * k / a);
	if (k <= n - x1)
		return ta + (k - x1) / (a * ta);
	return 2.0 * ta + tc - sqrt(2.0 * (n - k) / a);
}

/* Ideal duration (us) of the move in double precision. */
static double ideal_duration(const uint32_t n[], const uint32_t v[],
                             const uint32_t a[])
{
	double vs = 1e300, as = 1e300;
	for (int i = 0; i < OGM_NAXES; i++) {
		if (!n[i])
			continue;
		vs = fmin(vs, (double)v[i] / n[i]);
		as = fmin(as, (double)a[i] / n[i]);
	}
	double ta = vs / as;
	if (vs * ta >= 1.0)
		return 2e6 * sqrt(1.0 / as);
	return 1e6 * (ta + 1.0 / vs);
}

static unsigned long long seed = 12345;
static unsigned worst_err_us10; /* worst |t - exact| seen, 0.1 us units */

static void check_plan(const struct profile *p, const uint32_t v[],
                       const uint32_t a[], int stopped)
{
	for (int i = 0; i < OGM_NAXES; i++) {
		uint32_t c = p->count[i];
		if (!p->n[i]) {
			CHECK_EQ(c, 0);
			continue;
		}
		double min_iv = 1e6 / v[i];
		uint32_t prev = 0;
		for (uint32_t k = 1; k <= c; k++) {
			uint32_t t = profile_step_time(p, (uint8_t)i, k);
			if (k > 1) {
				CHECK(t > prev);
				/* rounding to whole us may cost < 1 us, the
				 * float of the accel phase a little more; the
				 * stepper clamps to floor(min_iv) on top */
				if ((double)(t - prev) < min_iv - 1.5) {
					fprintf(stderr,
					        "axis %d step %u: interval %u "
					        "< "
					        "%.2f\n",
					        i, k, t - prev, min_iv);
					check_failures++;
				}
			}
			/* no faster from rest than amax allows ... */
			double early = 1e6 * sqrt(2.0 * k / a[i]);
			CHECK((double)t >= early - 1.0);
			/* ... and enough time left to stop */
			double left = stopped ? p->xend[i] - k : p->n[i] - k;
			double brake =
			        1e6 * sqrt(2.0 * (left > 0 ? left : 0) / a[i]);
			CHECK((double)p->t3 - t >= brake - 1.5);
			if (!stopped) {
				double e = fabs(t - exact_time(p, i, k));
				if (e * 10 > worst_err_us10)
					worst_err_us10 = (unsigned)(e * 10);
				CHECK(e <= 2.0);
			}
			prev = t;
		}
		if (!stopped) {
			CHECK_EQ(c, p->n[i]);
			/* every axis's last step is the end of the profile */
			CHECK_EQ(profile_step_time(p, (uint8_t)i, c), p->t3);
		} else {
			CHECK(c <= p->n[i]);
			CHECK(profile_step_time(p, (uint8_t)i, c) <= p->t3);
		}
	}
}

static void test_random(void)
{
	for (int trial = 0; trial < 300; trial++) {
		uint32_t n[OGM_NAXES], v[OGM_NAXES], a[OGM_NAXES];
		for (int i = 0; i < OGM_NAXES; i++) {
			unsigned r = (unsigned)(check_rand(&seed) % 100);
			n[i] = r < 20   ? 0
			       : r < 35 ? (uint32_t)(1 + check_rand(&seed) % 5)
			                : (uint32_t)(check_rand(&seed) % 20000);
			v[i] = (uint32_t)(100 + check_rand(&seed) % 20000);
			a[i] = (uint32_t)(500 + check_rand(&seed) % 100000);
		}
		struct profile p;
		CHECK_EQ(profile_plan(&p, n, v, a), OGM_OK);
		int any = 0;
		for (int i = 0; i < OGM_NAXES; i++)
			any |= n[i] != 0;
		if (!any) {
			CHECK_EQ(p.t3, 0);
			continue;
		}
		/* time-optimal within rounding to whole microseconds */
		double ideal = ideal_duration(n, v, a);
		if ((double)p.t3 < ideal - 1.0 || (double)p.t3 > ideal + 3.0) {
			fprintf(stderr, "duration %u us, ideal %.1f\n", p.t3,
			        ideal);
			check_failures++;
		}
		/* each axis within its own speed and acceleration */
		for (int i = 0; i < OGM_NAXES; i++) {
			if (!n[i])
				continue;
			double tot = (double)p.ta0 + p.tc0;
			CHECK(n[i] / tot * 1e6 <= v[i] * (1 + 1e-6));
			CHECK(n[i] / (p.ta0 * tot) * 1e12 <= a[i] * (1 + 1e-6));
		}
		check_plan(&p, v, a, 0);
		/* stop somewhere: accel, cruise or decel */
		uint32_t ts = (uint32_t)(check_rand(&seed) % (p.t3 + 1));
		struct profile q = p;
		profile_stop(&q, ts);
		check_plan(&q, v, a, 1);
		if (ts >= p.t2) {
			CHECK(!memcmp(&q, &p, sizeof(p)));
		} else {
			CHECK_EQ(q.t3, ts < p.t1 ? 2 * ts : ts + p.ta0);
			for (int i = 0; i < OGM_NAXES; i++) {
				/* a stop ends where decelerating from ts ends */
				double xs =
				        n[i] ? (ts < p.t1
				                        ? 2.0 * ts * ts / p.c[i]
				                        : n[i] - (double)(p.t2 -
				                                          ts) *
				                                          n[i] /
				                                          (p.ta0 +
				                                           p.tc0))
				             : 0;
				CHECK(fabs((double)q.count[i] - floor(xs)) <=
				      1);
			}
		}
	}
}

static void test_cases(void)
{
	/* one axis, 8000 steps at 4000/s, 8000/s^2: 0.5 s ramps, 1.5 s
	 * cruise -> 2.5 s */
	uint32_t n[OGM_NAXES] = {8000}, v[OGM_NAXES] = {4000, 1, 1, 1, 1},
	         a[OGM_NAXES] = {8000, 1, 1, 1, 1};
	struct profile p;
	CHECK_EQ(profile_plan(&p, n, v, a), OGM_OK);
	CHECK_EQ(p.ta0, 500000);
	CHECK_EQ(p.tc0, 1500000);
	CHECK_EQ(p.t3, 2500000);
	/* cruise steps exactly 250 us apart */
	CHECK_EQ(profile_step_time(&p, 0, 4001) -
	                 profile_step_time(&p, 0, 4000),
	         250);
	/* short move: triangle, 2 x sqrt(1/(8000/100)) s */
	n[0] = 100;
	CHECK_EQ(profile_plan(&p, n, v, a), OGM_OK);
	CHECK_EQ(p.tc0, 0);
	CHECK_EQ(p.ta0, 111804); /* ceil(1e6 * sqrt(100/8000)) */
	/* a single step: at the end of its triangle */
	n[0] = 1;
	CHECK_EQ(profile_plan(&p, n, v, a), OGM_OK);
	CHECK_EQ(p.count[0], 1);
	CHECK_EQ(profile_step_time(&p, 0, 1), p.t3);
	/* limits */
	n[0] = (1u << 24) + 1;
	CHECK_EQ(profile_plan(&p, n, v, a), OGM_ERR_RANGE);
	n[0] = 10;
	a[0] = 0;
	CHECK_EQ(profile_plan(&p, n, v, a), OGM_ERR_INVAL);
	/* 16M steps at 1 step/s: far beyond the longest move */
	n[0] = 1u << 24;
	v[0] = 1;
	a[0] = 1;
	CHECK_EQ(profile_plan(&p, n, v, a), OGM_ERR_RANGE);
	/* nothing to move */
	memset(n, 0, sizeof(n));
	CHECK_EQ(profile_plan(&p, n, v, a), OGM_OK);
	CHECK_EQ(p.t3, 0);
}

int main(void)
{
	test_cases();
	test_random();
	printf("worst step time error vs exact profile: %.1f us\n",
	       worst_err_us10 / 10.0);
	return check_report();
}
