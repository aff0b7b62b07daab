/* plot.c - figures with Cairo (see plot.h) */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cairo.h>
#include <fontconfig/fontconfig.h>

#include "ogm_err.h"
#include "process/plot.h"

#define ML 80 /* margins: left, right, top, bottom */
#define MR 24
#define MT 44
#define MB 56

struct frame {
	cairo_surface_t *sf;
	cairo_t *cr;
	int w, h;
	double x0, x1, y0, y1; /* data range */
};

static double px_x(const struct frame *f, double x)
{
	return ML + (x - f->x0) / (f->x1 - f->x0) * (f->w - ML - MR);
}

static double px_y(const struct frame *f, double y)
{
	return f->h - MB - (y - f->y0) / (f->y1 - f->y0) * (f->h - MT - MB);
}

/* A "nice" tick step for a range, about 5-8 ticks. */
static double nice_step(double range)
{
	double raw = range / 6, mag = pow(10, floor(log10(raw))), r = raw / mag;
	return (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag;
}

static void text(cairo_t *cr, double x, double y, const char *s, double ax,
                 double ay)
{
	cairo_text_extents_t e;
	cairo_text_extents(cr, s, &e);
	cairo_move_to(cr, x - ax * e.width - e.x_bearing,
	              y - ay * e.height - e.y_bearing);
	cairo_show_text(cr, s);
}

static int frame_begin(struct frame *f, const struct plot_axes *ax, double x0,
                       double x1, double y0, double y1)
{
	f->w = ax->width > 0 ? ax->width : 800;
	f->h = ax->height > 0 ? ax->height : 500;
	if (ax->xmin != 0 || ax->xmax != 0) {
		x0 = ax->xmin;
		x1 = ax->xmax;
	}
	if (ax->ymin != 0 || ax->ymax != 0) {
		y0 = ax->ymin;
		y1 = ax->ymax;
	}
	if (!(x1 > x0)) {
		x0 -= 0.5;
		x1 = x0 + 1;
	}
	if (!(y1 > y0)) {
		y1 = y0 + (fabs(y0) > 0 ? fabs(y0) : 1);
	}
	f->x0 = x0;
	f->x1 = x1;
	f->y0 = y0;
	f->y1 = y1;
	f->sf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, f->w, f->h);
	if (cairo_surface_status(f->sf) != CAIRO_STATUS_SUCCESS)
		return OGM_ERR_NOMEM;
	f->cr = cairo_create(f->sf);
	cairo_set_source_rgb(f->cr, 1, 1, 1);
	cairo_paint(f->cr);
	cairo_select_font_face(f->cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
	                       CAIRO_FONT_WEIGHT_NORMAL);
	return OGM_OK;
}

static void frame_axes(struct frame *f, const struct plot_axes *ax)
{
	cairo_t *cr = f->cr;
	char buf[32];
	double st;

	cairo_set_line_width(cr, 1);
	/* grid and ticks */
	cairo_set_font_size(cr, 12);
	st = nice_step(f->x1 - f->x0);
	for (double t = ceil(f->x0 / st) * st; t <= f->x1 + 1e-9 * st;
	     t += st) {
		double x = px_x(f, t);
		cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
		cairo_move_to(cr, x, MT);
		cairo_line_to(cr, x, f->h - MB);
		cairo_stroke(cr);
		cairo_set_source_rgb(cr, 0, 0, 0);
		snprintf(buf, sizeof(buf), "%g", fabs(t) < 1e-12 * st ? 0 : t);
		text(cr, x, f->h - MB + 6, buf, 0.5, 0);
	}
	st = nice_step(f->y1 - f->y0);
	for (double t = ceil(f->y0 / st) * st; t <= f->y1 + 1e-9 * st;
	     t += st) {
		double y = px_y(f, t);
		cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
		cairo_move_to(cr, ML, y);
		cairo_line_to(cr, f->w - MR, y);
		cairo_stroke(cr);
		cairo_set_source_rgb(cr, 0, 0, 0);
		snprintf(buf, sizeof(buf), "%g", fabs(t) < 1e-12 * st ? 0 : t);
		text(cr, ML - 6, y, buf, 1, 0.5);
	}
	cairo_set_source_rgb(cr, 0, 0, 0);
	cairo_rectangle(cr, ML, MT, f->w - ML - MR, f->h - MT - MB);
	cairo_stroke(cr);
	cairo_set_font_size(cr, 14);
	if (ax->xlabel)
		text(cr, ML + (f->w - ML - MR) / 2.0, f->h - 22, ax->xlabel,
		     0.5, 0);
	if (ax->ylabel) {
		cairo_save(cr);
		cairo_translate(cr, 18, MT + (f->h - MT - MB) / 2.0);
		cairo_rotate(cr, -M_PI / 2);
		text(cr, 0, 0, ax->ylabel, 0.5, 0.5);
		cairo_restore(cr);
	}
	cairo_set_font_size(cr, 16);
	if (ax->title)
		text(cr, f->w / 2.0, 12, ax->title, 0.5, 0);
}

