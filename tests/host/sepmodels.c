/* sepmodels.c - test data with exact truth from material models of our own
 *
 *   sepmodels MODEL DIR [SIZE [SNR [GRID [SEED]]]]
 *   sepmodels --list
 *
 * Independent of ogm-sim's samples (hil/sample.c is not linked): nine
 * analytic reflectance models, each an explicit sum of the four components
 * of the generalized dichromatic model, so the truth of every component is
 * known exactly:
 *
 *   ward-red     anisotropic Ward fabric (twill: two thread families at 0
 *                and 90 deg), a wide body-coloured lobe and a narrow grey
 *                one; red dye that is not a pure primary (G, B > 0)
 *   ggx-green    GGX microfacet plastic (Smith G, Schlick F0 = 0.04): body
 *                diffuse plus a grey specular only (Shafer's case)
 *   fibre-blue   thread cloth after Marschner's hair/fibre lobes: a grey
 *                surface (R) lobe and a coloured transmission (TT) lobe,
 *                both Gaussians in the fibre's longitudinal half angle,
 *                the thread direction varying smoothly across the image;
 *                the TT lobe's azimuthal term is half isotropic (light
 *                scattered in the thread's volume, as in Sadeghi et al.'s
 *                cloth model) and half forward; its colour is the dye's
 *                squared (twice the path through it)
 *   as-orange    Ashikhmin-Shirley anisotropic satin, orange body colour
 *   ward-purple  Ward fabric with purple body colour and a wider lobe
 *
 * and four held out (added after the envelope method's constants were
 * chosen, and never used to choose them):
 *
 *   ct-yellow     Cook-Torrance plastic, Beckmann m = 0.25, F0 0.05,
 *                 V-groove shadowing: yellow body diffuse, a small grey
 *                 light diffuse, grey specular only
 *   satin-teal    Ashikhmin-Shirley satin with a medium lobe (40 x 120)
 *   ward-olive    Ward twill, olive dye, a narrower body lobe
 *   fibre-magenta thread cloth, magenta dye, narrower fibre lobes, 20 %
 *                 depolarized
 *
 * Values are reflectance factors (pi x BRDF: what white-plate
 * normalization gives). Camera at the rig's (15, 0). GRID: paper (theta
 * 0..80 step 1 x 8 azimuths = 648 directions) or sparse (step 10 x 8 =
 * 72). Noise: relative Gaussian, sd = value / SNR, independent per pass,
 * pixel and channel (splitmix64 counter: same arguments, same bytes).
 *
 * DIR (must not exist) receives
 *   sample/, crossed/, parallel/   import format (directions.csv and
 *                                  t%03d_p%03d.exr), the unpolarized pass
 *                                  and the two polarizer passes, each as
 *                                  normalized by its own white plate:
 *                                  crossed = D + depolarized share of the
 *                                  body specular (fibre-blue: 30 %, else
 *                                  0), parallel = crossed + 2 (S - that)
 *   truth/                         the `ogm-sim truth` layout that `ogm
 *                                  evaluate --truth` reads: body_diffuse
 *                                  .exr, light_diffuse.exr, body_specular/
 *                                  and light_specular/ per direction
 * and prints one JSON line describing what it wrote.
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "common/exr.h"    // ogm_exr_*
#include "files/dataset.h" // dataset_filename, dataset_write_csv
#include "ogm_err.h"

#define PI 3.14159265358979323846
#define DEG (PI / 180.0)

enum family { WARD, GGX, FIBRE, ASHIKHMIN, BECKMANN };

/* One model: the family and its parameters (meaning per family below). */
struct model {
	const char *name;
	enum family fam;
	double body[3]; /* body (dye) colour, reflectance of body diffuse */
	double light_d; /* light-colour diffuse (grey) */
	double body_s;  /* body specular strength */
	double light_s; /* light specular strength */
	double a_b[2];  /* body lobe: Ward alphas / AS exponents / TT beta */
	double a_l[2];  /* light lobe: the same for the grey lobe */
	double depol;   /* share of the body specular polarizers miss */
};

