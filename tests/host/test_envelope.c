/* test_envelope.c - the envelope's sort of a pixel's totals and its least
 * axis of a 3 x 3 covariance on adversarial inputs, and a generator of
 * import data that holds such totals.
 *
 *   test_envelope sort [OGM]     sort_values (and sort_lowest's sorted
 *                                lowest half, and its counts) against
 *                                qsort on the keys, bit for bit, on
 *                                ordinary and adversarial value sets; its CPU time on the
 *                                adversarial ones against the ordinary
 *                                ones; with OGM, `ogm separate --method
 *                                envelope` on a small generated dataset
 *   test_envelope axis           least_axis (closed form) against a
 *                                cyclic Jacobi eigensolver in long double
 *                                on diagonal, repeated-eigenvalue, rank 1
 *                                and 2, near-singular, sample-covariance
 *                                and non-finite matrices, each scaled by
 *                                1e-12 .. 1e6
 *   test_envelope time N [KIND]  the sort's CPU time per kind at n = N
 *   test_envelope gen DIR SIZE KIND
 *                                an import dataset (648 directions, SIZE
 *                                x SIZE) whose pixels hold KIND totals:
 *                                `ties` (647 totals a float ulp apart in
 *                                random order and one negative) or
 *                                `binades` (totals of both signs over 40
 *                                binades), for timing `ogm separate`
 *
 * The sort is static in process/envelope.c, so this file includes it
 * (the library's envelope.o is then not linked in). The reference is the
 * C library's qsort on the same order-preserving keys: a peer for the
 * order (our-code-only test otherwise). The axis reference is ours too
 * (our-code-only), but another algorithm (rotations to convergence, not
 * a formula) in a wider type. The CPU-time check compares two
 * timings taken in this process, minima of several runs, at a bound far
 * from what a quadratic fix-up gives (about 20x at n = 4096), so that
 * the load of a shared machine does not decide it.
 */
#include <float.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "common/exr.h"    // ogm_exr_*
#include "files/dataset.h" // dataset_filename, dataset_write_csv
#include "ogm_err.h"
#include "process/envelope.c" // sort_values, sort_lowest, least_axis
#include "../check.h"

static unsigned long long rng = 0x243f6a8885a308d3ULL;

static uint64_t rand64(void)
{
	rng ^= rng << 13;
	rng ^= rng >> 7;
	rng ^= rng << 17;
	return rng;
}

static double urand(void)
{
	return (double)(rand64() >> 11) / 9007199254740992.0;
}

static void shuffle(double *v, int n)
{
	for (int i = n - 1; i > 0; i--) {
		int j = (int)(rand64() % (uint64_t)(i + 1));
		double x = v[i];
		v[i] = v[j];
		v[j] = x;
	}
}

/* ---- value sets ---- */

enum kind {
	ORDINARY,   /* a noisy floor and lobes, sums of three floats */
	TIES,       /* float ulps apart, random order, one negative */
	DTIES,      /* double ulps apart, one negative: three levels */
	DESCENDING, /* TIES in descending order */
	BINADES,    /* both signs, 2^-60 .. 2^60 */
	EQUAL,      /* all alike */
	ONE_OFF,    /* all alike but one */
	ZEROS,      /* -0, +0 and subnormals of both signs */
	FEW,        /* three values many times, one negative */
	BITS,       /* random finite doubles */
	KINDS
};

static const char *const kind_names[KINDS] = {
        "ordinary", "ties",    "dties", "descending", "binades",
        "equal",    "one-off", "zeros", "few",        "bits"};

/* The sum of three floats as envelope_pixel forms a total. */
static double total3(float r, float g, float b)
{
	return (double)r + g + b;
}

