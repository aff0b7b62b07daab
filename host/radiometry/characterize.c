/* characterize.c - EMVA 1288 photon transfer measurement (characterize.h)
 *
 * Conventions from EMVA 1288 Release 4.0: mean mu_y over all pixels of the
 * two frames of a pair; temporal variance from their difference,
 * s^2_y = 1/(2N) sum (A - B)^2 - (mu_A - mu_B)^2 / 2, which the fixed
 * pattern cannot reach (it is the same in both); quantisation noise 1/12
 * DN^2. Fits are ordinary least squares lines.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
#include "radiometry/characterize.h"
#include "radiometry/fpnmap.h"

/* One run's state. */
struct run {
	const struct characterize_params *p;
	characterize_take_fn take;
	void *ctx;
	struct characterize_result *r;
	char *msg;
	size_t len;
	size_t npix; /* pixels per channel */
	unsigned ch;
	double white;       /* largest code */
	struct fpnmap *map; /* NULL: no per-pixel maps */
	float *pix;         /* per-pixel means of the last spatial() */
};

void characterize_params_default(struct characterize_params *p)
{
	p->points = 40;
	p->refine = 12;
	p->dark_points = 8;
	p->dark_max_s = 10.0;
	p->t_start_s = 1e-4;
	p->t_limit_s = 30.0;
	p->fpn_frames = 16;
}

/* A frame of exposure t; the first one fixes the size. *t_used is the
 * exposure the camera reports, where it reports one. */
static int take_frame(struct run *u, double t, int dark,
                      struct camera_frame *fr, double *t_used)
{
	struct characterize_result *r = u->r;
	memset(fr, 0, sizeof(*fr));
	int err = u->take(u->ctx, t, dark, r->frames++, fr, u->msg, u->len);
	if (err)
		return err;
	if (!r->width) {
		if (!fr->data || (fr->channels != 1 && fr->channels != 3) ||
		    !fr->width || !fr->height || fr->bit_depth < 8 ||
		    fr->bit_depth > 16) {
			camera_frame_clear(fr);
			return ogm_errmsg_set(u->msg, u->len, OGM_ERR_INVAL,
			                      "characterize: the camera's "
			                      "frame is empty or of an "
			                      "unsupported layout");
		}
		r->width = fr->width;
		r->height = fr->height;
		r->channels = u->ch = fr->channels;
		r->bit_depth = fr->bit_depth;
		u->npix = (size_t)fr->width * fr->height;
		u->white = (double)((1u << fr->bit_depth) - 1u);
	} else if (!fr->data || fr->width != r->width ||
	           fr->height != r->height || fr->channels != u->ch) {
		camera_frame_clear(fr);
		return ogm_errmsg_set(u->msg, u->len, OGM_ERR_INVAL,
		                      "characterize: the frame size changed "
		                      "during the run");
	}
	if (t_used)
		*t_used = fr->exposure_us ? fr->exposure_us / 1e6 : t;
	return OGM_OK;
}

/* Mean and temporal variance per channel from a pair at t. */
static int pair(struct run *u, double t, int dark, double mean[3],
                double var[3], double *t_used)
{
	struct camera_frame a, b;
	int err = take_frame(u, t, dark, &a, t_used);
	if (err)
		return err;
	err = take_frame(u, t, dark, &b, NULL);
	if (err) {
		camera_frame_clear(&a);
		return err;
	}
	for (unsigned c = 0; c < u->ch; c++) {
		double sa = 0, sb = 0, sd = 0;
		for (size_t i = 0; i < u->npix; i++) {
			double x = a.data[i * u->ch + c],
			       y = b.data[i * u->ch + c];
			sa += x;
			sb += y;
			sd += (x - y) * (x - y);
		}
		double n = (double)u->npix, ma = sa / n, mb = sb / n;
		mean[c] = 0.5 * (ma + mb);
		var[c] = sd / (2 * n) - 0.5 * (ma - mb) * (ma - mb);
	}
	camera_frame_clear(&a);
	camera_frame_clear(&b);
	return OGM_OK;
}

