/* separate.h - `ogm separate IN OUT`: the four-component separation
 *
 * Implements ../shared/docs/method.md step 3-4 exactly by default (min-RGB
 * colour split; per pixel and colour part, mean + population standard
 * deviation of the channel sum over all directions as the threshold;
 * diffuse = mean over the directions below it; specular = max(0, v -
 * diffuse) above it), and the options of docs/separation.md (dichromatic
 * colour split, mean + k sd, median + k MAD). The math of every option
 * is in docs/separation.md; this header is the API.
 *
 * Memory: one pass over bands of rows of all inputs (process/separate.c);
 * bounded by mem_budget whatever the number of directions N, and refused
 * up front (OGM_ERR_RANGE) when even the smallest band does not fit.
 *
 * Nothing reaches OUT before every input has been validated: CSV and
 * headers and sizes of all files first; pixels (NaN/Inf) and the
 * manifest's SHA-256 as the bands are read, with the outputs in a
 * temporary directory next to OUT that is removed on any failure and
 * renamed to OUT at the end, so
 * OUT is either complete or absent. OUT must not exist or be empty.
 */
#ifndef OGM_SEPARATE_H
#define OGM_SEPARATE_H

#include <stddef.h>

#include "common/exr.h" // enum ogm_exr_compression

enum separate_split {
	SEPARATE_MINRGB,      /* paper: light part = min(R, G, B) */
	SEPARATE_DICHROMATIC, /* per-pixel body colour + 2-colour LSQ */
};

enum separate_threshold {
	SEPARATE_MEAN_SD,    /* mean + k * population sd (paper: k=1) */
	SEPARATE_MEDIAN_MAD, /* median + k * 1.4826 * MAD */
};

/* The method: the paper's rule and its options (split x threshold), or
 * the lower-envelope method of process/envelope.h. */
enum separate_method {
	SEPARATE_RULE,     /* split + threshold below (paper: the default) */
	SEPARATE_ENVELOPE, /* noise-aware lower envelope, docs/separation.md */
};

struct separate_opts {
	enum separate_method method;
	enum separate_split split;
	enum separate_threshold threshold;
	double k;          /* threshold multiplier (default 1; see above;
	                      envelope: ENVELOPE_K) */
	double grey_tol;   /* dichromatic: a body colour with sin^2 of its
	                       angle to grey below this is grey (1e-4) */
	double chroma_k;   /* dichromatic: the body colour is the mean of
	                      the samples with s < center + chroma_k spread
	                      (default 0: below the mean / median) */
	const char *pass;  /* capture dataset pass (NULL: "sample") */
	int threads;       /* decoder/writer threads (0: one per CPU) */
	size_t mem_budget; /* bytes for the bands in flight (0: 300 MiB) */
	int band_rows;     /* rows per band (0: as many as the budget
	                      allows); tests force small bands with it */
	int overwrite;     /* allow a non-empty OUT (replaced at the end) */
	int portable;      /* 1: the baseline kernels even where the CPU has
	                      AVX2 (the same bits; tests run both) */
	int no_verify;     /* skip checking the inputs against the capture
	                      dataset's manifest (sizes, SHA-256) */
	enum ogm_exr_compression compression; /* of the outputs (RLE) */
	/* called after each band with the rows done of all (may be NULL;
	 * the engine never prints: util/log.h's log_progress_step fits) */
	void (*progress)(void *ctx, unsigned done, unsigned total);
	void *progress_ctx;
};

/* Per-pixel result of the separation: what a pixel's N samples give. */
struct separate_pixel {
	double chroma[3];    /* dichromatic body colour, unit sum (0: grey) */
	double center[2];    /* light, body: mean (mean-sd) or median */
	double spread[2];    /* population sd, or 1.4826 MAD */
	double thr[2];       /* classification threshold per part */
	double diffuse_l;    /* light diffuse (grey, per channel) */
	double diffuse_b[3]; /* body diffuse RGB */
	double weight[3];    /* envelope: a grey specular's channel weights */
	int ndiffuse[2];     /* |D| per part (N when D was empty) */
	int empty[2];        /* D was empty (so D = all) */
};

/* Fills o with the paper's method (min-RGB, mean-sd, k = 1). */
void separate_opts_default(struct separate_opts *o);

/* Runs the separation. OGM_OK or an enum ogm_err; msg (may be NULL) gets
 * a one-line reason naming the file (and CSV line) at fault. */
int separate_run(const char *in, const char *out, const struct separate_opts *o,
                 char *msg, size_t len);

/* Colour split of one sample v (RGB) with body colour c (unit sum, or all
 * zero = grey; ignored by min-RGB): grey part *g (per channel) and body
 * part b[3]. */
void separate_split(const struct separate_opts *o, const double c[3],
                    const double v[3], double *g, double b[3]);
/* The whole per-pixel algorithm on all N samples of one pixel (rgb: N x 3
 * interleaved); work: 4N doubles of scratch. Used by the median-mad band
 * pass, `ogm analyze` (Fig. 3) and as the definition the streaming passes
 * reproduce. */
void separate_pixel(const struct separate_opts *o, const float *rgb, int n,
                    double *work, struct separate_pixel *r);

/* Option names as used on the command line and in summary.json. */
const char *separate_split_name(enum separate_split s);
const char *separate_threshold_name(enum separate_threshold t);

/* The method names of `ogm separate --method`, NULL-terminated: paper
 * (min-rgb, mean-sd), median-mad, dichromatic, dichromatic-median-mad
 * (the rule with those options) and envelope. */
extern const char *const separate_method_names[];
/* The name of the method o describes (a rule with options is named by
 * them). */
const char *separate_method_name(const struct separate_opts *o);
/* Sets o's method, split and threshold from a name and k to the method's
 * default; OGM_ERR_INVAL for an unknown name. */
int separate_method_set(struct separate_opts *o, const char *name);
/* The default k of o's method and threshold (1, 3 for median-mad,
 * ENVELOPE_K for envelope). */
double separate_default_k(const struct separate_opts *o);

#endif /* OGM_SEPARATE_H */