static const struct model models[] = {
        {"ward-red",
         WARD,
         {0.55, 0.07, 0.05},
         0.02,
         0.30,
         0.08,
         {0.45, 0.20},
         {0.10, 0.05},
         0.0},
        {"ggx-green",
         GGX,
         {0.08, 0.40, 0.12},
         0.0,
         0.0,
         1.0,
         {0, 0},
         {0.18, 0.18},
         0.0},
        {"fibre-blue",
         FIBRE,
         {0.10, 0.20, 0.60},
         0.03,
         0.50,
         0.25,
         {14.0, 0.7},
         {5.0, 0},
         0.3},
        {"as-orange",
         ASHIKHMIN,
         {0.60, 0.30, 0.06},
         0.02,
         0.25,
         0.12,
         {6, 30},
         {300, 900},
         0.0},
        {"ward-purple",
         WARD,
         {0.40, 0.08, 0.45},
         0.03,
         0.35,
         0.10,
         {0.55, 0.30},
         {0.12, 0.07},
         0.0},
        /* held out: added after the envelope's constants were set, never
         * used to choose them (docs/separation.md reports them apart) */
        {"ct-yellow",
         BECKMANN,
         {0.50, 0.42, 0.08},
         0.015,
         0.0,
         0.8,
         {0, 0},
         {0.25, 0.25},
         0.0},
        {"satin-teal",
         ASHIKHMIN,
         {0.05, 0.35, 0.32},
         0.025,
         0.30,
         0.10,
         {40, 120},
         {400, 1200},
         0.0},
        {"ward-olive",
         WARD,
         {0.30, 0.32, 0.08},
         0.015,
         0.25,
         0.06,
         {0.30, 0.12},
         {0.08, 0.04},
         0.0},
        {"fibre-magenta",
         FIBRE,
         {0.50, 0.10, 0.40},
         0.02,
         0.40,
         0.20,
         {10.0, 0.5},
         {4.0, 0},
         0.2},
};
#define NMODELS ((int)(sizeof(models) / sizeof(models[0])))

/* ---- noise ---- */

static uint64_t mix(uint64_t x)
{
	x += 0x9e3779b97f4a7c15ull;
	x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
	x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
	return x ^ (x >> 31);
}

