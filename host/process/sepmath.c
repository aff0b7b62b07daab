/* sepmath.c - quickselects, median and MAD for the separation methods
 * (see sepmath.h) */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "process/sepmath.h"

/* k-th smallest of a[0..n-1] (reorders a); Hoare's quickselect. */
double sepmath_select(double *a, int n, int k)
{
	int lo = 0, hi = n - 1;

	while (lo < hi) {
		double pivot = a[lo + (hi - lo) / 2];
		int i = lo, j = hi;
		while (i <= j) {
			while (a[i] < pivot)
				i++;
			while (a[j] > pivot)
				j--;
			if (i <= j) {
				double t = a[i];
				a[i] = a[j];
				a[j] = t;
				i++;
				j--;
			}
		}
		if (k <= j)
			hi = j;
		else if (k >= i)
			lo = i;
		else
			break;
	}
	return a[k];
}

static inline void swap_d(double *a, int i, int j)
{
	double t = a[i];
	a[i] = a[j];
	a[j] = t;
}

/* k-th smallest of a[0..n-1] (reorders a: every value before a[k] is at
 * most a[k]): a branch-free partition (Lomuto's, the swap unconditional)
 * around the median of three, with insertion sort for the last few
 * values. A partition whose pivot is the smallest value gathers the
 * values equal to it (else many equal values would shrink the range by
 * one per pass); after 64 passes Hoare's selection finishes. The k-th
 * order statistic is one value whatever the algorithm. */
static double select_branchfree(double *a, int n, int k)
{
	int lo = 0, hi = n - 1;

	for (int pass = 0; hi - lo > 12; pass++) {
		int mid = lo + (hi - lo) / 2, j = lo, e;
		double pivot;
		if (pass == 64)
			return sepmath_select(a + lo, hi - lo + 1, k - lo);
		/* median of a[lo], a[mid], a[hi] into a[hi] */
		if (a[mid] < a[lo])
			swap_d(a, mid, lo);
		if (a[hi] < a[lo])
			swap_d(a, hi, lo);
		if (a[mid] < a[hi])
			swap_d(a, mid, hi);
		pivot = a[hi];
		for (int i = lo; i < hi; i++) {
			double x = a[i];
			a[i] = a[j];
			a[j] = x;
			j += x < pivot;
		}
		a[hi] = a[j];
		a[j] = pivot;
		if (k == j)
			return pivot;
		if (k < j) {
			hi = j - 1;
			continue;
		}
		if (j != lo) { /* values below the pivot: a normal step */
			lo = j + 1;
			continue;
		}
		/* the pivot was the smallest of [lo, hi]: the values equal to
		 * it go next to it */
		lo = j + 1;
		e = lo;
		for (int i = lo; i <= hi; i++) {
			double x = a[i];
			a[i] = a[e];
			a[e] = x;
			e += x <= pivot;
		}
		if (k < e)
			return pivot;
		lo = e;
	}
	for (int i = lo + 1; i <= hi; i++) {
		double x = a[i];
		int j = i - 1;
		for (; j >= lo && a[j] > x; j--)
			a[j + 1] = a[j];
		a[j + 1] = x;
	}
	return a[k];
}

/* The largest of a[0, n) (n > 0). */
static double max_of(const double *a, int n)
{
	double m = a[0];
	for (int i = 1; i < n; i++)
		m = a[i] > m ? a[i] : m;
	return m;
}

double sepmath_median(double *a, int n)
{
	double hi = select_branchfree(a, n, n / 2);
	if (n % 2)
		return hi;
	/* the lower middle is the largest of the lower half */
	return 0.5 * (max_of(a, n / 2) + hi);
}

/* ---- median and MAD by a vectorised three-way partition ---- */