/* A light pair and a dark pair at t. */
static int point(struct run *u, double t, struct characterize_point *pt)
{
	int err = pair(u, t, 0, pt->mean, pt->var, &pt->t);
	if (!err)
		err = pair(u, pt->t, 1, pt->dmean, pt->dvar, NULL);
	return err;
}

/* Weighted least-squares line y = a + b x over the points with use[i]
 * (w NULL: all weights 1). */
static int linfit_w(const double *x, const double *y, const double *w,
                    const int *use, size_t n, double *a, double *b)
{
	double sx = 0, sy = 0, sxx = 0, sxy = 0, m = 0;
	for (size_t i = 0; i < n; i++) {
		if (use && !use[i])
			continue;
		double wi = w ? w[i] : 1;
		sx += wi * x[i];
		sy += wi * y[i];
		sxx += wi * x[i] * x[i];
		sxy += wi * x[i] * y[i];
		m += wi;
	}
	double d = m * sxx - sx * sx;
	if (!(m > 0) || !(fabs(d) > 0))
		return -1;
	*b = (m * sxy - sx * sy) / d;
	*a = (sy - *b * sx) / m;
	return 0;
}

/* The longest exposure the light series needs: meter from t_start by
 * doubling until the weakest channel has a fifth of the range, then
 * extrapolate every channel's saturation time. */
static int meter(struct run *u, double *t_end)
{
	const struct characterize_params *p = u->p;
	double black[3], dv[3], t = p->t_start_s;
	int err = pair(u, t, 1, black, dv, NULL);
	if (err)
		return err;
	for (; t <= p->t_limit_s; t *= 2) {
		double m[3], v[3], tu, lo = INFINITY, tsat = 0;
		if ((err = pair(u, t, 0, m, v, &tu)))
			return err;
		for (unsigned c = 0; c < u->ch; c++) {
			double range = u->white - black[c], s = m[c] - black[c];
			if (s / range < lo)
				lo = s / range;
			if (s > 0 && range * tu / s > tsat)
				tsat = range * tu / s;
		}
		if (lo >= 0.2) {
			*t_end = 1.2 * tsat;
			if (*t_end > p->t_limit_s)
				*t_end = p->t_limit_s;
			return OGM_OK;
		}
	}
	return ogm_errmsg_set(u->msg, u->len, OGM_ERR_RANGE,
	                      "characterize: the target does not reach a "
	                      "fifth of the camera's range in %g s: more "
	                      "light, or a longer --max-exposure",
	                      p->t_limit_s);
}

static int cmp_t(const void *a, const void *b)
{
	double x = ((const struct characterize_point *)a)->t,
	       y = ((const struct characterize_point *)b)->t;
	return (x > y) - (x < y);
}

/* Index of the light point of largest temporal variance in channel c. */
static int linfit(const double *x, const double *y, const int *use, size_t n,
                  double *a, double *b)
{
	size_t m = 0;
	for (size_t i = 0; i < n; i++)
		m += !use || use[i];
	return m < 2 ? -1 : linfit_w(x, y, NULL, use, n, a, b);
}

static unsigned var_peak(const struct characterize_result *r, unsigned c)
{
	unsigned best = 0;
	for (unsigned i = 1; i < r->nlight; i++)
		if (r->light[i].var[c] - r->light[i].dvar[c] >
		    r->light[best].var[c] - r->light[best].dvar[c])
			best = i;
	return best;
}

/* The light series, then finer points around each channel's peak. */
static int light_series(struct run *u, double t_end)
{
	const struct characterize_params *p = u->p;
	struct characterize_result *r = u->r;
	int err;
	for (unsigned k = 1; k <= p->points; k++)
		if ((err = point(u, t_end * k / p->points,
		                 &r->light[r->nlight++])))
			return err;
	for (unsigned c = 0; c < u->ch && p->refine; c++) {
		double tp = r->light[var_peak(r, c)].t,
		       step = t_end / p->points;
		for (unsigned k = 0; k < p->refine; k++) {
			if (r->nlight == CHARACTERIZE_MAX_POINTS)
				break;
			double t = tp - step + 2 * step * (k + 0.5) / p->refine;
			if ((err = point(u, t, &r->light[r->nlight++])))
				return err;
		}
	}
	qsort(r->light, r->nlight, sizeof(r->light[0]), cmp_t);
	return OGM_OK;
}