static double unit(uint64_t x)
{
	return ((double)(mix(x) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

static double gauss(uint64_t key)
{
	double u = unit(key * 2), v = unit(key * 2 + 1);
	return sqrt(-2.0 * log(u)) * cos(2.0 * PI * v);
}

/* ---- geometry ---- */

static double dot3(const double a[3], const double b[3])
{
	return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void norm3(double a[3])
{
	double l = sqrt(dot3(a, a));
	for (int i = 0; i < 3; i++)
		a[i] /= l;
}

static void dir_of(double theta_deg, double phi_deg, double v[3])
{
	v[0] = sin(theta_deg * DEG) * cos(phi_deg * DEG);
	v[1] = sin(theta_deg * DEG) * sin(phi_deg * DEG);
	v[2] = cos(theta_deg * DEG);
}

/* Thread direction (angle in the surface plane) at pixel (x, y): the
 * Ward twill alternates two families along diagonals; the fibre cloth
 * turns smoothly across the image; the rest are uniform. */
static double thread_angle(const struct model *m, int x, int y, int size)
{
	double u = (x + 0.5) / size, v = (y + 0.5) / size;

	if (m->fam == WARD)
		return ((x + y / 2) / 4) % 2 ? 90 * DEG : 0;
	if (m->fam == FIBRE)
		return (20 + 70 * u + 40 * sin(PI * v)) * DEG;
	return 30 * DEG;
}

/* Texture of the albedo: a few percent, so pixels differ. */
static double texture(int x, int y)
{
	return 1.0 + 0.12 * sin(2 * PI * x / 11.0) * cos(2 * PI * y / 7.0);
}

/* Tangent-frame components of h for a thread angle psi. */
static void frame(const double h[3], double psi, double *hx, double *hy)
{
	*hx = h[0] * cos(psi) + h[1] * sin(psi);
	*hy = -h[0] * sin(psi) + h[1] * cos(psi);
}

/* Ward (Walter's normalization), as a reflectance factor. */
static double ward(const double l[3], const double v[3], double psi,
                   const double a[2], double rho)
{
	double h[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]}, hx, hy;

	norm3(h);
	frame(h, psi, &hx, &hy);
	return rho / (4.0 * a[0] * a[1] * sqrt(l[2] * v[2])) *
	       exp(-((hx / a[0]) * (hx / a[0]) + (hy / a[1]) * (hy / a[1])) /
	           (h[2] * h[2]));
}

static double smith_g1(double c, double a2)
{
	return 2.0 * c / (c + sqrt(a2 + (1.0 - a2) * c * c));
}

/* GGX with Smith shadowing and Schlick's Fresnel (F0 = 0.04). */
static double ggx(const double l[3], const double v[3], double alpha, double k)
{
	double h[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]};
	double a2 = alpha * alpha, d, f, t;

	norm3(h);
	t = h[2] * h[2] * (a2 - 1.0) + 1.0;
	d = a2 / (PI * t * t);
	f = 0.04 + 0.96 * pow(1.0 - dot3(l, h), 5.0);
	return PI * k * d * f * smith_g1(l[2], a2) * smith_g1(v[2], a2) /
	       (4.0 * l[2] * v[2]);
}

/* Cook-Torrance with Beckmann's distribution (roughness m), the
 * V-groove shadowing and Schlick's Fresnel (F0 = 0.05). */
static double beckmann(const double l[3], const double v[3], double m, double k)
{
	double h[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]}, c2, d, f, g;
	double vh;

	norm3(h);
	c2 = h[2] * h[2];
	vh = dot3(v, h);
	d = exp((c2 - 1.0) / (c2 * m * m)) / (PI * m * m * c2 * c2);
	f = 0.05 + 0.95 * pow(1.0 - vh, 5.0);
	g = fmin(1.0, fmin(2.0 * h[2] * v[2] / vh, 2.0 * h[2] * l[2] / vh));
	return PI * k * d * f * g / (4.0 * l[2] * v[2]);
}

/* Ashikhmin-Shirley anisotropic specular with Schlick's Fresnel. */
static double ashikhmin(const double l[3], const double v[3], double psi,
                        const double n[2], double rs)
{
	double h[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]}, hx, hy, e, f;
	double lh, mx;

	norm3(h);
	frame(h, psi, &hx, &hy);
	lh = dot3(l, h);
	mx = l[2] > v[2] ? l[2] : v[2];
	e = (n[0] * hx * hx + n[1] * hy * hy) / (1.0 - h[2] * h[2] + 1e-12);
	f = rs + (1.0 - rs) * pow(1.0 - lh, 5.0);
	return PI * sqrt((n[0] + 1) * (n[1] + 1)) / (8 * PI) * pow(h[2], e) /
	       (lh * mx) * f;
}

/* Marschner-style fibre lobes: longitudinal Gaussian in the half angle
 * (shifted by the scale tilt), azimuthal term of R (reflection) or TT
 * (forward transmission). beta in degrees; gamma (TT) in radians. */
static double fibre(const double l[3], const double v[3], double psi,
                    double shift_deg, double beta_deg, double gamma, int tt)
{
	double t[3] = {cos(psi), sin(psi), 0}, lp[3], vp[3], ti, to, th, td;
	double cphi, phi, mlong, naz, b = beta_deg * DEG;

	ti = asin(dot3(l, t));
	to = asin(dot3(v, t));
	th = 0.5 * (ti + to);
	td = 0.5 * (to - ti);
	for (int i = 0; i < 3; i++) {
		lp[i] = l[i] - dot3(l, t) * t[i];
		vp[i] = v[i] - dot3(v, t) * t[i];
	}
	norm3(lp);
	norm3(vp);
	cphi = dot3(lp, vp);
	phi = acos(cphi > 1 ? 1 : cphi < -1 ? -1 : cphi);
	th -= shift_deg * DEG;
	mlong = exp(-th * th / (2 * b * b)) / (b * sqrt(2 * PI));
	naz = tt ? 0.5 + 0.5 * exp(-(PI - phi) * (PI - phi) /
	                           (2 * gamma * gamma))
	         : cos(0.5 * phi);
	return mlong * naz / (cos(td) * cos(td));
}

