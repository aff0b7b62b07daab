/* test_sample.c - procedural samples: catalogue, white plate, diffuse
 * independence of direction, colour structure, energy, determinism and
 * Table 2 from truth. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../protocol/check.h"
#include "ogm_err.h"
#include "sample.h"

#define W 40
#define H 32
#define N (W * H)

static void test_names(void)
{
	size_t n;
	const char *const *names = sample_names(&n);
	CHECK_EQ(n, 10);
	const char *want[] = {"white",         "silk-red",    "silk-blue",
	                      "silk-orange",   "cotton-red",  "cotton-blue",
	                      "cotton-orange", "plastic-red", "plastic-blue",
	                      "plastic-orange"};
	for (size_t i = 0; i < n && i < 10; i++) {
		CHECK(strcmp(names[i], want[i]) == 0);
		CHECK_EQ(sample_lookup(names[i]), OGM_OK);
		struct sample *s = sample_new(names[i], 1);
		CHECK(s != NULL);
		if (!s)
			continue;
		struct sample_info info;
		sample_get_info(s, &info);
		CHECK(strcmp(info.name, names[i]) == 0);
		const double *c = info.body_color;
		double mx = fmax(c[0], fmax(c[1], c[2]));
		double mn = fmin(c[0], fmin(c[1], c[2]));
		CHECK(mx <= 1.0 && mn >= 0.0);
		if (strstr(names[i], "-red") || strstr(names[i], "-blue"))
			CHECK(mn < 0.01 * mx); /* ~no energy in one channel */
		if (strstr(names[i], "-orange"))
			CHECK(mn > 0.1 && c[0] > c[1] && c[1] > c[2]);
		if (strstr(names[i], "-red"))
			CHECK(c[0] == mx);
		if (strstr(names[i], "-blue"))
			CHECK(c[2] == mx);
		CHECK_EQ(info.material, i == 0   ? SAMPLE_WHITE
		                        : i <= 3 ? SAMPLE_SILK
		                        : i <= 6 ? SAMPLE_COTTON
		                                 : SAMPLE_PLASTIC);
		CHECK(info.white_reflectance ==
		      (i == 0 ? SAMPLE_WHITE_REFLECTANCE : 0.0));
		sample_free(s);
	}
	CHECK(sample_new("silk-green", 1) == NULL);
	CHECK(sample_new(NULL, 1) == NULL);
	CHECK_EQ(sample_lookup("silk"), OGM_ERR_NOT_FOUND);
	CHECK_EQ(sample_lookup(NULL), OGM_ERR_NOT_FOUND);
	sample_free(NULL);
}

static void test_white(void)
{
	struct sample *s = sample_new("white", 9);
	struct sample_truth t;
	CHECK_EQ(sample_truth_init(&t, W, H), OGM_OK);
	double dirs[][2] = {{0, 0}, {15, 180}, {80, 45}, {89, 270}};
	for (int d = 0; d < 4; d++) {
		struct sample_geometry g = {dirs[d][0], dirs[d][1], 15, 0, 33};
		CHECK_EQ(sample_eval(s, &g, &t), OGM_OK);
		for (int i = 0; i < N; i++) {
			CHECK(t.light_diffuse[i] ==
			      (float)SAMPLE_WHITE_REFLECTANCE);
			CHECK(t.light_specular[i] == 0.0f);
			for (int c = 0; c < 3; c++)
				CHECK(t.body_diffuse[c][i] == 0.0f &&
				      t.body_specular[c][i] == 0.0f);
		}
	}
	sample_truth_clear(&t);
	sample_free(s);
}

/* Diffuse planes are bit-identical for every light direction; all
 * planes finite and >= 0 over the whole hemisphere (and beyond). Light
 * components are grey by construction (one plane); body specular and
 * diffuse are the body colour times a scalar per pixel. */
