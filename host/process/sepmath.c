/* sepmath.c - quickselect and median for the separation methods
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

double sepmath_median(double *a, int n)
{
	double hi = sepmath_select(a, n, n / 2);
	if (n % 2)
		return hi;
	/* the lower middle is the largest of the lower half */
	double lo = a[0];
	for (int i = 1; i < n / 2; i++)
		lo = a[i] > lo ? a[i] : lo;
	return 0.5 * (lo + hi);
}
