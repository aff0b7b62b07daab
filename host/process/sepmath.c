/* sepmath.c - quickselects and median for the separation methods
 * (see sepmath.h) */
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

double sepmath_median(double *a, int n)
{
	double hi = select_branchfree(a, n, n / 2);
	if (n % 2)
		return hi;
	/* the lower middle is the largest of the lower half */
	double lo = a[0];
	for (int i = 1; i < n / 2; i++)
		lo = a[i] > lo ? a[i] : lo;
	return 0.5 * (lo + hi);
}
