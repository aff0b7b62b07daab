/* envelope.c - the `envelope` separation method's per-pixel and per-band math
 *
 * See envelope.h for the steps and docs/separation.md for why; this file
 * is the arithmetic. The colour split of a sample into grey and a body
 * colour is the dichromatic NNLS of sepmath.h, as in separate.c, so both
 * methods give the same split of the same vector.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "process/envelope.h"
#include "process/sepmath.h" // sepmath_dichromatic, _select, MAD_SCALE

/* Residuals below this many noise sds carry no usable colour. */
#define RELIABLE_SD 5.0
/* |sum of off-grey chromaticities|^2 over their sum of squares above this
 * (an effective count: about 1 for noise, e^-6 to exceed by chance) means
 * the residuals share a hue: there is a body-coloured specular. */
#define HUE_SIGNIFICANCE 6.0

/* The order-preserving unsigned key of a double (negative values bit-
 * flipped, positive ones with the sign bit set) and back. */
static uint64_t key_of(double v)
{
	uint64_t u;
	memcpy(&u, &v, sizeof(u));
	return u ^ (-(u >> 63) | (uint64_t)1 << 63);
}

static double value_of(uint64_t u)
{
	double v;
	u = u >> 63 ? u & ~((uint64_t)1 << 63) : ~u;
	memcpy(&v, &u, sizeof(v));
	return v;
}

/* The byte passes of sort_values: 3 on the 24 key bits from the highest
 * one in which the keys differ down (the sign and exponent bits above
 * it, alike in every key, order nothing), up to 5 on 40 where keys alike
 * in those 24 bits could be many. */
#define RADIX_PASSES 3
#define RADIX_MAX 5
/* Keys alike in the sorted bits are alike in their lowest byte: with at
 * most this many keys per value of that byte, the insertion sort after
 * the passes has runs this short (at most 16 n moves). */
#define RUN_MAX 32
/* More keys than this per value of the lowest sorted byte: the next byte
 * down is sorted too (an insertion move costs a mispredicted branch,
 * several times a radix pass's share per key). */
#define RUN_WIDEN 4

/* Insertion sort of s[0..n-1] by value. Stable, so the keys' order of
 * equal values (-0 before +0) that the radix passes left stays. */
static void insertion_sort(double *s, int n)
{
	for (int i = 1; i < n; i++) {
		double v = s[i];
		int j = i;
		for (; j > 0 && s[j - 1] > v; j--)
			s[j] = s[j - 1];
		s[j] = v;
	}
}

#define COUNT_BYTE(b) cnt[b][(u >> 8 * (b)) & 255]++

/* The histograms of the `nb` key bytes from bit sh (keys in s). */
static void histograms(const double *s, int n, int sh, int nb, int cnt[][256])
{
	memset(cnt, 0, (size_t)nb * sizeof(*cnt));
	for (int i = 0; i < n; i++) {
		uint64_t u;
		memcpy(&u, &s[i], sizeof(u));
		u >>= sh;
		/* the usual byte counts unrolled */
		if (nb == 3) {
			COUNT_BYTE(0);
			COUNT_BYTE(1);
			COUNT_BYTE(2);
		} else if (nb == 2) {
			COUNT_BYTE(0);
			COUNT_BYTE(1);
		} else {
			for (int b = 0; b < nb; b++)
				COUNT_BYTE(b);
		}
	}
}

/* The most keys that share one value of a byte. */
static int most_alike(const int cnt[256])
{
	int most = 0;

	for (int v = 0; v < 256; v++)
		most = cnt[v] > most ? cnt[v] : most;
	return most;
}

/* s[0..n-1] (keys) in ascending order on the key bytes b0 .. nb-1 from
 * bit `base`, as values; buf: n doubles of scratch holding the keys too.
 * A pass is skipped where every key has the same byte (the top one holds
 * the highest differing bit: one pass at least). */
static void radix_passes(double *s, int n, int base, int b0, int nb,
                         int cnt[RADIX_MAX][256], uint64_t u0, double *buf)
{
	int pass[RADIX_MAX], np = 0;
	double *src, *dst;

	for (int b = b0; b < nb; b++)
		if (cnt[b][(u0 >> (base + 8 * b)) & 255] != n)
			pass[np++] = b;
	src = np % 2 ? buf : s;
	dst = np % 2 ? s : buf;
	for (int p = 0; p < np; p++) {
		int pos = 0, b = pass[p], sh = base + 8 * b, *at = cnt[b];
		for (int v = 0; v < 256; v++) {
			int c = at[v];
			at[v] = pos;
			pos += c;
		}
		/* keys, and the values in the last pass (two loops: no test
		 * per key) */
		if (p < np - 1) {
			for (int i = 0; i < n; i++) {
				uint64_t u;
				memcpy(&u, &src[i], sizeof(u));
				memcpy(&dst[at[(u >> sh) & 255]++], &u,
				       sizeof(u));
			}
		} else {
			for (int i = 0; i < n; i++) {
				uint64_t u;
				memcpy(&u, &src[i], sizeof(u));
				dst[at[(u >> sh) & 255]++] = value_of(u);
			}
		}
		double *x = src;
		src = dst;
		dst = x;
	}
}

