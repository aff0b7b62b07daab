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
 * reorders a. */
double sepmath_median(double *a, int n);

/* The dichromatic split (docs/separation.md section 1): argmin over
 * a, b >= 0 of |v - a (1,1,1) - b c|^2, a into *g, b c into b[3]. Inline:
 * it runs per sample in the band loops. */
static inline void sepmath_dichromatic(const double c[3], const double v[3],
                                       double *g, double b[3])
{
	double uc = c[0] + c[1] + c[2];
	double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
	double uv = v[0] + v[1] + v[2];
	double cv = c[0] * v[0] + c[1] * v[1] + c[2] * v[2];
	double det = 3.0 * cc - uc * uc, a, w;

	if (!(uc > 0) || !(det > 0)) { /* grey body colour */
		*g = uv / 3.0;
		b[0] = b[1] = b[2] = 0;
		return;
	}
	a = (cc * uv - uc * cv) / det;
	w = (3.0 * cv - uc * uv) / det;
	if (a < 0 || w < 0) {
		/* the optimum lies on an edge of the feasible quadrant: take
		 * the better of the two one-colour fits */
		double a1 = uv > 0 ? uv / 3.0 : 0, w2 = cv > 0 ? cv / cc : 0;
		double r1 = 0, r2 = 0;
		for (int i = 0; i < 3; i++) {
			double e1 = v[i] - a1, e2 = v[i] - w2 * c[i];
			r1 += e1 * e1;
			r2 += e2 * e2;
		}
		if (r1 <= r2) {
			a = a1;
			w = 0;
		} else {
			a = 0;
			w = w2;
		}
	}
	*g = a;
	for (int i = 0; i < 3; i++)
		b[i] = w * c[i];
}

#endif /* OGM_SEPMATH_H */
