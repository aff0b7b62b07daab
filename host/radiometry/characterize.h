/* characterize.h - EMVA 1288 (Release 4.0, linear model) photon transfer
 *
 * The camera looks at a uniformly lit flat target (the white plate at one
 * fixed light direction, or a diffuser) whose irradiance does not change;
 * the exposure time is the variable, as EMVA 1288 allows. Per channel:
 *  - a dark series (shutter closed) up to dark_max_s: the mean dark signal
 *    against time gives the black level (intercept) and the dark current
 *    (slope / K); the temporal dark variance against time gives the
 *    temporal dark noise at t = 0 (less quantisation noise 1/12 DN^2);
 *  - a light series of `points` exposures from near 0 to beyond
 *    saturation, two frames each and two dark frames at the same time:
 *    temporal variance from the difference of the two frames (EMVA eq.
 *    for s^2_y), the photon transfer curve var - var_dark against
 *    mean - mean_dark whose slope up to 70 % of saturation is the system
 *    gain K (DN/e-); saturation is the point of largest temporal variance
 *    (EMVA 4.0), refined with a finer series around it, and the full
 *    well the plateau of the mean beyond it; linearity error
 *    from a straight-line fit of mean - mean_dark against exposure between
 *    5 % and 95 % of saturation; SNR per point;
 *  - spatial non-uniformity from fpn_frames averaged frames at 50 % of
 *    saturation and in the dark: DSNU (e-) and PRNU (%), the temporal
 *    noise left in the average removed (without EMVA's high-pass split of
 *    the total into its parts).
 * characterize_run_maps also keeps those averages per pixel: the dark-
 * offset and PRNU gain maps of fpnmap.h.
 * Frames come from a caller's source (the rig through the camera, or a
 * simulation in the tests), so this module takes no frames itself.
 */
#ifndef OGM_CHARACTERIZE_H
#define OGM_CHARACTERIZE_H

#include <stddef.h>
#include <stdint.h>

#include "camera/camera.h" // struct camera_frame

struct fpnmap;

#define CHARACTERIZE_MAX_POINTS 128

/* Takes one frame of exposure_s, shutter closed (dark 1) or open; index
 * numbers the frames of the run (a simulator seeds noise by it). OGM_OK
 * or an error with its reason in msg. */
typedef int (*characterize_take_fn)(void *ctx, double exposure_s, int dark,
                                    uint32_t index, struct camera_frame *fr,
                                    char *msg, size_t len);

struct characterize_params {
	unsigned points;      /* light series exposures; default 40 */
	unsigned refine;      /* extra exposures around saturation; 12 */
	unsigned dark_points; /* dark series exposures; default 8 */
	double dark_max_s;    /* longest dark exposure, s; default 10 */
	double t_start_s;     /* metering starts here, s; default 1e-4 */
	double t_limit_s;     /* longest exposure allowed, s; default 30 */
	unsigned fpn_frames;  /* frames averaged for DSNU/PRNU; default 16 */
};

/* One point of a series, per channel. */
struct characterize_point {
	double t;        /* exposure, s */
	double mean[3];  /* mean light signal, DN */
	double var[3];   /* temporal variance, DN^2 */
	double dmean[3]; /* mean dark at t, DN */
	double dvar[3];  /* temporal dark variance, DN^2 */
};

struct characterize_channel {
	double k_dn_per_e;       /* system gain K */
	double read_noise_e;     /* temporal dark noise at t = 0, e- */
	double dark_current_e_s; /* e-/s */
	double black_dn;         /* mean dark at t = 0, DN */
	double sat_e;            /* saturation capacity (EMVA 4.0: the mean
	                            signal at the largest temporal variance),
	                            e- */
	double full_well_e;      /* the plateau the mean signal reaches when
	                            every pixel has clipped, e-: the pixel's
	                            full well (or the ADC's end); sat_e lies
	                            below it by the spread of the pixels'
	                            onsets (shot noise, PRNU) */
	double sat_dn;           /* mean signal at saturation (with dark), DN */
	double linearity_pct;    /* EMVA linearity error LE, % */
	double dsnu_e;           /* DSNU, e- */
	double prnu_pct;         /* PRNU, % */
	double snr_max;          /* sqrt(sat_e) */
	double dynamic_range_db; /* 20 log10(sat_e / read_noise_e) */
	double rate_e_s;         /* photo-electrons per second on the target */
};

struct characterize_result {
	unsigned channels; /* 1 or 3 */
	unsigned bit_depth;
	uint32_t width, height;
	struct characterize_channel ch[3];
	struct characterize_point light[CHARACTERIZE_MAX_POINTS];
	unsigned nlight; /* in exposure order */
	struct characterize_point dark[CHARACTERIZE_MAX_POINTS];
	unsigned ndark;
	uint32_t frames; /* taken in all */
};

void characterize_params_default(struct characterize_params *p);

/* Run the measurement through take(ctx, ...). OGM_ERR_INVAL (bad params,
 * frames of changing size), OGM_ERR_RANGE (the target never reaches
 * saturation within t_limit_s, or is too dark to meter), OGM_ERR_NOMEM,
 * or the source's error; msg says why. */
int characterize_run(const struct characterize_params *p,
                     characterize_take_fn take, void *ctx,
                     struct characterize_result *r, char *msg, size_t len);
/* The same, and the per-pixel maps into *map (fpnmap.h; the caller
 * clears it with fpnmap_clear; empty on error). */
int characterize_run_maps(const struct characterize_params *p,
                          characterize_take_fn take, void *ctx,
                          struct characterize_result *r, struct fpnmap *map,
                          char *msg, size_t len);

#endif /* OGM_CHARACTERIZE_H */
