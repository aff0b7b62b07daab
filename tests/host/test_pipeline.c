/* test_pipeline.c - separate / evaluate / analyze / report on the
 * simulator's samples with known truth (hil/sample.h, `ogm-sim truth`).
 *
 *   test_pipeline sim          component errors vs truth, bounded; the
 *                              paper's findings in shape (Table 2);
 *                              dichromatic vs min-RGB on an orange sample
 *   test_pipeline evaluate     polarized references, Table 3, maps, errors
 *   test_pipeline analyze      Table 2 vs sample_shares, Fig. 3/6/7 data
 *   test_pipeline report PYTHON SCRIPT OGM SHOTS
 *                              the report in headless Chromium, driven by
 *                              tests/host/report_browser.py (SCRIPT)
 *
 * Data: a 48 x 48 view, light at theta 0..80 step 5 x phi 0..270 step 90
 * (68 directions), reflectance = sum of the four truth components (the
 * white normalization is exact in the simulator, docs/hil.md), crossed =
 * diffuse, parallel = diffuse + 2 specular (the polarizer transmissions
 * cancel against the white plate's; hil/simcam.h), with optional sensor-
 * like noise.
 */
#include <dirent.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cairo.h>
#include <jansson.h>

#include "process/analyze.h"
#include "files/dataset.h"
#include "process/evaluate.h"
#include "common/exr.h"
#include "ogm_err.h"
#include "process/report.h"
#include "sample.h"
#include "process/separate.h"
#include "truth.h"
#include "../check.h"

#define W 48
#define H 48

static char root[256];

/* snprintf for paths and commands; a truncation is a test failure */
static void fmt(char *buf, size_t len, const char *f, ...)
        __attribute__((format(printf, 3, 4)));

static void fmt(char *buf, size_t len, const char *f, ...)
{
	va_list ap;
	int n;

	va_start(ap, f);
	n = vsnprintf(buf, len, f, ap);
	va_end(ap);
	if (n < 0 || (size_t)n >= len) {
		fprintf(stderr, "path too long: %s\n", buf);
		check_failures++;
	}
}

static void path(char *buf, size_t len, const char *a, const char *b)
{
	fmt(buf, len, "%s/%s", a, b);
}

static unsigned long long rng = 0x9e3779b97f4a7c15ULL;

static double gauss(void)
{
	double u, v;
	rng ^= rng << 13;
	rng ^= rng >> 7;
	rng ^= rng << 17;
	u = ((double)(rng >> 11) + 0.5) / 9007199254740992.0;
	rng ^= rng << 13;
	rng ^= rng >> 7;
	rng ^= rng << 17;
	v = (double)(rng >> 11) / 9007199254740992.0;
	return sqrt(-2 * log(u)) * cos(2 * M_PI * v);
}

static int write_rgb(const char *file, float *const p[3], double t, double ph)
{
	struct ogm_exr *img = ogm_exr_new_rgb(W, H, NULL, 0);
	int err;
	for (int c = 0; c < 3; c++)
		memcpy(ogm_exr_plane(img, c == 0   ? "R"
		                          : c == 1 ? "G"
		                                   : "B"),
		       p[c], W * H * sizeof(float));
	err = ogm_exr_set_standard(img, t, ph, "reflectance factor", NULL, 0);
	if (!err)
		err = ogm_exr_write(img, file, NULL, 0);
	ogm_exr_free(img);
	return err;
}