/* Insertion sort of a[0..n-1] (n small). */
static void sort_small(double *a, int n)
{
	for (int i = 1; i < n; i++) {
		double x = a[i];
		int j = i - 1;
		for (; j >= 0 && a[j] > x; j--)
			a[j + 1] = a[j];
		a[j + 1] = x;
	}
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

/* The 32-bit lanes that move the doubles of a 4-bit mask to the front. */
static const int32_t pack4[16][8] = {
        {0, 1, 0, 1, 0, 1, 0, 1}, {0, 1, 0, 1, 0, 1, 0, 1},
        {2, 3, 0, 1, 0, 1, 0, 1}, {0, 1, 2, 3, 0, 1, 0, 1},
        {4, 5, 0, 1, 0, 1, 0, 1}, {0, 1, 4, 5, 0, 1, 0, 1},
        {2, 3, 4, 5, 0, 1, 0, 1}, {0, 1, 2, 3, 4, 5, 0, 1},
        {6, 7, 0, 1, 0, 1, 0, 1}, {0, 1, 6, 7, 0, 1, 0, 1},
        {2, 3, 6, 7, 0, 1, 0, 1}, {0, 1, 2, 3, 6, 7, 0, 1},
        {4, 5, 6, 7, 0, 1, 0, 1}, {0, 1, 4, 5, 6, 7, 0, 1},
        {2, 3, 4, 5, 6, 7, 0, 1}, {0, 1, 2, 3, 4, 5, 6, 7}};

#define AVX2 __attribute__((target("avx2")))

/* v(x): x, or |x - m| when dev (m broadcast in mv). */
static inline AVX2 __m256d dev4(__m256d x, int dev, __m256d mv)
{
	const __m256d sign = _mm256_set1_pd(-0.0);
	return dev ? _mm256_andnot_pd(sign, _mm256_sub_pd(x, mv)) : x;
}

/* One pass over a[0, n) (v applied when dev): the values below p packed
 * into lo, those above into hi (lo may be a itself: it is written behind
 * the reading); the counts into *nl, *nh; returns nonzero on a NaN when
 * chk (a pass after the first reads only values that compared below or
 * above a pivot, never a NaN). Inlined with constant dev and chk: a loop
 * for each. */
static inline __attribute__((always_inline)) AVX2 int
split3(const double *a, int n, int dev, int chk, double m, double p, double *lo,
       double *hi, int *nl, int *nh)
{
	__m256d pv = _mm256_set1_pd(p), mv = _mm256_set1_pd(m), nan;
	int l = 0, h = 0, i = 0, bad = 0;

	nan = _mm256_setzero_pd();
	for (; i + 4 <= n; i += 4) {
		__m256d v = dev4(_mm256_loadu_pd(a + i), dev, mv);
		int ml = _mm256_movemask_pd(_mm256_cmp_pd(v, pv, _CMP_LT_OQ));
		int mh = _mm256_movemask_pd(_mm256_cmp_pd(v, pv, _CMP_GT_OQ));
		__m256i iv = _mm256_castpd_si256(v);
		if (chk)
			nan = _mm256_or_pd(nan,
			                   _mm256_cmp_pd(v, v, _CMP_UNORD_Q));
		_mm256_storeu_si256(
		        (__m256i *)(lo + l),
		        _mm256_permutevar8x32_epi32(
		                iv, _mm256_loadu_si256(
		                            (const __m256i *)pack4[ml])));
		_mm256_storeu_si256(
		        (__m256i *)(hi + h),
		        _mm256_permutevar8x32_epi32(
		                iv, _mm256_loadu_si256(
		                            (const __m256i *)pack4[mh])));
		l += __builtin_popcount((unsigned)ml);
		h += __builtin_popcount((unsigned)mh);
	}
	bad = _mm256_movemask_pd(nan);
	for (; i < n; i++) {
		double x = dev ? fabs(a[i] - m) : a[i];
		lo[l] = x;
		l += x < p;
		hi[h] = x;
		h += x > p;
		bad |= x != x;
	}
	*nl = l;
	*nh = h;
	return bad;
}

/* The k-th smallest of v(s[0, n)) (s not modified; tmp: 2n doubles), or
 * NaN with *bad set when the values hold a NaN; *prev: the (k-1)-th
 * smallest (k > 0). Three-way partitions around the median of three, out
 * of place: each pass keeps the side holding rank k (lows compacted
 * where they were read, highs into the other half of tmp) and ends when
 * k falls among the values equal to the pivot; below 17 values an
 * insertion sort. Rank k-1 comes with it: the values a pass drops below
 * the kept side are the lows and the pivot's equals, whose largest is
 * the pivot (one of the values), so rank k-1 is the pivot when k is the
 * kept side's first rank, else the kept side's own rank k-1. */
static AVX2 double select_avx2(const double *s, int n, int k, int dev, double m,
                               double *tmp, int *bad, double *prev)
{
	double *buf[2] = {tmp, tmp + n};
	const double *a = s;
	int in = 0;               /* a is buf[in] after the first pass */
	double below = -INFINITY; /* the largest value dropped below a */

	for (int pass = 0;; pass++) {
		double x0, x1, x2, p, t[16];
		int nl, nh, lo;
		if (n <= 16 || pass == 64) {
			double *c = n <= 16 ? t : buf[in ^ 1];
			for (int i = 0; i < n; i++)
				c[i] = dev && !pass ? fabs(a[i] - m) : a[i];
			/* both leave every value before c[k] at most c[k] */
			if (n > 16)
				sepmath_select(c, n, k);
			else
				sort_small(c, n);
			*prev = k ? max_of(c, k) : below;
			return c[k];
		}
		x0 = dev && !pass ? fabs(a[0] - m) : a[0];
		x1 = dev && !pass ? fabs(a[n / 2] - m) : a[n / 2];
		x2 = dev && !pass ? fabs(a[n - 1] - m) : a[n - 1];
		p = x0 < x1 ? (x1 < x2   ? x1
		               : x0 < x2 ? x2
		                         : x0)
		            : (x0 < x2   ? x0
		               : x1 < x2 ? x2
		                         : x1);
		lo = pass ? in : 0;
		if (pass)
			split3(a, n, 0, 0, m, p, buf[lo], buf[lo ^ 1], &nl,
			       &nh);
		else if (dev ? split3(a, n, 1, 1, m, p, buf[0], buf[1], &nl,
		                      &nh)
		             : split3(a, n, 0, 1, m, p, buf[0], buf[1], &nl,
		                      &nh)) {
			*bad = 1;
			return NAN;
		}
		if (k < nl) {
			a = buf[lo];
			in = lo;
			n = nl;
		} else if (k >= n - nh) {
			k -= n - nh;
			a = buf[lo ^ 1];
			in = lo ^ 1;
			n = nh;
			below = p;
		} else {
			*prev = k > nl ? p : nl ? max_of(buf[lo], nl) : below;
			return p;
		}
	}
}

/* The median of v(s[0, n)) as sepmath_median gives it: rank n/2, and for
 * even n the mean with rank n/2 - 1 (taken as rank n/2 itself when the
 * two are equal, so that a zero's sign is the one rank n/2 has). */
static AVX2 double median_avx2(const double *s, int n, int dev, double m,
                               double *tmp, int *bad)
{
	double prev, hi = select_avx2(s, n, n / 2, dev, m, tmp, bad, &prev);

	if (*bad || n % 2)
		return hi;
	return 0.5 * ((prev == hi ? hi : prev) + hi);
}

int sepmath_cpu_avx2(void)
{
	__builtin_cpu_init();
	return __builtin_cpu_supports("avx2");
}
#else
static double median_avx2(const double *s, int n, int dev, double m,
                          double *tmp, int *bad)
{
	(void)s, (void)n, (void)dev, (void)m, (void)tmp;
	*bad = 1;
	return 0;
}

int sepmath_cpu_avx2(void)
{
	return 0;
}
#endif

void sepmath_median_mad(const double *s, int n, double *tmp, int avx2,
                        double *median, double *mad)
{
	/* below 32 values the scalar selections are as fast */
	int bad = n < 32 || !avx2;

	if (!bad)
		*median = median_avx2(s, n, 0, 0.0, tmp, &bad);
	if (!bad)
		*mad = median_avx2(s, n, 1, *median, tmp, &bad);
	if (!bad)
		return;
	/* the scalar selections (also for a NaN, whose result is theirs) */
	memcpy(tmp, s, (size_t)n * sizeof(*s));
	*median = sepmath_median(tmp, n);
	for (int i = 0; i < n; i++)
		tmp[i] = fabs(s[i] - *median);
	*mad = sepmath_median(tmp, n);
}