static int dark_series(struct run *u)
{
	const struct characterize_params *p = u->p;
	struct characterize_result *r = u->r;
	for (unsigned k = 1; k <= p->dark_points; k++) {
		struct characterize_point *d = &r->dark[r->ndark++];
		int err = pair(u, p->dark_max_s * k / p->dark_points, 1,
		               d->dmean, d->dvar, &d->t);
		if (err)
			return err;
	}
	return OGM_OK;
}

/* Spatial variance per channel of the mean of n frames at t, less the
 * temporal noise left in it (the mean per-pixel sample variance / n). */
static int spatial(struct run *u, double t, int dark, double sv[3])
{
	unsigned n = u->p->fpn_frames;
	size_t m = u->npix * u->ch;
	double *s = calloc(2 * m, sizeof(double));
	if (!s)
		return OGM_ERR_NOMEM;
	int err = OGM_OK;
	for (unsigned k = 0; k < n && !err; k++) {
		struct camera_frame fr;
		if ((err = take_frame(u, t, dark, &fr, NULL)))
			break;
		for (size_t i = 0; i < m; i++) {
			s[i] += fr.data[i];
			s[m + i] += (double)fr.data[i] * fr.data[i];
		}
		camera_frame_clear(&fr);
	}
	for (unsigned c = 0; c < u->ch && !err; c++) {
		double sm = 0, smm = 0, st = 0;
		for (size_t i = 0; i < u->npix; i++) {
			double mu = s[i * u->ch + c] / n;
			sm += mu;
			smm += mu * mu;
			st += (s[m + i * u->ch + c] - n * mu * mu) / (n - 1);
		}
		double np = (double)u->npix, mean = sm / np;
		sv[c] = (smm / np - mean * mean) * np / (np - 1) - st / np / n;
	}
	for (size_t i = 0; u->pix && !err && i < m; i++)
		u->pix[i] = (float)(s[i] / n);
	free(s);
	return err;
}

/* Black level, dark current and dark noise of channel c from every dark
 * pair of the run (the light series' and the dark series'). */
static void dark_fit(const struct characterize_result *r, unsigned c,
                     double *black, double *slope, double *var0)
{
	double t[2 * CHARACTERIZE_MAX_POINTS], m[2 * CHARACTERIZE_MAX_POINTS],
	        v[2 * CHARACTERIZE_MAX_POINTS];
	size_t n = 0;
	for (unsigned i = 0; i < r->nlight; i++, n++) {
		t[n] = r->light[i].t;
		m[n] = r->light[i].dmean[c];
		v[n] = r->light[i].dvar[c];
	}
	for (unsigned i = 0; i < r->ndark; i++, n++) {
		t[n] = r->dark[i].t;
		m[n] = r->dark[i].dmean[c];
		v[n] = r->dark[i].dvar[c];
	}
	double b;
	if (linfit(t, m, NULL, n, black, slope))
		*black = *slope = 0;
	if (linfit(t, v, NULL, n, var0, &b))
		*var0 = 0;
}

