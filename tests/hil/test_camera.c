/* test_camera.c - the simulated camera: white plate flat after white
 * normalization, frame = truth within noise, polarization, stage, speed. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../protocol/check.h"
#include "ogm_err.h"
#include "simcam.h"

#define W 96
#define H 80
#define N (W * H)

static float *planes3(size_t n, float *p[3])
{
	float *b = malloc(3 * n * sizeof(float));
	for (int c = 0; c < 3; c++)
		p[c] = b ? b + (size_t)c * n : NULL;
	return b;
}

static void scene(struct simcam_scene *sc, double ti, double pi)
{
	simcam_scene_default(sc);
	sc->theta_i_deg = ti;
	sc->phi_i_deg = pi;
}

/* White plate, two independent frames A and B at the same direction:
 * r = (A - dark) / (B - dark) * 0.95 must be 0.95 everywhere, with the
 * spread the sensor model predicts, and no structure. */
static void test_white_flat(void)
{
	struct sample *white = sample_new("white", 1);
	struct simcam_optics o;
	simcam_optics_default(&o);
	struct sensor_model m;
	sensor_model_default(&m, 14);
	uint16_t *a = malloc(3 * N * sizeof(uint16_t));
	uint16_t *b = malloc(3 * N * sizeof(uint16_t));
	double angles[] = {0.0, 45.0, 75.0};
	for (int k = 0; k < 3; k++) {
		struct simcam_scene sc;
		scene(&sc, angles[k], 180.0);
		double ci = cos(angles[k] * M_PI / 180.0);
		/* ~12000 e- in green */
		sc.exposure_s = 12000.0 / (o.light_e_per_s[1] * ci * 0.95);
		CHECK_EQ(simcam_capture(white, &o, &m, &sc, W, H, 5, 2 * k, a),
		         OGM_OK);
		CHECK_EQ(simcam_capture(white, &o, &m, &sc, W, H, 5, 2 * k + 1,
		                        b),
		         OGM_OK);
		double dark = m.dark_e_per_s * sc.exposure_s;
		for (int c = 0; c < 3; c++) {
			double e =
			        o.light_e_per_s[c] * ci * 0.95 * sc.exposure_s +
			        dark;
			double mu = e / m.gain_e_per_dn; /* above black */
			double var = sensor_var_dn(&m, e) + 1.0 / 12.0;
			double rel = var / (mu * mu);
			/* ratio of two independent frames */
			double sd_pred = 0.95 * sqrt(2.0 * rel);
			double off = sensor_mean_dn(&m, dark);
			double sum = 0, sum2 = 0;
			double blk[H / 16][W / 16] = {{0}};
			for (int i = 0; i < N; i++) {
				double r = (a[3 * i + c] - off) /
				           (b[3 * i + c] - off) * 0.95;
				sum += r;
				sum2 += r * r;
				blk[(i / W) / 16][(i % W) / 16] += r / 256.0;
			}
			double mean = sum / N;
			double sd = sqrt(sum2 / N - mean * mean);
			printf("  theta %2.0f ch %d: mean %.6f sd %.6f (model "
			       "%.6f)\n",
			       angles[k], c, mean, sd, sd_pred);
			/* ratio bias is +rel (second order) */
			CHECK(fabs(mean - 0.95) <
			      5.0 * sd_pred / sqrt(N) + 0.95 * 2.0 * rel);
			CHECK(fabs(sd / sd_pred - 1.0) < 0.06);
			for (int by = 0; by < H / 16; by++)
				for (int bx = 0; bx < W / 16; bx++)
					CHECK(fabs(blk[by][bx] - 0.95) <
					      5.0 * sd_pred / 16.0 +
					              0.95 * 2.0 * rel);
		}
	}
	free(a);
	free(b);
	sample_free(white);
}

/* total reflectance of channel c at pixel i */
static double total(const struct sample_truth *t, int c, int i)
{
	return t->light_diffuse[i] + t->light_specular[i] +
	       t->body_diffuse[c][i] + t->body_specular[c][i];
}

