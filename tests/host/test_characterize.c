/* test_characterize.c - EMVA 1288 characterization, camera profiles and the
 * chart's colour matrix against the simulator's known sensor
 *
 * Kind: our-code-only for the measurement (the truth is the simulator's
 * sensor model, hil/sensor.h, which it was not fitted to: the frames go
 * through the sensor's noise, quantisation and clipping and the
 * measurement only sees DN); the CIEDE2000 check is against published
 * values (Sharma, Wu and Dalal 2005, Table 1 test pairs), an
 * implementation we did not write.
 *
 *   test_characterize sets|chart|profile|deltae|merge|response8|maps
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../check.h"
#include "common/colorchecker.h"
#include "ogm_err.h"
#include "radiometry/characterize.h"
#include "radiometry/colour.h"
#include "radiometry/fpnmap.h"
#include "radiometry/hdr.h"
#include "radiometry/profile.h"
#include "radiometry/rawfile.h"
#include "radiometry/response.h"
#include "sample.h"
#include "simcam.h"

#define W 96
#define H 64

/* The frame source: the white plate through the simulated camera. */
struct src {
	struct sample *s;
	struct simcam_optics o;
	struct sensor_model m;
	int w, h;
};

static int take(void *ctx, double t, int dark, uint32_t index,
                struct camera_frame *fr, char *msg, size_t len)
{
	struct src *u = ctx;
	struct simcam_scene sc;
	(void)msg;
	(void)len;
	simcam_scene_default(&sc);
	uint32_t us = (uint32_t)(t * 1e6 + 0.5);
	sc.exposure_s = us / 1e6;
	sc.shutter_open = dark ? 0.0 : 1.0;
	fr->data = malloc((size_t)u->w * u->h * 3 * sizeof(uint16_t));
	if (!fr->data)
		return OGM_ERR_NOMEM;
	fr->width = (uint32_t)u->w;
	fr->height = (uint32_t)u->h;
	fr->channels = 3;
	fr->bit_depth = (uint32_t)sensor_output_bits(&u->m);
	fr->exposure_us = us;
	return simcam_capture(u->s, &u->o, &u->m, &sc, u->w, u->h, 7, index,
	                      fr->data);
}

/* The three sensors of the issue: a noisy 12-bit, a clean 16-bit and a
 * 14-bit one whose full well comes before the ADC's end. */
static void sensor_set(int which, struct sensor_model *m)
{
	static const struct {
		int bits;
		double gain, read, dark, black, well, prnu, dsnu;
	} set[] = {
	        {12, 5.0, 12.0, 20.0, 64, 20000, 0.010, 3.0},
	        {16, 0.3125, 1.5, 0.5, 1024, 20000, 0.005, 0.5},
	        {14, 1.25, 4.0, 5.0, 256, 16000, 0.020, 1.0},
	};
	sensor_model_default(m, set[which].bits);
	m->gain_e_per_dn = set[which].gain;
	m->read_noise_e = set[which].read;
	m->dark_e_per_s = set[which].dark;
	m->black_level_dn = set[which].black;
	m->full_well_e = set[which].well;
	m->prnu = set[which].prnu;
	m->dsnu_e = set[which].dsnu;
	m->fpn_seed = 3 + (uint64_t)which;
}

static int src_init(struct src *u, const char *sample, int which)
{
	memset(u, 0, sizeof(*u));
	u->s = sample_new(sample, 1);
	simcam_optics_default(&u->o);
	sensor_set(which, &u->m);
	u->w = W;
	u->h = H;
	return u->s ? 0 : -1;
}

static double rel(double a, double b)
{
	return fabs(a / b - 1);
}

static void test_sets(void)
{
	for (int which = 0; which < 3; which++) {
		struct src u;
		struct characterize_params p;
		struct characterize_result *r = malloc(sizeof(*r));
		char msg[256];
		CHECK(src_init(&u, "white", which) == 0 && r);
		characterize_params_default(&p);
		int err = characterize_run(&p, take, &u, r, msg, sizeof msg);
		CHECK(err == OGM_OK, "set %d: %s", which, msg);
		const struct sensor_model *m = &u.m;
		double k = 1 / m->gain_e_per_dn, sat = simcam_saturation_e(m);
		for (unsigned c = 0; !err && c < 3; c++) {
			const struct characterize_channel *h = &r->ch[c];
			printf("set %d ch %u: K %.5f (%.5f) read %.3f (%.3f) "
			       "dark %.3f (%.3f) black %.3f (%.1f) sat %.0f "
			       "(%.0f) well %.0f prnu %.3f%% (%.3f) dsnu %.3f "
			       "(%.3f) "
			       "LE %.3f%%\n",
			       which, c, h->k_dn_per_e, k, h->read_noise_e,
			       m->read_noise_e, h->dark_current_e_s,
			       m->dark_e_per_s, h->black_dn, m->black_level_dn,
			       h->sat_e, sat, h->full_well_e, h->prnu_pct,
			       100 * m->prnu, h->dsnu_e, m->dsnu_e,
			       h->linearity_pct);
			CHECK(rel(h->k_dn_per_e, k) < 0.02, "set %d K", which);
			CHECK(rel(h->read_noise_e, m->read_noise_e) < 0.02,
			      "set %d read noise", which);
			CHECK(fabs(h->black_dn - m->black_level_dn) < 0.5,
			      "set %d black", which);
			CHECK(rel(h->full_well_e, sat) < 0.02,
			      "set %d saturation (full well)", which);
			/* EMVA's var-peak saturation: below, not far */
			CHECK(h->sat_e < sat && h->sat_e > 0.85 * sat,
			      "set %d EMVA saturation", which);
			CHECK(rel(h->dark_current_e_s, m->dark_e_per_s) < 0.10,
			      "set %d dark current", which);
			CHECK(rel(h->prnu_pct, 100 * m->prnu) < 0.10,
			      "set %d PRNU", which);
			CHECK(h->linearity_pct < 0.5, "set %d linearity",
			      which);
		}
		printf("set %d: %u frames\n", which, r->frames);
		free(r);
		sample_free(u.s);
	}
}

