/* report_images.h - the image data of the HTML report, from the separated
 * components (and the measured input) of every direction
 *
 * Writes into DATA/ (scripts, see report_data.h):
 *   full_NAME.js       float32 planes at full resolution: body_diffuse
 *                      (RGB), light_diffuse (Y), and at the panel direction
 *                      body_specular (RGB), light_specular (Y), input (RGB)
 *   relight/dNNNN.js   per direction, float16, at the relighting size
 *                      (block means of F x F pixels, F from relight_max /
 *                      relight_budget_mb, below): input R,G,B (when
 *                      given), body_specular R,G,B, light_specular
 *   relight_diffuse.js float32 body_diffuse R,G,B, light_diffuse at that
 *                      size
 *   hemi.js            float32 [direction][block][3]: means over B x B
 *                      pixel blocks (a grid of at most 16 x 16) of the
 *                      input's (R+G+B)/3 (NaN without input), body_specular
 *                      (R+G+B)/3, light_specular; hemi_diffuse.js the
 *                      diffuse components' block means [block][2]
 * With truth (the `ogm-sim truth` layout, the same file names) also
 *   full_truth_NAME.js the truth's four components as the full_ files
 *                      (the specular ones at the panel direction)
 * and its scores over every pixel, direction and channel in meta "truth"
 * ({dir, directions, scores: {COMPONENT: {all, R, G, B: {mean,
 * mean_truth, bias, rmse, relative_rmse}}}}, the channels for the RGB
 * components; relative_rmse = RMSE / RMS of the truth, as `ogm evaluate
 * --truth` defines it).
 * It describes them in meta ("image", "relight", "hemi", "directions",
 * "panel"). The hemisphere maps' region selector works on that block grid,
 * so its size does not grow with the image (648 x 16 x 16 x 3 floats).
 */
#ifndef OGM_REPORT_IMAGES_H
#define OGM_REPORT_IMAGES_H

#include <stddef.h>

#include <jansson.h>

struct report_images_in {
	const char *separated; /* `ogm separate` OUT */
	json_t *summary;       /* its summary.json */
	const char *input;     /* the separated input or NULL */
	const char *pass;      /* its pass, for a capture dataset */
	int no_verify;         /* do not check input files against a manifest */
	const char *truth;     /* `ogm-sim truth` OUT or NULL */
	int panel; /* index (in summary's directions) of the panel */
	/* long side of the relighting images: N, -1 full resolution, 0
	 * auto: the largest (block factor 1, 2, ...) whose relighting files
	 * take at most relight_budget_mb megabytes (10^6 bytes) */
	int relight_max;
	int relight_budget_mb;
};

/* Bytes of the relighting files for w x h images in blocks of f x f
 * pixels over ndir directions (7 planes with the input, else 4). */
size_t report_images_relight_bytes(int w, int h, int f, int ndir, int input);

int report_images_write(const struct report_images_in *in, const char *datadir,
                        json_t *meta, char *msg, size_t len);

/* An error map of `ogm evaluate` (EXR) as DATA/full_map_NAME.js; appends
 * {name, w, h, channels} to the array maps. */
int report_images_map(const char *exr, const char *datadir, const char *name,
                      json_t *maps, char *msg, size_t len);

#endif /* OGM_REPORT_IMAGES_H */