/* Everything of channel c that the series give (characterize.h). */
static int analyze_channel(struct run *u, unsigned c)
{
	struct characterize_result *r = u->r;
	struct characterize_channel *h = &r->ch[c];
	size_t n = r->nlight;
	double x[CHARACTERIZE_MAX_POINTS], y[CHARACTERIZE_MAX_POINTS],
	        t[CHARACTERIZE_MAX_POINTS];
	int use[CHARACTERIZE_MAX_POINTS];
	unsigned pk = var_peak(r, c);
	double a, k, slope, var0;

	for (size_t i = 0; i < n; i++) {
		x[i] = r->light[i].mean[c] - r->light[i].dmean[c];
		y[i] = r->light[i].var[c] - r->light[i].dvar[c];
		t[i] = r->light[i].t;
	}
	double sat_sig = x[pk], wt[CHARACTERIZE_MAX_POINTS];
	/* A variance estimate's error is proportional to the variance: weigh
	 * each point by 1 / var^2, or the few points near 70 % decide the
	 * slope alone. */
	for (size_t i = 0; i < n; i++) {
		double v = r->light[i].var[c];
		use[i] = i < pk && x[i] > 0 && x[i] <= 0.7 * sat_sig;
		wt[i] = v > 0 ? 1 / (v * v) : 0;
	}
	if (pk < 3 || linfit_w(x, y, wt, use, n, &a, &k) || !(k > 0))
		return ogm_errmsg_set(u->msg, u->len, OGM_ERR_RANGE,
		                      "characterize: channel %u: too few "
		                      "points below saturation for the photon "
		                      "transfer fit",
		                      c);
	h->k_dn_per_e = k;
	h->sat_dn = r->light[pk].mean[c];
	h->sat_e = sat_sig / k;
	double top = 0;
	for (size_t i = pk; i < n; i++)
		top = x[i] > top ? x[i] : top;
	h->full_well_e = top / k;
	dark_fit(r, c, &h->black_dn, &slope, &var0);
	h->dark_current_e_s = slope / k;
	h->read_noise_e = var0 > 1.0 / 12 ? sqrt(var0 - 1.0 / 12) / k : 0;
	h->snr_max = sqrt(h->sat_e);
	h->dynamic_range_db = h->read_noise_e > 0
	                              ? 20 * log10(h->sat_e / h->read_noise_e)
	                              : 0;
	/* Linearity between 5 % and 95 % of saturation. */
	for (size_t i = 0; i < n; i++)
		use[i] = i < pk && x[i] >= 0.05 * sat_sig &&
		         x[i] <= 0.95 * sat_sig;
	double b, dmin = INFINITY, dmax = -INFINITY;
	if (linfit(t, x, use, n, &a, &b) || !(b > 0))
		return ogm_errmsg_set(u->msg, u->len, OGM_ERR_RANGE,
		                      "characterize: channel %u: no linear "
		                      "range",
		                      c);
	for (size_t i = 0; i < n; i++) {
		if (!use[i])
			continue;
		double f = a + b * t[i], d = 100 * (x[i] - f) / f;
		dmin = d < dmin ? d : dmin;
		dmax = d > dmax ? d : dmax;
	}
	h->linearity_pct = (dmax - dmin) / 2;
	h->rate_e_s = b / k;
	return OGM_OK;
}

/* The per-pixel maps (fpnmap.h) of channel c from the light means at t
 * (u->pix) and the dark means at td (u->map->dark so far). */
static void map_gain(struct run *u, unsigned c, double t, double td)
{
	const struct characterize_channel *h = &u->r->ch[c];
	double dc = h->dark_current_e_s * h->k_dn_per_e, sum = 0;
	float *g = u->map->gain;
	/* the dark at t from the one at td: the dark current's difference */
	for (size_t i = 0; i < u->npix; i++) {
		size_t k = i * u->ch + c;
		g[k] = (float)(u->pix[k] - u->map->dark[k] - dc * (t - td));
		sum += g[k];
	}
	double mean = sum / (double)u->npix;
	for (size_t i = 0; i < u->npix && mean > 0; i++)
		g[i * u->ch + c] = (float)(g[i * u->ch + c] / mean);
}

/* The dark map at t = 0 from the dark means at td, once K and the dark
 * current are known. */
static void map_dark(struct run *u, double td)
{
	for (unsigned c = 0; c < u->ch; c++) {
		const struct characterize_channel *h = &u->r->ch[c];
		double dc = h->dark_current_e_s * h->k_dn_per_e;
		u->map->dark_current_dn_s[c] = dc > 0 ? dc : 0;
		for (size_t i = 0; i < u->npix; i++)
			u->map->dark[i * u->ch + c] -= (float)(dc * td);
	}
}

