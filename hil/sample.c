/* sample.c - procedural materials: satin silk, cotton, textured plastic,
 * white plate, each as the four components of the generalized dichromatic
 * model (docs/hil.md "Samples" has the math and the parameter choice).
 *
 * Evaluation is split in two: sample_prepare() computes the per-pixel
 * texture (fibre tangent, bundle orientation, amplitude, diffuse albedo
 * or surface normal) for an image size, camera direction and stage angle,
 * and caches it; sample_eval() then runs one flat, branch-light loop per
 * light direction. A full 648-direction pass re-evaluates only the loop.
 */
#include "sample.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/colorchecker.h" // ogm_colorchecker_rec709
#include "ogm_err.h"             // OGM_OK, OGM_ERR_*

#define DEG (M_PI / 180.0)

/* Body colours: red and blue have ~no energy in one channel, as the
 * paper's samples (so its min-RGB split applies); orange has energy in
 * all three (where min-RGB fails and a dichromatic split is needed). */
static const double color_red[3] = {0.90, 0.12, 0.004};
static const double color_blue[3] = {0.004, 0.18, 0.90};
static const double color_orange[3] = {0.85, 0.45, 0.12};
static const double color_white[3] = {1.0, 1.0, 1.0};

/* Parameters of one material; angles in radians. See docs/hil.md. */
struct material {
	double light_diffuse; /* grey diffuse reflectance factor */
	double body_diffuse;  /* body diffuse albedo (x body colour) */
	double diffuse_var;   /* relative per-pixel albedo variation */
	double ls_amp;        /* light-colour specular lobe peak */
	double ls_width;      /* its longitudinal width (fibres) or GGX
	                         alpha (plastic) */
	double ls_shift;      /* fibre: longitudinal shift of the lobe */
	double bs_amp;        /* body-colour specular lobe peak */
	double bs_width;      /* its longitudinal width */
	double bs_shift;      /* its longitudinal shift */
	double ls_az;         /* fibre: azimuthal spread of the visible
	                         facet normals about the bundle's up (R) */
	double bs_az;         /* the same for the body-colour lobe */
	double f0;            /* Fresnel reflectance at normal incidence */
	double amp_var;       /* relative per-filament amplitude variation */
	double tilt;          /* silk: max float tilt; cotton: rms fibre
	                         elevation; plastic: rms bump slope */
	double jitter;        /* rms per-texel tangent jitter */
	double roll;          /* silk: max bundle roll across a thread */
	double size_px;       /* thread pitch / fibre cell / bump scale */
};

static const struct material mat_silk = {
        .light_diffuse = 0.01,
        .body_diffuse = 0.08,
        .diffuse_var = 0.15,
        .ls_amp = 1.312,
        .ls_width = 2.0 * DEG,
        .ls_shift = -1.0 * DEG,
        .bs_amp = 7.504,
        .bs_width = 2.5 * DEG,
        .bs_shift = 2.0 * DEG,
        .f0 = 0.046, /* n = 1.54 (fibroin) */
        .amp_var = 0.1,
        .tilt = 4.0 * DEG,
        .jitter = 1.0 * DEG,
        .roll = 12.0 * DEG,
        .size_px = 16.0,
        .ls_az = 5.0 * DEG,
        .bs_az = 8.0 * DEG,
};

static const struct material mat_cotton = {
        .light_diffuse = 0.03,
        .body_diffuse = 0.30,
        .diffuse_var = 0.2,
        .ls_amp = 1.312,
        .ls_width = 5.0 * DEG,
        .ls_shift = -2.0 * DEG,
        .bs_amp = 2.387,
        .bs_width = 7.0 * DEG,
        .bs_shift = 3.0 * DEG,
        .f0 = 0.043, /* n = 1.52 (cellulose) */
        .amp_var = 0.1,
        .tilt = 25.0 * DEG,
        .jitter = 4.0 * DEG,
        .roll = 0.0,
        .size_px = 6.0,
        .ls_az = 10.0 * DEG,
        .bs_az = 14.0 * DEG,
};

static const struct material mat_plastic = {
        .light_diffuse = 0.0,
        .body_diffuse = 0.19,
        .diffuse_var = 0.05,
        .ls_amp = 1.0,
        .ls_width = 0.06, /* GGX alpha */
        .f0 = 0.045,
        .amp_var = 0.0,
        .tilt = 2.0 * DEG,
        .size_px = 24.0,
};