static double value(enum kind k, int i, int n)
{
	float f = 0.3f;

	switch (k) {
	case ORDINARY: {
		double lobe = urand() < 0.2 ? 2 * urand() : 0;
		return total3((float)(0.1 + 0.01 * urand() + lobe),
		              (float)(0.15 + 0.01 * urand()),
		              (float)(0.05 + 0.01 * urand() + 0.3 * lobe));
	}
	case TIES:
	case DESCENDING:
		if (i == n - 1)
			return -f;
		/* i float ulps above 0.3 (all in the same binade) */
		uint32_t fu;
		memcpy(&fu, &f, sizeof(fu));
		fu += (uint32_t)i;
		memcpy(&f, &fu, sizeof(f));
		return total3(f, f, f);
	case DTIES:
		return i == n - 1 ? -1.0 : 1.0 + (double)i * DBL_EPSILON;
	case BINADES:
		return (rand64() & 1 ? -1 : 1) *
		       ldexp(1 + urand(), (int)(rand64() % 121) - 60);
	case EQUAL:
		return 0.7;
	case ONE_OFF:
		return i == n / 3 ? 0.7 + 1e-9 : 0.7;
	case ZEROS: {
		static const double z[4] = {-0.0, 0.0, DBL_TRUE_MIN,
		                            -DBL_TRUE_MIN};
		return z[rand64() % 4];
	}
	case FEW:
		return i == 0 ? -2.0 : (double)(rand64() % 3);
	case BITS:
	default:
		for (;;) {
			uint64_t u = rand64();
			double v;
			memcpy(&v, &u, sizeof(v));
			if (isfinite(v))
				return v;
		}
	}
}

static void fill(enum kind k, double *v, int n)
{
	for (int i = 0; i < n; i++)
		v[i] = value(k, i, n);
	if (k == DESCENDING)
		for (int i = 0; i < n / 2; i++) {
			double x = v[i];
			v[i] = v[n - 1 - i];
			v[n - 1 - i] = x;
		}
	else if (k != ORDINARY && k != BINADES && k != ZEROS && k != BITS)
		shuffle(v, n);
}

/* ---- the sort against qsort ---- */

static int cmp_key(const void *a, const void *b)
{
	uint64_t x = key_of(*(const double *)a), y = key_of(*(const double *)b);
	return x < y ? -1 : x > y;
}

static void check_sort(enum kind k, int n)
{
	double *t = malloc(4 * (size_t)n * sizeof(double));
	double *s = t + n, *buf = t + 2 * n, *ref = t + 3 * n;

	fill(k, t, n);
	memcpy(ref, t, (size_t)n * sizeof(double));
	qsort(ref, (size_t)n, sizeof(double), cmp_key);
	sort_values(t, n, s, buf);
	CHECK(!memcmp(s, ref, (size_t)n * sizeof(double)), "%s, n = %d",
	      kind_names[k], n);
	/* the lowest half: the sorted front, the rest above it, and every
	 * count as on the whole sorted set */
	int m = sort_lowest(t, n, n / 2 + 1, s, buf);
	CHECK(m >= n / 2 + 1 && m <= n, "%s, n = %d: m = %d", kind_names[k], n,
	      m);
	CHECK(!memcmp(s, ref, (size_t)m * sizeof(double)), "%s, n = %d, lowest",
	      kind_names[k], n);
	for (int i = m; i < n; i++)
		CHECK(cmp_key(&s[i], &s[m - 1]) >= 0, "%s, n = %d, tail %d",
		      kind_names[k], n, i);
	for (int i = 0; i < n; i += 1 + n / 16)
		CHECK(count_lowest(s, n, m, ref[i]) ==
		              count_below(ref, n, ref[i]),
		      "%s, n = %d, count below [%d]", kind_names[k], n, i);
	CHECK(count_lowest(s, n, m, INFINITY) == count_below(ref, n, INFINITY));
	/* in place, as the fix-up sorts a run */
	sort_values(t, n, t, buf);
	CHECK(!memcmp(t, ref, (size_t)n * sizeof(double)),
	      "%s, n = %d, in place", kind_names[k], n);
	free(t);
}