/* The noise-free render is E cos(theta_i) x the truth's sum, and a noisy
 * frame scatters about it exactly as the sensor model says. */
static void test_truth_sum(void)
{
	const char *names[] = {"silk-red", "cotton-blue", "plastic-orange"};
	double dirs[][2] = {{15, 180}, {50, 90}, {70, 0}};
	struct simcam_optics o;
	simcam_optics_default(&o);
	struct sensor_model m;
	sensor_model_default(&m, 16);
	float *rate[3];
	float *buf = planes3(N, rate);
	uint16_t *rgb = malloc(3 * N * sizeof(uint16_t));
	struct sample_truth t;
	CHECK_EQ(sample_truth_init(&t, W, H), OGM_OK);
	for (int s = 0; s < 3; s++) {
		struct sample *smp = sample_new(names[s], 3);
		for (int d = 0; d < 3; d++) {
			struct simcam_scene sc;
			scene(&sc, dirs[d][0], dirs[d][1]);
			CHECK_EQ(simcam_render(smp, &o, &sc, W, H, rate),
			         OGM_OK);
			struct sample_geometry g = {
			        sc.theta_i_deg, sc.phi_i_deg, sc.theta_c_deg,
			        sc.phi_c_deg, sc.stage_deg};
			CHECK_EQ(sample_eval(smp, &g, &t), OGM_OK);
			double ci = cos(dirs[d][0] * M_PI / 180.0);
			double maxr = 0.0, maxerr = 0.0;
			for (int c = 0; c < 3; c++)
				for (int i = 0; i < N; i++) {
					double want = o.light_e_per_s[c] * ci *
					              total(&t, c, i);
					double err = fabs(rate[c][i] - want) /
					             (want + 1e-3);
					if (err > maxerr)
						maxerr = err;
					if (rate[c][i] > maxr)
						maxr = rate[c][i];
				}
			CHECK(maxerr < 1e-5);
			/* expose the brightest pixel to 15000 e-: no clipping */
			sc.exposure_s = 15000.0 / maxr;
			CHECK_EQ(simcam_capture(smp, &o, &m, &sc, W, H, 11,
			                        (uint64_t)(s * 3 + d), rgb),
			         OGM_OK);
			double zs = 0, zs2 = 0;
			for (int c = 0; c < 3; c++)
				for (int i = 0; i < N; i++) {
					double e =
					        rate[c][i] * sc.exposure_s +
					        m.dark_e_per_s * sc.exposure_s;
					double z = (rgb[3 * i + c] -
					            sensor_mean_dn(&m, e)) /
					           sqrt(sensor_var_dn(&m, e) +
					                1.0 / 12.0);
					zs += z;
					zs2 += z * z;
				}
			double n = 3.0 * N, zm = zs / n, zv = zs2 / n - zm * zm;
			printf("  %s (%g,%g): z mean %.4f var %.4f\n", names[s],
			       dirs[d][0], dirs[d][1], zm, zv);
			CHECK(fabs(zm) < 5.0 / sqrt(n));
			CHECK(fabs(zv - 1.0) < 5.0 * sqrt(2.0 / n) + 0.01);
		}
		sample_free(smp);
	}
	sample_truth_clear(&t);
	free(rgb);
	free(buf);
}

/* sample / white (same polarizer configuration) x 0.95, noise-free */
static void normalized(struct sample *smp, struct sample *white,
                       const struct simcam_optics *o,
                       const struct simcam_scene *sc, float *out[3])
{
	float *w[3];
	float *wb = planes3(N, w);
	CHECK_EQ(simcam_render(smp, o, sc, W, H, out), OGM_OK);
	CHECK_EQ(simcam_render(white, o, sc, W, H, w), OGM_OK);
	for (int c = 0; c < 3; c++)
		for (int i = 0; i < N; i++)
			out[c][i] = (float)(out[c][i] / w[c][i] *
			                    SAMPLE_WHITE_REFLECTANCE);
	free(wb);
}

