/* check.h - minimal assertions for the protocol tests
 *
 * CHECK() and CHECK_EQ() report file:line and the values, count the
 * failure and carry on, so one run shows every broken case; a test's
 * main() ends with `return check_report();` (exit status 1 on failure). */
#ifndef OGM_TEST_CHECK_H
#define OGM_TEST_CHECK_H

#include <stdio.h>

static int check_failures;

#define CHECK(cond)                                                            \
	do {                                                                   \
		if (!(cond)) {                                                 \
			fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, \
			        __LINE__, #cond);                              \
			check_failures++;                                      \
		}                                                              \
	} while (0)

#define CHECK_EQ(a, b)                                                         \
	do {                                                                   \
		long long a_ = (long long)(a), b_ = (long long)(b);            \
		if (a_ != b_) {                                                \
			fprintf(stderr,                                        \
			        "%s:%d: %s == %lld, expected %s == %lld\n",    \
			        __FILE__, __LINE__, #a, a_, #b, b_);           \
			check_failures++;                                      \
		}                                                              \
	} while (0)

static inline int check_report(void)
{
	if (check_failures)
		fprintf(stderr, "%d check(s) failed\n", check_failures);
	return check_failures ? 1 : 0;
}

/* Deterministic PRNG (xorshift64*): the same seed gives the same run on
 * every machine, so a failure reproduces. */
static inline unsigned long long check_rand(unsigned long long *s)
{
	*s ^= *s >> 12;
	*s ^= *s << 25;
	*s ^= *s >> 27;
	return *s * 2685821657736338717ull;
}

#endif /* OGM_TEST_CHECK_H */