/* The merge's sensor model from the simulator's truth, as camera_sim.c
 * makes it of what ogm-sim reports. */
static void true_sensor(const struct sensor_model *m, struct camera_sensor *s)
{
	camera_sensor_default(s, (unsigned)m->adc_bits);
	s->gain_e_per_dn = m->gain_e_per_dn;
	s->read_noise_dn = m->read_noise_e / m->gain_e_per_dn;
	s->black_level_dn = m->black_level_dn;
	s->full_well_e = m->full_well_e;
	s->dark_current_e_s = m->dark_e_per_s;
	if (m->black_level_dn + m->full_well_e / m->gain_e_per_dn <
	    s->white_level_dn)
		s->white_level_dn =
		        m->black_level_dn + m->full_well_e / m->gain_e_per_dn;
	s->measured = 1;
}

#define MERGE_T 5
#define MERGE_DARKS 4
#define MERGE_REPEATS 3

/* One bracket of the textured sample (frames[MERGE_T], darks averaged),
 * repeat r; the truth in DN/s with the pixel's PRNU into truth. */
static void merge_bracket(struct src *u, const double *t, int r,
                          uint16_t **data, float **dark, float *truth)
{
	size_t npix = (size_t)u->w * u->h, m = npix * 3;
	uint32_t seq = 100000u + (uint32_t)r * 1000u;
	for (int j = 0; j < MERGE_T; j++) {
		struct camera_frame fr = {0};
		CHECK_EQ(take(u, t[j], 0, seq++, &fr, NULL, 0), OGM_OK);
		memcpy(data[j], fr.data, m * sizeof(uint16_t));
		camera_frame_clear(&fr);
		memset(dark[j], 0, m * sizeof(float));
		for (int k = 0; k < MERGE_DARKS; k++) {
			CHECK_EQ(take(u, t[j], 1, seq++, &fr, NULL, 0), OGM_OK);
			for (size_t i = 0; fr.data && i < m; i++)
				dark[j][i] += (float)fr.data[i] / MERGE_DARKS;
			camera_frame_clear(&fr);
		}
	}
	struct simcam_scene sc;
	float *rate[3];
	simcam_scene_default(&sc);
	for (int c = 0; c < 3; c++)
		rate[c] = malloc(npix * sizeof(float));
	CHECK_EQ(simcam_render(u->s, &u->o, &sc, u->w, u->h, rate), OGM_OK);
	for (size_t i = 0; i < npix; i++)
		for (int c = 0; c < 3; c++) {
			double g, off;
			sensor_fpn(&u->m, i, c, &g, &off);
			truth[i * 3 + (size_t)c] =
			        (float)(rate[c][i] * g / u->m.gain_e_per_dn);
		}
	for (int c = 0; c < 3; c++)
		free(rate[c]);
}

/* rRMSE of the merge of the brackets with sensor model s. */
static double merge_rrmse(const struct camera_sensor *s, uint16_t ***data,
                          float ***dark, const float *truth, const double *t,
                          int w, int h)
{
	size_t m = (size_t)w * h * 3;
	float *rad = malloc(m * sizeof(float));
	struct hdr_params hp;
	double se = 0;
	size_t n = 0;
	hdr_params_default(&hp, s);
	for (int r = 0; r < MERGE_REPEATS; r++) {
		struct hdr_frame f[MERGE_T];
		for (int j = 0; j < MERGE_T; j++)
			f[j] = (struct hdr_frame){data[r][j], dark[r][j],
			                          MERGE_DARKS, t[j]};
		CHECK_EQ(hdr_merge(&hp, f, MERGE_T, (uint32_t)w, (uint32_t)h, 3,
		                   rad, NULL, NULL, NULL, 0),
		         OGM_OK);
		for (size_t i = 0; i < m; i++, n++) {
			double e = rad[i] / truth[i] - 1;
			se += e * e;
		}
	}
	free(rad);
	return sqrt(se / (double)n);
}