static void test_components(void)
{
	size_t n;
	const char *const *names = sample_names(&n);
	struct sample_truth t, t0;
	CHECK_EQ(sample_truth_init(&t, W, H), OGM_OK);
	CHECK_EQ(sample_truth_init(&t0, W, H), OGM_OK);
	for (size_t k = 1; k < n; k++) {
		struct sample *s = sample_new(names[k], 5);
		struct sample_info info;
		sample_get_info(s, &info);
		struct sample_geometry g0 = {15, 180, 15, 0, 10};
		CHECK_EQ(sample_eval(s, &g0, &t0), OGM_OK);
		double bad = 0, spec_max = 0;
		for (double th = 0; th <= 100; th += 12.5)
			for (double ph = 0; ph < 360; ph += 45) {
				struct sample_geometry g = {th, ph, 15, 0, 10};
				CHECK_EQ(sample_eval(s, &g, &t), OGM_OK);
				CHECK(memcmp(t.light_diffuse, t0.light_diffuse,
				             N * sizeof(float)) == 0);
				for (int c = 0; c < 3; c++)
					CHECK(memcmp(t.body_diffuse[c],
					             t0.body_diffuse[c],
					             N * sizeof(float)) == 0);
				for (int i = 0; i < N; i++) {
					float v[8] = {t.light_diffuse[i],
					              t.light_specular[i]};
					for (int c = 0; c < 3; c++) {
						v[2 + c] = t.body_diffuse[c][i];
						v[5 + c] =
						        t.body_specular[c][i];
					}
					for (int q = 0; q < 8; q++)
						if (!isfinite(v[q]) || v[q] < 0)
							bad++;
					spec_max = fmax(spec_max, v[1]);
					if (th >= 90.0 &&
					    (v[1] != 0 || v[5] != 0))
						bad++;
					/* body planes proportional to the
					 * body colour: x_c col_m == x_m col_c,
					 * m the strongest channel */
					int m = 0;
					for (int c = 1; c < 3; c++)
						if (info.body_color[c] >
						    info.body_color[m])
							m = c;
					double cm = info.body_color[m];
					for (int c = 0; c < 3; c++) {
						double cc = info.body_color[c];
						for (int q = 2; q <= 5;
						     q += 3) {
							double a = v[q + c] *
							           cm,
							       b = v[q + m] *
							           cc;
							if (fabs(a - b) >
							    1e-6 * (a + b) +
							            1e-30)
								bad++;
						}
					}
				}
			}
		CHECK(bad == 0);
		CHECK(spec_max > 0.0);
		sample_free(s);
	}
	sample_truth_clear(&t);
	sample_truth_clear(&t0);
	/* bad arguments */
	struct sample *s = sample_new("silk-red", 1);
	struct sample_geometry g = {15, 180, 15, 0, 0};
	CHECK_EQ(sample_truth_init(&t, 0, 4), OGM_ERR_INVAL);
	CHECK(t.light_diffuse == NULL);
	CHECK_EQ(sample_eval(s, &g, &t), OGM_ERR_INVAL);
	CHECK_EQ(sample_eval(NULL, &g, &t0), OGM_ERR_INVAL);
	sample_free(s);
}

/* Same seed, same sample; another seed, another texture (not the white
 * plate, which has none). */
static void test_seed(void)
{
	const char *names[] = {"silk-red", "cotton-blue", "plastic-orange"};
	struct sample_truth a, b;
	CHECK_EQ(sample_truth_init(&a, W, H), OGM_OK);
	CHECK_EQ(sample_truth_init(&b, W, H), OGM_OK);
	struct sample_geometry g = {30, 135, 15, 0, 0};
	for (int k = 0; k < 3; k++) {
		struct sample *s1 = sample_new(names[k], 77);
		struct sample *s2 = sample_new(names[k], 77);
		struct sample *s3 = sample_new(names[k], 78);
		CHECK_EQ(sample_eval(s1, &g, &a), OGM_OK);
		CHECK_EQ(sample_eval(s2, &g, &b), OGM_OK);
		CHECK(memcmp(a.light_specular, b.light_specular,
		             N * sizeof(float)) == 0);
		CHECK(memcmp(a.body_diffuse[0], b.body_diffuse[0],
		             N * sizeof(float)) == 0);
		CHECK_EQ(sample_eval(s3, &g, &b), OGM_OK);
		CHECK(memcmp(a.light_specular, b.light_specular,
		             N * sizeof(float)) != 0);
		/* the cache: a different view then back gives the same */
		struct sample_geometry g2 = {30, 135, 15, 0, 45};
		CHECK_EQ(sample_eval(s2, &g2, &b), OGM_OK);
		CHECK_EQ(sample_eval(s2, &g, &b), OGM_OK);
		CHECK(memcmp(a.light_specular, b.light_specular,
		             N * sizeof(float)) == 0);
		sample_free(s1);
		sample_free(s2);
		sample_free(s3);
	}
	sample_truth_clear(&a);
	sample_truth_clear(&b);
}

/* Energy: the directional albedo for the rig's view (15, 0),
 * integral over the light hemisphere of R cos(theta_i) / pi, is <= 1 in
 * every pixel and channel (white: exactly 0.95, checking the
 * quadrature). Orange has the largest body colour, so it bounds red and
 * blue of the same material. */