static const struct material mat_white = {
        .light_diffuse = SAMPLE_WHITE_REFLECTANCE,
};

struct catalog_entry {
	const char *name;
	enum sample_material material;
	const double *color;
};

static const struct catalog_entry catalog[] = {
        {"white", SAMPLE_WHITE, color_white},
        {"silk-red", SAMPLE_SILK, color_red},
        {"silk-blue", SAMPLE_SILK, color_blue},
        {"silk-orange", SAMPLE_SILK, color_orange},
        {"cotton-red", SAMPLE_COTTON, color_red},
        {"cotton-blue", SAMPLE_COTTON, color_blue},
        {"cotton-orange", SAMPLE_COTTON, color_orange},
        {"plastic-red", SAMPLE_PLASTIC, color_red},
        {"plastic-blue", SAMPLE_PLASTIC, color_blue},
        {"plastic-orange", SAMPLE_PLASTIC, color_orange},
};
#define CATALOG_LEN (sizeof(catalog) / sizeof(catalog[0]))

static const struct catalog_entry chart_entry = {SAMPLE_CHART_NAME,
                                                 SAMPLE_CHART, color_white};

static const char *const catalog_names[CATALOG_LEN] = {
        "white",        "silk-red",       "silk-blue",     "silk-orange",
        "cotton-red",   "cotton-blue",    "cotton-orange", "plastic-red",
        "plastic-blue", "plastic-orange",
};

/* The per-pixel texture for one view; planes of npix floats. */
struct texture {
	int width, height;
	double stage_deg, theta_c_deg, phi_c_deg;
	int valid;
	float *plane[8]; /* tx ty tz ux uy uz amp dmod (fibres);
	                    nx ny nz - - - - dmod (plastic) */
};

struct sample {
	const struct catalog_entry *entry;
	const struct material *mat;
	uint64_t seed;
	struct texture tex;
	struct sample_truth scratch;        /* sample_combine()'s buffer */
	double bump_k[6][2], bump_phase[6]; /* plastic height field */
};

const char *const *sample_names(size_t *count)
{
	if (count)
		*count = CATALOG_LEN;
	return catalog_names;
}

void sample_unknown(char *buf, size_t len, const char *name)
{
	size_t n;

	if (!len)
		return;
	n = (size_t)snprintf(buf, len,
	                     "unknown sample '%s' (known:", name ? name : "");
	for (size_t i = 0; i < CATALOG_LEN && n < len; i++)
		n += (size_t)snprintf(buf + n, len - n, "%s %s", i ? "," : "",
		                      catalog_names[i]);
	if (n < len)
		snprintf(buf + n, len - n, ", %s)", SAMPLE_CHART_NAME);
}

static const struct catalog_entry *find_entry(const char *name)
{
	if (!name)
		return NULL;
	for (size_t i = 0; i < CATALOG_LEN; i++)
		if (strcmp(catalog[i].name, name) == 0)
			return &catalog[i];
	if (strcmp(name, SAMPLE_CHART_NAME) == 0)
		return &chart_entry;
	return NULL;
}

int sample_lookup(const char *name)
{
	return find_entry(name) ? OGM_OK : OGM_ERR_NOT_FOUND;
}

/* Integer hash -> [0, 1): the texture is a function of sample-plane
 * position and seed only, never of the pixel grid or the view. */