/* Crossed analyzer removes the specular truth exactly and passes half
 * the diffuse; parallel passes all of both; white normalization in the
 * same configuration gives D = R_crossed, S = (R_par - R_crossed) / 2 =
 * R_open - R_crossed, to float precision. */
static void test_polarization(void)
{
	struct simcam_optics o;
	simcam_optics_default(&o);
	double pd, ps;
	struct simcam_scene sc;
	scene(&sc, 15, 180);
	simcam_pol_factors(&o, &sc, &pd, &ps);
	CHECK(pd == 1.0 && ps == 1.0);
	sc.analyzer_in = 1;
	sc.light_pol_deg = 30.0;
	sc.analyzer_deg = 120.0;
	simcam_pol_factors(&o, &sc, &pd, &ps);
	CHECK(ps == 0.0);
	CHECK(fabs(pd - 0.45) < 1e-15);
	sc.analyzer_deg = 30.0 + 45.0;
	simcam_pol_factors(&o, &sc, &pd, &ps);
	CHECK(fabs(ps - 0.45) < 1e-12 && fabs(pd - 0.45) < 1e-15);
	sc.analyzer_deg = 30.0 - 180.0; /* parallel, other way round */
	simcam_pol_factors(&o, &sc, &pd, &ps);
	CHECK(fabs(ps - 0.9) < 1e-12);

	const char *names[] = {"silk-red", "cotton-red", "plastic-blue"};
	struct sample *white = sample_new("white", 1);
	float *ro[3], *rc[3], *rp[3], *raw[3];
	float *bo = planes3(N, ro), *bc = planes3(N, rc), *bp = planes3(N, rp),
	      *br = planes3(N, raw);
	struct sample_truth t;
	CHECK_EQ(sample_truth_init(&t, W, H), OGM_OK);
	for (int s = 0; s < 3; s++) {
		struct sample *smp = sample_new(names[s], 2);
		double dirs[][2] = {{15, 180}, {35, 135}};
		for (int d = 0; d < 2; d++) {
			struct simcam_scene so, sx, sp;
			scene(&so, dirs[d][0], dirs[d][1]);
			so.light_pol_deg = 10.0;
			sx = so;
			sx.analyzer_in = 1;
			sx.analyzer_deg = 100.0;
			sp = sx;
			sp.analyzer_deg = 10.0;
			struct sample_geometry g = {so.theta_i_deg,
			                            so.phi_i_deg, 15, 0, 0};
			CHECK_EQ(sample_eval(smp, &g, &t), OGM_OK);
			/* crossed raw radiance: k/2 E cos (ld + bd) exactly */
			CHECK_EQ(simcam_render(smp, &o, &sx, W, H, raw),
			         OGM_OK);
			double ci = cos(dirs[d][0] * M_PI / 180.0), e1 = 0;
			for (int c = 0; c < 3; c++)
				for (int i = 0; i < N; i++) {
					double dif = t.light_diffuse[i] +
					             t.body_diffuse[c][i];
					double want = 0.45 *
					              o.light_e_per_s[c] * ci *
					              dif;
					e1 = fmax(e1, fabs(raw[c][i] - want) /
					                      (want + 1e-6));
				}
			CHECK(e1 < 1e-5);
			normalized(smp, white, &o, &so, ro);
			normalized(smp, white, &o, &sx, rc);
			normalized(smp, white, &o, &sp, rp);
			double ed = 0, es = 0, es2 = 0, eo = 0, spec = 0;
			for (int c = 0; c < 3; c++)
				for (int i = 0; i < N; i++) {
					double dif = t.light_diffuse[i] +
					             t.body_diffuse[c][i];
					double sp_ = t.light_specular[i] +
					             t.body_specular[c][i];
					spec += sp_;
					ed = fmax(ed, fabs(rc[c][i] - dif));
					es = fmax(es,
					          fabs((rp[c][i] - rc[c][i]) /
					                       2.0 -
					               sp_));
					es2 = fmax(es2, fabs(ro[c][i] -
					                     rc[c][i] - sp_));
					eo = fmax(eo,
					          fabs(ro[c][i] - dif - sp_) /
					                  (dif + sp_));
				}
			CHECK(spec > 0.0); /* something to remove */
			CHECK(ed < 1e-6);
			CHECK(es < 2e-5 * (1.0 + spec / (3.0 * N)));
			CHECK(es2 < 2e-5 * (1.0 + spec / (3.0 * N)));
			CHECK(eo < 1e-5);
		}
		sample_free(smp);
	}
	sample_truth_clear(&t);
	free(bo);
	free(bc);
	free(bp);
	free(br);
	sample_free(white);
}