/* s = t[0..n-1] in ascending order (s may be t); buf: n doubles of
 * scratch. An LSD radix sort on the 24 key bits from the highest one
 * that differs between the keys, then an insertion sort that orders the
 * few keys alike in those bits: a few n operations, against the repeated
 * selections over the set that step 1 would otherwise need. Where more
 * than RUN_WIDEN keys share the lowest sorted byte (near-ties under a
 * sign or binade spread that the 24 bits go to), the passes take 32 or 40
 * bits from the highest differing one (as many as a sort on the top 40
 * bits does); where that still leaves more than RUN_MAX keys per value of
 * the lowest byte, each run of keys alike in the sorted bits is sorted
 * on its own, the long ones by this function on the 24 or fewer bits
 * below (which it sorts fully). So a few n operations whatever the
 * values. The result is the keys' order whatever the bits sorted on: a
 * zero's sign bit, the only difference of two equal values, is the
 * highest differing bit where it occurs. */
static void sort_values(const double *t, int n, double *s, double *buf)
{
	int cnt[RADIX_MAX][256], hb, lo, base, b0 = 2, nb = RADIX_MAX, few;
	uint64_t u0 = key_of(t[0]), diff = 0;
	double v0 = t[0];

	/* the keys in both arrays, so that the last pass can write s */
	for (int i = 0; i < n; i++) {
		uint64_t u = key_of(t[i]);
		memcpy(&s[i], &u, sizeof(u));
		memcpy(&buf[i], &u, sizeof(u));
		diff |= u ^ u0;
	}
	if (!diff) {
		/* the keys, so the values, all alike (t may be s) */
		for (int i = 0; i < n; i++)
			s[i] = v0;
		return;
	}
	for (hb = 0; diff >> hb >> 1; hb++)
		;
	/* the 24 bits as the top 3 of 5 bytes from base */
	lo = hb > 8 * RADIX_PASSES - 1 ? hb - (8 * RADIX_PASSES - 1) : 0;
	base = lo - 16;
	histograms(s, n, lo, RADIX_PASSES, cnt + 2);
	few = !lo || most_alike(cnt[2]) <= RUN_WIDEN;
	if (!few) {
		if (base >= 0) {
			histograms(s, n, base, 2, cnt);
		} else {
			base = 0;
			nb = hb / 8 + 1;
			histograms(s, n, 0, nb, cnt);
		}
		b0 = nb == RADIX_MAX && most_alike(cnt[1]) <= RUN_WIDEN;
		few = b0 || most_alike(cnt[0]) <= RUN_MAX;
	}
	radix_passes(s, n, base, b0, nb, cnt, u0, buf);
	lo = base + 8 * b0;
	/* no key differs below the sorted bits: in order */
	if (!(diff & (((uint64_t)1 << lo) - 1)))
		return;
	if (few) {
		insertion_sort(s, n);
		return;
	}
	for (int a = 0, e; a < n; a = e) {
		uint64_t p = key_of(s[a]) >> lo;
		for (e = a + 1; e < n && key_of(s[e]) >> lo == p; e++)
			;
		if (e - a > RUN_MAX)
			sort_values(s + a, e - a, s + a, buf + a);
		else
			insertion_sort(s + a, e - a);
	}
}

/* The number of s[0..n-1] (ascending) below hi. */
static int count_below(const double *s, int n, double hi)
{
	int lo = 0;

	while (n > 0) {
		int half = n / 2;
		if (s[lo + half] < hi) {
			lo += half + 1;
			n -= half + 1;
		} else {
			n = half;
		}
	}
	return lo;
}

/* Step 1 reads the sorted totals only up to the median of all of them:
 * the medians of its shrinking sets are below it, the noise below them.
 * Sorting the lowest half (and a margin) is enough, the others above it
 * in no order, with its counts taken past the sorted part by a scan. */
#define LOW_SAMPLES 64
/* The partition's pivot: this rank of the LOW_SAMPLES, about the 60 %
 * quantile of an even sample of the totals (where fewer than half of
 * them are below it, all are sorted: 9 of 9216 pixels of a 96 x 96
 * silk-red dataset). */
#define LOW_RANK 38
/* Fewer totals than this are sorted whole. */
#define LOW_MIN 128

/* s[0..m) = the m smallest of t[0..n-1] (m >= need) ascending, as
 * sort_values orders them, s[m..n) the others, none below s[m - 1], in
 * no order; returns m. The pivot is a quantile of an even sample of t;
 * where fewer than `need` totals are below it, the whole of t is sorted
 * (m = n). buf: n doubles of scratch. */
static int sort_lowest(const double *t, int n, int need, double *s, double *buf)
{
	double smp[LOW_SAMPLES], p;
	int lo = 0, hi = n;

	if (n < LOW_MIN || need >= n) {
		sort_values(t, n, s, buf);
		return n;
	}
	for (int i = 0; i < LOW_SAMPLES; i++)
		smp[i] = t[(int)((long)i * n / LOW_SAMPLES)];
	p = sepmath_select(smp, LOW_SAMPLES, LOW_RANK);
	/* below p to the front, the others to the back (both slots are free
	 * until the last total: one of the two writes stays) */
	for (int i = 0; i < n; i++) {
		double v = t[i];
		int below = v < p;
		s[lo] = v;
		s[hi - 1] = v;
		lo += below;
		hi -= !below;
	}
	if (lo < need) {
		sort_values(t, n, s, buf);
		return n;
	}
	/* every value below p is below every other (a smaller key too): the
	 * sorted front is the front of the whole sorted t */
	sort_values(s, lo, s, buf);
	return lo;
}

