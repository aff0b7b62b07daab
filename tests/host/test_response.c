/* test_response.c - recovery of known response curves (gammas, and
 * curves that are no power law), merge through it, the response file,
 * and bad input
 *
 * Kind: our-code-only (the truth is the synthetic curves below).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "radiometry/hdr.h"
#include "hdr_synth.h"
#include "ogm_err.h"
#include "radiometry/response.h"
#include "../check.h"

/* The reason of a library error (common/errmsg.h), shown by CHECK. */
static char msg[256];

#define W 64
#define H 64
#define C 3
#define COUNT (W * H * C)
#define NEXP 6

static const double exposures[NEXP] = {1.0 / 400, 1.0 / 50, 1.0 / 8,
                                       0.8,       5.0,      15.0};
/* The camera's curves, per channel: code = 255 f(X / S), X = E t,
 * clipped. Set 0: gammas 2.2, 1.8, 2.6 (different per channel so a mix-up
 * shows); set 1: curves that are no power law, so a recovery that assumed
 * one would show: sRGB (a linear toe under a 1/2.4 power), a logarithmic
 * shoulder ln(1 + 50 x) / ln 51, and linear. */
static const double gam[C] = {2.2, 1.8, 2.6};
static int curve_set;
#define S 1000.0

static double curve(double x, int c)
{
	if (!curve_set)
		return pow(x, 1.0 / gam[c]);
	if (c == 0)
		return x <= 0.0031308 ? 12.92 * x
		                      : 1.055 * pow(x, 1 / 2.4) - 0.055;
	if (c == 1)
		return log1p(50 * x) / log(51.0);
	return x;
}

/* Its inverse: the linear X / S of a code fraction y. */
static double curve_inv(double y, int c)
{
	if (!curve_set)
		return pow(y, gam[c]);
	if (c == 0)
		return y <= 0.04045 ? y / 12.92 : pow((y + 0.055) / 1.055, 2.4);
	if (c == 1)
		return expm1(y * log(51.0)) / 50;
	return y;
}

static unsigned encode(double x, int c, double dither)
{
	double z = 255.0 * curve(x / S, c) + dither;
	z = floor(z + 0.5);
	return z < 0 ? 0 : z > 255 ? 255 : (unsigned)z;
}

/* True g(z) - g(128): ln of the exposure at the code's centre. */
static double true_g(unsigned z, int c)
{
	return log(curve_inv(z / 255.0, c)) - log(curve_inv(128 / 255.0, c));
}

static float E[COUNT];
static uint16_t frames[NEXP][COUNT];
static struct response_frame rf[NEXP];

static void make(void)
{
	struct synth_rng r = {17};

	/* 5 decades, so every code is hit by some exposure */
	synth_radiance(&r, E, COUNT, 0.1, 2e4);
	for (int i = 0; i < NEXP; i++) {
		for (size_t k = 0; k < COUNT; k++)
			frames[i][k] = (uint16_t)encode(
			        E[k] * exposures[i], (int)(k % C),
			        synth_uniform(&r) - 0.5);
		rf[i] = (struct response_frame){frames[i], exposures[i]};
	}
}

static void test_recover(int set)
{
	struct response_params p;
	struct response resp;
	double maxerr = 0;

	curve_set = set;
	make();
	response_params_default(&p);
	CHECK(response_recover(&p, rf, NEXP, W, H, C, &resp, msg, sizeof msg) ==
	              OGM_OK,
	      "recover");
	CHECK(resp.channels == C, "channels");
	for (int c = 0; c < C; c++) {
		CHECK(fabs(resp.g[c][128]) < 0.05, "gauge %g", resp.g[c][128]);
		for (unsigned z = 16; z <= 250; z++) {
			double e = fabs((resp.g[c][z] - resp.g[c][128]) -
			                true_g(z, c));
			if (e > maxerr)
				maxerr = e;
		}
	}
	/* ln units: 0.02 = 2% in exposure over codes 16..250 (measured
	 * 0.0018 and 0.0104; Debevec-Malik alone: 0.026 and 0.024) */
	printf("curves %d: max |g error| over codes 16..250: %.4f (ln "
	       "units)\n",
	       set, maxerr);
	CHECK(maxerr < 0.02, "max error %g", maxerr);
	/* monotonic where the data is */
	for (int c = 0; c < C; c++)
		for (unsigned z = 5; z < 255; z++)
			CHECK(resp.g[c][z] > resp.g[c][z - 1],
			      "monotonic %d %u", c, z);
}