/* DIR/{sample,crossed,parallel}/ (import format) and DIR/truth/. */
static int make_dataset(const char *dir, const char *name, double noise)
{
	static const char *const passes[] = {"sample", "crossed", "parallel"};
	struct sample *s = sample_new(name, 7);
	struct sample_truth t;
	double th[200], ph[200];
	char names[200][32], p[512], csv[512];
	const char *files[200];
	float *buf[3][3];
	int n = 0, err = OGM_OK;

	if (!s || sample_truth_init(&t, W, H))
		return OGM_ERR_NOMEM;
	mkdir(dir, 0755);
	for (int k = 0; k < 3; k++) {
		path(p, sizeof(p), dir, passes[k]);
		mkdir(p, 0755);
		for (int c = 0; c < 3; c++)
			buf[k][c] = malloc(W * H * sizeof(float));
	}
	for (int a = 0; a < 4; a++)
		for (int e = 0; e <= 80; e += 5) {
			/* the pole at every azimuth, as the paper's grid */
			th[n] = e;
			ph[n] = 90.0 * a;
			dataset_filename(names[n], 32, th[n], ph[n]);
			files[n] = names[n];
			n++;
		}
	for (int d = 0; d < n && !err; d++) {
		struct sample_geometry g = {.theta_i_deg = th[d],
		                            .phi_i_deg = ph[d],
		                            .theta_c_deg = 15,
		                            .phi_c_deg = 0,
		                            .stage_deg = 0};
		if ((err = sample_eval(s, &g, &t)))
			break;
		for (int c = 0; c < 3; c++)
			for (int i = 0; i < W * H; i++) {
				double dif = t.light_diffuse[i] +
				             t.body_diffuse[c][i];
				double spe = t.light_specular[i] +
				             t.body_specular[c][i];
				double v[3] = {dif + spe, dif, dif + 2 * spe};
				for (int k = 0; k < 3; k++) {
					/* shot-like noise (0.5 % at 1)
					 * plus a floor */
					double sd =
					        noise *
					        (0.005 * sqrt(v[k]) + 0.0005);
					buf[k][c][i] =
					        (float)(v[k] + sd * gauss());
				}
			}
		for (int k = 0; k < 3 && !err; k++) {
			fmt(p, sizeof(p), "%s/%s/%s", dir, passes[k], names[d]);
			err = write_rgb(p, buf[k], th[d], ph[d]);
		}
	}
	for (int k = 0; k < 3 && !err; k++) {
		path(p, sizeof(p), dir, passes[k]);
		err = dataset_write_csv(p, th, ph, files, n, NULL, 0);
	}
	for (int k = 0; k < 3; k++)
		for (int c = 0; c < 3; c++)
			free(buf[k][c]);
	sample_truth_clear(&t);
	sample_free(s);
	if (!err) {
		/* the truth through `ogm-sim truth`'s code */
		struct truth_opts to;
		char msg[256];
		truth_opts_default(&to);
		to.sample = name;
		to.width = W;
		to.height = H;
		to.seed = 7;
		path(csv, sizeof(csv), dir, "sample/directions.csv");
		to.directions = csv;
		path(p, sizeof(p), dir, "truth");
		to.out = p;
		err = truth_write(&to, msg, sizeof(msg));
		if (err)
			fprintf(stderr, "truth_write: %s\n", msg);
	}
	return err;
}

/* The engines' progress callbacks: counts that only grow, ending at the
 * total (what the progress line of util/log.h is fed with). */
struct progress_seen {
	unsigned calls, last, total, backwards;
};

static void progress_seen(void *ctx, unsigned done, unsigned total)
{
	struct progress_seen *p = ctx;

	p->backwards += done < p->last || done > total ||
	                (p->calls && total != p->total);
	p->calls++;
	p->last = done;
	p->total = total;
}

static void check_progress(const char *what, const struct progress_seen *p)
{
	CHECK(p->calls > 0 && p->last == p->total && !p->backwards,
	      "%s: progress %u calls, last %u of %u, %u out of order", what,
	      p->calls, p->last, p->total, p->backwards);
}

static int separate(const char *dir, const char *out, enum separate_split split)
{
	struct separate_opts o;
	struct progress_seen ps = {0};
	char in[512], msg[1024];
	int err;

	separate_opts_default(&o);
	o.split = split;
	o.band_rows = 3; /* several bands, several calls */
	o.progress = progress_seen;
	o.progress_ctx = &ps;
	path(in, sizeof(in), dir, "sample");
	err = separate_run(in, out, &o, msg, sizeof(msg));
	if (err)
		fprintf(stderr, "separate: %s\n", msg);
	else
		check_progress("separate", &ps);
	return err;
}