static void test_energy(void)
{
	const char *names[] = {"white", "silk-orange", "cotton-orange",
	                       "plastic-orange", "silk-red"};
	enum { w = 24, h = 24, n = w * h };
	struct sample_truth t;
	CHECK_EQ(sample_truth_init(&t, w, h), OGM_OK);
	const double dth = 1.5, dph = 6.0, rad = M_PI / 180.0;
	for (int k = 0; k < 5; k++) {
		struct sample *s = sample_new(names[k], 1);
		static double alb[3][n];
		memset(alb, 0, sizeof(alb));
		for (double th = 0.5 * dth; th < 90.0; th += dth)
			for (double ph = 0; ph < 360.0; ph += dph) {
				struct sample_geometry g = {th, ph, 15, 0, 0};
				CHECK_EQ(sample_eval(s, &g, &t), OGM_OK);
				double wgt = cos(th * rad) * sin(th * rad) *
				             dth * rad * dph * rad / M_PI;
				for (int c = 0; c < 3; c++)
					for (int i = 0; i < n; i++)
						alb[c][i] +=
						        wgt *
						        (t.light_diffuse[i] +
						         t.light_specular[i] +
						         t.body_diffuse[c][i] +
						         t.body_specular[c][i]);
			}
		double mx = 0, mean = 0;
		for (int c = 0; c < 3; c++)
			for (int i = 0; i < n; i++) {
				mx = fmax(mx, alb[c][i]);
				mean += alb[c][i] / (3.0 * n);
			}
		printf("  %-15s albedo mean %.3f max %.3f\n", names[k], mean,
		       mx);
		if (k == 0)
			CHECK(fabs(mx - 0.95) < 2e-3 &&
			      fabs(mean - 0.95) < 2e-3);
		else
			CHECK(mx < 1.0);
		CHECK(mean > 0.05);
		sample_free(s);
	}
	sample_truth_clear(&t);
}

/* Table 2 from truth at the paper's direction (light 15, 180; camera 15,
 * 0): the defaults reproduce its ordering and rough shares. */
static void test_table2(void)
{
	struct sample_geometry g = {15, 180, 15, 0, 0};
	const char *names[] = {"silk-red",    "silk-blue",   "cotton-red",
	                       "cotton-blue", "plastic-red", "plastic-blue"};
	for (int k = 0; k < 6; k++) {
		struct sample *s = sample_new(names[k], 1);
		double ls, bs, df;
		CHECK_EQ(sample_shares(s, &g, 256, 256, &ls, &bs, &df), OGM_OK);
		printf("  %-13s light-colour specular %5.1f %%, body-colour "
		       "specular %5.1f %%, diffuse %5.1f %%\n",
		       names[k], 100 * ls, 100 * bs, 100 * df);
		CHECK(fabs(ls + bs + df - 1.0) < 1e-9);
		if (k < 2) { /* silk-like: 23 % / 74 % */
			CHECK(bs > ls);
			CHECK(fabs(ls - 0.23) < 0.04);
			CHECK(fabs(bs - 0.74) < 0.04);
		} else if (k < 4) { /* cotton: 25 % / 29 % */
			CHECK(fabs(ls - 0.25) < 0.04);
			CHECK(fabs(bs - 0.29) < 0.04);
			CHECK(df > 0.35);
		} else { /* plastic: 97 % / 1 % */
			CHECK(ls > 0.95);
			CHECK(bs < 0.01);
		}
		sample_free(s);
	}
	/* off the peak the specular share drops (it is directional) */
	struct sample *s = sample_new("plastic-red", 1);
	struct sample_geometry off = {60, 0, 15, 0, 0};
	double ls, bs, df;
	CHECK_EQ(sample_shares(s, &off, 64, 64, &ls, &bs, &df), OGM_OK);
	CHECK(ls < 0.2);
	sample_free(s);
}

/* The paper's method (method.md: min-RGB colour split, per-pixel mu +
 * sigma over the 648 directions, classification on the channel sum) as a
 * plain loop on the noise-free truth totals of a 32 x 32 region: the
 * samples must show the paper's findings in shape (silk-like body-colour
 * share > light-colour share at 15 deg, plastic light-colour > 90 %), and
 * orange must be where min-RGB fails (its light-colour share is off by
 * far more than red's). */
enum { PW = 32, PN = PW * PW, PD = 648 };

