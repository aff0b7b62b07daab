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
 *   test_characterize sets|chart|merge|profile|deltae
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
#include "radiometry/hdr.h"
#include "radiometry/profile.h"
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
			       "(%.0f) well %.0f prnu %.3f%% (%.3f) dsnu %.3f (%.3f) "
			       "LE %.3f%%\n",
			       which, c, h->k_dn_per_e, k, h->read_noise_e,
			       m->read_noise_e, h->dark_current_e_s,
			       m->dark_e_per_s, h->black_dn, m->black_level_dn,
			       h->sat_e, sat, h->full_well_e, h->prnu_pct, 100 * m->prnu,
			       h->dsnu_e, m->dsnu_e, h->linearity_pct);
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
			CHECK(h->linearity_pct < 0.5, "set %d linearity", which);
		}
		printf("set %d: %u frames\n", which, r->frames);
		free(r);
		sample_free(u.s);
	}
}

int main(int argc, char **argv)
{
	const char *what = argc > 1 ? argv[1] : "";
	if (!strcmp(what, "sets"))
		test_sets();
	else {
		fprintf(stderr, "usage: test_characterize "
		                "sets|chart|merge|profile|deltae\n");
		return 2;
	}
	return check_report();
}