static json_t *load(const char *dir, const char *name)
{
	char p[512];
	json_error_t je;
	json_t *j;
	path(p, sizeof(p), dir, name);
	j = json_load_file(p, 0, &je);
	if (!j)
		fprintf(stderr, "%s: %s\n", p, je.text);
	return j;
}

static double jnum(json_t *o, const char *dotted)
{
	char key[64];
	const char *s = dotted;
	while (o && *s) {
		const char *dot = strchr(s, '.');
		size_t n = dot ? (size_t)(dot - s) : strlen(s);
		memcpy(key, s, n);
		key[n] = 0;
		o = json_object_get(o, key);
		s += n + (dot ? 1 : 0);
	}
	return json_is_number(o) ? json_number_value(o) : NAN;
}

static int evaluate(const char *dir, const char *sep, const char *out,
                    int with_parallel)
{
	struct evaluate_opts o;
	struct progress_seen ps = {0};
	char cr[512], par[512], smp[512], tr[512], msg[1024];
	int err;

	evaluate_opts_default(&o);
	path(cr, sizeof(cr), dir, "crossed");
	path(par, sizeof(par), dir, "parallel");
	path(smp, sizeof(smp), dir, "sample");
	path(tr, sizeof(tr), dir, "truth");
	o.separated = sep;
	o.crossed = cr;
	if (with_parallel)
		o.parallel = par;
	else
		o.sample = smp;
	o.truth = tr;
	o.progress = progress_seen;
	o.progress_ctx = &ps;
	err = evaluate_run(&o, out, msg, sizeof(msg));
	if (err)
		fprintf(stderr, "evaluate: %s\n", msg);
	else
		check_progress("evaluate", &ps);
	return err;
}

static int analyze(const char *dir, const char *sep, const char *out)
{
	struct analyze_opts o;
	char in[512], tr[512], msg[1024];
	int err;

	analyze_opts_default(&o);
	path(in, sizeof(in), dir, "sample");
	path(tr, sizeof(tr), dir, "truth");
	o.input = in;
	o.separated = sep;
	o.truth = tr;
	err = analyze_run(&o, out, msg, sizeof(msg));
	if (err)
		fprintf(stderr, "analyze: %s\n", msg);
	return err;
}

/* ---- sim: errors vs truth and the paper's findings ---- */

struct result {
	double ls_share, bs_share, t_ls_share, t_bs_share;
	double bd[3], ld, t_bd[3], t_ld;  /* summary.json means */
	double rel_diffuse, rel_specular; /* relative mean errors vs truth */
	double rmse[6];
};

