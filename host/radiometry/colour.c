/* colour.c - white-preserving colour matrix and CIEDE2000 (colour.h) */
#include <math.h>

#include <string.h>

#include "common/colorchecker.h"
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
#include "radiometry/colour.h"

#define DEG (M_PI / 180.0)

/* Inverse of a 3x3 matrix; -1 when singular. */
static int inv3(const double a[3][3], double o[3][3])
{
	double d = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
	           a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
	           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
	if (!(fabs(d) > 1e-300))
		return -1;
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			/* cofactor of (j, i) */
			int r0 = (j + 1) % 3, r1 = (j + 2) % 3;
			int c0 = (i + 1) % 3, c1 = (i + 2) % 3;
			o[i][j] = (a[r0][c0] * a[r1][c1] -
			           a[r0][c1] * a[r1][c0]) /
			          d;
		}
	return 0;
}

int colour_fit_matrix(const double (*cam)[3], const double (*ref)[3], size_t n,
                      double m[3][3], char *msg, size_t len)
{
	/* Per row r: minimise sum (r . c_i - t_i)^2 subject to r . 1 = 1.
	 * With A = sum c c^T, b = sum c t: r = A^-1 (b - l 1),
	 * l = (1 . A^-1 b - 1) / (1 . A^-1 1). */
	double a[3][3] = {{0}}, ai[3][3];
	if (!cam || !ref || n < 4)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "colour: %zu patches, at least 4 needed",
		                      n);
	for (size_t i = 0; i < n; i++)
		for (int j = 0; j < 3; j++)
			for (int k = 0; k < 3; k++)
				a[j][k] += cam[i][j] * cam[i][k];
	if (inv3(a, ai))
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "colour: the patches' camera values do "
		                      "not span three colours");
	double u[3], uu = 0;
	for (int j = 0; j < 3; j++) {
		u[j] = ai[j][0] + ai[j][1] + ai[j][2];
		uu += u[j];
	}
	for (int row = 0; row < 3; row++) {
		double b[3] = {0}, x[3], ux = 0;
		for (size_t i = 0; i < n; i++)
			for (int j = 0; j < 3; j++)
				b[j] += cam[i][j] * ref[i][row];
		for (int j = 0; j < 3; j++) {
			x[j] = ai[j][0] * b[0] + ai[j][1] * b[1] +
			       ai[j][2] * b[2];
			ux += x[j];
		}
		double l = (ux - 1) / uu;
		for (int j = 0; j < 3; j++)
			m[row][j] = x[j] - l * u[j];
	}
	return OGM_OK;
}

void colour_apply3(const double m[3][3], const double in[3], double out[3])
{
	double r[3];
	for (int i = 0; i < 3; i++)
		r[i] = m[i][0] * in[0] + m[i][1] * in[1] + m[i][2] * in[2];
	for (int i = 0; i < 3; i++)
		out[i] = r[i];
}

void colour_apply(const double m[3][3], float *rgb, size_t npix)
{
	for (size_t i = 0; i < npix; i++) {
		double v[3] = {rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]};
		colour_apply3(m, v, v);
		for (int c = 0; c < 3; c++)
			rgb[3 * i + c] = (float)v[c];
	}
}

/* Hue angle in degrees, 0..360 (0 for a neutral). */
static double hue(double b, double a)
{
	if (a == 0 && b == 0)
		return 0;
	double h = atan2(b, a) / DEG;
	return h < 0 ? h + 360 : h;
}