/* The number of s[0..n-1] below hi, s as sort_lowest leaves it (the
 * first m ascending, the rest not below s[m - 1]): what count_below gives
 * on the fully sorted values. */
static int count_lowest(const double *s, int n, int m, double hi)
{
	int c = m;

	if (m == n || !(hi > s[m - 1]))
		return count_below(s, m, hi);
	for (int i = m; i < n; i++)
		c += s[i] < hi;
	return c;
}

/* The median of s[a..b-1] (ascending; b > a) as sepmath_median gives it. */
static double sorted_median(const double *s, int a, int b)
{
	int m = b - a;
	return m % 2 ? s[a + m / 2] : 0.5 * (s[a + m / 2 - 1] + s[a + m / 2]);
}

/* One step of the envelope: the set { t < hi } (the first cnt of the
 * sorted s) gives the centre and the noise from the lower side, the
 * median of centre - s over the set's samples below the centre (those
 * differences are the first lo of s in descending order). s is sorted
 * up to m > cnt / 2 (sort_lowest): the centre is not above s[m - 1], so
 * the count below it is the first m's. */
static void centre_noise(const double *s, int cnt, int m, double *centre,
                         double *noise)
{
	int lo, h;

	*centre = sorted_median(s, 0, cnt);
	lo = count_below(s, cnt < m ? cnt : m, *centre);
	h = lo / 2;
	if (!lo)
		*noise = 0;
	else if (lo % 2)
		*noise = SEPMATH_MAD_SCALE * (*centre - s[lo - 1 - h]);
	else
		*noise = SEPMATH_MAD_SCALE *
		         (0.5 *
		          ((*centre - s[lo - h]) + (*centre - s[lo - 1 - h])));
}

/* The noise from the lowest eighth of the samples (s ascending): for
 * normal noise alone their span is about 1.25 sd (n = 72 to 648), so this
 * bounds the noise where a lobe's tail rises slowly under every sample. */
static double low_span_noise(const double *s, int n)
{
	int k = n / 8;

	if (k < 2)
		return INFINITY;
	return (s[k] - s[0]) / 1.25;
}

/* The eigenvalues of the symmetric a (entries at most 1 in size) with
 * the trigonometric formula for a symmetric 3 x 3: with q = tr a / 3 and
 * p the rms size of a - q I, they are q + 2 p cos(phi + 2 pi j / 3),
 * phi = acos(r) / 3, r = det((a - q I) / p) / 2; l[0] the least (j = 1),
 * l[1] the largest (j = 0). Returns r, or 2 where p = 0 (a = q I). */
static double eigenvalues(const double a[3][3], double l[2])
{
	double q = (a[0][0] + a[1][1] + a[2][2]) / 3, b[3][3], p, r, phi;

	p = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
	p = 2 * p + (a[0][0] - q) * (a[0][0] - q) +
	    (a[1][1] - q) * (a[1][1] - q) + (a[2][2] - q) * (a[2][2] - q);
	p = sqrt(p / 6);
	l[0] = l[1] = q;
	if (!(p > 0))
		return 2;
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			b[i][j] = (a[i][j] - (i == j ? q : 0)) / p;
	r = 0.5 * (b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) -
	           b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0]) +
	           b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]));
	r = r < -1 ? -1 : r > 1 ? 1 : r;
	phi = acos(r) / 3;
	l[0] = q + 2 * p * cos(phi + 2 * M_PI / 3);
	l[1] = q + 2 * p * cos(phi);
	return r;
}

/* The unit eigenvector u of a for its simple eigenvalue l: the rows of
 * a - l I are normal to it, so it is their largest cross product. 0
 * where they have none (no simple eigenvalue to rounding). */
static int eigenvector(const double a[3][3], double l, double u[3])
{
	double m[3][3], best = 0;

	memcpy(m, a, sizeof(m));
	for (int i = 0; i < 3; i++)
		m[i][i] -= l;
	for (int i = 0; i < 3; i++) {
		const double *x = m[i], *y = m[(i + 1) % 3];
		double v[3] = {x[1] * y[2] - x[2] * y[1],
		               x[2] * y[0] - x[0] * y[2],
		               x[0] * y[1] - x[1] * y[0]};
		double n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
		if (n2 > best) {
			best = n2;
			memcpy(u, v, sizeof(v));
		}
	}
	if (!(best > 0))
		return 0;
	best = sqrt(best);
	for (int i = 0; i < 3; i++)
		u[i] /= best;
	return 1;
}

/* The unit vector u of a's least spread normal to its unit eigenvector v:
 * in an orthonormal basis e, f of the plane normal to v, a is the 2 x 2
 * [[x, y], [y, z]], whose major axis is at angle atan2(2 y, x - z) / 2
 * from e; u is normal to it. */