static void run_sample(const char *name, enum separate_split split,
                       double noise, struct result *r)
{
	char dir[300], sep[320], ev[320], an[320];
	static const char *const comps[] = {"body_diffuse",  "light_diffuse",
	                                    "body_specular", "light_specular",
	                                    "diffuse",       "specular"};
	json_t *e, *a;

	fmt(dir, sizeof(dir), "%s/%s", root, name);
	fmt(sep, sizeof(sep), "%s/sep-%d", dir, split);
	fmt(ev, sizeof(ev), "%s/ev-%d", dir, split);
	fmt(an, sizeof(an), "%s/an-%d", dir, split);
	if (access(dir, F_OK) != 0)
		CHECK_EQ(make_dataset(dir, name, noise), OGM_OK);
	CHECK_EQ(separate(dir, sep, split), OGM_OK);
	CHECK_EQ(evaluate(dir, sep, ev, 1), OGM_OK);
	CHECK_EQ(analyze(dir, sep, an), OGM_OK);
	e = load(ev, "evaluation.json");
	a = load(an, "analysis.json");
	memset(r, 0, sizeof(*r));
	r->ls_share = jnum(a, "table2.ours.light_specular");
	r->bs_share = jnum(a, "table2.ours.body_specular");
	r->t_ls_share = jnum(a, "table2.truth.light_specular");
	r->t_bs_share = jnum(a, "table2.truth.body_specular");
	r->rel_diffuse = jnum(e, "truth.ours.diffuse.relative_mean_error");
	r->rel_specular = jnum(e, "truth.ours.specular.relative_mean_error");
	printf("  %-15s %-11s Table 2 at (15,180): light %.1f %% body "
	       "%.1f %% (truth %.1f / %.1f)\n",
	       name, separate_split_name(split), 100 * r->ls_share,
	       100 * r->bs_share, 100 * r->t_ls_share, 100 * r->t_bs_share);
	printf("  %-15s %-11s mean error vs truth: diffuse %+.1f %%, "
	       "specular %+.1f %%; RMSE",
	       "", "", 100 * r->rel_diffuse, 100 * r->rel_specular);
	for (int k = 0; k < 6; k++) {
		char key[96];
		fmt(key, sizeof(key), "truth.ours.%s.rmse", comps[k]);
		r->rmse[k] = jnum(e, key);
		printf(" %s %.4f", comps[k], r->rmse[k]);
	}
	printf("\n");
	for (int k = 0; k < 6; k++)
		CHECK(isfinite(r->rmse[k]));
	{
		char tr[340];
		json_t *so = load(sep, "summary.json"), *st;
		fmt(tr, sizeof(tr), "%s/truth", dir);
		st = load(tr, "summary.json");
		for (int k = 0; k < 3; k++) {
			r->bd[k] = json_number_value(json_array_get(
			        json_object_get(json_object_get(so, "mean"),
			                        "body_diffuse"),
			        (size_t)k));
			r->t_bd[k] = json_number_value(json_array_get(
			        json_object_get(json_object_get(st, "mean"),
			                        "body_diffuse"),
			        (size_t)k));
		}
		r->ld = jnum(so, "mean.light_diffuse");
		r->t_ld = jnum(st, "mean.light_diffuse");
		json_decref(so);
		json_decref(st);
	}
	json_decref(e);
	json_decref(a);
}

/* Blue share of the mean body diffuse colour. */
static double blue(const double c[3])
{
	return c[2] / (c[0] + c[1] + c[2]);
}

static void test_sim(void)
{
	struct result silk, cotton, plastic, om, od;

	run_sample("silk-red", SEPARATE_MINRGB, 1, &silk);
	run_sample("cotton-red", SEPARATE_MINRGB, 1, &cotton);
	run_sample("plastic-red", SEPARATE_MINRGB, 1, &plastic);
	/* the paper's findings, in shape */
	CHECK(silk.bs_share > silk.ls_share);
	CHECK(plastic.ls_share > 0.90);
	CHECK(plastic.bs_share < 0.05);
	/* the errors of the paper's method on data with known truth: the
	 * mu + sigma rule is biased (the broad lobes of fibres push many
	 * specular samples below the threshold, docs/separation.md); the
	 * bounds are the measured errors (seeded, deterministic) + ~30 % */
	CHECK(fabs(silk.rel_diffuse) < 1.6 && fabs(silk.rel_specular) < 0.45);
	CHECK(fabs(cotton.rel_diffuse) < 0.45 &&
	      fabs(cotton.rel_specular) < 0.45);
	CHECK(fabs(plastic.rel_diffuse) < 0.5 &&
	      fabs(plastic.rel_specular) < 0.45);
	CHECK(fabs(plastic.ls_share - plastic.t_ls_share) < 0.05);

	/* orange: min-RGB fails (body colour has energy in every channel,
	 * so min(R,G,B) takes body colour into the light part), the
	 * dichromatic split does not */
	run_sample("plastic-orange", SEPARATE_MINRGB, 1, &om);
	run_sample("plastic-orange", SEPARATE_DICHROMATIC, 1, &od);
	printf("  orange: body diffuse colour B/(R+G+B) min-rgb %.3f, "
	       "dichromatic %.3f, truth %.3f; light diffuse mean %.4f vs "
	       "%.4f (truth %.4f); body diffuse RMSE %.4f vs %.4f\n",
	       blue(om.bd), blue(od.bd), blue(od.t_bd), om.ld, od.ld, od.t_ld,
	       om.rmse[0], od.rmse[0]);
	/* min-RGB cannot see the blue of the body colour: it is the
	 * minimum, so it goes to the light part */
	CHECK(blue(om.bd) < 0.01);
	/* the dichromatic body colour is close (a little desaturated by
	 * grey specular tails in the diffuse-dominated samples,
	 * docs/separation.md) */
	CHECK(fabs(blue(od.bd) - blue(od.t_bd)) < 0.035);
	CHECK(fabs(blue(od.bd) - blue(od.t_bd)) <
	      0.5 * fabs(blue(om.bd) - blue(om.t_bd)));
	/* plastic has no light-colour diffuse: min-RGB invents some */
	CHECK(om.ld > od.ld + 0.02);
	CHECK(od.rmse[0] < 0.5 * om.rmse[0]);
	CHECK(od.rmse[1] < 0.6 * om.rmse[1]);
}