static double cpu_now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The least CPU time of 7 runs of `reps` sorts of the n values of kind k
 * (fresh sets, so that no run sorts what another sorted). */
static double sort_time(enum kind k, int n, int reps)
{
	double *t = malloc((size_t)reps * 3 * (size_t)n * sizeof(double));
	double best = INFINITY;

	for (int r = 0; r < 7; r++) {
		double t0;
		for (int i = 0; i < reps; i++)
			fill(k, t + (size_t)i * 3 * (size_t)n, n);
		t0 = cpu_now();
		for (int i = 0; i < reps; i++) {
			double *v = t + (size_t)i * 3 * (size_t)n;
			sort_values(v, n, v + n, v + 2 * n);
		}
		t0 = cpu_now() - t0;
		best = t0 < best ? t0 : best;
	}
	free(t);
	return best;
}

/* Every kind's sort time at n against the ordinary kind's: at most
 * `bound` times it (0: no bound). */
static void time_sorts(int n, double bound, const char *only)
{
	int reps = 160000 / n + 1;
	double base = sort_time(ORDINARY, n, reps);

	for (int k = 0; k < KINDS; k++) {
		double tk;
		if (only && strcmp(only, kind_names[k]))
			continue;
		tk = sort_time((enum kind)k, n, reps);
		printf("sort n = %d %-10s %.2f us (%.2fx ordinary)\n", n,
		       kind_names[k], 1e6 * tk / reps, tk / base);
		CHECK(!bound || tk < bound * base,
		      "%s: %.2f us against %.2f us ordinary", kind_names[k],
		      1e6 * tk / reps, 1e6 * base / reps);
	}
}

static void test_sort(void)
{
	static const int sizes[] = {1, 2, 3, 5, 17, 100, 648, 1296, 4096};

	for (int k = 0; k < KINDS; k++)
		for (size_t i = 0; i < sizeof(sizes) / sizeof(*sizes); i++)
			check_sort((enum kind)k, sizes[i]);
	/* at n = 4096 the quadratic fix-up this replaced took 20-70x */
	time_sorts(4096, 5, NULL);
}

/* ---- the least axis against Jacobi ---- */

/* The eigenvalues w (ascending) and eigenvectors (columns of v) of the
 * symmetric a by cyclic Jacobi rotations in long double, to convergence. */
static void jacobi3(const double a[3][3], long double w[3], long double v[3][3])
{
	long double m[3][3];

	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			m[i][j] = a[i][j];
			v[i][j] = i == j;
		}
	for (int sweep = 0; sweep < 60; sweep++) {
		long double off = 0;
		for (int p = 0; p < 3; p++)
			for (int q = p + 1; q < 3; q++)
				off += m[p][q] * m[p][q];
		if (off == 0)
			break;
		for (int p = 0; p < 3; p++)
			for (int q = p + 1; q < 3; q++) {
				long double th, t, c, s;
				if (m[p][q] == 0)
					continue;
				th = (m[q][q] - m[p][p]) / (2 * m[p][q]);
				t = (th >= 0 ? 1 : -1) /
				    (fabsl(th) + sqrtl(th * th + 1));
				c = 1 / sqrtl(t * t + 1);
				s = t * c;
				for (int k = 0; k < 3; k++) {
					long double x = m[k][p], y = m[k][q];
					m[k][p] = c * x - s * y;
					m[k][q] = s * x + c * y;
				}
				for (int k = 0; k < 3; k++) {
					long double x = m[p][k], y = m[q][k];
					m[p][k] = c * x - s * y;
					m[q][k] = s * x + c * y;
				}
				for (int k = 0; k < 3; k++) {
					long double x = v[k][p], y = v[k][q];
					v[k][p] = c * x - s * y;
					v[k][q] = s * x + c * y;
				}
			}
	}
	for (int i = 0; i < 3; i++)
		w[i] = m[i][i];
	/* ascending, with the vectors */
	for (int i = 0; i < 3; i++)
		for (int j = i + 1; j < 3; j++)
			if (w[j] < w[i]) {
				long double x = w[i];
				w[i] = w[j];
				w[j] = x;
				for (int k = 0; k < 3; k++) {
					x = v[k][i];
					v[k][i] = v[k][j];
					v[k][j] = x;
				}
			}
}