/* The four components of model m at pixel (x, y), light l, camera v. */
static void components(const struct model *m, int x, int y, int size,
                       const double l[3], const double v[3], double *ld,
                       double bd[3], double *ls, double bs[3])
{
	double psi = thread_angle(m, x, y, size), tex = texture(x, y);
	double sb = 0, colour[3];

	*ld = m->light_d;
	*ls = 0;
	for (int k = 0; k < 3; k++) {
		bd[k] = m->body[k] * tex;
		colour[k] = m->body[k];
	}
	switch (m->fam) {
	case WARD:
		sb = ward(l, v, psi, m->a_b, m->body_s);
		*ls = ward(l, v, psi, m->a_l, m->light_s);
		break;
	case GGX:
		*ls = ggx(l, v, m->a_l[0], m->light_s);
		break;
	case BECKMANN:
		*ls = beckmann(l, v, m->a_l[0], m->light_s);
		break;
	case FIBRE:
		*ls = 0.5 * m->light_s *
		      fibre(l, v, psi, -m->a_l[0], m->a_l[0] + 3, 0, 0);
		sb = m->body_s *
		     fibre(l, v, psi, 1.5 * m->a_l[0], m->a_b[0], m->a_b[1], 1);
		/* through the dye twice: squared, scaled to the dye's sum */
		for (int k = 0; k < 3; k++)
			colour[k] = m->body[k] * m->body[k] /
			            (m->body[0] + m->body[1] + m->body[2]) * 3;
		break;
	case ASHIKHMIN:
		sb = ashikhmin(l, v, psi, m->a_b, 0.04) * m->body_s;
		*ls = ashikhmin(l, v, psi, m->a_l, 0.04) * m->light_s;
		break;
	}
	for (int k = 0; k < 3; k++)
		bs[k] = sb * colour[k];
}

/* ---- output ---- */

struct grid {
	int n;
	double *th, *ph;
	char **files;
};

static int make_grid(const char *name, struct grid *g)
{
	double step = !strcmp(name, "paper")    ? 1
	              : !strcmp(name, "sparse") ? 10
	                                        : 0;
	int nth;

	if (!step)
		return -1;
	nth = (int)floor(80.0 / step + 1e-9) + 1;
	g->n = 0;
	g->th = calloc((size_t)nth * 8, sizeof(double));
	g->ph = calloc((size_t)nth * 8, sizeof(double));
	g->files = calloc((size_t)nth * 8, sizeof(char *));
	if (!g->th || !g->ph || !g->files)
		return -1;
	for (int pj = 0; pj < 8; pj++)
		for (int ti = 0; ti < nth; ti++, g->n++) {
			g->th[g->n] = ti * step;
			g->ph[g->n] = pj * 45.0;
			if (!(g->files[g->n] = malloc(32)))
				return -1;
			dataset_filename(g->files[g->n], 32, g->th[g->n],
			                 g->ph[g->n]);
		}
	return 0;
}

static void free_grid(struct grid *g)
{
	for (int i = 0; g->files && i < g->n; i++)
		free(g->files[i]);
	free(g->files);
	free(g->th);
	free(g->ph);
}

static int write_img(struct ogm_exr *img, const char *dir, const char *sub,
                     const char *name, double th, double ph)
{
	char path[4096], msg[512];
	int err;

	snprintf(path, sizeof(path), "%s/%s/%s", dir, sub, name);
	/* uncompressed: test data, written fast */
	err = ogm_exr_set_compression(img, OGM_EXR_NONE, msg, sizeof(msg));
	if (!err)
		err = ogm_exr_set_standard(img, th, ph, "reflectance factor",
		                           msg, sizeof(msg));
	if (!err)
		err = ogm_exr_write_unsynced(img, path, msg, sizeof(msg));
	if (err)
		fprintf(stderr, "sepmodels: %s\n", msg);
	return err;
}