/* ---- evaluate ---- */

static void test_evaluate(void)
{
	char dir[300], sep[320], ev1[320], ev2[320], p[400];
	json_t *a, *b;
	struct evaluate_opts o;
	char msg[512];

	fmt(dir, sizeof(dir), "%s/silk", root);
	fmt(sep, sizeof(sep), "%s/sep", dir);
	fmt(ev1, sizeof(ev1), "%s/ev-par", dir);
	fmt(ev2, sizeof(ev2), "%s/ev-smp", dir);
	CHECK_EQ(make_dataset(dir, "silk-red", 0), OGM_OK);
	CHECK_EQ(separate(dir, sep, SEPARATE_MINRGB), OGM_OK);
	CHECK_EQ(evaluate(dir, sep, ev1, 1), OGM_OK);
	CHECK_EQ(evaluate(dir, sep, ev2, 0), OGM_OK);
	a = load(ev1, "evaluation.json");
	b = load(ev2, "evaluation.json");
	/* noise-free: the polarization method recovers the truth (the
	 * simulator's polarizers are ideal), with either formula */
	CHECK(jnum(a, "truth.polarized.diffuse.rmse") < 1e-6);
	CHECK(jnum(a, "truth.polarized.specular.rmse") < 1e-5);
	CHECK(jnum(b, "truth.polarized.specular.rmse") < 1e-5);
	CHECK_NEAR(jnum(a, "table3.polarized.specular"),
	           jnum(b, "table3.polarized.specular"), 1e-6);
	CHECK_NEAR(jnum(a, "table3.polarized.diffuse"),
	           jnum(a, "truth.table3.diffuse"), 1e-6);
	/* ours vs polarized = ours vs truth here */
	CHECK_NEAR(jnum(a, "diffuse.rmse"), jnum(a, "truth.ours.diffuse.rmse"),
	           1e-5);
	CHECK_NEAR(jnum(a, "table3.ours.diffuse"), jnum(a, "diffuse.mean"),
	           1e-6);
	CHECK(jnum(a, "diffuse.correlation") > 0.5);
	CHECK(jnum(a, "specular.correlation") > 0.5);
	CHECK_EQ(json_array_size(json_object_get(a, "per_direction")), 68);
	CHECK(json_is_object(
	        json_object_get(json_object_get(a, "table3"), "at_direction")));
	printf("  Table 3 (silk-red, noise-free): ours %.5f / %.5f, "
	       "polarized %.5f / %.5f, truth %.5f / %.5f (diffuse / "
	       "specular)\n",
	       jnum(a, "table3.ours.diffuse"), jnum(a, "table3.ours.specular"),
	       jnum(a, "table3.polarized.diffuse"),
	       jnum(a, "table3.polarized.specular"),
	       jnum(a, "truth.table3.diffuse"),
	       jnum(a, "truth.table3.specular"));
	/* the same through a capture dataset's layout (--dataset):
	 * DATASET/reflectance/<pass>/, parallel pass preferred */
	{
		char cap[340], refl[360], link[400], target[400], ev3[340];
		struct evaluate_opts o3;
		char m3[512];
		json_t *c3;
		static const char *const passes[] = {"sample", "crossed",
		                                     "parallel"};
		fmt(cap, sizeof(cap), "%s/capture", dir);
		fmt(refl, sizeof(refl), "%s/reflectance", cap);
		mkdir(cap, 0755);
		mkdir(refl, 0755);
		for (int k = 0; k < 3; k++) {
			fmt(link, sizeof(link), "%s/%s", refl, passes[k]);
			fmt(target, sizeof(target), "%s/%s", dir, passes[k]);
			CHECK(symlink(target, link) == 0);
		}
		evaluate_opts_default(&o3);
		o3.separated = sep;
		o3.dataset = cap;
		fmt(ev3, sizeof(ev3), "%s/ev-cap", dir);
		CHECK_EQ(evaluate_run(&o3, ev3, m3, sizeof(m3)), OGM_OK);
		c3 = load(ev3, "evaluation.json");
		CHECK(jnum(c3, "table3.polarized.specular") ==
		      jnum(a, "table3.polarized.specular"));
		CHECK(jnum(c3, "specular.rmse") == jnum(a, "specular.rmse"));
		json_decref(c3);
	}
	json_decref(a);
	json_decref(b);
	/* maps */
	{
		static const char *const maps[] = {
		        "diffuse_error.exr", "specular_error.exr",
		        "specular_rmse.exr", "truth_diffuse_error_ours.exr",
		        "truth_diffuse_error_pol.exr"};
		for (size_t i = 0; i < sizeof(maps) / sizeof(*maps); i++) {
			struct ogm_exr *img = NULL;
			fmt(p, sizeof(p), "%s/maps/%s", ev1, maps[i]);
			CHECK_EQ(ogm_exr_read(p, &img, NULL, 0), OGM_OK);
			CHECK(img && ogm_exr_width(img) == W &&
			      ogm_exr_check_finite(img, p, NULL, 0) == OGM_OK);
			ogm_exr_free(img);
		}
		fmt(p, sizeof(p), "%s/table3.csv", ev1);
		CHECK(access(p, F_OK) == 0);
	}
	/* bad input: a direction missing from the parallel pass -> clear
	 * error, nothing written */
	fmt(p, sizeof(p), "%s/parallel/directions.csv", dir);
	{
		FILE *f = fopen(p, "w");
		fprintf(f, "theta_deg,phi_deg,file\n0,0,t000_p000.exr\n");
		fclose(f);
	}
	evaluate_opts_default(&o);
	{
		char cr[512], par[512];
		path(cr, sizeof(cr), dir, "crossed");
		path(par, sizeof(par), dir, "parallel");
		o.separated = sep;
		o.crossed = cr;
		o.parallel = par;
		fmt(p, sizeof(p), "%s/ev-bad", dir);
		CHECK_EQ(evaluate_run(&o, p, msg, sizeof(msg)),
		         OGM_ERR_NOT_FOUND);
		CHECK(strstr(msg, "parallel") != NULL);
		CHECK(access(p, F_OK) != 0);
		/* an existing result is not overwritten */
		CHECK_EQ(evaluate_run(&o, ev1, msg, sizeof(msg)),
		         OGM_ERR_EXISTS);
	}
}