/* DSNU and PRNU (characterize.h) at each channel's 50 % exposure, and
 * with u->map the per-pixel maps from the same frames. */
static int nonuniformity(struct run *u)
{
	struct characterize_result *r = u->r;
	double t50[3], tmax = 0, sd[3], sl[3];
	for (unsigned c = 0; c < u->ch; c++) {
		const struct characterize_channel *h = &r->ch[c];
		t50[c] = 0.5 * h->sat_e / h->rate_e_s;
		tmax = t50[c] > tmax ? t50[c] : tmax;
	}
	int err = spatial(u, tmax, 1, sd);
	if (!err && u->map)
		memcpy(u->map->dark, u->pix, u->npix * u->ch * sizeof(float));
	for (unsigned c = 0; c < u->ch && !err; c++) {
		/* One light set per distinct exposure: channels within 2 %
		 * share it. */
		int same = -1;
		for (unsigned e = 0; e < c; e++)
			if (fabs(t50[e] / t50[c] - 1) < 0.02)
				same = (int)e;
		double v[3];
		if (same >= 0)
			continue;
		if ((err = spatial(u, t50[c], 0, v)))
			break;
		for (unsigned e = c; e < u->ch; e++)
			if (e == c || fabs(t50[e] / t50[c] - 1) < 0.02) {
				sl[e] = v[e];
				if (u->map)
					map_gain(u, e, t50[c], tmax);
			}
	}
	if (!err && u->map)
		map_dark(u, tmax);
	for (unsigned c = 0; c < u->ch && !err; c++) {
		struct characterize_channel *h = &r->ch[c];
		double sig = h->rate_e_s * t50[c] * h->k_dn_per_e;
		h->dsnu_e = sd[c] > 0 ? sqrt(sd[c]) / h->k_dn_per_e : 0;
		h->prnu_pct =
		        sl[c] > sd[c] ? 100 * sqrt(sl[c] - sd[c]) / sig : 0;
	}
	return err;
}

int characterize_run(const struct characterize_params *p,
                     characterize_take_fn take, void *ctx,
                     struct characterize_result *r, char *msg, size_t len)
{
	return characterize_run_maps(p, take, ctx, r, NULL, msg, len);
}

int characterize_run_maps(const struct characterize_params *p,
                          characterize_take_fn take, void *ctx,
                          struct characterize_result *r, struct fpnmap *map,
                          char *msg, size_t len)
{
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (map)
		memset(map, 0, sizeof(*map));
	if (!p || !take || !r || p->points < 8 || p->fpn_frames < 2 ||
	    p->points + 3 * p->refine > CHARACTERIZE_MAX_POINTS ||
	    p->dark_points < 2 || p->dark_points > CHARACTERIZE_MAX_POINTS ||
	    !(p->dark_max_s > 0) || !(p->t_start_s > 0) ||
	    !(p->t_limit_s > p->t_start_s))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "characterize: bad parameters (at least "
		                      "8 points and 2 dark points, %d in all)",
		                      CHARACTERIZE_MAX_POINTS);
	memset(r, 0, sizeof(*r));
	struct run u = {.p = p,
	                .take = take,
	                .ctx = ctx,
	                .r = r,
	                .msg = msg,
	                .len = len};
	double t_end = 0;
	int err = meter(&u, &t_end);
	if (!err)
		err = light_series(&u, t_end);
	if (!err)
		err = dark_series(&u);
	for (unsigned c = 0; c < u.ch && !err; c++)
		err = analyze_channel(&u, c);
	if (!err && map) {
		err = fpnmap_alloc(map, r->width, r->height, r->channels);
		u.pix = err ? NULL : malloc(u.npix * u.ch * sizeof(float));
		err = err ? err : u.pix ? OGM_OK : OGM_ERR_NOMEM;
		u.map = map;
		map->frames = p->fpn_frames;
	}
	if (!err)
		err = nonuniformity(&u);
	free(u.pix);
	if (err && map)
		fpnmap_clear(map);
	return err;
}