/* least_axis(c) is a unit vector whose Rayleigh quotient and residual
 * are the least eigenvalue's to rounding (relative to the largest
 * eigenvalue's size), and, where that eigenvalue is apart from the next
 * by more than 1e-6 of the largest, the reference's vector up to sign. */
static void check_axis(const char *name, const double c[3][3])
{
	double cc[3][3], u[3];
	long double w[3], v[3][3], len = 0, ray = 0, res = 0, dot = 0, big;

	memcpy(cc, c, sizeof(cc));
	least_axis(cc, u);
	CHECK(!memcmp(cc, c, sizeof(cc)), "%s: c kept", name);
	jacobi3(c, w, v);
	big = fmaxl(fabsl(w[0]), fabsl(w[2]));
	for (int i = 0; i < 3; i++) {
		long double cu = 0;
		for (int j = 0; j < 3; j++)
			cu += c[i][j] * (long double)u[j];
		len += (long double)u[i] * u[i];
		ray += u[i] * cu;
		res += (cu - w[0] * u[i]) * (cu - w[0] * u[i]);
		dot += u[i] * v[i][0];
	}
	CHECK(fabsl(len - 1) < 1e-14L, "%s: |u|^2 = %.17Lg", name, len);
	CHECK(fabsl(ray - w[0]) <= 1e-13L * big,
	      "%s: u'cu %.17Lg, least %.17Lg", name, ray, w[0]);
	CHECK(sqrtl(res) <= 1e-12L * big, "%s: |cu - lu| = %Lg (max %Lg)", name,
	      sqrtl(res), big);
	if (w[1] - w[0] > 1e-6L * big)
		CHECK(fabsl(fabsl(dot) - 1) < 1e-9L, "%s: u . ref = %.17Lg",
		      name, dot);
}

/* The sample covariance (as colour_noise forms it, times n) of n RGB
 * samples: a diffuse D, noise of sd `sd` per channel and, in a share of
 * them, a grey and a coloured lobe. */
static void sample_cov(int n, double sd, double lobe, double c[3][3])
{
	double sum[MOMENTS] = {0}, m[3];

	for (int i = 0; i < n; i++) {
		double g = urand() < 0.2 ? lobe * urand() : 0;
		double b = urand() < 0.3 ? lobe * urand() : 0;
		double x[3] = {0.30 + g + 0.60 * b, 0.20 + g + 0.10 * b,
		               0.10 + g + 0.05 * b};
		for (int k = 0; k < 3; k++)
			x[k] += sd * (2 * urand() - 1);
		sum[0] += x[0];
		sum[1] += x[1];
		sum[2] += x[2];
		sum[3] += x[0] * x[0];
		sum[4] += x[0] * x[1];
		sum[5] += x[0] * x[2];
		sum[6] += x[1] * x[1];
		sum[7] += x[1] * x[2];
		sum[8] += x[2] * x[2];
	}
	for (int k = 0; k < 3; k++)
		m[k] = sum[k] / n;
	c[0][0] = sum[3] - sum[0] * m[0];
	c[0][1] = c[1][0] = sum[4] - sum[0] * m[1];
	c[0][2] = c[2][0] = sum[5] - sum[0] * m[2];
	c[1][1] = sum[6] - sum[1] * m[1];
	c[1][2] = c[2][1] = sum[7] - sum[1] * m[2];
	c[2][2] = sum[8] - sum[2] * m[2];
}

