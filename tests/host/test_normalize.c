/* test_normalize.c - white normalization: exact on noise-free data, clear
 * errors for a missing or too-dark white pass */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "radiometry/normalize.h"
#include "ogm_err.h"
#include "../check.h"

/* The reason of a library error (common/errmsg.h), shown by CHECK. */
static char msg[256];

#define NPIX 1000
#define C 3

static float sample[NPIX * C], white[NPIX * C], dark[NPIX * C], truth[NPIX * C],
        out[NPIX * C];
static uint8_t smask[NPIX], wmask[NPIX], omask[NPIX];

static void make(void)
{
	const double plate[3] = {0.99, 0.98, 0.97};
	unsigned s = 1;

	for (size_t k = 0; k < NPIX * C; k++) {
		/* a deterministic spread of values (LCG) */
		s = s * 1103515245u + 12345u;
		double w = 100.0 + (s >> 8) % 100000;
		s = s * 1103515245u + 12345u;
		double r = ((s >> 8) % 10000) / 7000.0; /* 0 .. 1.43 */
		s = s * 1103515245u + 12345u;
		double d = 50.0 + (s >> 8) % 20;
		truth[k] = (float)r;
		white[k] = (float)(w + d);
		sample[k] = (float)(r / plate[k % C] * w + d);
		dark[k] = (float)d;
	}
}

static void test_exact(void)
{
	struct normalize_params p;
	struct normalize_stats st;
	double maxerr = 0;

	make();
	normalize_params_default(&p);
	p.plate_reflectance[1] = 0.98;
	p.plate_reflectance[2] = 0.97;
	CHECK(normalize_reflectance(&p, sample, white, dark, NULL, NULL, NPIX,
	                            C, out, omask, &st, msg,
	                            sizeof msg) == OGM_OK,
	      "normalize");
	for (size_t k = 0; k < NPIX * C; k++) {
		double e = fabs(out[k] - truth[k]);
		if (e > maxerr)
			maxerr = e;
	}
	/* float32 rounding of the inputs only */
	CHECK(maxerr < 2e-5, "max error %g", maxerr);
	CHECK(st.pixels == NPIX && st.white_dark == 0 && st.masked == 0,
	      "stats %zu %zu %zu", st.pixels, st.white_dark, st.masked);
	for (size_t i = 0; i < NPIX; i++)
		CHECK(omask[i] == 0, "mask %zu", i);

	/* HDR input: dark already subtracted, dark NULL */
	for (size_t k = 0; k < NPIX * C; k++) {
		sample[k] -= dark[k];
		white[k] -= dark[k];
	}
	CHECK(normalize_reflectance(&p, sample, white, NULL, NULL, NULL, NPIX,
	                            C, out, NULL, NULL, msg,
	                            sizeof msg) == OGM_OK,
	      "no dark");
	maxerr = 0;
	for (size_t k = 0; k < NPIX * C; k++)
		if (fabs(out[k] - truth[k]) > maxerr)
			maxerr = fabs(out[k] - truth[k]);
	CHECK(maxerr < 2e-5, "max error %g", maxerr);
	printf("max |reflectance error| on noise-free data: %.2g\n", maxerr);
}

static void test_masks(void)
{
	struct normalize_params p;
	struct normalize_stats st;
	size_t expect_dark = 0, expect_masked = 0;

	make();
	normalize_params_default(&p);
	p.min_white = 10;
	memset(smask, 0, sizeof(smask));
	memset(wmask, 0, sizeof(wmask));
	for (size_t i = 0; i < NPIX; i++) {
		int d = i % 10 == 0, m = i % 7 == 0;
		if (d) /* blue channel of the white at the limit */
			white[i * C + 2] = dark[i * C + 2] + 10;
		if (m)
			smask[i] = 1;
		if (i % 11 == 0)
			wmask[i] = 2, m = 1;
		expect_dark += d;
		expect_masked += d || m;
	}
	CHECK(normalize_reflectance(&p, sample, white, dark, smask, wmask, NPIX,
	                            C, out, omask, &st, msg,
	                            sizeof msg) == OGM_OK,
	      "normalize");
	CHECK(st.white_dark == expect_dark && st.masked == expect_masked,
	      "stats %zu/%zu %zu/%zu", st.white_dark, expect_dark, st.masked,
	      expect_masked);
	for (size_t i = 0; i < NPIX; i++) {
		uint8_t want =
		        (i % 10 == 0 ? NORMALIZE_MASK_WHITE_DARK : 0) |
		        (i % 7 == 0 || i % 11 == 0 ? NORMALIZE_MASK_INPUT : 0);
		CHECK(omask[i] == want, "px %zu mask %u want %u", i, omask[i],
		      want);
		if (i % 10 == 0)
			CHECK(out[i * C + 2] == 0.f, "px %zu not zeroed", i);
	}
}