static double hash01(uint64_t seed, int64_t a, int64_t b, uint32_t salt)
{
	uint64_t z = seed ^ ((uint64_t)a * 0x9e3779b97f4a7c15ull) ^
	             ((uint64_t)b * 0xc2b2ae3d27d4eb4full) ^
	             ((uint64_t)salt << 32);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
	z ^= z >> 31;
	return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

/* Approximately standard normal (Irwin-Hall of 4, rescaled). */
static double hashn(uint64_t seed, int64_t a, int64_t b, uint32_t salt)
{
	double s = 0.0;
	for (uint32_t k = 0; k < 4; k++)
		s += hash01(seed, a, b, salt * 4u + k);
	return (s - 2.0) * sqrt(3.0);
}

static const struct material *material_of(enum sample_material m)
{
	switch (m) {
	case SAMPLE_SILK:
		return &mat_silk;
	case SAMPLE_COTTON:
		return &mat_cotton;
	case SAMPLE_PLASTIC:
		return &mat_plastic;
	case SAMPLE_WHITE:
	case SAMPLE_CHART:
		break;
	}
	return &mat_white;
}

struct sample *sample_new(const char *name, uint64_t seed)
{
	const struct catalog_entry *e = find_entry(name);
	if (!e)
		return NULL;
	struct sample *s = calloc(1, sizeof(*s));
	if (!s)
		return NULL;
	s->entry = e;
	s->mat = material_of(e->material);
	s->seed = seed;
	/* Plastic: six plane waves, wavelengths size_px .. 4 size_px, random
	 * directions; amplitudes set in prepare for the rms slope. */
	for (int k = 0; k < 6; k++) {
		double dir = 2.0 * M_PI * hash01(seed, k, 0, 101);
		double lambda = s->mat->size_px * (1.0 + 3.0 * k / 5.0);
		double kk = 2.0 * M_PI / (lambda > 0.0 ? lambda : 1.0);
		s->bump_k[k][0] = kk * cos(dir);
		s->bump_k[k][1] = kk * sin(dir);
		s->bump_phase[k] = 2.0 * M_PI * hash01(seed, k, 1, 102);
	}
	return s;
}

static void texture_clear(struct texture *t)
{
	for (int i = 0; i < 8; i++) {
		free(t->plane[i]);
		t->plane[i] = NULL;
	}
	t->valid = 0;
}

void sample_free(struct sample *s)
{
	if (!s)
		return;
	texture_clear(&s->tex);
	sample_truth_clear(&s->scratch);
	free(s);
}

void sample_get_info(const struct sample *s, struct sample_info *info)
{
	info->name = s->entry->name;
	info->material = s->entry->material;
	for (int c = 0; c < 3; c++)
		info->body_color[c] = s->entry->color[c];
	info->white_reflectance = s->entry->material == SAMPLE_WHITE
	                                  ? SAMPLE_WHITE_REFLECTANCE
	                                  : 0.0;
	info->thread_px = s->mat->size_px;
}

int sample_truth_init(struct sample_truth *t, int width, int height)
{
	memset(t, 0, sizeof(*t));
	if (width <= 0 || height <= 0 || width > 16384 || height > 16384)
		return OGM_ERR_INVAL;
	size_t n = (size_t)width * (size_t)height;
	t->width = width;
	t->height = height;
	t->light_diffuse = calloc(n, sizeof(float));
	t->light_specular = calloc(n, sizeof(float));
	int ok = t->light_diffuse && t->light_specular;
	for (int c = 0; c < 3; c++) {
		t->body_diffuse[c] = calloc(n, sizeof(float));
		t->body_specular[c] = calloc(n, sizeof(float));
		ok = ok && t->body_diffuse[c] && t->body_specular[c];
	}
	if (!ok) {
		sample_truth_clear(t);
		return OGM_ERR_NOMEM;
	}
	return OGM_OK;
}

void sample_truth_clear(struct sample_truth *t)
{
	free(t->light_diffuse);
	free(t->light_specular);
	for (int c = 0; c < 3; c++) {
		free(t->body_diffuse[c]);
		free(t->body_specular[c]);
	}
	memset(t, 0, sizeof(*t));
}

/* Rotate (x, y, z) about the unit axis a by angle g (Rodrigues). */
static void rotate_about(double v[3], const double a[3], double g)
{
	double c = cos(g), s = sin(g);
	double d = a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
	double x[3] = {a[1] * v[2] - a[2] * v[1], a[2] * v[0] - a[0] * v[2],
	               a[0] * v[1] - a[1] * v[0]};
	for (int i = 0; i < 3; i++)
		v[i] = v[i] * c + x[i] * s + a[i] * d * (1.0 - c);
}

/* Bundle "up" for tangent t: the normal z made orthogonal to t, then
 * rolled about t by g (the thread's round cross-section). */
static void bundle_up(const double t[3], double g, double u[3])
{
	u[0] = -t[2] * t[0];
	u[1] = -t[2] * t[1];
	u[2] = 1.0 - t[2] * t[2];
	double n = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
	if (n < 1e-9) {
		u[0] = 1.0;
		u[1] = u[2] = 0.0;
	} else {
		for (int i = 0; i < 3; i++)
			u[i] /= n;
	}
	if (g != 0.0)
		rotate_about(u, t, g);
}

/* Tangent at azimuth a (in the sample plane) and elevation e. */
static void tangent(double a, double e, double t[3])
{
	t[0] = cos(e) * cos(a);
	t[1] = cos(e) * sin(a);
	t[2] = sin(e);
}

static int64_t ifloor(double x)
{
	return (int64_t)floor(x);
}

/* Satin (5-harness, move 2) at sample position (x, y): warp threads run
 * along x, one in five cells shows the weft. */
static void texel_silk(const struct sample *s, double x, double y, double t[3],
                       double u[3], double *amp, double *dmod)
{
	const struct material *m = s->mat;
	double p = m->size_px;
	int64_t i = ifloor(x / p), j = ifloor(y / p);
	double fx = x / p - (double)i, fy = y / p - (double)j;
	int64_t i0 = ((2 * j) % 5 + 5) % 5; /* weft-on-top column of row j */
	int weft = (((i - i0) % 5) + 5) % 5 == 0;
	double along, across, az, tilt_max;
	int64_t thread, fil;
	if (weft) {
		/* A one-cell float of the weft (runs along y): short and
		 * strongly curved. */
		along = fy;
		across = fx;
		az = M_PI / 2.0;
		tilt_max = 2.5 * m->tilt;
		thread = i;
		fil = ifloor(fx * p / 3.0);
	} else {
		/* Four-cell float of the warp, from the cell after the weft
		 * crossing to the one before the next. */
		int64_t k = (((i - i0 - 1) % 5) + 5) % 5;
		along = ((double)k + fx) / 4.0;
		across = fy;
		az = 0.0;
		tilt_max = m->tilt;
		thread = j + 1000003;
		fil = ifloor(fy * p / 3.0);
	}
	/* Height ~ sin(pi along): slope tilt_max cos(pi along). */
	double e = tilt_max * cos(M_PI * along);
	int64_t tx = ifloor(x), ty = ifloor(y);
	e += m->jitter * hashn(s->seed, tx, ty, 1);
	az += m->jitter * hashn(s->seed, tx, ty, 2);
	tangent(az, e, t);
	bundle_up(t, m->roll * (2.0 * across - 1.0), u);
	/* Filaments: ~3 px stripes along the thread with their own sheen. */
	*amp = 1.0 + m->amp_var * (2.0 * hash01(s->seed, thread, fil, 3) - 1.0);
	/* Thread centres look a little denser (more dye) than the edges. */
	double c = sin(M_PI * across);
	*dmod = (1.0 - 0.5 * m->diffuse_var) + m->diffuse_var * c +
	        0.25 * m->diffuse_var *
	                (2.0 * hash01(s->seed, tx, ty, 4) - 1.0);
}

/* Cotton: short fibres in random orientation; each pixel belongs to the
 * nearest of one jittered fibre centre per cell (a Worley partition). */
static void texel_cotton(const struct sample *s, double x, double y,
                         double t[3], double u[3], double *amp, double *dmod)
{
	const struct material *m = s->mat;
	double p = m->size_px;
	int64_t ci = ifloor(x / p), cj = ifloor(y / p);
	double best = 1e30;
	int64_t bi = ci, bj = cj;
	for (int64_t dj = -1; dj <= 1; dj++)
		for (int64_t di = -1; di <= 1; di++) {
			int64_t a = ci + di, b = cj + dj;
			double px = ((double)a + hash01(s->seed, a, b, 11)) * p;
			double py = ((double)b + hash01(s->seed, a, b, 12)) * p;
			double d = (x - px) * (x - px) + (y - py) * (y - py);
			if (d < best) {
				best = d;
				bi = a;
				bj = b;
			}
		}
	double az = M_PI * hash01(s->seed, bi, bj, 13);
	double e = m->tilt * hashn(s->seed, bi, bj, 14);
	int64_t tx = ifloor(x), ty = ifloor(y);
	e += m->jitter * hashn(s->seed, tx, ty, 15);
	az += m->jitter * hashn(s->seed, tx, ty, 16);
	tangent(az, e, t);
	bundle_up(t, 0.6 * hashn(s->seed, tx, ty, 17), u);
	*amp = 1.0 + m->amp_var * (2.0 * hash01(s->seed, bi, bj, 18) - 1.0);
	*dmod = 1.0 +
	        m->diffuse_var * (2.0 * hash01(s->seed, bi, bj, 19) - 1.0);
}

/* Plastic: normal of the height field h = sum a_k sin(k.x + phase). */
static void texel_plastic(const struct sample *s, double x, double y,
                          double n[3], double *dmod)
{
	const struct material *m = s->mat;
	double gx = 0.0, gy = 0.0, hsum = 0.0;
	/* Amplitudes: each wave contributes an rms slope tilt / sqrt(6). */
	for (int k = 0; k < 6; k++) {
		double kx = s->bump_k[k][0], ky = s->bump_k[k][1];
		double kn = sqrt(kx * kx + ky * ky);
		double a = m->tilt * sqrt(2.0 / 6.0) / kn;
		double ph = kx * x + ky * y + s->bump_phase[k];
		double c = cos(ph);
		gx += a * kx * c;
		gy += a * ky * c;
		hsum += sin(ph);
	}
	double len = sqrt(gx * gx + gy * gy + 1.0);
	n[0] = -gx / len;
	n[1] = -gy / len;
	n[2] = 1.0 / len;
	/* Pigment density follows the texture slightly (mould marks). */
	*dmod = 1.0 + m->diffuse_var * hsum / 6.0;
}

static int texture_alloc(struct texture *t, size_t n)
{
	for (int i = 0; i < 8; i++) {
		t->plane[i] = malloc(n * sizeof(float));
		if (!t->plane[i]) {
			texture_clear(t);
			return OGM_ERR_NOMEM;
		}
	}
	return OGM_OK;
}

/* Compute (or reuse) the texture for a view. The camera is orthographic:
 * image x runs along e_u = (-sin phi_c, cos phi_c), image y (down) along
 * e_v = (cos phi_c, sin phi_c) foreshortened by cos theta_c; the stage
 * rotates the sample by stage_deg, so sample = R(-stage) rig. */
static int sample_prepare(struct sample *s, int w, int h, double stage_deg,
                          double theta_c_deg, double phi_c_deg)
{
	struct texture *t = &s->tex;
	if (t->valid && t->width == w && t->height == h &&
	    t->stage_deg == stage_deg && t->theta_c_deg == theta_c_deg &&
	    t->phi_c_deg == phi_c_deg)
		return OGM_OK;
	enum sample_material mat = s->entry->material;
	if (mat == SAMPLE_WHITE || mat == SAMPLE_CHART)
		return OGM_OK;
	size_t n = (size_t)w * (size_t)h;
	if (!t->plane[0] || t->width != w || t->height != h) {
		texture_clear(t);
		int err = texture_alloc(t, n);
		if (err)
			return err;
	}
	t->valid = 0;
	double cosc = cos(theta_c_deg * DEG);
	if (cosc < 0.05)
		cosc = 0.05;
	double eu[2] = {-sin(phi_c_deg * DEG), cos(phi_c_deg * DEG)};
	double ev[2] = {cos(phi_c_deg * DEG) / cosc,
	                sin(phi_c_deg * DEG) / cosc};
	double cs = cos(stage_deg * DEG), ss = sin(stage_deg * DEG);
	double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);
	for (int py = 0; py < h; py++) {
		for (int px = 0; px < w; px++) {
			size_t i = (size_t)py * (size_t)w + (size_t)px;
			double rx = (px - cx) * eu[0] + (py - cy) * ev[0];
			double ry = (px - cx) * eu[1] + (py - cy) * ev[1];
			double x = rx * cs + ry * ss, y = -rx * ss + ry * cs;
			double a[3], b[3] = {0}, amp = 1.0, dmod = 1.0;
			if (mat == SAMPLE_SILK)
				texel_silk(s, x, y, a, b, &amp, &dmod);
			else if (mat == SAMPLE_COTTON)
				texel_cotton(s, x, y, a, b, &amp, &dmod);
			else
				texel_plastic(s, x, y, a, &dmod);
			for (int k = 0; k < 3; k++) {
				t->plane[k][i] = (float)a[k];
				t->plane[3 + k][i] = (float)b[k];
			}
			t->plane[6][i] = (float)amp;
			t->plane[7][i] = (float)dmod;
		}
	}
	t->width = w;
	t->height = h;
	t->stage_deg = stage_deg;
	t->theta_c_deg = theta_c_deg;
	t->phi_c_deg = phi_c_deg;
	t->valid = 1;
	return OGM_OK;
}