/* q diag(d) q' for the rotation q about the unit axis (1, 2, 3)/|.| by t. */
static void rotated(const double d[3], double t, double c[3][3])
{
	double k[3] = {1 / sqrt(14.0), 2 / sqrt(14.0), 3 / sqrt(14.0)};
	double q[3][3], ct = cos(t), st = sin(t);

	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			q[i][j] = (i == j ? ct : 0) + (1 - ct) * k[i] * k[j];
	q[0][1] -= st * k[2];
	q[0][2] += st * k[1];
	q[1][0] += st * k[2];
	q[1][2] -= st * k[0];
	q[2][0] -= st * k[1];
	q[2][1] += st * k[0];
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			c[i][j] = 0;
			for (int l = 0; l < 3; l++)
				c[i][j] += q[i][l] * d[l] * q[j][l];
		}
	/* symmetric to the bit, as a covariance is */
	for (int i = 0; i < 3; i++)
		for (int j = i + 1; j < 3; j++)
			c[j][i] = c[i][j];
}

static void test_axis(void)
{
	static const double scales[] = {1e-12, 1e-6, 1e-3, 1, 1e3, 1e6};
	static const double spectra[][3] = {
	        {1, 2, 3},       {1, 1, 3},       {1, 3, 3},
	        {2, 2, 2},       {0, 0, 1},       {0, 1, 2},
	        {1e-9, 1, 2},    {1e-14, 0.5, 1}, {1, 1 + 1e-9, 2},
	        {1e-6, 2e-6, 1}, {0, 0, 0},       {5, 1e-3, 1e-3}};
	char name[96];
	double c[3][3], u[3];

	for (size_t s = 0; s < sizeof(scales) / sizeof(*scales); s++) {
		for (size_t k = 0; k < sizeof(spectra) / sizeof(*spectra);
		     k++) {
			double d[3];
			for (int i = 0; i < 3; i++)
				d[i] = scales[s] * spectra[k][i];
			/* diagonal as given, and rotated off the axes */
			memset(c, 0, sizeof(c));
			for (int i = 0; i < 3; i++)
				c[i][i] = d[(i + k) % 3];
			snprintf(name, sizeof(name), "diag %zu x %g", k,
			         scales[s]);
			check_axis(name, c);
			rotated(d, 0.3 + 0.1 * (double)k, c);
			snprintf(name, sizeof(name), "rotated %zu x %g", k,
			         scales[s]);
			check_axis(name, c);
		}
		for (int r = 0; r < 40; r++) {
			sample_cov(r % 2 ? 72 : 648, r % 4 < 2 ? 0.003 : 0.01,
			           r % 5 ? 2.0 : 0.0, c);
			for (int i = 0; i < 3; i++)
				for (int j = 0; j < 3; j++)
					c[i][j] *= scales[s];
			snprintf(name, sizeof(name), "samples %d x %g", r,
			         scales[s]);
			check_axis(name, c);
		}
	}
	/* rank 1: v v' */
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			c[i][j] = (0.6 - 0.2 * i) * (0.6 - 0.2 * j);
	check_axis("rank 1", c);
	/* not finite: the fallback, a unit vector */
	memset(c, 0, sizeof(c));
	c[1][1] = NAN;
	least_axis(c, u);
	CHECK(u[0] == u[1] && u[1] == u[2] &&
	              fabs(u[0] - 1 / sqrt(3.0)) < 1e-15,
	      "NaN: %g %g %g", u[0], u[1], u[2]);
	c[1][1] = INFINITY;
	least_axis(c, u);
	CHECK(u[0] == u[1] && u[1] == u[2], "Inf: %g %g %g", u[0], u[1], u[2]);
}

/* ---- import data ---- */

