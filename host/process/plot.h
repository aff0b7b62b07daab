/* plot.h - line plots, histograms and tone-mapped images as PNG (Cairo)
 *
 * The figures of `ogm analyze` and `ogm report`. All drawing and PNG
 * encoding is Cairo's; this module only lays out axes, ticks and legends.
 * Every function returns OGM_OK or OGM_ERR_IO / OGM_ERR_NOMEM /
 * OGM_ERR_INVAL.
 */
#ifndef OGM_PLOT_H
#define OGM_PLOT_H

/* One curve: n points (x[i], y[i]), drawn in rgba with line width. */
struct plot_series {
	const double *x, *y;
	int n;
	double rgba[4];
	double width;      /* line width in pixels (0: 2) */
	const char *label; /* legend text, NULL: not in the legend */
	int dashed;
	int markers; /* draw a dot at each point */
};

struct plot_axes {
	const char *title, *xlabel, *ylabel;
	int width, height;             /* image size (0: 800 x 500) */
	double xmin, xmax, ymin, ymax; /* all 0: from the data */
};

/* A line plot of ns series into PNG. */
int plot_lines(const char *png, const struct plot_axes *ax,
               const struct plot_series *s, int ns);

/* A vertical line drawn over a histogram. */
struct plot_marker {
	double x;
	double rgba[4];
	const char *label;
};

/* A histogram of nbins bars between edges[0] .. edges[nbins] with counts,
 * plus vertical markers. */
int plot_histogram(const char *png, const struct plot_axes *ax,
                   const double *edges, const int *counts, int nbins,
                   double bar_rgba[4], const struct plot_marker *m, int nm);

/* A tone-mapped image: planes r, g, b (g = b = r for grey) of w x h
 * linear values; displayed value = clamp(v / scale) with the sRGB
 * transfer curve. */
int plot_image(const char *png, const float *r, const float *g, const float *b,
               int w, int h, double scale);

/* The value below which fraction q (0..1) of the finite samples of the
 * (up to) three planes lie; for choosing a tone-mapping scale. */
double plot_quantile(const float *const *planes, int nplanes, long n, double q);

/* Releases Cairo's and fontconfig's process-wide caches (they would show
 * as leaks under LeakSanitizer). Call when no drawing is in progress;
 * both libraries re-initialize on the next use. analyze and report call
 * it when they finish. */
void plot_cleanup(void);

#endif /* OGM_PLOT_H */