/* For each sensor of "sets": the bracket of the textured sample merged
 * with the measured profile's model is within 2 % of the rRMSE with the
 * true parameters (exposures from the read-noise floor to saturation of
 * the brightest samples in the longer frames). */
static void test_merge(void)
{
	static const double t[MERGE_T] = {0.001, 0.004, 0.016, 0.064, 0.256};
	for (int which = 0; which < 3; which++) {
		struct src u, w;
		struct characterize_params p;
		struct characterize_result *r = malloc(sizeof(*r));
		struct profile *pr = malloc(sizeof(*pr));
		struct camera_sensor meas, truth_s;
		char msg[256];
		CHECK(src_init(&w, "white", which) == 0 && r && pr);
		characterize_params_default(&p);
		p.points = 24; /* as host.characterize_sim: faster */
		p.fpn_frames = 8;
		CHECK(characterize_run(&p, take, &w, r, msg, sizeof msg) ==
		              OGM_OK,
		      "set %d: %s", which, msg);
		profile_from_result(r, pr);
		profile_sensor(pr, &meas);
		true_sensor(&w.m, &truth_s);
		CHECK(src_init(&u, "silk-red", which) == 0);
		size_t m = (size_t)u.w * u.h * 3;
		uint16_t **data[MERGE_REPEATS];
		float **dark[MERGE_REPEATS], *truth = malloc(m * sizeof(float));
		for (int k = 0; k < MERGE_REPEATS; k++) {
			data[k] = malloc(MERGE_T * sizeof(*data[k]));
			dark[k] = malloc(MERGE_T * sizeof(*dark[k]));
			for (int j = 0; j < MERGE_T; j++) {
				data[k][j] = malloc(m * sizeof(uint16_t));
				dark[k][j] = malloc(m * sizeof(float));
			}
			merge_bracket(&u, t, k, data[k], dark[k], truth);
		}
		double e_true =
		        merge_rrmse(&truth_s, data, dark, truth, t, u.w, u.h);
		double e_meas =
		        merge_rrmse(&meas, data, dark, truth, t, u.w, u.h);
		/* the test can tell a model off: the capture's uncalibrated
		 * fallback (1 e-/DN, 1 DN, the black level right) is worse
		 * for the noisy 12-bit sensor and for the 14-bit one whose
		 * well clips before the ADC; the clean 16-bit one is shot-
		 * noise bound in every used frame, where the weights hardly
		 * matter (measured: equal to 5 digits) */
		struct camera_sensor fb;
		camera_sensor_default(&fb, (unsigned)u.m.adc_bits);
		fb.black_level_dn = u.m.black_level_dn;
		double e_fb = merge_rrmse(&fb, data, dark, truth, t, u.w, u.h);
		printf("set %d: rRMSE %.5f with the true sensor, %.5f with the "
		       "measured profile (%+.2f %%), %.5f uncalibrated\n",
		       which, e_true, e_meas, 100 * (e_meas / e_true - 1),
		       e_fb);
		CHECK(fabs(e_meas / e_true - 1) < 0.02, "set %d", which);
		CHECK(which == 1 || e_fb > 1.02 * e_true,
		      "set %d: uncalibrated as good", which);
		for (int k = 0; k < MERGE_REPEATS; k++) {
			for (int j = 0; j < MERGE_T; j++) {
				free(data[k][j]);
				free(dark[k][j]);
			}
			free(data[k]);
			free(dark[k]);
		}
		free(truth);
		free(r);
		free(pr);
		sample_free(u.s);
		sample_free(w.s);
	}
}

#define R8_T 7
#define R8_REPEATS 4

/* ln-exposure variance of one frame's code for a linear signal u (fraction
 * of the range S DN above black, 0 < u < 1) on the 8-bit camera: the
 * sensor's shot + read noise in u plus the code's quantisation (1/12
 * code^2) through the curve, d ln E / dz = gamma / z. */
static double r8_var(const struct sensor_model *m, double u, double range)
{
	double g = m->gain_e_per_dn, dn = u * range;
	double var_dn = dn / g + pow(m->read_noise_e / g, 2);
	double zz = 255 * pow(u, 1 / m->response_gamma);
	double q = pow(m->response_gamma / zz, 2) / 12;
	return var_dn / (dn * dn) + q;
}

/* The brackets of test_response8 and what judges a merge of them. */
struct r8_set {
	uint16_t *(*data)[R8_T]; /* [R8_REPEATS][R8_T] */
	const float *truth;
	const unsigned char *part; /* saturated in some frames */
	size_t m, nsat;
	uint32_t w, h;
	const double *t;
};

/* rRMSE and bias of the merges through curve cur over all samples and
 * over those saturated in some frames. A recovered curve's scale is
 * arbitrary (g(128) = 0): rescaled by the first repeat's mean log ratio. */