static int make_dirs(const char *dir)
{
	static const char *const subs[] = {"",
	                                   "sample",
	                                   "crossed",
	                                   "parallel",
	                                   "truth",
	                                   "truth/body_specular",
	                                   "truth/light_specular"};
	char path[4096];

	for (size_t i = 0; i < sizeof(subs) / sizeof(subs[0]); i++) {
		snprintf(path, sizeof(path), "%s/%s", dir, subs[i]);
		if (mkdir(path, 0777)) {
			fprintf(stderr, "sepmodels: %s: %s\n", path,
			        strerror(errno));
			return -1;
		}
	}
	return 0;
}

struct job {
	const struct model *m;
	const char *dir;
	int size;
	double snr;
	uint64_t seed;
};

/* Noisy value of pass p, direction d, channel c, pixel i. */
static float noisy(const struct job *j, double r, int p, int d, int c, size_t i)
{
	size_t np = (size_t)j->size * (size_t)j->size;
	uint64_t key =
	        (((j->seed * 1000003u + (uint64_t)d) * 3 + (uint64_t)p) * 3 +
	         (uint64_t)c) *
	                (uint64_t)np +
	        i;
	return (float)(r * (1.0 + gauss(key) / j->snr));
}

/* One direction: the three passes and the truth's two specular images.
 * diff: the truth's diffuse planes (light, body RGB) are filled at d 0. */
static int direction(const struct job *j, const struct grid *g, int d,
                     float *diff[4])
{
	static const char *const y[] = {"Y"};
	const char *passes[3] = {"sample", "crossed", "parallel"};
	struct ogm_exr *img[5];
	double l[3], v[3];
	int n = j->size, err = 0;

	dir_of(g->th[d], g->ph[d], l);
	dir_of(15, 0, v);
	for (int p = 0; p < 3; p++)
		img[p] = ogm_exr_new_rgb(n, n, NULL, 0);
	img[3] = ogm_exr_new_rgb(n, n, NULL, 0);
	img[4] = ogm_exr_new(n, n, y, 1, NULL, 0);
	for (int p = 0; p < 5; p++)
		if (!img[p])
			err = -1;
	for (int yy = 0; !err && yy < n; yy++)
		for (int x = 0; x < n; x++) {
			size_t i = (size_t)yy * n + x;
			double ld, bd[3], ls, bs[3];
			components(j->m, x, yy, n, l, v, &ld, bd, &ls, bs);
			ogm_exr_plane(img[4], "Y")[i] = (float)ls;
			if (d == 0) {
				diff[0][i] = (float)ld;
				for (int c = 0; c < 3; c++)
					diff[1 + c][i] = (float)bd[c];
			}
			for (int c = 0; c < 3; c++) {
				const char *ch = c == 0   ? "R"
				                 : c == 1 ? "G"
				                          : "B";
				double s = bs[c] + ls, dd = bd[c] + ld;
				double hid = j->m->depol * bs[c];
				double r[3] = {dd + s, dd + hid,
				               dd + hid + 2 * (s - hid)};
				ogm_exr_plane(img[3], ch)[i] = (float)bs[c];
				for (int p = 0; p < 3; p++)
					ogm_exr_plane(img[p], ch)[i] =
					        noisy(j, r[p], p, d, c, i);
			}
		}
	for (int p = 0; !err && p < 3; p++)
		err = write_img(img[p], j->dir, passes[p], g->files[d],
		                g->th[d], g->ph[d]);
	if (!err)
		err = write_img(img[3], j->dir, "truth/body_specular",
		                g->files[d], g->th[d], g->ph[d]);
	if (!err)
		err = write_img(img[4], j->dir, "truth/light_specular",
		                g->files[d], g->th[d], g->ph[d]);
	for (int p = 0; p < 5; p++)
		ogm_exr_free(img[p]);
	return err;
}