static int frame_end(struct frame *f, const char *png)
{
	cairo_status_t st;

	cairo_surface_flush(f->sf);
	st = cairo_surface_write_to_png(f->sf, png);
	cairo_destroy(f->cr);
	cairo_surface_destroy(f->sf);
	return st == CAIRO_STATUS_SUCCESS ? OGM_OK : OGM_ERR_IO;
}

static void legend(struct frame *f, const char *const *labels,
                   const double (*rgba)[4], const int *dashed, int n)
{
	cairo_t *cr = f->cr;
	double x = f->w - MR - 220, y = MT + 12;
	int shown = 0;

	for (int i = 0; i < n; i++)
		shown += labels[i] != NULL;
	if (!shown)
		return;
	cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
	cairo_rectangle(cr, x - 8, y - 10, 220, 20.0 * shown + 4);
	cairo_fill(cr);
	cairo_set_font_size(cr, 12);
	for (int i = 0; i < n; i++) {
		static const double dash[] = {6, 4};
		if (!labels[i])
			continue;
		cairo_set_source_rgba(cr, rgba[i][0], rgba[i][1], rgba[i][2],
		                      rgba[i][3] > 0 ? fmax(rgba[i][3], 0.8)
		                                     : 1);
		cairo_set_line_width(cr, 2.5);
		cairo_set_dash(cr, dash, dashed[i] ? 2 : 0, 0);
		cairo_move_to(cr, x, y);
		cairo_line_to(cr, x + 28, y);
		cairo_stroke(cr);
		cairo_set_dash(cr, NULL, 0, 0);
		cairo_set_source_rgb(cr, 0, 0, 0);
		text(cr, x + 36, y, labels[i], 0, 0.5);
		y += 20;
	}
}