static void r8_eval(const struct r8_set *s, const struct response *cur,
                    int rescale, float *rad, double *rr, double *b, double *srr,
                    double *sb)
{
	double se = 0, bias = 0, sse = 0, sbias = 0, scale = 1;
	struct response_frame rf[R8_T];
	for (int r = 0; r < R8_REPEATS; r++) {
		for (int j = 0; j < R8_T; j++)
			rf[j] = (struct response_frame){s->data[r][j], s->t[j]};
		CHECK_EQ(response_merge(cur, rf, R8_T, s->w, s->h, 3, rad, NULL,
		                        NULL, 0),
		         OGM_OK);
		if (r == 0 && rescale) {
			double lsum = 0;
			for (size_t k = 0; k < s->m; k++)
				lsum += log(rad[k] / s->truth[k]);
			scale = exp(-lsum / (double)s->m);
		}
		for (size_t k = 0; k < s->m; k++) {
			double e = rad[k] * scale / s->truth[k] - 1;
			se += e * e;
			bias += e;
			if (s->part[k]) {
				sse += e * e;
				sbias += e;
			}
		}
	}
	size_t n = s->m * R8_REPEATS, ns = s->nsat * R8_REPEATS;
	*rr = sqrt(se / (double)n);
	*b = bias / (double)n;
	*srr = sqrt(sse / (double)ns);
	*sb = sbias / (double)ns;
}

/* The simulator's 8-bit camera (gamma 2.2 over the 14-bit linear sensor):
 * a bracket of silk-red merged through the camera's true curve, against
 * the noise bound (Cramer-Rao: 1 / sum of the frames' Fisher information
 * 1/r8_var over the frames whose expected code is below the clip). rRMSE
 * within 1.5x of the bound and |bias| < 1 % for all samples and for
 * those saturated in some frames, through the camera's true curve and
 * through the curve response_recover() (what `ogm calibrate` stores)
 * recovers from the first repeat; Debevec-Malik alone (its shape error
 * dominated: 1.62x) is reported and must stay distinguishable. */
static void test_response8(void)
{
	static const double t[R8_T] = {0.0005, 0.001, 0.002, 0.004,
	                               0.008,  0.016, 0.032};
	struct src u;
	CHECK(src_init(&u, "silk-red", 0) == 0);
	sensor_model_default(&u.m, 14);
	u.m.response_8bit = 1;
	u.m.response_gamma = 2.2;
	u.o.light_e_per_s[0] *= 8;
	u.o.light_e_per_s[1] *= 8;
	u.o.light_e_per_s[2] *= 8;
	size_t npix = (size_t)u.w * u.h, m = npix * 3;
	double range = sensor_max_dn(&(struct sensor_model){.adc_bits = 14}) -
	               u.m.black_level_dn;
	struct response truth_curve, rec, dm;
	truth_curve.channels = 3;
	for (int c = 0; c < 3; c++)
		for (int z = 0; z < RESPONSE_LEVELS; z++)
			truth_curve.g[c][z] =
			        log(range) +
			        u.m.response_gamma * log((z ? z : 0.5) / 255.0);
	uint16_t *data[R8_REPEATS][R8_T];
	float *truth = malloc(m * sizeof(float)),
	      *rad = malloc(m * sizeof(float));
	float *rate[3];
	struct simcam_scene sc;
	simcam_scene_default(&sc);
	for (int c = 0; c < 3; c++)
		rate[c] = malloc(npix * sizeof(float));
	CHECK_EQ(simcam_render(u.s, &u.o, &sc, u.w, u.h, rate), OGM_OK);
	for (size_t i = 0; i < npix; i++)
		for (int c = 0; c < 3; c++)
			truth[i * 3 + (size_t)c] =
			        (float)(rate[c][i] / u.m.gain_e_per_dn);
	for (int c = 0; c < 3; c++)
		free(rate[c]);
	for (int r = 0; r < R8_REPEATS; r++)
		for (int j = 0; j < R8_T; j++) {
			struct camera_frame fr = {0};
			CHECK_EQ(take(&u, t[j], 0,
			              5000u + (uint32_t)(r * 100 + j), &fr,
			              NULL, 0),
			         OGM_OK);
			data[r][j] = fr.data;
		}
	/* the bound per sample, and which are saturated in some frame */
	double bound2 = 0, sbound2 = 0;
	size_t nsat = 0;
	unsigned char *part = calloc(m, 1);
	for (size_t k = 0; k < m; k++) {
		double fisher = 0;
		for (int j = 0; j < R8_T; j++) {
			double x = truth[k] * t[j] / range;
			if (255 * pow(x, 1 / 2.2) < 250)
				fisher += 1 / r8_var(&u.m, x, range);
			else
				part[k] = 1;
		}
		bound2 += 1 / fisher;
		if (part[k]) {
			sbound2 += 1 / fisher;
			nsat++;
		}
	}
	struct response_params rp;
	struct response_frame rf[R8_T];
	struct r8_set set = {data, truth,         part,          m,
	                     nsat, (uint32_t)u.w, (uint32_t)u.h, t};
	double bnd = sqrt(bound2 / (double)m),
	       sbnd = sqrt(sbound2 / (double)nsat);
	CHECK(nsat > m / 10, "saturated samples %zu", nsat);
	for (int j = 0; j < R8_T; j++)
		rf[j] = (struct response_frame){data[0][j], t[j]};
	response_params_default(&rp);
	CHECK_EQ(
	        response_recover(&rp, rf, R8_T, set.w, set.h, 3, &rec, NULL, 0),
	        OGM_OK);
	rp.refine = 0;
	CHECK_EQ(response_recover(&rp, rf, R8_T, set.w, set.h, 3, &dm, NULL, 0),
	         OGM_OK);
	static const char *const name[3] = {
	        "true", "recovered (Debevec-Malik + all-pixel refinement)",
	        "Debevec-Malik alone"};
	const struct response *curve[3] = {&truth_curve, &rec, &dm};
	for (int which = 0; which < 3; which++) {
		double rr, b, srr, sb;
		r8_eval(&set, curve[which], which > 0, rad, &rr, &b, &srr, &sb);
		printf("8-bit camera, %s curve: rRMSE %.5f (bound %.5f, "
		       "%.2fx), bias %+.4f %%; the %zu of %zu samples "
		       "saturated in some frames: rRMSE %.5f (bound %.5f, "
		       "%.2fx), bias %+.4f %%\n",
		       name[which], rr, bnd, rr / bnd, 100 * b, nsat, m, srr,
		       sbnd, srr / sbnd, 100 * sb);
		if (which == 2) {
			/* the test tells a worse curve (measured 1.62x) */
			CHECK(rr > 1.3 * bnd, "D-M alone: %g, bound %g", rr,
			      bnd);
			continue;
		}
		CHECK(rr < 1.5 * bnd, "%d: rRMSE %g bound %g", which, rr, bnd);
		CHECK(fabs(b) < 0.01, "%d: bias %g", which, b);
		CHECK(srr < 1.5 * sbnd, "%d: sat rRMSE %g bound %g", which, srr,
		      sbnd);
		CHECK(fabs(sb) < 0.01, "%d: sat bias %g", which, sb);
	}
	for (int r = 0; r < R8_REPEATS; r++)
		for (int j = 0; j < R8_T; j++)
			free(data[r][j]);
	free(part);
	free(truth);
	free(rad);
	sample_free(u.s);
}