/* ---- analyze ---- */

static int png_width(const char *p)
{
	cairo_surface_t *s = cairo_image_surface_create_from_png(p);
	int w = cairo_surface_status(s) == CAIRO_STATUS_SUCCESS
	                ? cairo_image_surface_get_width(s)
	                : 0;
	cairo_surface_destroy(s);
	return w;
}

static int count_lines(const char *p)
{
	FILE *f = fopen(p, "r");
	int n = 0, c;
	if (!f)
		return -1;
	while ((c = fgetc(f)) != EOF)
		n += c == '\n';
	fclose(f);
	return n;
}

static void test_analyze(void)
{
	static const char *const pngs[] = {"fig3_body.png", "fig3_light.png",
	                                   "fig6.png", "fig7.png"};
	char dir[300], sep[320], an[320], p[400];
	double ls, bs, dif;
	json_t *a;

	fmt(dir, sizeof(dir), "%s/cotton", root);
	fmt(sep, sizeof(sep), "%s/sep", dir);
	fmt(an, sizeof(an), "%s/an", dir);
	CHECK_EQ(make_dataset(dir, "cotton-red", 1), OGM_OK);
	CHECK_EQ(separate(dir, sep, SEPARATE_MINRGB), OGM_OK);
	CHECK_EQ(analyze(dir, sep, an), OGM_OK);
	a = load(an, "analysis.json");
	/* the truth row is D2's sample_shares, computed independently */
	{
		struct sample *s = sample_new("cotton-red", 7);
		struct sample_geometry g = {.theta_i_deg = 15,
		                            .phi_i_deg = 180,
		                            .theta_c_deg = 15,
		                            .phi_c_deg = 0};
		CHECK_EQ(sample_shares(s, &g, W, H, &ls, &bs, &dif), OGM_OK);
		sample_free(s);
	}
	CHECK_NEAR(jnum(a, "table2.truth.light_specular"), ls, 1e-5);
	CHECK_NEAR(jnum(a, "table2.truth.body_specular"), bs, 1e-5);
	/* the truth's four shares partition the total exactly; ours need
	 * not (the method drops v - diffuse where d is classified diffuse):
	 * the rest is reported as the residual */
	CHECK_NEAR(jnum(a, "table2.truth.light_specular") +
	                   jnum(a, "table2.truth.body_specular") +
	                   jnum(a, "table2.truth.light_diffuse") +
	                   jnum(a, "table2.truth.body_diffuse"),
	           1.0, 1e-9);
	CHECK_NEAR(jnum(a, "table2.ours.light_specular") +
	                   jnum(a, "table2.ours.body_specular") +
	                   jnum(a, "table2.ours.light_diffuse") +
	                   jnum(a, "table2.ours.body_diffuse") +
	                   jnum(a, "table2.ours.residual"),
	           1.0, 1e-9);
	CHECK(fabs(jnum(a, "table2.ours.residual")) < 0.3);
	/* Fig. 6: theta 0..80 step 5 at phi 180 (17 rows + header) */
	CHECK_EQ(json_array_size(
	                 json_object_get(json_object_get(a, "fig6"), "rows")),
	         17);
	fmt(p, sizeof(p), "%s/fig6.csv", an);
	CHECK_EQ(count_lines(p), 18);
	/* Fig. 7: 15 x 15 pixels x 17 directions + header */
	fmt(p, sizeof(p), "%s/fig7.csv", an);
	CHECK_EQ(count_lines(p), 15 * 15 * 17 + 1);
	/* Fig. 3: the histogram holds all 68 values */
	{
		json_t *c = json_object_get(
		        json_object_get(json_object_get(a, "fig3"), "body"),
		        "counts");
		size_t i;
		json_t *v;
		long sum = 0;
		json_array_foreach(c, i, v) sum += json_integer_value(v);
		CHECK_EQ(sum, 68);
		CHECK(jnum(a, "fig3.body.threshold") >
		      jnum(a, "fig3.body.center"));
	}
	for (size_t i = 0; i < sizeof(pngs) / sizeof(*pngs); i++) {
		fmt(p, sizeof(p), "%s/%s", an, pngs[i]);
		CHECK(png_width(p) == 800);
	}
	printf("  Table 2 (cotton-red): ours light %.1f %% body %.1f %%, truth "
	       "%.1f %% / %.1f %%\n",
	       100 * jnum(a, "table2.ours.light_specular"),
	       100 * jnum(a, "table2.ours.body_specular"), 100 * ls, 100 * bs);
	json_decref(a);
	/* a direction that is not in the input */
	{
		struct analyze_opts o;
		char in[512], msg[512];
		analyze_opts_default(&o);
		path(in, sizeof(in), dir, "sample");
		o.input = in;
		o.separated = sep;
		o.theta_deg = 17;
		fmt(p, sizeof(p), "%s/an-bad", dir);
		CHECK_EQ(analyze_run(&o, p, msg, sizeof(msg)),
		         OGM_ERR_NOT_FOUND);
		CHECK(access(p, F_OK) != 0);
	}
}