static void least_in_plane(const double a[3][3], const double v[3], double u[3])
{
	double e[3], f[3], ae[3], af[3], x = 0, y = 0, z = 0, l, t;
	int k = fabs(v[0]) <= fabs(v[1]) ? 0 : 1;

	/* e: v crossed with the axis least along it */
	k = fabs(v[2]) < fabs(v[k]) ? 2 : k;
	e[0] = k == 0 ? 0 : k == 1 ? v[2] : -v[1];
	e[1] = k == 0 ? -v[2] : k == 1 ? 0 : v[0];
	e[2] = k == 0 ? v[1] : k == 1 ? -v[0] : 0;
	l = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
	for (int i = 0; i < 3; i++)
		e[i] /= l;
	f[0] = v[1] * e[2] - v[2] * e[1];
	f[1] = v[2] * e[0] - v[0] * e[2];
	f[2] = v[0] * e[1] - v[1] * e[0];
	for (int i = 0; i < 3; i++) {
		ae[i] = a[i][0] * e[0] + a[i][1] * e[1] + a[i][2] * e[2];
		af[i] = a[i][0] * f[0] + a[i][1] * f[1] + a[i][2] * f[2];
	}
	for (int i = 0; i < 3; i++) {
		x += e[i] * ae[i];
		y += e[i] * af[i];
		z += f[i] * af[i];
	}
	t = 0.5 * atan2(2 * y, x - z);
	for (int i = 0; i < 3; i++)
		u[i] = cos(t) * f[i] - sin(t) * e[i];
}

/* The unit vector u of the smallest spread of the 3 x 3 covariance c:
 * the eigenvector of its least eigenvalue, in closed form. Where that
 * eigenvalue is the one apart from the other two (r < 0), the null
 * vector of c - l0 I; otherwise the largest is (r >= 0: the least two
 * may be close, where the formula's eigenvalues are accurate to only the
 * root of the rounding), and u is the least axis in the plane normal to
 * its eigenvector, which the 2 x 2 there gives to rounding. 1/sqrt(3)
 * each where every direction is alike (c a multiple of I, or zero) or c
 * is not finite: colour_noise then reads the same spread whatever u is
 * (none where c is 0 or not finite). */
static void least_axis(double c[3][3], double u[3])
{
	double a[3][3], s = 0, l[2], r, v[3];

	u[0] = u[1] = u[2] = 1 / sqrt(3.0);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			s = fabs(c[i][j]) > s ? fabs(c[i][j]) : s;
	if (!(s > 0) || !isfinite(s))
		return;
	/* scaled to entries of at most 1: no square underflows */
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			a[i][j] = c[i][j] / s;
	r = eigenvalues(a, l);
	if (r > 1)
		return;
	if (r < 0) {
		if (!eigenvector(a, l[0], v))
			return;
		memcpy(u, v, sizeof(v));
	} else if (eigenvector(a, l[1], v)) {
		least_in_plane(a, v, u);
	}
}

/* The raw moments colour_noise takes. */
#define MOMENTS 9

/* The noise from the colour no reflection adds to: the samples are the
 * constant diffuse plus grey and one body-coloured lobe, so they lie in a
 * plane of RGB up to the noise; their sd normal to it (the covariance's
 * least axis) is noise alone, even where lobes reach every direction (a
 * lobe sample's larger noise and any colour off the plane only raise it:
 * the bound errs high, where it is harmless). As the sd of R+G+B, from
 * the raw sums of R, G, B, RR, RG, RB, GG, GB, BB. */
static double colour_noise(const double sum[MOMENTS], int n)
{
	double m[3], c[3][3], u[3], var = 0, ratio = 0;
	double s0 = sum[0], s1 = sum[1], s2 = sum[2], s00 = sum[3];
	double s01 = sum[4], s02 = sum[5], s11 = sum[6], s12 = sum[7];
	double s22 = sum[8];

	if (n < 8)
		return INFINITY;
	m[0] = s0 / n;
	m[1] = s1 / n;
	m[2] = s2 / n;
	c[0][0] = s00 - s0 * m[0];
	c[0][1] = c[1][0] = s01 - s0 * m[1];
	c[0][2] = c[2][0] = s02 - s0 * m[2];
	c[1][1] = s11 - s1 * m[1];
	c[1][2] = c[2][1] = s12 - s1 * m[2];
	c[2][2] = s22 - s2 * m[2];
	least_axis(c, u);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			var += u[i] * c[i][j] * u[j] / n;
	/* var(R+G+B) / var(u . noise) for channel noise sd ~ level^p: the
	 * largest of p = 0 (constant), 1/2 (photon noise), 1 (relative),
	 * so that the bound is not below the noise of any of them */
	for (int p = 0; p <= 2; p++) {
		double num = 0, den = 0;
		for (int i = 0; i < 3; i++) {
			double w = p == 0   ? 1
			           : p == 1 ? fabs(m[i])
			                    : m[i] * m[i];
			num += w;
			den += u[i] * u[i] * w;
		}
		if (den > 0 && num / den > ratio)
			ratio = num / den;
	}
	return ratio > 0 && var > 0 ? sqrt(ratio * var) : INFINITY;
}

