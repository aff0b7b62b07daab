/* colorchecker.c - ColorChecker reference colours and L*a*b* <-> Rec.709 */
#include "common/colorchecker.h"

#include <math.h>

/* X-Rite, ColorChecker Classic after November 2014, L*a*b* D50 2 deg
 * (colorchecker.h). */
static const struct {
	const char *name;
	double lab[3];
} patches[OGM_COLORCHECKER_PATCHES] = {
        {"dark skin", {37.54, 14.37, 14.92}},
        {"light skin", {64.66, 19.27, 17.50}},
        {"blue sky", {49.32, -3.82, -22.54}},
        {"foliage", {43.46, -12.74, 22.72}},
        {"blue flower", {54.94, 9.61, -24.79}},
        {"bluish green", {70.48, -32.26, -0.37}},
        {"orange", {62.73, 35.83, 56.50}},
        {"purplish blue", {39.43, 10.75, -45.17}},
        {"moderate red", {50.57, 48.64, 16.67}},
        {"purple", {30.10, 22.54, -20.87}},
        {"yellow green", {71.77, -24.13, 58.19}},
        {"orange yellow", {71.51, 18.24, 67.37}},
        {"blue", {28.37, 15.42, -49.80}},
        {"green", {54.38, -39.72, 32.27}},
        {"red", {42.43, 51.05, 28.62}},
        {"yellow", {81.80, 2.67, 80.41}},
        {"magenta", {50.63, 51.28, -14.12}},
        {"cyan", {49.57, -29.71, -28.32}},
        {"white 9.5", {95.19, -1.03, 2.93}},
        {"neutral 8", {81.29, -0.57, 0.44}},
        {"neutral 6.5", {66.89, -0.75, -0.06}},
        {"neutral 5", {50.76, -0.13, 0.14}},
        {"neutral 3.5", {35.63, -0.46, -0.48}},
        {"black 2", {20.64, 0.07, -0.46}},
};

/* D50 white (ICC), the Bradford adaptations and the Rec.709 primaries
 * (IEC 61966-2-1), all as Lindbloom tabulates them. */
static const double white_d50[3] = {0.96422, 1.0, 0.82521};
static const double d50_to_d65[3][3] = {{0.9555766, -0.0230393, 0.0631636},
                                        {-0.0282895, 1.0099416, 0.0210077},
                                        {0.0122982, -0.0204830, 1.3299098}};
static const double d65_to_d50[3][3] = {{1.0478112, 0.0228866, -0.0501270},
                                        {0.0295424, 0.9904844, -0.0170491},
                                        {-0.0092345, 0.0150436, 0.7521316}};
static const double xyz_to_rgb[3][3] = {{3.2404542, -1.5371385, -0.4985314},
                                        {-0.9692660, 1.8760108, 0.0415560},
                                        {0.0556434, -0.2040259, 1.0572252}};
static const double rgb_to_xyz[3][3] = {{0.4124564, 0.3575761, 0.1804375},
                                        {0.2126729, 0.7151522, 0.0721750},
                                        {0.0193339, 0.1191920, 0.9503041}};

static void mul(const double m[3][3], const double v[3], double out[3])
{
	double r[3];
	for (int i = 0; i < 3; i++)
		r[i] = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
	for (int i = 0; i < 3; i++)
		out[i] = r[i];
}

const char *ogm_colorchecker_name(int i)
{
	return i >= 0 && i < OGM_COLORCHECKER_PATCHES ? patches[i].name : "?";
}

void ogm_colorchecker_lab(int i, double lab[3])
{
	if (i < 0 || i >= OGM_COLORCHECKER_PATCHES)
		i = 0;
	for (int k = 0; k < 3; k++)
		lab[k] = patches[i].lab[k];
}

void ogm_colorchecker_rec709(int i, double rgb[3])
{
	double lab[3];
	ogm_colorchecker_lab(i, lab);
	ogm_colorchecker_lab_to_rec709(lab, rgb);
}

/* CIE 1976 f and its inverse, with the linear segment near black. */
static double lab_f(double t)
{
	const double e = 216.0 / 24389.0, k = 24389.0 / 27.0;
	return t > e ? cbrt(t) : (k * t + 16.0) / 116.0;
}

static double lab_finv(double f)
{
	const double e = 216.0 / 24389.0, k = 24389.0 / 27.0;
	double t = f * f * f;
	return t > e ? t : (116.0 * f - 16.0) / k;
}

void ogm_colorchecker_lab_to_rec709(const double lab[3], double rgb[3])
{
	double fy = (lab[0] + 16.0) / 116.0;
	double fx = fy + lab[1] / 500.0, fz = fy - lab[2] / 200.0;
	double xyz[3] = {white_d50[0] * lab_finv(fx),
	                 white_d50[1] * lab_finv(fy),
	                 white_d50[2] * lab_finv(fz)};
	mul(d50_to_d65, xyz, xyz);
	mul(xyz_to_rgb, xyz, rgb);
}

void ogm_colorchecker_rec709_to_lab(const double rgb[3], double lab[3])
{
	double xyz[3];
	mul(rgb_to_xyz, rgb, xyz);
	mul(d65_to_d50, xyz, xyz);
	double fx = lab_f(xyz[0] / white_d50[0]), fy = lab_f(xyz[1]),
	       fz = lab_f(xyz[2] / white_d50[2]);
	lab[0] = 116.0 * fy - 16.0;
	lab[1] = 500.0 * (fx - fy);
	lab[2] = 200.0 * (fy - fz);
}
