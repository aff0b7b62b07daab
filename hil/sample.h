/* sample.h - procedural samples with known four-component truth
 *
 * Every sample is defined by the four components of the generalized
 * dichromatic model (docs/method.md, docs/hil.md "Samples"):
 * light-colour diffuse and specular (grey, one value per pixel) and
 * body-colour diffuse and specular (RGB). All values are reflectance
 * factors: the ratio of the sample's radiance to that of a perfect
 * Lambertian reflector under the same light, so a light-coloured component
 * has R = G = B and the white plate reads SAMPLE_WHITE_REFLECTANCE. The
 * diffuse components do not depend on the light or camera direction; the
 * specular components do.
 *
 * Pure functions, no I/O. A struct sample caches the per-pixel texture of
 * the last (size, stage angle, camera elevation) it was evaluated for, so
 * it is not thread-safe: use one per thread.
 */
#ifndef HIL_SAMPLE_H
#define HIL_SAMPLE_H

#include <stddef.h>
#include <stdint.h>

/* The white reference plate's flat, spectrally neutral reflectance factor.
 * White normalization multiplies sample/white by this value. */
#define SAMPLE_WHITE_REFLECTANCE 0.95

enum sample_material {
	SAMPLE_WHITE,   /* Lambertian reference plate */
	SAMPLE_SILK,    /* satin of long filaments, strongly anisotropic */
	SAMPLE_COTTON,  /* short fibres in random orientation */
	SAMPLE_PLASTIC, /* textured dichromatic plastic */
	SAMPLE_CHART,   /* ColorChecker Classic: 24 matte patches */
};

struct sample_info {
	const char *name;              /* e.g. "silk-red"; static storage */
	enum sample_material material; /* which model */
	double body_color[3];     /* body colour S(λ) per RGB channel (0..1) */
	double white_reflectance; /* the plate's reflectance (white), else 0 */
	double thread_px;         /* thread (silk) / fibre cell (cotton) / bump
	                     (plastic) size in sample pixels */
};

/* Light and camera geometry, angles in degrees in the rig frame: elevation
 * from the sample normal, azimuth about it; the stage rotates the sample
 * (and its threads) about the normal by stage_deg. */
struct sample_geometry {
	double theta_i_deg; /* light elevation */
	double phi_i_deg;   /* light azimuth */
	double theta_c_deg; /* camera elevation (rig: 15) */
	double phi_c_deg;   /* camera azimuth (rig: 0) */
	double stage_deg;   /* stage rotation */
};

/* Per-pixel truth for one geometry: planes of width * height floats, row
 * major, pixel (x, y) at index y * width + x. */
struct sample_truth {
	int width, height;
	float *light_diffuse;    /* grey, direction-independent */
	float *light_specular;   /* grey */
	float *body_diffuse[3];  /* R, G, B planes, direction-independent */
	float *body_specular[3]; /* R, G, B planes */
};

/* "colorchecker": the ColorChecker Classic filling the view, 6 x 4 cells
 * of equal size, each the patch's reference colour (common/colorchecker.h,
 * as linear Rec.709 reflectance factors, so body diffuse only: cyan's red
 * is slightly negative, as the real patch is outside Rec.709) in the
 * middle 80 % of the cell and the chart's black frame (0.03) around it;
 * Lambertian, not rotated by the stage. It is a calibration target, not a
 * separation sample: sample_new() and sample_lookup() know it,
 * sample_names() does not list it. */
#define SAMPLE_CHART_NAME "colorchecker"
#define SAMPLE_CHART_FRAME 0.03

/* The patch (0..23) pixel (x, y) of a width x height view of the chart
 * shows, or -1 on the black frame. */
int sample_chart_patch(int x, int y, int width, int height);

/* The names sample_new() accepts, in a fixed order; static storage. */
const char *const *sample_names(size_t *count);
/* "unknown sample 'NAME' (known: silk-red, ...)" into buf, for every
 * message that refuses a name: the user sees what to type instead. */
void sample_unknown(char *buf, size_t len, const char *name);

/* Create a sample by name ("white", "silk-red", "silk-blue", "silk-orange",
 * "cotton-red", ..., "plastic-orange"); seed selects the procedural texture
 * (same seed, same sample). NULL for an unknown name (sample_lookup() says
 * which) or out of memory. Free with sample_free(). */
struct sample *sample_new(const char *name, uint64_t seed);
void sample_free(struct sample *s);

/* OGM_OK if name is a known sample, OGM_ERR_NOT_FOUND if not. */
int sample_lookup(const char *name);

void sample_get_info(const struct sample *s, struct sample_info *info);

/* Allocate (zeroed) / release the planes of a truth image. */
int sample_truth_init(struct sample_truth *t, int width, int height);
void sample_truth_clear(struct sample_truth *t);

/* Evaluate the four components of every pixel of t (t->width x
 * t->height, the camera's view of the stage centre, 1 sample pixel = 1
 * camera pixel along the axis perpendicular to the camera's azimuth) for
 * geometry g. OGM_ERR_INVAL for bad arguments, OGM_ERR_NOMEM. Light below
 * the horizon gives zero specular (the diffuse planes stay filled: they
 * are properties of the material, not of the geometry). */
int sample_eval(struct sample *s, const struct sample_geometry *g,
                struct sample_truth *t);

/* The combination the camera renders, without a truth image per call:
 * out[c][i] = kd[c] (ld + bd_c) + ks[c] (ls + bs_c) for every pixel of a
 * width x height view (planes of width * height floats). The components
 * are evaluated into a scratch image the sample keeps (reused while the
 * size stays). OGM_ERR_INVAL, OGM_ERR_NOMEM. */
int sample_combine(struct sample *s, const struct sample_geometry *g, int width,
                   int height, const double kd[3], const double ks[3],
                   float *const out[3]);

/* Table 2 from truth: at geometry g, the shares of light-colour and
 * body-colour specular in the total reflectance, as ratios of the
 * all-pixel means of the channel sums (a grey component counts 3 times).
 * Also the diffuse share (1 - the two). OGM_OK or an error. */
int sample_shares(struct sample *s, const struct sample_geometry *g, int width,
                  int height, double *light_spec, double *body_spec,
                  double *diffuse);

#endif /* HIL_SAMPLE_H */