/* Step 1: the threshold of the diffuse set (INFINITY: all samples); tmp:
 * 2n doubles. Every median and count of the iteration comes from one
 * copy of t sorted up to its median (sort_lowest). */
static double lower_envelope(const double moments[MOMENTS], const double *t,
                             int n, double k, double *tmp, double *noise)
{
	double *s = tmp, hi = INFINITY, centre, sd, cap;
	int cnt, m, minset = n / 20 > 3 ? n / 20 : 3;

	*noise = 0;
	if (n < 1)
		return hi;
	m = sort_lowest(t, n, n / 2 + 1, s, tmp + n);
	cap = low_span_noise(s, n);
	sd = colour_noise(moments, n);
	cap = sd < cap ? sd : cap;
	cnt = n;
	for (int it = 0; it < 64; it++) {
		double nhi;
		int set = count_lowest(s, n, m, hi), c2;
		if (!set)
			break;
		centre_noise(s, set, m, &centre, &sd);
		sd = sd < cap ? sd : cap;
		nhi = centre + k * sd;
		c2 = count_lowest(s, n, m, nhi);
		/* the set only shrinks; a set too small to hold the floor
		 * (sd = 0: a constant pixel) keeps the previous one */
		if (c2 < minset || !(nhi < hi))
			break;
		hi = nhi;
		*noise = sd;
		if (c2 == cnt)
			break;
		cnt = c2;
	}
	return hi;
}

/* The mean of the `top` largest of a[0..n-1] (a is reordered). */
static double top_mean(double *a, int n, int top)
{
	double sum = 0;

	sepmath_select(a, n, n - top);
	/* quickselect leaves the `top` largest after position n - top */
	for (int i = n - top; i < n; i++)
		sum += a[i];
	return sum / top;
}

/* Whether the residuals reach their largest saturation often (at least
 * PLATEAU_SHARE of them within PLATEAU_NEAR of it): then some directions
 * see the body-coloured specular alone, and the cone's edge is measured.
 * Otherwise (both lobes everywhere, as in fibre cloth) every residual is
 * a mixture and the edge is not in the data. */
#define PLATEAU_SHARE 0.2
#define PLATEAU_NEAR 0.8
static int plateau(const double *h, int m, double sat)
{
	int near = 0;
	for (int j = 0; j < m; j++)
		near += h[j] >= PLATEAU_NEAR * sat;
	return near >= PLATEAU_SHARE * m;
}

/* The saturation at which the unit-sum colour 1/3 + s e loses its first
 * channel: the most saturated colour of that hue (min-RGB's prior, "one
 * channel is zero", applied along the measured hue). */
static double boundary_saturation(const double e[3])
{
	double s = INFINITY;
	for (int i = 0; i < 3; i++)
		if (e[i] < 0 && -1.0 / (3.0 * e[i]) < s)
			s = -1.0 / (3.0 * e[i]);
	return isfinite(s) ? s : 0;
}

/* Step 2: the body colour from the residuals of the specular samples;
 * 1 when its saturation was measured (a plateau), 0 when it is the hue's
 * boundary colour or grey (c = 0). */
static int body_colour(const float *rgb, int n, const double *t, double thr,
                       const double dsum[3], double noise, double *h,
                       double c[3])
{
	double p_sum[3] = {0}, q = 0, e[3], len, sat, sum = 0;
	int m = 0, measured;
	/* the off-grey unit-sum colour of every reliable residual, kept in
	 * h (3 per sample) until the hue is known */
	for (int d = 0; d < n; d++) {
		double r[3], sr;
		if (!(t[d] >= thr))
			continue;
		for (int i = 0; i < 3; i++)
			r[i] = rgb[3 * d + i] - dsum[i];
		sr = r[0] + r[1] + r[2];
		if (!(sr > RELIABLE_SD * noise) || !(sr > 0))
			continue;
		for (int i = 0; i < 3; i++) {
			h[3 * m + i] = r[i] / sr - 1.0 / 3.0;
			/* weighted by the residual's size: the off-grey
			 * part of r itself, whose noise does not grow as r
			 * shrinks */
			p_sum[i] += sr * h[3 * m + i];
			q += sr * sr * h[3 * m + i] * h[3 * m + i];
		}
		m++;
	}
	c[0] = c[1] = c[2] = 0;
	len = sqrt(p_sum[0] * p_sum[0] + p_sum[1] * p_sum[1] +
	           p_sum[2] * p_sum[2]);
	/* no hue shared by the residuals beyond chance: grey */
	if (!m || !(len * len > HUE_SIGNIFICANCE * q))
		return 0;
	for (int i = 0; i < 3; i++)
		e[i] = p_sum[i] / len;
	for (int j = 0; j < m; j++)
		h[j] = h[3 * j] * e[0] + h[3 * j + 1] * e[1] +
		       h[3 * j + 2] * e[2];
	sat = top_mean(h, m, m / 10 > 1 ? m / 10 : 1);
	measured = plateau(h, m, sat);
	if (!measured)
		sat = boundary_saturation(e);
	for (int i = 0; i < 3; i++) {
		c[i] = 1.0 / 3.0 + sat * e[i];
		/* at the boundary one channel is exactly zero */
		c[i] = c[i] > 1e-9 ? c[i] : 0;
		sum += c[i];
	}
	for (int i = 0; i < 3; i++)
		c[i] /= sum;
	return measured;
}