/* Correlation of a and b over channel c of n interleaved pixels, and
 * the rms of their difference. */
static double corr(const float *a, const double *b, size_t n, unsigned c,
                   double *rms)
{
	double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, sd = 0;
	for (size_t i = 0; i < n; i++) {
		double x = a[i * 3 + c], y = b[i * 3 + c];
		sa += x;
		sb += y;
		saa += x * x;
		sbb += y * y;
		sab += x * y;
		sd += (x - y) * (x - y);
	}
	double na = (double)n, va = saa / na - sa * sa / na / na,
	       vb = sbb / na - sb * sb / na / na,
	       cv = sab / na - sa * sb / na / na;
	*rms = sqrt(sd / na);
	return cv / sqrt(va * vb);
}

#define FF_T 3

/* The flat-field merges A and B (two brackets of the plate, no darks) of
 * channel c: the fixed pattern left, relative: sqrt(var((A + B) / 2) -
 * var((A - B) / 2)) / mean, the temporal noise so taken out. */
static double flat_fpn(const float *a, const float *b, size_t n, unsigned c)
{
	double s = 0, ss = 0, d = 0, dd = 0;
	for (size_t i = 0; i < n; i++) {
		double m = 0.5 * (a[i * 3 + c] + b[i * 3 + c]),
		       h = 0.5 * (a[i * 3 + c] - b[i * 3 + c]);
		s += m;
		ss += m * m;
		d += h;
		dd += h * h;
	}
	double na = (double)n, mean = s / na;
	double v = ss / na - mean * mean - (dd / na - d * d / na / na);
	return v > 0 ? sqrt(v) / mean : 0;
}

/* Two brackets of the plate merged with the profile's model, without
 * darks, with maps m (NULL: none) into a and b. */
