/* check.h - the assertions every test shares
 *
 * CHECK(cond) and CHECK(cond, fmt, ...) (a printf note), CHECK_EQ(a, b)
 * (compared as long long) and CHECK_NEAR(a, b, tol) (|a - b| <= tol)
 * report file:line and the values, count the failure and carry on, so one
 * run shows every broken case; a test's main() ends with
 * `return check_report();` (exit status 1 on failure).
 *
 * A test that passes one message buffer to the functions it checks
 * defines CHECK_DETAIL to it before including this file (e.g. `static
 * char msg[512];` and `#define CHECK_DETAIL msg`, with `msg, sizeof(msg)`
 * in the calls): every failure then prints it too, which is usually the
 * reason. */
#ifndef OGM_TEST_CHECK_H
#define OGM_TEST_CHECK_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static int check_failures;

#ifdef CHECK_DETAIL
#define CHECK_END_() fprintf(stderr, " (%s)\n", CHECK_DETAIL)
#else
#define CHECK_END_() fputc('\n', stderr)
#endif

#define CHECK_1_(cond)                                                         \
	do {                                                                   \
		if (!(cond)) {                                                 \
			fprintf(stderr, "%s:%d: CHECK(%s) failed", __FILE__,   \
			        __LINE__, #cond);                              \
			CHECK_END_();                                          \
			check_failures++;                                      \
		}                                                              \
	} while (0)
#define CHECK_N_(cond, ...)                                                    \
	do {                                                                   \
		if (!(cond)) {                                                 \
			fprintf(stderr, "%s:%d: CHECK(%s) failed: ", __FILE__, \
			        __LINE__, #cond);                              \
			fprintf(stderr, __VA_ARGS__);                          \
			CHECK_END_();                                          \
			check_failures++;                                      \
		}                                                              \
	} while (0)
/* Picks CHECK_1_ for one argument, CHECK_N_ for 2 to 17 (standard C: no
 * empty __VA_ARGS__, and the note keeps printf format checking). */
#define CHECK_PICK_(a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13,    \
                    a14, a15, a16, a17, name, ...)                             \
	name
#define CHECK(...)                                                             \
	CHECK_PICK_(__VA_ARGS__, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_,       \
	            CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_,          \
	            CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_, CHECK_N_,          \
	            CHECK_N_, CHECK_N_, CHECK_1_, unused)                      \
	(__VA_ARGS__)

#define CHECK_EQ(a, b)                                                         \
	do {                                                                   \
		long long a_ = (long long)(a), b_ = (long long)(b);            \
		if (a_ != b_) {                                                \
			fprintf(stderr,                                        \
			        "%s:%d: %s == %lld, expected %s == %lld",      \
			        __FILE__, __LINE__, #a, a_, #b, b_);           \
			CHECK_END_();                                          \
			check_failures++;                                      \
		}                                                              \
	} while (0)

#define CHECK_NEAR(a, b, tol)                                                  \
	do {                                                                   \
		double a_ = (a), b_ = (b);                                     \
		if (!(fabs(a_ - b_) <= (tol))) {                               \
			fprintf(stderr,                                        \
			        "%s:%d: %s = %.6g, expected %.6g +- %g",       \
			        __FILE__, __LINE__, #a, a_, b_,                \
			        (double)(tol));                                \
			CHECK_END_();                                          \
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

/* A fresh directory /tmp/NAME.XXXXXX into buf (at least 64 bytes); 0 on
 * success, -1 (and a failure counted) if it cannot be made. */
static inline int check_tmpdir(char *buf, size_t len, const char *name)
{
	int n = snprintf(buf, len, "/tmp/%s.XXXXXX", name);
	if (n < 0 || (size_t)n >= len || !mkdtemp(buf)) {
		fprintf(stderr, "cannot make a temporary directory for %s\n",
		        name);
		check_failures++;
		return -1;
	}
	return 0;
}

/* rm -rf PATH; a failure is counted (a test must not leave its tree). */
static inline void check_rmtree(const char *path)
{
	char cmd[1100];
	int n = snprintf(cmd, sizeof(cmd), "rm -rf '%s'", path);
	if (n < 0 || (size_t)n >= sizeof(cmd) || system(cmd) != 0) {
		fprintf(stderr, "cannot remove %s\n", path);
		check_failures++;
	}
}

#endif /* OGM_TEST_CHECK_H */