/* The dichromatic split of v into grey g and body b along c (grey c:
 * all grey, not negative). */
static void split(const double c[3], const double v[3], double *g, double b[3])
{
	sepmath_dichromatic(c, v, g, b);
	if (*g < 0)
		*g = 0;
}

/* Step 4's weights of the channels for a grey residual: the inverse of
 * each channel's noise variance, measured as the spread of the diffuse
 * set's samples (win: the nd RGB samples in the window of
 * envelope_pixel) about their mean d; unit sum. A grey residual is the
 * same in every channel up to the noise, so this weighted mean is its
 * minimum-variance estimate; the plain mean carries the noisiest
 * channel's noise (noise grows with level: the body colour's brightest
 * channel). 1/3 each when a spread is not measured (fewer than 3
 * samples, or noise-free data). */
static void channel_weights(const double *win, int nd, const double d[3],
                            double w[3])
{
	double v[3] = {0}, sum = 0;

	w[0] = w[1] = w[2] = 1.0 / 3.0;
	if (nd < 3)
		return;
	for (int i = 0; i < nd; i++) {
		double e0 = win[3 * i] - d[0], e1 = win[3 * i + 1] - d[1];
		double e2 = win[3 * i + 2] - d[2];
		v[0] += e0 * e0;
		v[1] += e1 * e1;
		v[2] += e2 * e2;
	}
	if (!(v[0] > 0 && v[1] > 0 && v[2] > 0))
		return;
	for (int j = 0; j < 3; j++)
		sum += 1 / v[j];
	for (int j = 0; j < 3; j++)
		w[j] = 1 / v[j] / sum;
}

void envelope_pixel(const float *rgb, int n, double k, double *work,
                    struct envelope_pixel *r)
{
	double *t = work, *tmp = work + n, d[3] = {0}, g, b[3], lo;
	double s0 = 0, s1 = 0, s2 = 0, s00 = 0, s01 = 0, s02 = 0, s11 = 0;
	double s12 = 0, s22 = 0;
	int nd = 0;

	memset(r, 0, sizeof(*r));
	/* the totals and colour_noise's raw moments in one pass (sums in
	 * locals, kept in registers); the values are of order 1 and their
	 * spread above 1e-6, far from cancellation */
	for (int i = 0; i < n; i++) {
		double cr = rgb[3 * i], cg = rgb[3 * i + 1];
		double cb = rgb[3 * i + 2];
		t[i] = cr + cg + cb;
		s0 += cr;
		s1 += cg;
		s2 += cb;
		s00 += cr * cr;
		s01 += cr * cg;
		s02 += cr * cb;
		s11 += cg * cg;
		s12 += cg * cb;
		s22 += cb * cb;
	}
	double mom[MOMENTS] = {s0, s1, s2, s00, s01, s02, s11, s12, s22};
	r->thr = lower_envelope(mom, t, n, k, tmp, &r->noise);
	/* the mean over a window symmetric about the centre: a one-sided cut
	 * would keep the samples whose noise is negative in R+G+B, most in
	 * the brightest channel, and tint the diffuse */
	lo = isfinite(r->thr) ? r->thr - 2 * k * r->noise : -INFINITY;
	/* the window's samples, packed into tmp without a branch (each one
	 * written, the next kept where it is in): the mean and channel_weights
	 * then pass over those only, in the same order */
	for (int i = 0; i < n; i++) {
		double *w = tmp + 3 * nd;
		w[0] = rgb[3 * i];
		w[1] = rgb[3 * i + 1];
		w[2] = rgb[3 * i + 2];
		nd += (t[i] < r->thr) & (t[i] > lo);
	}
	for (int i = 0; i < nd; i++) {
		d[0] += tmp[3 * i];
		d[1] += tmp[3 * i + 1];
		d[2] += tmp[3 * i + 2];
	}
	r->ndiffuse = nd;
	for (int j = 0; j < 3; j++)
		d[j] /= nd ? nd : 1;
	channel_weights(tmp, nd, d, r->weight);
	/* tmp (3N doubles from work + N) holds the colours of step 2 */
	/* the diffuse's grey share is identifiable only with a measured body
	 * colour; otherwise it lies between 0 and min(D), and 0 is the
	 * nearer end for real materials (a small light-colour diffuse) */
	if (body_colour(rgb, n, t, r->thr, d, r->noise, tmp, r->chroma)) {
		double mn = d[0] < d[1] ? d[0] : d[1];
		mn = mn < d[2] ? mn : d[2];
		split(r->chroma, d, &g, b);
		r->diffuse_l = g < mn ? g : mn > 0 ? mn : 0;
	}
	for (int j = 0; j < 3; j++)
		r->diffuse_b[j] = d[j] - r->diffuse_l;
}