static void flat_merges(struct src *u, const struct camera_sensor *s,
                        const struct fpnmap *m, const double *t, float *a,
                        float *b)
{
	struct rawfile rf[FF_T];
	struct rawfile_merge_opts mo = {0};
	size_t npix = (size_t)u->w * u->h;
	uint8_t *mask = malloc(npix);
	hdr_params_default(&mo.hdr, s);
	mo.dark_frames = 1;
	mo.maps = m;
	for (int r = 0; r < 2; r++) {
		for (int j = 0; j < FF_T; j++) {
			struct camera_frame fr = {0};
			CHECK_EQ(take(u, t[j], 0,
			              90000u + (uint32_t)(r * 10 + j), &fr,
			              NULL, 0),
			         OGM_OK);
			rf[j] = (struct rawfile){fr.data, NULL,
			                         u->w,    u->h,
			                         3,       fr.exposure_us / 1e6};
		}
		CHECK_EQ(rawfile_merge(&mo, rf, NULL, FF_T, r ? b : a, mask,
		                       NULL, 0),
		         OGM_OK);
		for (int j = 0; j < FF_T; j++)
			free(rf[j].data);
	}
	free(mask);
}

/* The per-pixel maps of characterize_run_maps against the simulator's
 * truth maps (sensor_fpn), and a flat field merged with them: its fixed
 * pattern must fall from the PRNU to the maps' own noise. */
static void test_maps(void)
{
	static const int sets[] = {0, 2};
	for (size_t q = 0; q < sizeof sets / sizeof sets[0]; q++) {
		int which = sets[q];
		struct src u;
		struct characterize_params p;
		struct characterize_result *r = malloc(sizeof(*r));
		struct fpnmap map;
		struct profile pr;
		struct camera_sensor s;
		char msg[256];
		CHECK(src_init(&u, "white", which) == 0 && r);
		characterize_params_default(&p);
		p.points = 24;
		CHECK(characterize_run_maps(&p, take, &u, r, &map, msg,
		                            sizeof msg) == OGM_OK,
		      "set %d: %s", which, msg);
		size_t npix = (size_t)u.w * u.h, m = npix * 3;
		double *tg = malloc(m * sizeof(double)),
		       *td = malloc(m * sizeof(double));
		for (size_t i = 0; i < npix; i++)
			for (int c = 0; c < 3; c++) {
				double g, off;
				sensor_fpn(&u.m, i, c, &g, &off);
				tg[i * 3 + (size_t)c] = g;
				td[i * 3 + (size_t)c] = u.m.black_level_dn +
				                        off / u.m.gain_e_per_dn;
			}
		profile_from_result(r, &pr);
		profile_sensor(&pr, &s);
		double t50 = 0.5 * r->ch[1].sat_e / r->ch[1].rate_e_s;
		const double t[FF_T] = {t50 / 4, t50 / 2, t50};
		float *a0 = malloc(m * sizeof(float)),
		      *b0 = malloc(m * sizeof(float)),
		      *a1 = malloc(m * sizeof(float)),
		      *b1 = malloc(m * sizeof(float));
		flat_merges(&u, &s, NULL, t, a0, b0);
		flat_merges(&u, &s, &map, t, a1, b1);
		for (unsigned c = 0; c < 3; c++) {
			double ge, de;
			double gc = corr(map.gain, tg, npix, c, &ge);
			double dc = corr(map.dark, td, npix, c, &de);
			double before = flat_fpn(a0, b0, npix, c),
			       after = flat_fpn(a1, b1, npix, c);
			printf("set %d ch %u: PRNU map r %.4f (rms error "
			       "%.3f %%), dark map r %.3f (rms error %.3f "
			       "DN, truth DSNU %.3f DN); flat field's fixed "
			       "pattern %.3f %% uncorrected, %.3f %% "
			       "corrected\n",
			       which, c, gc, 100 * ge, dc, de,
			       u.m.dsnu_e / u.m.gain_e_per_dn, 100 * before,
			       100 * after);
			CHECK(gc > 0.95, "set %d ch %u: PRNU map r %g", which,
			      c, gc);
			/* the dark map's error is its own temporal noise:
			 * read, dark shot and quantisation over the frames */
			double dn = sqrt(((u.m.read_noise_e * u.m.read_noise_e +
			                   u.m.dark_e_per_s * t50) /
			                          (u.m.gain_e_per_dn *
			                           u.m.gain_e_per_dn) +
			                  1.0 / 12) /
			                 p.fpn_frames);
			CHECK(rel(de, dn) < 0.15,
			      "set %d ch %u: dark map error %g, its noise %g",
			      which, c, de, dn);
			CHECK(dc > 0.5, "set %d ch %u: dark map r %g", which, c,
			      dc);
			CHECK(rel(before, u.m.prnu) < 0.15,
			      "set %d ch %u: uncorrected %g", which, c, before);
			CHECK(after < 1.25 * ge && after < 0.3 * before,
			      "set %d ch %u: corrected %g, map noise %g", which,
			      c, after, ge);
		}
		free(a0);
		free(b0);
		free(a1);
		free(b1);
		free(tg);
		free(td);
		fpnmap_clear(&map);
		free(r);
		sample_free(u.s);
	}
}

/* Sharma, Wu and Dalal (2005), Table 1: pairs 1, 7, 17, 25 and their
 * published CIEDE2000. */
