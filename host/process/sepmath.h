/* sepmath.h - small numerical pieces shared by the separation methods
 *
 * separate.c (the paper's rule and its options) and envelope.c (the
 * envelope method) both use them; a module of its own so that neither
 * calls the other back (separate.c runs envelope.c's per-pixel math).
 */
#ifndef OGM_SEPMATH_H
#define OGM_SEPMATH_H

#define SEPMATH_MAD_SCALE 1.482602218505602 /* 1 / Phi^-1(3/4): MAD -> sd */

/* The k-th smallest of a[0..n-1] (Hoare's quickselect; reorders a so that
 * a[0..k-1] <= a[k] <= a[k+1..n-1]). */
double sepmath_select(double *a, int n, int k);
/* The median of a[0..n-1] (the mean of the middle two for even n);
 * reorders a, by a branch-free partition (the median-mad threshold spends
 * most of its time here, on noisy samples whose comparisons a branch
 * predictor cannot guess): a[0..n/2-1] <= a[n/2] afterwards, but not in
 * sepmath_select's order. */
double sepmath_median(double *a, int n);
/* 1 where the CPU runs AVX2 code (sepmath_median_mad's partitions and
 * separate.c's kernels): asked once by the caller, not per pixel. */
int sepmath_cpu_avx2(void);

/* The median of s[0..n-1] into *median and the median of |s[i] - *median|
 * (the unscaled MAD) into *mad: the values sepmath_median gives (an order
 * statistic is one value whatever the algorithm); s is not modified,
 * tmp: 2n doubles of scratch. With avx2 (sepmath_cpu_avx2()'s answer:
 * the caller asks once) and n >= 32, by three-way partitions four values
 * at a time, out of place, with no branch on a comparison
 * (docs/performance.md); else, or when a value is NaN, by
 * sepmath_median. */
void sepmath_median_mad(const double *s, int n, double *tmp, int avx2,
                        double *median, double *mad);

/* The dichromatic split (docs/separation.md section 1): argmin over
 * a, b >= 0 of |v - a (1,1,1) - b c|^2 for a body colour c (unit sum, or
 * all zero = grey). What depends on c alone is computed once per pixel
 * (sepmath_dichro_init); sepmath_dichro_solve then runs per sample in the
 * band loops (inline for that). */
struct sepmath_dichro {
	double c[3], uc, cc, det;
	double grey; /* 1: c is grey (or zero), everything is light part */
};

static inline void sepmath_dichro_init(const double c[3],
                                       struct sepmath_dichro *k)
{
	k->c[0] = c[0];
	k->c[1] = c[1];
	k->c[2] = c[2];
	k->uc = c[0] + c[1] + c[2];
	k->cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
	k->det = 3.0 * k->cc - k->uc * k->uc;
	k->grey = !(k->uc > 0) || !(k->det > 0);
}

/* One sample v0..v2 split with the constants of sepmath_dichro (one
 * argument each, so that loops over planes of them vectorise): *g = a,
 * *w = b. Branch-free, as no branch predictor guesses which edge of the
 * feasible quadrant a noisy sample falls on: every candidate is computed
 * (a division by zero in a case not taken is discarded) and the case
 * analysis selects one: where the unconstrained optimum has a < 0 or
 * b < 0 it lies on an edge, and the better of the two one-colour fits
 * is taken; a grey c puts everything in the grey part. */
static inline void sepmath_dichro_solve(double c0, double c1, double c2,
                                        double uc, double cc, double det,
                                        double grey, double v0, double v1,
                                        double v2, double *g, double *w)
{
	double uv = v0 + v1 + v2;
	double cv = c0 * v0 + c1 * v1 + c2 * v2;
	double a = (cc * uv - uc * cv) / det;
	double b = (3.0 * cv - uc * uv) / det;
	double u3 = uv / 3.0, q = cv / cc;
	double a1 = uv > 0 ? u3 : 0, w2 = cv > 0 ? q : 0;
	double e0 = v0 - a1, e1 = v1 - a1, e2 = v2 - a1;
	double f0 = v0 - w2 * c0, f1 = v1 - w2 * c1, f2 = v2 - w2 * c2;
	double r1 = e0 * e0 + e1 * e1 + e2 * e2;
	double r2 = f0 * f0 + f1 * f1 + f2 * f2;
	int edge = (a < 0) | (b < 0), first = r1 <= r2;

	a = edge ? (first ? a1 : 0) : a;
	b = edge ? (first ? 0 : w2) : b;
	*g = grey != 0 ? u3 : a;
	*w = grey != 0 ? 0 : b;
}

/* The split of v with the pixel's constants: a into *g, b c into b[3]. */
static inline void sepmath_dichro_split(const struct sepmath_dichro *k,
                                        const double v[3], double *g,
                                        double b[3])
{
	double w;

	sepmath_dichro_solve(k->c[0], k->c[1], k->c[2], k->uc, k->cc, k->det,
	                     k->grey, v[0], v[1], v[2], g, &w);
	for (int i = 0; i < 3; i++)
		b[i] = w * k->c[i];
}

/* The same from c itself (its constants computed for this sample). */
static inline void sepmath_dichromatic(const double c[3], const double v[3],
                                       double *g, double b[3])
{
	struct sepmath_dichro k;

	sepmath_dichro_init(c, &k);
	sepmath_dichro_split(&k, v, g, b);
}

#endif /* OGM_SEPMATH_H */