double colour_delta_e2000(const double lab1[3], const double lab2[3])
{
	double c1 = hypot(lab1[1], lab1[2]), c2 = hypot(lab2[1], lab2[2]);
	double cm = 0.5 * (c1 + c2), cm7 = pow(cm, 7);
	double g = 0.5 * (1 - sqrt(cm7 / (cm7 + pow(25, 7))));
	double a1 = (1 + g) * lab1[1], a2 = (1 + g) * lab2[1];
	double cp1 = hypot(a1, lab1[2]), cp2 = hypot(a2, lab2[2]);
	double h1 = hue(lab1[2], a1), h2 = hue(lab2[2], a2);
	double dl = lab2[0] - lab1[0], dc = cp2 - cp1, dh = 0;
	if (cp1 * cp2 != 0) {
		dh = h2 - h1;
		if (dh > 180)
			dh -= 360;
		else if (dh < -180)
			dh += 360;
	}
	double dH = 2 * sqrt(cp1 * cp2) * sin(0.5 * dh * DEG);
	double lm = 0.5 * (lab1[0] + lab2[0]), cpm = 0.5 * (cp1 + cp2), hm;
	if (cp1 * cp2 == 0)
		hm = h1 + h2;
	else if (fabs(h1 - h2) <= 180)
		hm = 0.5 * (h1 + h2);
	else
		hm = h1 + h2 < 360 ? 0.5 * (h1 + h2 + 360)
		                   : 0.5 * (h1 + h2 - 360);
	double t = 1 - 0.17 * cos((hm - 30) * DEG) + 0.24 * cos(2 * hm * DEG) +
	           0.32 * cos((3 * hm + 6) * DEG) -
	           0.20 * cos((4 * hm - 63) * DEG);
	double dtheta = 30 * exp(-((hm - 275) / 25) * ((hm - 275) / 25));
	double cpm7 = pow(cpm, 7);
	double rc = 2 * sqrt(cpm7 / (cpm7 + pow(25, 7)));
	double l50 = (lm - 50) * (lm - 50);
	double sl = 1 + 0.015 * l50 / sqrt(20 + l50), sc = 1 + 0.045 * cpm,
	       sh = 1 + 0.015 * cpm * t;
	double rt = -sin(2 * dtheta * DEG) * rc;
	double x = dl / sl, y = dc / sc, z = dH / sh;
	return sqrt(x * x + y * y + z * z + rt * y * z);
}

/* Patch means of chart / white * plate (the middle half of each cell). */
static int patch_means(const float *chart, const float *white, uint32_t w,
                       uint32_t h, double plate, double cam[COLOUR_PATCHES][3])
{
	double n[COLOUR_PATCHES] = {0}, ws[COLOUR_PATCHES][3];
	memset(ws, 0, sizeof ws);
	memset(cam, 0, COLOUR_PATCHES * sizeof(cam[0]));
	for (uint32_t y = 0; y < h; y++)
		for (uint32_t x = 0; x < w; x++) {
			double u = (x + 0.5) * OGM_COLORCHECKER_COLS / w,
			       v = (y + 0.5) * OGM_COLORCHECKER_ROWS / h;
			double fu = u - (int)u, fv = v - (int)v;
			if (fu < 0.25 || fu > 0.75 || fv < 0.25 || fv > 0.75)
				continue;
			int p = (int)v * OGM_COLORCHECKER_COLS + (int)u;
			size_t i = (size_t)y * w + x;
			for (int c = 0; c < 3; c++) {
				cam[p][c] += chart[3 * i + (size_t)c];
				ws[p][c] += white[3 * i + (size_t)c];
			}
			n[p]++;
		}
	/* ratio of means: robust to the noise of single white pixels */
	for (int p = 0; p < COLOUR_PATCHES; p++)
		for (int c = 0; c < 3; c++) {
			if (!(n[p] > 0) || !(ws[p][c] > 0))
				return -1;
			cam[p][c] = cam[p][c] / ws[p][c] * plate;
		}
	return 0;
}

int colour_chart_fit(const float *chart, const float *white, uint32_t w,
                     uint32_t h, double plate, double m[3][3],
                     double de_before[COLOUR_PATCHES],
                     double de_after[COLOUR_PATCHES], char *msg, size_t len)
{
	double cam[COLOUR_PATCHES][3], ref[COLOUR_PATCHES][3];
	if (!chart || !white || w < OGM_COLORCHECKER_COLS * 2 ||
	    h < OGM_COLORCHECKER_ROWS * 2)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_INVAL,
		        "colour: a %ux%u chart image is too small", w, h);
	if (patch_means(chart, white, w, h, plate, cam))
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "colour: the white plate is dark under a "
		                      "patch (plate missing, shutter closed?)");
	for (int p = 0; p < COLOUR_PATCHES; p++)
		ogm_colorchecker_rec709(p, ref[p]);
	int err = colour_fit_matrix((const double(*)[3])cam,
	                            (const double(*)[3])ref, COLOUR_PATCHES, m,
	                            msg, len);
	if (err)
		return err;
	for (int p = 0; p < COLOUR_PATCHES; p++) {
		double lab_ref[3], lab[3], fixed[3];
		ogm_colorchecker_lab(p, lab_ref);
		ogm_colorchecker_rec709_to_lab(cam[p], lab);
		de_before[p] = colour_delta_e2000(lab_ref, lab);
		colour_apply3(m, cam[p], fixed);
		ogm_colorchecker_rec709_to_lab(fixed, lab);
		de_after[p] = colour_delta_e2000(lab_ref, lab);
	}
	return OGM_OK;
}