static void test_deltae(void)
{
	static const double t[][7] = {
	        {50.0, 2.6772, -79.7751, 50.0, 0.0, -82.7485, 2.0425},
	        {50.0, 0.0, 0.0, 50.0, -1.0, 2.0, 2.3669},
	        {50.0, 2.5, 0.0, 73.0, 25.0, -18.0, 27.1492},
	        {60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387,
	         1.2644},
	};
	for (size_t i = 0; i < sizeof(t) / sizeof(t[0]); i++) {
		double de = colour_delta_e2000(t[i], t[i] + 3);
		CHECK(fabs(de - t[i][6]) < 1e-4,
		      "pair %zu: %.4f, published %.4f", i, de, t[i][6]);
	}
}

/* The profile's text with "version": 2 made 1 (an old profile). */
static void make_v1(const char *path)
{
	char buf[65536];
	FILE *f = fopen(path, "r");
	size_t n = f ? fread(buf, 1, sizeof buf - 1, f) : 0;
	if (f)
		fclose(f);
	buf[n] = 0;
	char *v = strstr(buf, "\"version\": 2");
	CHECK(v != NULL, "no version 2 in %s", path);
	if (v)
		v[11] = '1';
	f = fopen(path, "w");
	fputs(buf, f);
	fclose(f);
}

/* Maps next to the profile: round trip through the files, a map file
 * that changed is refused, and a version 1 profile (no maps) reads. */
static void test_profile_maps(struct profile *p, const char *path)
{
	struct fpnmap m, back;
	struct profile q;
	char msg[512];
	CHECK_EQ(fpnmap_alloc(&m, p->width, p->height, 3), OGM_OK);
	for (size_t k = 0; k < (size_t)p->width * p->height * 3; k++) {
		m.dark[k] = 64 + (float)(k % 7) * 0.25f;
		m.gain[k] = 1 + (float)(k % 5 - 2) * 0.01f;
	}
	m.frames = 16;
	CHECK_EQ(profile_maps_save(p, path, &m, msg, sizeof msg), OGM_OK);
	CHECK_EQ(profile_save(p, path, msg, sizeof msg), OGM_OK);
	CHECK_EQ(profile_load(path, &q, msg, sizeof msg), OGM_OK);
	CHECK(q.has_maps && q.map_frames == 16 &&
	      !strcmp(q.dark_file, "dark_map.exr"));
	CHECK_EQ(profile_maps_load(&q, path, &back, msg, sizeof msg), OGM_OK);
	size_t n = (size_t)p->width * p->height * 3;
	CHECK(back.frames == 16 && !memcmp(back.gain, m.gain, n * 4) &&
	      !memcmp(back.dark, m.dark, n * 4));
	CHECK(fabs(back.dark_current_dn_s[1] -
	           q.ch[1].dark_current_e_s * q.ch[1].k_dn_per_e) < 1e-9);
	fpnmap_clear(&back);
	m.gain[5] = 2; /* another PRNU map under the recorded name */
	CHECK_EQ(fpnmap_save(&m, "dark_map.exr", "prnu_map.exr", msg,
	                     sizeof msg),
	         OGM_OK);
	CHECK_EQ(profile_maps_load(&q, path, &back, msg, sizeof msg),
	         OGM_ERR_CRC);
	CHECK(strstr(msg, "prnu_map.exr") != NULL, "%s", msg);
	fpnmap_clear(&m);
	remove("dark_map.exr");
	remove("prnu_map.exr");
	/* a version 1 profile, as the earlier ogm wrote it */
	p->has_maps = 0;
	CHECK_EQ(profile_save(p, path, msg, sizeof msg), OGM_OK);
	make_v1(path);
	CHECK_EQ(profile_load(path, &q, msg, sizeof msg), OGM_OK);
	CHECK(!q.has_maps && q.ch[0].k_dn_per_e == p->ch[0].k_dn_per_e);
	CHECK_EQ(profile_maps_load(&q, path, &back, msg, sizeof msg),
	         OGM_ERR_NOT_FOUND);
}