static void paper_shares(const char *name, double *ls_sep, double *bs_sep,
                         double *ls_true, double *bs_true)
{
	static float tot[PD][3][PN];
	struct sample *s = sample_new(name, 1);
	struct sample_truth t;
	CHECK_EQ(sample_truth_init(&t, PW, PW), OGM_OK);
	int peak = -1;
	double tl = 0, tb = 0, tt = 0;
	for (int d = 0; d < PD; d++) {
		int th = d % 81, ph = (d / 81) * 45;
		struct sample_geometry g = {th, ph, 15, 0, 0};
		CHECK_EQ(sample_eval(s, &g, &t), OGM_OK);
		for (int c = 0; c < 3; c++)
			for (int i = 0; i < PN; i++)
				tot[d][c][i] = t.light_diffuse[i] +
				               t.light_specular[i] +
				               t.body_diffuse[c][i] +
				               t.body_specular[c][i];
		if (th == 15 && ph == 180) {
			peak = d;
			for (int i = 0; i < PN; i++) {
				tl += 3.0 * t.light_specular[i];
				for (int c = 0; c < 3; c++) {
					tb += t.body_specular[c][i];
					tt += tot[d][c][i];
				}
			}
		}
	}
	CHECK(peak >= 0);
	double ls = 0, bs = 0;
	static double m[PD], b[PD][3], sv[PD];
	for (int i = 0; i < PN; i++) {
		for (int d = 0; d < PD; d++) {
			m[d] = fmin(tot[d][0][i],
			            fmin(tot[d][1][i], tot[d][2][i]));
			sv[d] = 0;
			for (int c = 0; c < 3; c++) {
				b[d][c] = tot[d][c][i] - m[d];
				sv[d] += b[d][c];
			}
		}
		/* light-colour part: s_d = 3 m_d */
		double mu = 0, var = 0;
		for (int d = 0; d < PD; d++)
			mu += 3 * m[d] / PD;
		for (int d = 0; d < PD; d++)
			var += (3 * m[d] - mu) * (3 * m[d] - mu) / PD;
		double thr = mu + sqrt(var), dif = 0;
		int nd = 0;
		for (int d = 0; d < PD; d++)
			if (3 * m[d] < thr) {
				dif += m[d];
				nd++;
			}
		dif = nd ? dif / nd : 0;
		if (3 * m[peak] >= thr)
			ls += 3 * fmax(0, m[peak] - dif);
		/* body-colour part */
		mu = var = 0;
		for (int d = 0; d < PD; d++)
			mu += sv[d] / PD;
		for (int d = 0; d < PD; d++)
			var += (sv[d] - mu) * (sv[d] - mu) / PD;
		thr = mu + sqrt(var);
		double bd[3] = {0};
		nd = 0;
		for (int d = 0; d < PD; d++)
			if (sv[d] < thr) {
				for (int c = 0; c < 3; c++)
					bd[c] += b[d][c];
				nd++;
			}
		if (sv[peak] >= thr)
			for (int c = 0; c < 3; c++)
				bs += fmax(0,
				           b[peak][c] - (nd ? bd[c] / nd : 0));
	}
	*ls_sep = ls / tt;
	*bs_sep = bs / tt;
	*ls_true = tl / tt;
	*bs_true = tb / tt;
	sample_truth_clear(&t);
	sample_free(s);
}

static void test_paper_method(void)
{
	const char *names[] = {"silk-red", "plastic-red", "silk-orange",
	                       "plastic-orange"};
	double r[4][4];
	for (int k = 0; k < 4; k++) {
		paper_shares(names[k], &r[k][0], &r[k][1], &r[k][2], &r[k][3]);
		printf("  %-15s paper's method: light %5.1f %% body %5.1f %%; "
		       "truth %5.1f %% / %5.1f %%\n",
		       names[k], 100 * r[k][0], 100 * r[k][1], 100 * r[k][2],
		       100 * r[k][3]);
	}
	CHECK(r[0][1] > r[0][0]); /* silk: body > light */
	CHECK(r[1][0] > 0.90);    /* plastic: light > 90 % */
	CHECK(r[1][1] < 0.02);
	/* min-RGB counts orange's blue channel as light colour */
	double err_red = fabs(r[0][0] - r[0][2]);
	double err_orange = fabs(r[2][0] - r[2][2]);
	CHECK(err_orange > 2.0 * err_red);
	CHECK(r[3][0] > 0.90); /* a sharp lobe survives min-RGB */
}

static const struct {
	const char *name;
	void (*fn)(void);
} cases[] = {
        {"names", test_names},
        {"white", test_white},
        {"components", test_components},
        {"seed", test_seed},
        {"energy", test_energy},
        {"table2", test_table2},
        {"paper_method", test_paper_method},
};

int main(int argc, char **argv)
{
	int ran = 0;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++)
		if (argc < 2 || strcmp(argv[1], cases[i].name) == 0) {
			printf("sample_%s\n", cases[i].name);
			cases[i].fn();
			ran++;
		}
	CHECK(ran > 0);
	return check_report();
}