int plot_lines(const char *png, const struct plot_axes *ax,
               const struct plot_series *s, int ns)
{
	double x0 = INFINITY, x1 = -INFINITY, y0 = 0, y1 = -INFINITY;
	struct frame f;
	const char **labels;
	double(*colors)[4];
	int *dashed, err;

	for (int i = 0; i < ns; i++)
		for (int k = 0; k < s[i].n; k++) {
			if (!isfinite(s[i].x[k]) || !isfinite(s[i].y[k]))
				continue;
			x0 = fmin(x0, s[i].x[k]);
			x1 = fmax(x1, s[i].x[k]);
			y0 = fmin(y0, s[i].y[k]);
			y1 = fmax(y1, s[i].y[k]);
		}
	if (!isfinite(x0)) {
		x0 = 0;
		x1 = 1;
		y1 = 1;
	}
	y1 += 0.05 * (y1 - y0);
	if ((err = frame_begin(&f, ax, x0, x1, y0, y1)))
		return err;
	frame_axes(&f, ax);
	cairo_save(f.cr);
	cairo_rectangle(f.cr, ML, MT, f.w - ML - MR, f.h - MT - MB);
	cairo_clip(f.cr);
	for (int i = 0; i < ns; i++) {
		static const double dash[] = {6, 4};
		int pen = 0;
		cairo_set_source_rgba(f.cr, s[i].rgba[0], s[i].rgba[1],
		                      s[i].rgba[2],
		                      s[i].rgba[3] > 0 ? s[i].rgba[3] : 1);
		cairo_set_line_width(f.cr, s[i].width > 0 ? s[i].width : 2);
		cairo_set_dash(f.cr, dash, s[i].dashed ? 2 : 0, 0);
		for (int k = 0; k < s[i].n; k++) {
			if (!isfinite(s[i].x[k]) || !isfinite(s[i].y[k])) {
				pen = 0;
				continue;
			}
			if (pen)
				cairo_line_to(f.cr, px_x(&f, s[i].x[k]),
				              px_y(&f, s[i].y[k]));
			else
				cairo_move_to(f.cr, px_x(&f, s[i].x[k]),
				              px_y(&f, s[i].y[k]));
			pen = 1;
		}
		cairo_stroke(f.cr);
		cairo_set_dash(f.cr, NULL, 0, 0);
		if (s[i].markers)
			for (int k = 0; k < s[i].n; k++) {
				if (!isfinite(s[i].x[k]) ||
				    !isfinite(s[i].y[k]))
					continue;
				cairo_arc(f.cr, px_x(&f, s[i].x[k]),
				          px_y(&f, s[i].y[k]), 3, 0, 2 * M_PI);
				cairo_fill(f.cr);
			}
	}
	cairo_restore(f.cr);
	labels = calloc((size_t)(ns ? ns : 1), sizeof(*labels));
	colors = calloc((size_t)(ns ? ns : 1), sizeof(*colors));
	dashed = calloc((size_t)(ns ? ns : 1), sizeof(*dashed));
	if (labels && colors && dashed) {
		for (int i = 0; i < ns; i++) {
			labels[i] = s[i].label;
			memcpy(colors[i], s[i].rgba, sizeof(colors[i]));
			dashed[i] = s[i].dashed;
		}
		legend(&f, labels, (const double(*)[4])colors, dashed, ns);
	}
	free(labels);
	free(colors);
	free(dashed);
	return frame_end(&f, png);
}

int plot_histogram(const char *png, const struct plot_axes *ax,
                   const double *edges, const int *counts, int nbins,
                   double bar_rgba[4], const struct plot_marker *m, int nm)
{
	double ymax = 1, x0, x1;
	struct frame f;
	const char **labels;
	double(*colors)[4];
	int *dashed, err;

	if (nbins < 1)
		return OGM_ERR_INVAL;
	for (int i = 0; i < nbins; i++)
		ymax = fmax(ymax, counts[i]);
	x0 = edges[0];
	x1 = edges[nbins];
	for (int i = 0; i < nm; i++)
		if (isfinite(m[i].x)) {
			x0 = fmin(x0, m[i].x);
			x1 = fmax(x1, m[i].x);
		}
	if ((err = frame_begin(&f, ax, x0, x1, 0, ymax * 1.08)))
		return err;
	frame_axes(&f, ax);
	cairo_set_source_rgba(f.cr, bar_rgba[0], bar_rgba[1], bar_rgba[2],
	                      bar_rgba[3] > 0 ? bar_rgba[3] : 1);
	for (int i = 0; i < nbins; i++) {
		double a = px_x(&f, edges[i]), b = px_x(&f, edges[i + 1]);
		double top = px_y(&f, counts[i]), base = px_y(&f, 0);
		cairo_rectangle(f.cr, a + 0.5, top, fmax(b - a - 1, 1),
		                base - top);
	}
	cairo_fill(f.cr);
	for (int i = 0; i < nm; i++) {
		static const double dash[] = {6, 4};
		if (!isfinite(m[i].x))
			continue;
		cairo_set_source_rgba(f.cr, m[i].rgba[0], m[i].rgba[1],
		                      m[i].rgba[2], 1);
		cairo_set_line_width(f.cr, 2.5);
		cairo_set_dash(f.cr, dash, i % 2 ? 2 : 0, 0);
		cairo_move_to(f.cr, px_x(&f, m[i].x), MT);
		cairo_line_to(f.cr, px_x(&f, m[i].x), f.h - MB);
		cairo_stroke(f.cr);
		cairo_set_dash(f.cr, NULL, 0, 0);
	}
	labels = calloc((size_t)(nm ? nm : 1), sizeof(*labels));
	colors = calloc((size_t)(nm ? nm : 1), sizeof(*colors));
	dashed = calloc((size_t)(nm ? nm : 1), sizeof(*dashed));
	if (labels && colors && dashed) {
		for (int i = 0; i < nm; i++) {
			labels[i] = m[i].label;
			memcpy(colors[i], m[i].rgba, sizeof(colors[i]));
			dashed[i] = i % 2;
		}
		legend(&f, labels, (const double(*)[4])colors, dashed, nm);
	}
	free(labels);
	free(colors);
	free(dashed);
	return frame_end(&f, png);
}