/* The profile file: round trip, and refusals that name the problem. */
static void test_profile(void)
{
	struct profile p, q;
	char msg[512];
	const char *path = "test_characterize_profile.json";
	memset(&p, 0, sizeof(p));
	p.channels = 3;
	p.bit_depth = 12;
	p.width = 96;
	p.height = 64;
	p.gain = 2;
	p.temperature_c = NAN;
	snprintf(p.camera, sizeof p.camera, "sim");
	for (int c = 0; c < 3; c++) {
		p.ch[c].k_dn_per_e = 0.2 + 0.01 * c;
		p.ch[c].read_noise_e = 12;
		p.ch[c].black_dn = 64;
		p.ch[c].sat_e = 19000;
		p.ch[c].full_well_e = 20000;
		p.ch[c].sat_dn = 3900;
	}
	p.has_colour = 1;
	for (int i = 0; i < 9; i++)
		p.colour[i / 3][i % 3] = i % 4 == 0 ? 1.25 : -0.125;
	CHECK_EQ(profile_save(&p, path, msg, sizeof msg), OGM_OK);
	CHECK_EQ(profile_load(path, &q, msg, sizeof msg), OGM_OK);
	CHECK(q.channels == 3 && q.bit_depth == 12 && q.gain == 2 &&
	      isnan(q.temperature_c) && q.has_colour && !q.has_response);
	CHECK(fabs(q.ch[2].k_dn_per_e - 0.22) < 1e-9 &&
	      q.colour[0][1] == -0.125);
	struct camera_sensor s;
	profile_sensor(&q, &s);
	CHECK(fabs(s.gain_e_per_dn - 1 / 0.21) < 1e-6 && s.measured);
	CHECK(fabs(s.white_level_dn - (64 + 20000 * 0.2)) < 1e-6);
	test_profile_maps(&p, path);
	FILE *f = fopen(path, "w");
	fputs("{\"format\": \"ogm-camera-profile\", \"version\": 9}", f);
	fclose(f);
	CHECK_EQ(profile_load(path, &q, msg, sizeof msg), OGM_ERR_FORMAT);
	CHECK(strstr(msg, "version 9") != NULL, "%s", msg);
	f = fopen(path, "w");
	fputs("{\"format\": \"ogm-camera-profile\", \"version\": 1}", f);
	fclose(f);
	CHECK_EQ(profile_load(path, &q, msg, sizeof msg), OGM_ERR_FORMAT);
	CHECK(strstr(msg, "missing") != NULL, "%s", msg);
	remove(path);
	CHECK_EQ(profile_load(path, &q, msg, sizeof msg), OGM_ERR_NOT_FOUND);
}

/* Mean of n frames at t, black subtracted, per sample. */
static void average(struct src *u, double t, int n, uint32_t seq, float *out)
{
	size_t m = (size_t)u->w * u->h * 3;
	memset(out, 0, m * sizeof(float));
	for (int k = 0; k < n; k++) {
		struct camera_frame fr = {0};
		CHECK_EQ(take(u, t, 0, seq + (uint32_t)k, &fr, NULL, 0),
		         OGM_OK);
		for (size_t i = 0; fr.data && i < m; i++)
			out[i] +=
			        (float)((fr.data[i] - u->m.black_level_dn) / n);
		camera_frame_clear(&fr);
	}
}

/* The chart through the simulator's colour matrix: mean CIEDE2000 to the
 * published references before and after the fitted matrix. */
static void test_chart(void)
{
	struct src chart, white;
	CHECK(src_init(&chart, SAMPLE_CHART_NAME, 1) == 0);
	CHECK(src_init(&white, "white", 1) == 0);
	simcam_optics_colour_default(&chart.o);
	simcam_optics_colour_default(&white.o);
	size_t m = (size_t)W * H * 3;
	float *a = malloc(m * sizeof(float)), *b = malloc(m * sizeof(float));
	average(&chart, 0.1, 8, 100, a);
	average(&white, 0.1, 8, 200, b);
	double mat[3][3], de0[COLOUR_PATCHES], de1[COLOUR_PATCHES],
	        before = 0, after = 0, worst = 0;
	char msg[256];
	/* colour_chart_fit subtracts nothing: the frames' black is */
	CHECK_EQ(colour_chart_fit(a, b, W, H, SAMPLE_WHITE_REFLECTANCE, mat,
	                          de0, de1, msg, sizeof msg),
	         OGM_OK);
	for (int i = 0; i < 3; i++)
		CHECK(fabs(mat[i][0] + mat[i][1] + mat[i][2] - 1) < 1e-9);
	for (int p = 0; p < COLOUR_PATCHES; p++) {
		before += de0[p] / COLOUR_PATCHES;
		after += de1[p] / COLOUR_PATCHES;
		worst = de1[p] > worst ? de1[p] : worst;
	}
	printf("chart: mean dE2000 %.2f before, %.3f after (worst %.3f)\n",
	       before, after, worst);
	CHECK(before > 3, "the sim's matrix is not identity: %.2f", before);
	CHECK(after < 1, "mean dE2000 after %.3f", after);
	free(a);
	free(b);
	sample_free(chart.s);
	sample_free(white.s);
}

int main(int argc, char **argv)
{
	const char *what = argc > 1 ? argv[1] : "";
	if (!strcmp(what, "sets"))
		test_sets();
	else if (!strcmp(what, "deltae"))
		test_deltae();
	else if (!strcmp(what, "profile"))
		test_profile();
	else if (!strcmp(what, "chart"))
		test_chart();
	else if (!strcmp(what, "merge"))
		test_merge();
	else if (!strcmp(what, "response8"))
		test_response8();
	else if (!strcmp(what, "maps"))
		test_maps();
	else {
		fprintf(stderr,
		        "usage: test_characterize "
		        "sets|chart|profile|deltae|merge|response8|maps\n");
		return 2;
	}
	return check_report();
}