static void direction(double theta_deg, double phi_deg, double stage_deg,
                      double d[3])
{
	double th = theta_deg * DEG, ph = (phi_deg - stage_deg) * DEG;
	d[0] = sin(th) * cos(ph);
	d[1] = sin(th) * sin(ph);
	d[2] = cos(th);
}

static double clamp1(double x)
{
	return x < -1.0 ? -1.0 : (x > 1.0 ? 1.0 : x);
}

static double schlick(double f0, double cosv)
{
	double m = 1.0 - (cosv < 0.0 ? 0.0 : cosv);
	double m2 = m * m;
	return f0 + (1.0 - f0) * m2 * m2 * m;
}

/* Fibre lobes (silk, cotton). Longitudinal angles to the normal plane of
 * the tangent t: sin(theta_i) = l.t, sin(theta_o) = v.t, half angle
 * theta_h = (theta_i + theta_o)/2, difference theta_d = (theta_o -
 * theta_i)/2. In the normal plane, the mirror facet's normal is the
 * bisector n_f of the projections of l and v; a = angle(n_f, u) is how far
 * it is from the bundle's up u. The filaments of a flattened thread show
 * facet normals only within a few tens of degrees of u (the rest face
 * into the bundle or are shadowed by the neighbours), so
 *   ls = A_R amp F(cos(phi/2) cos theta_d)/F0
 *        * exp(-(theta_h - alpha_R)^2 / 2 beta_R^2) exp(-a^2 / 2 g_R^2)
 *        / cos^2 theta_d
 *   bs = A_B amp S
 *        * exp(-(theta_h - alpha_B)^2 / 2 beta_B^2) exp(-a^2 / 2 g_B^2)
 *        / cos^2 theta_d
 * (phi: the angle between the projections; cos^2 theta_d clamped at 0.5). */