static uint32_t srgb8(double v)
{
	if (!(v > 0))
		return 0;
	if (v >= 1)
		return 255;
	v = v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1 / 2.4) - 0.055;
	return (uint32_t)lround(v * 255);
}

int plot_image(const char *png, const float *r, const float *g, const float *b,
               int w, int h, double scale)
{
	cairo_surface_t *sf;
	unsigned char *data;
	int stride;
	cairo_status_t st;

	if (w <= 0 || h <= 0 || !(scale > 0))
		return OGM_ERR_INVAL;
	sf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
	if (cairo_surface_status(sf) != CAIRO_STATUS_SUCCESS)
		return OGM_ERR_NOMEM;
	cairo_surface_flush(sf);
	data = cairo_image_surface_get_data(sf);
	stride = cairo_image_surface_get_stride(sf);
	for (int y = 0; y < h; y++) {
		uint32_t *row = (uint32_t *)(void *)(data + (size_t)y * stride);
		for (int x = 0; x < w; x++) {
			size_t i = (size_t)y * (size_t)w + (size_t)x;
			double vr = r[i] / scale, vg = (g ? g : r)[i] / scale,
			       vb = (b ? b : r)[i] / scale;
			row[x] = srgb8(vr) << 16 | srgb8(vg) << 8 | srgb8(vb);
		}
	}
	cairo_surface_mark_dirty(sf);
	st = cairo_surface_write_to_png(sf, png);
	cairo_surface_destroy(sf);
	return st == CAIRO_STATUS_SUCCESS ? OGM_OK : OGM_ERR_IO;
}

static int cmp_float(const void *a, const void *b)
{
	float x = *(const float *)a, y = *(const float *)b;
	return x < y ? -1 : x > y;
}

double plot_quantile(const float *const *planes, int nplanes, long n, double q)
{
	/* on a subsample of at most 65536 values: enough for a display
	 * scale, and bounded time */
	long step = n * nplanes > 65536 ? n * nplanes / 65536 : 1, m = 0;
	float *v = malloc((size_t)(n * nplanes / step + 1) * sizeof(float));
	double r;

	if (!v)
		return 1;
	for (long i = 0; i < n * nplanes; i += step) {
		float x = planes[i % nplanes][i / nplanes];
		if (isfinite(x))
			v[m++] = x;
	}
	if (!m) {
		free(v);
		return 1;
	}
	qsort(v, (size_t)m, sizeof(float), cmp_float);
	r = v[(long)fmin((double)(m - 1), floor(q * (double)m))];
	free(v);
	return r;
}

void plot_cleanup(void)
{
	/* cairo's font cache holds fontconfig patterns: drop it first */
	cairo_debug_reset_static_data();
	FcFini();
}