/* ---- report in a real browser ---- */

/* The whole chain through the command line, then report_browser.py
 * (python3-selenium + chromium-driver) drives the page; its screenshots go
 * to SHOTS. */
static void test_report(const char *python, const char *script, const char *ogm,
                        const char *shots)
{
	char dir[300], sep[320], an[320], ev[320], rep[320], in[320];
	char cmd[2400], p[400];

	fmt(dir, sizeof(dir), "%s/silk", root);
	fmt(sep, sizeof(sep), "%s/sep", dir);
	fmt(an, sizeof(an), "%s/an", dir);
	fmt(ev, sizeof(ev), "%s/ev", dir);
	fmt(rep, sizeof(rep), "%s/report", dir);
	fmt(in, sizeof(in), "%s/sample", dir);
	CHECK_EQ(make_dataset(dir, "silk-red", 1), OGM_OK);
	fmt(cmd, sizeof(cmd),
	    "%s -q separate %s %s && %s -q evaluate --crossed %s/crossed "
	    "--parallel %s/parallel --truth %s/truth %s %s && %s -q "
	    "analyze --truth %s/truth %s %s %s && %s -q report "
	    "--separated %s --analysis %s --evaluation %s --input %s "
	    "--truth %s/truth %s",
	    ogm, in, sep, ogm, dir, dir, dir, sep, ev, ogm, dir, in, sep, an,
	    ogm, sep, an, ev, in, dir, rep);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 0);
	fmt(p, sizeof(p), "%s/index.html", rep);
	CHECK(access(p, F_OK) == 0);
	/* nothing in the report points outside its directory */
	fmt(cmd, sizeof(cmd),
	    "grep -q 'src=\"/\\|src=\"http\\|href=\"/\\|href=\"http' "
	    "%s/index.html",
	    rep);
	CHECK(WEXITSTATUS(system(cmd)) == 1); /* grep: no match */
	/* a --truth that is not the truth layout: refused, naming the file,
	 * and no report left behind */
	fmt(cmd, sizeof(cmd),
	    "%s -q report --separated %s --analysis %s --truth %s %s/bad "
	    "2>%s/bad.txt && exit 9; grep -q '%s/body_diffuse.exr.*"
	    "OGM_ERR_NOT_FOUND' %s/bad.txt && test ! -e %s/bad",
	    ogm, sep, an, in, dir, dir, in, dir, dir);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 0);
	fmt(cmd, sizeof(cmd), "%s %s %s %s %s %s %s/truth", python, script, rep,
	    sep, shots, ev, dir);
	CHECK_EQ(WEXITSTATUS(system(cmd)), 0);
}

int main(int argc, char **argv)
{
	const char *mode = argc > 1 ? argv[1] : "sim";

	/* thousands of small files: skip fsync (renames stay atomic) */
	setenv("OGM_NO_FSYNC", "1", 1);
	if (check_tmpdir(root, sizeof(root), "test_pipeline"))
		return check_report();
	if (!strcmp(mode, "sim"))
		test_sim();
	else if (!strcmp(mode, "evaluate"))
		test_evaluate();
	else if (!strcmp(mode, "analyze"))
		test_analyze();
	else if (!strcmp(mode, "report") && argc > 5)
		test_report(argv[2], argv[3], argv[4], argv[5]);
	else
		return 2;
	if (!check_failures && !getenv("OGM_TEST_KEEP"))
		check_rmtree(root);
	else
		fprintf(stderr, "kept %s for inspection\n", root);
	return check_report();
}