static int write_truth_diffuse(const struct job *j, float *diff[4])
{
	static const char *const y[] = {"Y"};
	struct ogm_exr *ld = ogm_exr_new(j->size, j->size, y, 1, NULL, 0);
	struct ogm_exr *bd = ogm_exr_new_rgb(j->size, j->size, NULL, 0);
	size_t np = (size_t)j->size * (size_t)j->size;
	int err = -1;

	if (ld && bd) {
		memcpy(ogm_exr_plane(ld, "Y"), diff[0], np * sizeof(float));
		memcpy(ogm_exr_plane(bd, "R"), diff[1], np * sizeof(float));
		memcpy(ogm_exr_plane(bd, "G"), diff[2], np * sizeof(float));
		memcpy(ogm_exr_plane(bd, "B"), diff[3], np * sizeof(float));
		err = write_img(ld, j->dir, "truth", "light_diffuse.exr", NAN,
		                NAN);
		if (!err)
			err = write_img(bd, j->dir, "truth", "body_diffuse.exr",
			                NAN, NAN);
	}
	ogm_exr_free(ld);
	ogm_exr_free(bd);
	return err;
}

static int run(const struct job *j, const struct grid *g)
{
	const char *passes[3] = {"sample", "crossed", "parallel"};
	size_t np = (size_t)j->size * (size_t)j->size;
	float *diff[4];
	char msg[512], path[4096];
	int err = 0;

	for (int k = 0; k < 4; k++)
		if (!(diff[k] = calloc(np, sizeof(float))))
			err = -1;
	for (int d = 0; !err && d < g->n; d++)
		err = direction(j, g, d, diff);
	if (!err)
		err = write_truth_diffuse(j, diff);
	for (int p = 0; !err && p < 3; p++) {
		snprintf(path, sizeof(path), "%s/%s", j->dir, passes[p]);
		err = dataset_write_csv(path, g->th, g->ph,
		                        (const char *const *)g->files, g->n,
		                        msg, sizeof(msg));
		if (err)
			fprintf(stderr, "sepmodels: %s\n", msg);
	}
	for (int k = 0; k < 4; k++)
		free(diff[k]);
	return err;
}

int main(int argc, char **argv)
{
	struct job j = {.size = 32, .snr = 100, .seed = 1};
	struct grid g = {0};
	const char *grid = "paper";
	int err;

	if (argc == 2 && !strcmp(argv[1], "--list")) {
		for (int i = 0; i < NMODELS; i++)
			printf("%s\n", models[i].name);
		return 0;
	}
	if (argc < 3 || argc > 7) {
		fprintf(stderr, "usage: sepmodels MODEL DIR [SIZE [SNR [GRID "
		                "[SEED]]]]  (GRID paper|sparse)\n"
		                "       sepmodels --list\n");
		return 2;
	}
	for (int i = 0; i < NMODELS; i++)
		if (!strcmp(argv[1], models[i].name))
			j.m = &models[i];
	j.dir = argv[2];
	if (argc > 3)
		j.size = atoi(argv[3]);
	if (argc > 4)
		j.snr = atof(argv[4]);
	if (argc > 5)
		grid = argv[5];
	if (argc > 6)
		j.seed = strtoull(argv[6], NULL, 10);
	if (!j.m || j.size < 1 || j.size > 1024 || !(j.snr > 0) ||
	    make_grid(grid, &g)) {
		fprintf(stderr, "sepmodels: bad MODEL (sepmodels --list), "
		                "SIZE (1..1024), SNR (> 0) or GRID "
		                "(paper|sparse)\n");
		free_grid(&g);
		return 2;
	}
	err = make_dirs(j.dir) || run(&j, &g);
	if (!err)
		printf("{\"model\": \"%s\", \"dir\": \"%s\", \"directions\": "
		       "%d, \"size\": %d, \"snr\": %g, \"grid\": \"%s\"}\n",
		       j.m->name, j.dir, g.n, j.size, j.snr, grid);
	free_grid(&g);
	return err ? 1 : 0;
}