static void test_errors(void)
{
	struct normalize_params p;
	struct normalize_stats st;

	make();
	normalize_params_default(&p);
	CHECK(normalize_reflectance(&p, sample, NULL, dark, NULL, NULL, NPIX, C,
	                            out, NULL, NULL, msg,
	                            sizeof msg) == OGM_ERR_INVAL,
	      "white missing");
	CHECK(strstr(msg, "white reference pass is missing") != NULL,
	      "white missing: %s", msg);
	CHECK(normalize_reflectance(&p, NULL, white, dark, NULL, NULL, NPIX, C,
	                            out, NULL, NULL, msg,
	                            sizeof msg) == OGM_ERR_INVAL,
	      "sample missing");
	CHECK(normalize_reflectance(&p, sample, white, dark, NULL, NULL, NPIX,
	                            4, out, NULL, NULL, msg,
	                            sizeof msg) == OGM_ERR_INVAL,
	      "4 channels");
	p.plate_reflectance[1] = 0;
	CHECK(normalize_reflectance(&p, sample, white, dark, NULL, NULL, NPIX,
	                            C, out, NULL, NULL, msg,
	                            sizeof msg) == OGM_ERR_INVAL,
	      "plate 0");
	normalize_params_default(&p);
	/* white pass taken with the shutter closed: white == dark */
	memcpy(white, dark, sizeof(white));
	CHECK(normalize_reflectance(&p, sample, white, dark, NULL, NULL, NPIX,
	                            C, out, omask, &st, msg,
	                            sizeof msg) == OGM_ERR_RANGE,
	      "too dark");
	CHECK(st.white_dark == NPIX, "all dark: %zu", st.white_dark);
	/* 40% too dark: usable (masked), 60%: refused */
	make();
	for (size_t i = 0; i < NPIX * 4 / 10; i++)
		white[i * C] = dark[i * C] - 1;
	CHECK(normalize_reflectance(&p, sample, white, dark, NULL, NULL, NPIX,
	                            C, out, omask, &st, msg,
	                            sizeof msg) == OGM_OK,
	      "40%% dark");
	CHECK(st.white_dark == NPIX * 4 / 10, "%zu", st.white_dark);
	for (size_t i = 0; i < NPIX * 6 / 10; i++)
		white[i * C + 1] = NAN;
	CHECK(normalize_reflectance(&p, sample, white, dark, NULL, NULL, NPIX,
	                            C, out, omask, &st, msg,
	                            sizeof msg) == OGM_ERR_RANGE,
	      "60%% dark/NaN");
	CHECK(st.white_dark == NPIX * 6 / 10, "%zu", st.white_dark);
}

/* With a colour matrix: the result is the matrix times the plain
 * reflectance per pixel (the ColorChecker patch "red" seen through the
 * simulator's camera matrix comes back as itself), and a white-preserving
 * matrix keeps the plate's white. */
static void test_colour(void)
{
	/* the sim's camera matrix (hil/simcam.c) and its inverse */
	static const double cam[3][3] = {
	        {0.78, 0.18, 0.04}, {0.10, 0.80, 0.10}, {0.03, 0.17, 0.80}};
	double inv[3][3], d;
	struct normalize_params p;
	float s3[6], w3[6], o3[6];
	d = cam[0][0] * (cam[1][1] * cam[2][2] - cam[1][2] * cam[2][1]) -
	    cam[0][1] * (cam[1][0] * cam[2][2] - cam[1][2] * cam[2][0]) +
	    cam[0][2] * (cam[1][0] * cam[2][1] - cam[1][1] * cam[2][0]);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			int r0 = (j + 1) % 3, r1 = (j + 2) % 3;
			int c0 = (i + 1) % 3, c1 = (i + 2) % 3;
			inv[i][j] = (cam[r0][c0] * cam[r1][c1] -
			             cam[r0][c1] * cam[r1][c0]) /
			            d;
		}
	normalize_params_default(&p);
	p.has_colour = 1;
	memcpy(p.colour, inv, sizeof inv);
	const double red[3] = {0.4, 0.05, 0.04}; /* a red patch, Rec.709 */
	for (int c = 0; c < 3; c++) {
		double seen = cam[c][0] * red[0] + cam[c][1] * red[1] +
		              cam[c][2] * red[2];
		w3[c] = w3[3 + c] = 1000.f;
		s3[c] = (float)(seen / 0.99 * 1000); /* pixel 0: the patch */
		s3[3 + c] = 1000.f;                  /* pixel 1: the plate */
	}
	CHECK(normalize_reflectance(&p, s3, w3, NULL, NULL, NULL, 2, 3, o3,
	                            NULL, NULL, msg, sizeof msg) == OGM_OK,
	      "colour");
	for (int c = 0; c < 3; c++) {
		CHECK(fabsf(o3[c] - (float)red[c]) < 1e-5f, "red %d: %g %g", c,
		      o3[c], red[c]);
		CHECK(fabsf(o3[3 + c] - 0.99f) < 1e-5f, "plate %d: %g", c,
		      o3[3 + c]);
	}
	p.has_colour = 0;
	CHECK(normalize_reflectance(&p, s3, w3, NULL, NULL, NULL, 2, 3, o3,
	                            NULL, NULL, msg, sizeof msg) == OGM_OK &&
	              fabsf(o3[0] - (float)red[0]) > 0.01f,
	      "without the matrix the camera's colour");
}

int main(void)
{
	test_exact();
	test_colour();
	test_masks();
	test_errors();
	return check_report();
}