static void eval_fibres(const struct sample *s, const double l[3],
                        const double v[3], struct sample_truth *out)
{
	const struct material *m = s->mat;
	const struct texture *t = &s->tex;
	size_t n = (size_t)out->width * (size_t)out->height;
	const float *tx = t->plane[0], *ty = t->plane[1], *tz = t->plane[2];
	const float *ux = t->plane[3], *uy = t->plane[4], *uz = t->plane[5];
	const float *amp = t->plane[6];
	double ir = 1.0 / (2.0 * m->ls_width * m->ls_width);
	double ib = 1.0 / (2.0 * m->bs_width * m->bs_width);
	double iar = 1.0 / (2.0 * m->ls_az * m->ls_az);
	double iab = 1.0 / (2.0 * m->bs_az * m->bs_az);
	const double *col = s->entry->color;
	for (size_t i = 0; i < n; i++) {
		double si = clamp1(l[0] * tx[i] + l[1] * ty[i] + l[2] * tz[i]);
		double so = clamp1(v[0] * tx[i] + v[1] * ty[i] + v[2] * tz[i]);
		double ai = asin(si), ao = asin(so);
		double th = 0.5 * (ai + ao), td = 0.5 * (ao - ai);
		double cd = cos(td);
		double cd2 = cd * cd < 0.5 ? 0.5 : cd * cd;
		double lp[3] = {l[0] - si * tx[i], l[1] - si * ty[i],
		                l[2] - si * tz[i]};
		double vp[3] = {v[0] - so * tx[i], v[1] - so * ty[i],
		                v[2] - so * tz[i]};
		double ln = sqrt(lp[0] * lp[0] + lp[1] * lp[1] + lp[2] * lp[2]);
		double vn = sqrt(vp[0] * vp[0] + vp[1] * vp[1] + vp[2] * vp[2]);
		double ls = 0.0, bsf = 0.0;
		if (ln > 1e-6 && vn > 1e-6) {
			double nf[3], nfn = 0.0;
			for (int k = 0; k < 3; k++) {
				nf[k] = lp[k] / ln + vp[k] / vn;
				nfn += nf[k] * nf[k];
			}
			nfn = sqrt(nfn);
			/* |l^ + v^| = 2 cos(phi/2) */
			double chalf = 0.5 * nfn;
			if (nfn > 1e-9) {
				double ca = (nf[0] * ux[i] + nf[1] * uy[i] +
				             nf[2] * uz[i]) /
				            nfn;
				double a = acos(clamp1(ca)), a2 = a * a;
				double dr = th - m->ls_shift,
				       db = th - m->bs_shift;
				double fr = schlick(m->f0, chalf * cd) / m->f0;
				ls = m->ls_amp * amp[i] * fr *
				     exp(-dr * dr * ir - a2 * iar) / cd2;
				bsf = m->bs_amp * amp[i] *
				      exp(-db * db * ib - a2 * iab) / cd2;
			}
		}
		out->light_specular[i] = (float)ls;
		for (int c = 0; c < 3; c++)
			out->body_specular[c][i] = (float)(bsf * col[c]);
	}
}