static double mean_plane(const float *p)
{
	double s = 0;
	for (int i = 0; i < N; i++)
		s += p[i];
	return s / N;
}

/* Rotating stage, light and camera together changes nothing (the texture
 * lives on the sample); rotating the stage alone changes the silk's
 * highlights (anisotropy) but not the white plate. */
static void test_stage(void)
{
	struct sample *silk = sample_new("silk-blue", 4);
	struct sample_truth a, b;
	CHECK_EQ(sample_truth_init(&a, W, H), OGM_OK);
	CHECK_EQ(sample_truth_init(&b, W, H), OGM_OK);
	struct sample_geometry g0 = {40, 180, 15, 0, 0};
	struct sample_geometry g1 = {40, 180 + 70, 15, 70, 70};
	CHECK_EQ(sample_eval(silk, &g0, &a), OGM_OK);
	CHECK_EQ(sample_eval(silk, &g1, &b), OGM_OK);
	int differ = 0;
	for (int i = 0; i < N; i++)
		if (fabs(a.light_specular[i] - b.light_specular[i]) >
		            1e-4 * (1.0 + a.light_specular[i]) ||
		    fabs(a.body_specular[2][i] - b.body_specular[2][i]) >
		            1e-4 * (1.0 + a.body_specular[2][i]))
			differ++;
	/* texel boundaries may round differently: allow a few pixels */
	CHECK(differ < N / 200);
	/* at (50, 180), in the plane of the camera, the fibre cone of
	 * threads across that plane (the warp at stage 90) reaches the
	 * camera; the warp at stage 0 runs in the plane and does not */
	struct sample_geometry g2 = {50, 180, 15, 0, 0};
	struct sample_geometry g3 = {50, 180, 15, 0, 90};
	CHECK_EQ(sample_eval(silk, &g2, &a), OGM_OK);
	CHECK_EQ(sample_eval(silk, &g3, &b), OGM_OK);
	double la = mean_plane(a.light_specular),
	       lb = mean_plane(b.light_specular);
	double ba = mean_plane(a.body_specular[2]),
	       bb = mean_plane(b.body_specular[2]);
	printf("  silk at (50,180): ls stage 0 %.4f, stage 90 %.4f; bs "
	       "%.4f, %.4f\n",
	       la, lb, ba, bb);
	CHECK(lb > 5.0 * la);
	CHECK(bb > 3.0 * ba);
	/* the white plate does not care */
	struct sample *white = sample_new("white", 4);
	CHECK_EQ(sample_eval(white, &g3, &b), OGM_OK);
	for (int i = 0; i < N; i++)
		CHECK(b.light_diffuse[i] == (float)SAMPLE_WHITE_REFLECTANCE &&
		      b.light_specular[i] == 0.0f);
	sample_free(white);
	sample_truth_clear(&a);
	sample_truth_clear(&b);
	sample_free(silk);
}

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* 512 x 512 frames (CPU time, so a loaded machine does not fail it):
 * texture prepared once per view, then each frame
 * (render + sensor) must be fast (< 100 ms natively). */