static void test_merge(void)
{
	struct response_params p;
	struct response resp, back;
	static float rad[COUNT];
	static uint8_t mask[W * H];
	double sum = 0, sum2 = 0;
	size_t n = 0;
	char path[] = "/tmp/ogm-test-response-XXXXXX";
	int fd = mkstemp(path);

	make();
	response_params_default(&p);
	CHECK(response_recover(&p, rf, NEXP, W, H, C, &resp, msg, sizeof msg) ==
	              OGM_OK,
	      "rec");
	CHECK(response_merge(&resp, rf, NEXP, W, H, C, rad, mask, msg,
	                     sizeof msg) == OGM_OK,
	      "merge");
	/* relative radiance: ln(rad/E) constant up to the curve's error */
	for (size_t k = 0; k < COUNT; k++) {
		double d;
		CHECK(mask[k / C] == 0, "mask %zu", k / C);
		int good = 0;
		if (k % C)
			continue; /* one channel: the gauge differs per channel */
		/* 8-bit quantisation dominates where no frame has a code of
		 * at least 64 (a 1/64 step is 3% at gamma 2.2): judge the
		 * curve where one frame is well exposed */
		for (int i = 0; i < NEXP; i++)
			good |= frames[i][k] >= 64 && frames[i][k] <= 250;
		if (!good)
			continue;
		d = log(rad[k] / E[k]);
		sum += d;
		sum2 += d * d;
		n++;
	}
	{
		double mean = sum / n, sd = sqrt(sum2 / n - mean * mean);
		printf("merged ln(radiance/true): sd %.4f over %zu pixels\n",
		       sd, n);
		CHECK(n > W * H / 2, "%zu well-exposed pixels", n);
		CHECK(sd < 0.02, "sd %g", sd);
	}
	/* all-255 pixel: saturated flag */
	for (int i = 0; i < NEXP; i++)
		frames[i][0] = 255;
	CHECK(response_merge(&resp, rf, NEXP, W, H, C, rad, mask, msg,
	                     sizeof msg) == OGM_OK,
	      "merge2");
	CHECK(mask[0] == HDR_MASK_SATURATED, "sat %u", mask[0]);
	for (int i = 0; i < NEXP; i++)
		frames[i][3] = 0;
	CHECK(response_merge(&resp, rf, NEXP, W, H, C, rad, mask, msg,
	                     sizeof msg) == OGM_OK,
	      "merge3");
	CHECK(mask[1] == HDR_MASK_LOW_SNR, "dark %u", mask[1]);

	/* file round trip, exact */
	close(fd);
	CHECK(response_save(&resp, path, msg, sizeof msg) == OGM_OK, "save");
	CHECK(response_load(path, &back, msg, sizeof msg) == OGM_OK, "load");
	CHECK(back.channels == C &&
	              !memcmp(back.g, resp.g, sizeof(double) * 3 * 256),
	      "round trip");
	{
		FILE *f = fopen(path, "w");
		fputs("ogm-response 1\nchannels 3\n1 2 3\n", f);
		fclose(f);
	}
	CHECK(response_load(path, &back, msg, sizeof msg) == OGM_ERR_FORMAT,
	      "truncated");
	remove(path);
	CHECK(response_load(path, &back, msg, sizeof msg) == OGM_ERR_NOT_FOUND,
	      "missing");
	CHECK(strstr(msg, "No such file") != NULL, "missing: %s", msg);
}

static void test_bad(void)
{
	struct response_params p;
	struct response resp;
	static uint16_t flat[COUNT];

	response_params_default(&p);
	make();
	CHECK(response_recover(&p, rf, 1, W, H, C, &resp, msg, sizeof msg) ==
	              OGM_ERR_INVAL,
	      "one frame");
	frames[2][5] = 256;
	CHECK(response_recover(&p, rf, NEXP, W, H, C, &resp, msg, sizeof msg) ==
	              OGM_ERR_INVAL,
	      "not 8-bit");
	/* everything saturated: nothing constrains the curve */
	for (size_t k = 0; k < COUNT; k++)
		flat[k] = 255;
	for (int i = 0; i < NEXP; i++)
		rf[i].data = flat;
	CHECK(response_recover(&p, rf, NEXP, W, H, C, &resp, msg, sizeof msg) ==
	              OGM_ERR_RANGE,
	      "saturated");
}

int main(void)
{
	test_recover(0);
	test_recover(1);
	curve_set = 0;
	test_merge();
	test_bad();
	return check_report();
}