/* Plastic: GGX microfacet lobe about the bumped normal n,
 *   ls = pi F(l.h) D(n.h) G / (4 cos theta_i cos theta_o) * f0-normalised
 * with D = alpha^2 / (pi ((n.h)^2 (alpha^2 - 1) + 1)^2) and G the
 * separable Smith term; no body-colour specular (Shafer's model). */
static void eval_plastic(const struct sample *s, const double l[3],
                         const double v[3], struct sample_truth *out)
{
	const struct material *m = s->mat;
	const struct texture *t = &s->tex;
	size_t n = (size_t)out->width * (size_t)out->height;
	const float *nx = t->plane[0], *ny = t->plane[1], *nz = t->plane[2];
	double hv[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]};
	double hn = sqrt(hv[0] * hv[0] + hv[1] * hv[1] + hv[2] * hv[2]);
	if (hn < 1e-9)
		hn = 1e-9;
	for (int k = 0; k < 3; k++)
		hv[k] /= hn;
	double a2 = m->ls_width * m->ls_width;
	double fr = schlick(m->f0, l[0] * hv[0] + l[1] * hv[1] + l[2] * hv[2]);
	double ci = l[2], co = v[2];
	double denom = 4.0 * ci * co;
	for (size_t i = 0; i < n; i++) {
		double nl = nx[i] * l[0] + ny[i] * l[1] + nz[i] * l[2];
		double nv = nx[i] * v[0] + ny[i] * v[1] + nz[i] * v[2];
		double nh = nx[i] * hv[0] + ny[i] * hv[1] + nz[i] * hv[2];
		double ls = 0.0;
		if (nl > 0.0 && nv > 0.0 && nh > 0.0) {
			double q = nh * nh * (a2 - 1.0) + 1.0;
			double d = a2 / (M_PI * q * q);
			double gl = 2.0 * nl /
			            (nl + sqrt(a2 + (1.0 - a2) * nl * nl));
			double gv = 2.0 * nv /
			            (nv + sqrt(a2 + (1.0 - a2) * nv * nv));
			ls = m->ls_amp * M_PI * fr * d * gl * gv / denom;
		}
		out->light_specular[i] = (float)ls;
	}
	for (int c = 0; c < 3; c++)
		memset(out->body_specular[c], 0, n * sizeof(float));
}