static void test_speed(void)
{
	const int w = 512, h = 512;
	struct simcam_optics o;
	simcam_optics_default(&o);
	struct sensor_model m;
	sensor_model_default(&m, 14);
	uint16_t *rgb = malloc((size_t)3 * w * h * sizeof(uint16_t));
	const char *names[] = {"silk-red", "cotton-red", "plastic-red",
	                       "white"};
	for (int s = 0; s < 4; s++) {
		struct sample *smp = sample_new(names[s], 1);
		struct simcam_scene sc;
		scene(&sc, 15, 180);
		double t0 = now_s();
		CHECK_EQ(simcam_capture(smp, &o, &m, &sc, w, h, 1, 0, rgb),
		         OGM_OK);
		double t1 = now_s();
		for (int k = 1; k <= 4; k++) {
			sc.theta_i_deg = 15 + 10 * k;
			CHECK_EQ(simcam_capture(smp, &o, &m, &sc, w, h, 1,
			                        (uint64_t)k, rgb),
			         OGM_OK);
		}
		double t2 = now_s();
		double per = (t2 - t1) / 4.0;
		printf("  %-12s first frame %.1f ms (texture), then %.1f ms "
		       "per 512x512 frame\n",
		       names[s], 1e3 * (t1 - t0), 1e3 * per);
#if !defined(__SANITIZE_ADDRESS__) && !defined(__OPTIMIZE__)
		/* -O0 Debug builds: generous bound */
		CHECK(per < 0.5);
#elif !defined(__SANITIZE_ADDRESS__)
		CHECK(per < 0.1);
#endif
		sample_free(smp);
	}
	free(rgb);
}

static void test_args(void)
{
	struct sample *s = sample_new("silk-red", 1);
	struct simcam_optics o;
	simcam_optics_default(&o);
	struct sensor_model m;
	sensor_model_default(&m, 12);
	struct simcam_scene sc;
	scene(&sc, 15, 180);
	float *r[3];
	float *b = planes3(16, r);
	uint16_t rgb[48];
	CHECK_EQ(simcam_render(s, &o, &sc, 4, 4, r), OGM_OK);
	CHECK_EQ(simcam_render(NULL, &o, &sc, 4, 4, r), OGM_ERR_INVAL);
	CHECK_EQ(simcam_render(s, &o, &sc, 0, 4, r), OGM_ERR_INVAL);
	sc.shutter_open = 1.5;
	CHECK_EQ(simcam_render(s, &o, &sc, 4, 4, r), OGM_ERR_INVAL);
	sc.shutter_open = 1.0;
	sc.theta_i_deg = NAN;
	CHECK_EQ(simcam_render(s, &o, &sc, 4, 4, r), OGM_ERR_INVAL);
	sc.theta_i_deg = 15;
	m.adc_bits = 8;
	CHECK_EQ(simcam_capture(s, &o, &m, &sc, 4, 4, 1, 1, rgb),
	         OGM_ERR_INVAL);
	/* light below the horizon: black frame (dark + black level only) */
	sensor_model_default(&m, 12);
	m.read_noise_e = 0.0;
	m.dark_e_per_s = 0.0;
	sc.theta_i_deg = 95.0;
	CHECK_EQ(simcam_capture(s, &o, &m, &sc, 4, 4, 1, 1, rgb), OGM_OK);
	for (int i = 0; i < 48; i++)
		CHECK_EQ(rgb[i], 64);
	free(b);
	sample_free(s);
}

static const struct {
	const char *name;
	void (*fn)(void);
} cases[] = {
        {"white_flat", test_white_flat},
        {"truth_sum", test_truth_sum},
        {"polarization", test_polarization},
        {"stage", test_stage},
        {"speed", test_speed},
        {"args", test_args},
};

int main(int argc, char **argv)
{
	int ran = 0;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++)
		if (argc < 2 || strcmp(argv[1], cases[i].name) == 0) {
			printf("camera_%s\n", cases[i].name);
			cases[i].fn();
			ran++;
		}
	CHECK(ran > 0);
	return check_report();
}