/* The dataset of kind k (TIES or BINADES) in dir: 648 directions. */
static int write_dataset(const char *dir, int size, enum kind k)
{
	enum { N = 648 };
	size_t np = (size_t)size * (size_t)size;
	double theta[N], phi[N], *t = malloc(np * N * sizeof(double));
	char names[N][32], path[512];
	const char *files[N];
	int err = OGM_OK;

	for (size_t i = 0; i < np; i++)
		fill(k, t + i * N, N);
	mkdir(dir, 0755);
	for (int d = 0; d < N && !err; d++) {
		struct ogm_exr *img = ogm_exr_new_rgb(size, size, NULL, 0);
		theta[d] = d % 81;
		phi[d] = 45.0 * (d / 81);
		dataset_filename(names[d], sizeof(names[d]), theta[d], phi[d]);
		files[d] = names[d];
		/* a third of the total in each channel: R+G+B keeps the
		 * total's order (a float's 24 bits, three times) */
		for (int c = 0; c < 3; c++) {
			float *p = ogm_exr_plane(img, c == 0   ? "R"
			                              : c == 1 ? "G"
			                                       : "B");
			for (size_t i = 0; i < np; i++)
				p[i] = (float)(t[i * N + d] / 3);
		}
		snprintf(path, sizeof(path), "%s/%s", dir, names[d]);
		err = ogm_exr_write(img, path, NULL, 0);
		ogm_exr_free(img);
	}
	if (!err)
		err = dataset_write_csv(dir, theta, phi, files, N, NULL, 0);
	free(t);
	return err;
}

static int run_ogm(const char *ogm, const char *in, const char *out)
{
	pid_t pid = fork();
	int st;

	if (!pid) {
		execl(ogm, ogm, "-q", "separate", "--method", "envelope",
		      "--threads", "2", in, "-o", out, (char *)NULL);
		_exit(127);
	}
	return pid > 0 && waitpid(pid, &st, 0) == pid && WIFEXITED(st)
	               ? WEXITSTATUS(st)
	               : -1;
}

static void test_ogm(const char *ogm)
{
	char root[] = "/tmp/ogm-envelope-XXXXXX", in[64], out[64], cmd[160];

	CHECK(mkdtemp(root) != NULL);
	for (int k = TIES; k <= BINADES; k += BINADES - TIES) {
		snprintf(in, sizeof(in), "%s/in-%s", root, kind_names[k]);
		snprintf(out, sizeof(out), "%s/out-%s", root, kind_names[k]);
		CHECK(write_dataset(in, 4, (enum kind)k) == OGM_OK);
		CHECK(run_ogm(ogm, in, out) == 0, "%s", kind_names[k]);
	}
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", root);
	CHECK(system(cmd) == 0);
}

int main(int argc, char **argv)
{
	const char *mode = argc > 1 ? argv[1] : "";

	setenv("OGM_NO_FSYNC", "1", 1); /* 2 x 648 small files a run */

	if (!strcmp(mode, "sort")) {
		test_sort();
		if (argc > 2)
			test_ogm(argv[2]);
	} else if (!strcmp(mode, "axis")) {
		test_axis();
	} else if (!strcmp(mode, "time") && argc >= 3 && atoi(argv[2]) > 0) {
		time_sorts(atoi(argv[2]), 0, argc > 3 ? argv[3] : NULL);
	} else if (!strcmp(mode, "gen") && argc == 5) {
		int k = !strcmp(argv[4], "ties")      ? TIES
		        : !strcmp(argv[4], "binades") ? BINADES
		                                      : -1;
		if (k < 0 || atoi(argv[3]) < 1) {
			fprintf(stderr, "test_envelope gen: KIND is ties or "
			                "binades, SIZE at least 1\n");
			return 2;
		}
		return write_dataset(argv[2], atoi(argv[3]), (enum kind)k) ? 1
		                                                           : 0;
	} else {
		fprintf(stderr, "usage: test_envelope sort [OGM] | axis | time "
		                "N [KIND] | "
		                "gen DIR SIZE ties|binades\n");
		return 2;
	}
	return check_report();
}