int envelope_specular(const double chroma[3], const double weight[3],
                      double thr, double diffuse_l, const double diffuse_b[3],
                      const double v[3], double *ls, double bs[3])
{
	double res[3];

	*ls = 0;
	bs[0] = bs[1] = bs[2] = 0;
	if (!(v[0] + v[1] + v[2] >= thr))
		return 0;
	for (int i = 0; i < 3; i++)
		res[i] = v[i] - diffuse_l - diffuse_b[i];
	if (chroma[0] + chroma[1] + chroma[2] > 0 &&
	    (chroma[0] == 0 || chroma[1] == 0 || chroma[2] == 0)) {
		/* a body colour with a zero channel: that channel is all
		 * grey (min-RGB's prior), each residual with its own hue */
		double mn = res[0] < res[1] ? res[0] : res[1];
		mn = mn < res[2] ? mn : res[2];
		*ls = mn > 0 ? mn : 0;
		for (int i = 0; i < 3; i++)
			bs[i] = res[i] - *ls > 0 ? res[i] - *ls : 0;
		return 1;
	}
	if (!(chroma[0] + chroma[1] + chroma[2] > 0)) {
		/* grey: all light, the minimum-variance mean of the channels
		 * (each weighted by the inverse of its noise variance) */
		double m = weight[0] * res[0] + weight[1] * res[1] +
		           weight[2] * res[2];
		*ls = m > 0 ? m : 0;
		return 1;
	}
	split(chroma, res, ls, bs);
	return 1;
}

/* ---- the band's light-colour diffuse and specular body colour ----
 *
 * Over a material the body diffuse varies (dye density, texture) while
 * the light-colour diffuse (surface scattering, grey) does not: the
 * pixels' diffuse totals D_p = g (1, 1, 1) + a_p c lie on a line of
 * direction c that crosses the grey axis at g. A body-coloured share of
 * the specular left in D moves points along the same line, so g is not
 * biased by it. Fit the line (principal axis, trimmed), take its grey
 * crossing as every pixel's light diffuse. Its direction c is also the
 * colour of a body-coloured specular (the same dye, in the dichromatic
 * model), for the pixels too few of whose residuals rose above the noise
 * to show it. */

/* Trimmed refits, at BAND_TRIM x the RMS distance from the line. */
#define BAND_REFITS 3
#define BAND_TRIM 2.5
/* Pixels spread along the line less than this many times across it are
 * a cloud (several colours, or noise alone), not one body colour. */
#define BAND_LINE 4.0
/* A line passing the grey axis further than this many RMS distances is
 * not grey + one body colour: the pixels' own split is kept. */
#define BAND_GAP 5.0

/* A line through the pixels' diffuse totals: mean m, unit direction u,
 * the RMS distance from it (perp) and the sd along it (along). */
struct line {
	double m[3], u[3], perp, along;
	int count;
};

/* The diffuse total of pixel i, 0 when it is not finite. */
static int total_of(float *const diff[4], size_t i, double p[3])
{
	for (int k = 0; k < 3; k++)
		p[k] = (double)diff[0][i] + diff[1 + k][i];
	return isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]);
}

static double perp_dist(const struct line *l, const double p[3])
{
	double a[3], s = 0, d2 = 0;

	for (int k = 0; k < 3; k++) {
		a[k] = p[k] - l->m[k];
		s += a[k] * l->u[k];
	}
	for (int k = 0; k < 3; k++)
		d2 += (a[k] - s * l->u[k]) * (a[k] - s * l->u[k]);
	return sqrt(d2);
}

/* The principal axis of the points within `within` of the line l (all:
 * INFINITY) by power iteration from l->u; 0 when fewer than 8 points. */
static int fit_line(float *const diff[4], size_t np, double within,
                    struct line *l)
{
	struct line f = {0};
	double c[3][3] = {{0}}, p[3], u[3], var_perp = 0, var_along = 0;

	for (int pass = 0; pass < 2; pass++) {
		if (pass)
			for (int k = 0; k < 3; k++)
				f.m[k] /= f.count ? f.count : 1;
		for (size_t i = 0; i < np; i++) {
			if (!total_of(diff, i, p) ||
			    (isfinite(within) && !(perp_dist(l, p) < within)))
				continue;
			if (!pass) {
				for (int k = 0; k < 3; k++)
					f.m[k] += p[k];
				f.count++;
				continue;
			}
			for (int a = 0; a < 3; a++)
				for (int b = 0; b < 3; b++)
					c[a][b] += (p[a] - f.m[a]) *
					           (p[b] - f.m[b]);
		}
	}
	if (f.count < 8)
		return 0;
	memcpy(f.u, l->u, sizeof(f.u));
	for (int it = 0; it < 64; it++) {
		double n = 0;
		for (int a = 0; a < 3; a++)
			u[a] = c[a][0] * f.u[0] + c[a][1] * f.u[1] +
			       c[a][2] * f.u[2];
		n = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
		if (!(n > 0))
			return 0;
		for (int a = 0; a < 3; a++)
			f.u[a] = u[a] / n;
	}
	for (int a = 0; a < 3; a++)
		for (int b = 0; b < 3; b++) {
			double t = c[a][b] / f.count;
			var_along += f.u[a] * t * f.u[b];
			var_perp += a == b ? t : 0;
		}
	f.along = sqrt(var_along);
	f.perp = sqrt(var_perp > var_along ? var_perp - var_along : 0);
	*l = f;
	return 1;
}