static double plane_mean(const float *p, size_t n)
{
	double sum = 0.0;
	for (size_t i = 0; i < n; i++)
		sum += p[i];
	return n ? sum / (double)n : 0.0;
}

int sample_shares(struct sample *s, const struct sample_geometry *g, int width,
                  int height, double *light_spec, double *body_spec,
                  double *diffuse)
{
	if (!s || !g || !light_spec || !body_spec || !diffuse)
		return OGM_ERR_INVAL;
	struct sample_truth t;
	int err = sample_truth_init(&t, width, height);
	if (err)
		return err;
	err = sample_eval(s, g, &t);
	if (!err) {
		size_t n = (size_t)width * (size_t)height;
		double ls = 3.0 * plane_mean(t.light_specular, n);
		double ld = 3.0 * plane_mean(t.light_diffuse, n);
		double bs = 0.0, bd = 0.0;
		for (int c = 0; c < 3; c++) {
			bs += plane_mean(t.body_specular[c], n);
			bd += plane_mean(t.body_diffuse[c], n);
		}
		double tot = ls + ld + bs + bd;
		if (tot > 0.0) {
			*light_spec = ls / tot;
			*body_spec = bs / tot;
			*diffuse = (ld + bd) / tot;
		} else {
			err = OGM_ERR_RANGE;
		}
	}
	sample_truth_clear(&t);
	return err;
}

int sample_chart_patch(int x, int y, int width, int height)
{
	if (width <= 0 || height <= 0 || x < 0 || y < 0 || x >= width ||
	    y >= height)
		return -1;
	/* Cell and position inside it in units of the cell, from pixel
	 * centres; the patch is the middle 80 %. */
	double u = (x + 0.5) * OGM_COLORCHECKER_COLS / width;
	double v = (y + 0.5) * OGM_COLORCHECKER_ROWS / height;
	int col = (int)u, row = (int)v;
	double fu = u - col, fv = v - row;
	if (fu < 0.1 || fu > 0.9 || fv < 0.1 || fv > 0.9)
		return -1;
	return row * OGM_COLORCHECKER_COLS + col;
}