/* The line's point nearest the grey axis: *g the grey level there, *gap
 * how far the line passes from the axis; 0 when the line is within about
 * 10 degrees of grey (no body colour to tell the two apart). */
static int grey_crossing(const struct line *l, double *g, double *gap)
{
	double q = l->u[0] + l->u[1] + l->u[2], det = 3 - q * q;
	double uw = 0, sw = 0, s, d2 = 0;

	if (!(det > 0.1))
		return 0;
	for (int k = 0; k < 3; k++) {
		uw += l->u[k] * l->m[k];
		sw += l->m[k];
	}
	/* least squares of m + s u = g (1, 1, 1) in (s, g) */
	*g = (sw - q * uw) / det;
	s = q * *g - uw;
	for (int k = 0; k < 3; k++) {
		double r = l->m[k] + s * l->u[k] - *g;
		d2 += r * r;
	}
	*gap = sqrt(d2);
	return 1;
}

/* The band's body colour: the line's direction as a unit-sum colour (no
 * negative channel); 0 when it has no positive sum. */
static int line_colour(const struct line *l, double c[3])
{
	double sum = 0;

	for (int k = 0; k < 3; k++)
		sum += l->u[k];
	for (int k = 0; k < 3; k++)
		c[k] = sum < 0 ? -l->u[k] : l->u[k];
	sum = 0;
	for (int k = 0; k < 3; k++) {
		c[k] = c[k] > 0 ? c[k] : 0;
		sum += c[k];
	}
	if (!(sum > 0))
		return 0;
	for (int k = 0; k < 3; k++)
		c[k] /= sum;
	return 1;
}

/* The share of a band's pixels whose own residuals measured a body
 * colour (a plateau of saturation: no zero channel) that makes the
 * band's specular body-coloured. A plateau needs directions that see a
 * body-coloured lobe alone, which neither noise nor a grey lobe forms;
 * a hue alone does not do (the noise of the samples above the threshold
 * is tinted like the diffuse: up to a third of a grey-specular plastic's
 * pixels find a hue, none a plateau). Measured on 32 x 32: grey-specular
 * models 0-1 pixels in 1024, the weakest body lobe (a satin, 72
 * directions, SNR 100) 10 %, twills all. */
#define BAND_MEASURED 0.01

static int measured_colour(double *const chroma[3], size_t i)
{
	return chroma[0][i] > 0 && chroma[1][i] > 0 && chroma[2][i] > 0;
}

/* Where the band's specular is body-coloured (BAND_MEASURED), the pixels
 * whose residuals showed no hue (grey: too few above the noise) take the
 * band's body colour bc; the others keep their own. */
static void band_specular_colour(double *const chroma[3],
                                 float *const colour[3], size_t np,
                                 const double bc[3])
{
	size_t measured = 0;

	for (size_t i = 0; i < np; i++)
		measured += measured_colour(chroma, i);
	if (measured < 2 || (double)measured < BAND_MEASURED * (double)np)
		return;
	for (size_t i = 0; i < np; i++) {
		if (chroma[0][i] + chroma[1][i] + chroma[2][i] != 0)
			continue;
		for (int k = 0; k < 3; k++) {
			chroma[k][i] = bc[k];
			colour[k][i] = (float)bc[k];
		}
	}
}

void envelope_band(float *const diff[4], double *const chroma[3],
                   float *const colour[3], size_t np)
{
	struct line l = {.u = {0.8, 0.5, 0.3}};
	double g, gap, p[3], bc[3];
	size_t valid = 0;

	for (size_t i = 0; i < np; i++)
		valid += total_of(diff, i, p);
	if (!fit_line(diff, np, INFINITY, &l))
		return;
	/* trimmed refits: pixels off the line (another material, an edge)
	 * leave it */
	for (int it = 0; it < BAND_REFITS; it++) {
		double m = sqrt(l.m[0] * l.m[0] + l.m[1] * l.m[1] +
		                l.m[2] * l.m[2]);
		if (!fit_line(diff, np, BAND_TRIM * l.perp + 1e-6 * m, &l))
			return;
	}
	if (2 * (size_t)l.count < valid || !(l.along > BAND_LINE * l.perp) ||
	    !grey_crossing(&l, &g, &gap) || gap > BAND_GAP * l.perp)
		return;
	for (size_t i = 0; i < np; i++) {
		double mn, ld;
		if (!total_of(diff, i, p))
			continue;
		mn = p[0] < p[1] ? p[0] : p[1];
		mn = mn < p[2] ? mn : p[2];
		ld = g < mn ? g : mn;
		ld = ld > 0 ? ld : 0;
		diff[0][i] = (float)ld;
		for (int k = 0; k < 3; k++)
			diff[1 + k][i] = (float)(p[k] - ld);
	}
	if (line_colour(&l, bc))
		band_specular_colour(chroma, colour, np, bc);
}