/* The chart: body diffuse only (sample.h). */
static void eval_chart(struct sample_truth *out)
{
	int w = out->width, h = out->height;
	double ref[OGM_COLORCHECKER_PATCHES][3];
	for (int p = 0; p < OGM_COLORCHECKER_PATCHES; p++)
		ogm_colorchecker_rec709(p, ref[p]);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			size_t i = (size_t)y * (size_t)w + (size_t)x;
			int p = sample_chart_patch(x, y, w, h);
			out->light_diffuse[i] = 0.0f;
			out->light_specular[i] = 0.0f;
			for (int c = 0; c < 3; c++) {
				out->body_diffuse[c][i] =
				        (float)(p < 0 ? SAMPLE_CHART_FRAME
				                      : ref[p][c]);
				out->body_specular[c][i] = 0.0f;
			}
		}
}

int sample_eval(struct sample *s, const struct sample_geometry *g,
                struct sample_truth *out)
{
	if (!s || !g || !out || !out->light_diffuse || out->width <= 0 ||
	    out->height <= 0)
		return OGM_ERR_INVAL;
	int w = out->width, h = out->height;
	size_t n = (size_t)w * (size_t)h;
	int err = sample_prepare(s, w, h, g->stage_deg, g->theta_c_deg,
	                         g->phi_c_deg);
	if (err)
		return err;
	const struct material *m = s->mat;
	const double *col = s->entry->color;
	enum sample_material mat = s->entry->material;

	if (mat == SAMPLE_CHART) {
		eval_chart(out);
		return OGM_OK;
	}
	/* Diffuse: direction-independent by definition. */
	if (mat == SAMPLE_WHITE) {
		for (size_t i = 0; i < n; i++)
			out->light_diffuse[i] = (float)m->light_diffuse;
		for (int c = 0; c < 3; c++) {
			memset(out->body_diffuse[c], 0, n * sizeof(float));
			memset(out->body_specular[c], 0, n * sizeof(float));
		}
		memset(out->light_specular, 0, n * sizeof(float));
		return OGM_OK;
	}
	const float *dmod = s->tex.plane[7];
	for (size_t i = 0; i < n; i++)
		out->light_diffuse[i] = (float)m->light_diffuse;
	for (int c = 0; c < 3; c++) {
		double k = m->body_diffuse * col[c];
		float *bd = out->body_diffuse[c];
		for (size_t i = 0; i < n; i++)
			bd[i] = (float)(k * dmod[i]);
	}

	double l[3], v[3];
	direction(g->theta_i_deg, g->phi_i_deg, g->stage_deg, l);
	direction(g->theta_c_deg, g->phi_c_deg, g->stage_deg, v);
	if (l[2] <= 1e-6 || v[2] <= 1e-6) {
		memset(out->light_specular, 0, n * sizeof(float));
		for (int c = 0; c < 3; c++)
			memset(out->body_specular[c], 0, n * sizeof(float));
		return OGM_OK;
	}
	if (mat == SAMPLE_PLASTIC)
		eval_plastic(s, l, v, out);
	else
		eval_fibres(s, l, v, out);
	return OGM_OK;
}

int sample_combine(struct sample *s, const struct sample_geometry *g, int width,
                   int height, const double kd[3], const double ks[3],
                   float *const out[3])
{
	if (!s || !g || !kd || !ks || !out || !out[0] || !out[1] || !out[2])
		return OGM_ERR_INVAL;
	struct sample_truth *t = &s->scratch;
	if (!t->light_diffuse || t->width != width || t->height != height) {
		sample_truth_clear(t);
		int err = sample_truth_init(t, width, height);
		if (err)
			return err;
	}
	int err = sample_eval(s, g, t);
	if (err)
		return err;
	size_t n = (size_t)width * (size_t)height;
	for (int c = 0; c < 3; c++) {
		float fd = (float)kd[c], fs = (float)ks[c];
		const float *ld = t->light_diffuse, *ls = t->light_specular;
		const float *bd = t->body_diffuse[c], *bs = t->body_specular[c];
		float *r = out[c];
		for (size_t i = 0; i < n; i++)
			r[i] = fd * (ld[i] + bd[i]) + fs * (ls[i] + bs[i]);
	}
	return OGM_OK;
}
