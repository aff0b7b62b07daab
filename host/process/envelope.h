/* envelope.h - the `envelope` separation method: per-pixel and per-band math
 *
 * The physics it rests on (docs/separation.md, "2a. Methods"): in
 * white-normalized reflectance factor the diffuse is constant over the
 * light directions and the specular is non-negative and directional, so
 * a pixel's diffuse is the noise floor under its N samples, not the mean
 * of the samples under mean + sd. Per pixel (steps 1-5) and band (6):
 *
 *  1. Floor of t_d = R + G + B: starting from all samples, repeatedly
 *     c = median of the set, s = 1.4826 x the median distance of the
 *     samples below c (the noise, from the side the specular does not
 *     reach; capped by two bounds a lobe cannot inflate much: the span of
 *     the lowest eighth, and the samples' spread normal to their plane in
 *     RGB, where the diffuse, grey and one body colour leave only noise),
 *     set = { t_d < c + k s }, until the set stops shrinking. Every median
 *     and count comes from one copy of t sorted up to its median (the
 *     sets' medians lie below it). Samples at or above the final
 *     threshold are specular.
 *  2. Diffuse total D (RGB) = mean of the samples within c +- k s.
 *  3. Body colour from the specular residuals r_d = v_d - D: they lie in
 *     the cone of grey and the body colour; the hue is their size-
 *     weighted mean chromaticity off grey, the saturation the largest
 *     they reach when many reach it (a plateau: the body lobe alone in
 *     some directions), else the hue's boundary (one channel zero). No
 *     shared hue: grey (Shafer's case).
 *  4. Specular of a specular sample: r_d split by the dichromatic NNLS
 *     onto grey and c; with a zero channel in c, by min-RGB of r_d; grey
 *     c: all light, the mean of r_d's channels weighted by the inverse of
 *     their noise variances (measured on the diffuse set of step 2).
 *  5. Diffuse: with a measured c, D split the same way (the light part at
 *     most min(D), body = D - light, so the total is kept); otherwise
 *     all of D is body diffuse (the grey share is not identifiable).
 *  6. Per band (envelope_band, after step 5 on all its pixels): where the
 *     pixels' diffuse totals lie on one line g (1,1,1) + a c (the body
 *     diffuse varies across a material, the light-colour diffuse does
 *     not), every pixel's light diffuse is that line's grey crossing g;
 *     and where at least 1 % of the band's pixels measured a body colour
 *     in step 3 (a body-coloured specular), the pixels whose residuals
 *     showed no hue take the line's direction as theirs, so that step 4
 *     splits their specular by it instead of calling it all grey.
 *
 * Runs inside separate.c's one-pass band loop (envelope_pixel per pixel
 * of the band, envelope_band once per band, envelope_specular per sample
 * as the outputs are written): no state beyond the band's.
 */
#ifndef OGM_ENVELOPE_H
#define OGM_ENVELOPE_H

#include <stddef.h>

/* Default k of the envelope: set = t < centre + k noise. */
#define ENVELOPE_K 2.5

struct envelope_pixel {
	double chroma[3];    /* body colour, unit sum; all 0: grey */
	double thr;          /* R+G+B at or above: specular */
	double diffuse_l;    /* light diffuse (grey, per channel) */
	double diffuse_b[3]; /* body diffuse RGB */
	double noise;        /* estimated sd of R+G+B of a diffuse sample */
	double weight[3];    /* the channels' inverse noise variances, unit
	                        sum: step 4's weights for a grey split */
	int ndiffuse;        /* samples in the envelope's set */
};

/* The per-pixel estimate from the N samples rgb (N x 3 interleaved);
 * work: 4N doubles of scratch; k: ENVELOPE_K unless told. */
void envelope_pixel(const float *rgb, int n, double k, double *work,
                    struct envelope_pixel *r);

/* Specular of sample v given the pixel's chroma, channel weights,
 * threshold and stored diffuse (light, body RGB as written): 1 and *ls,
 * bs[3] set when v is specular; 0 (and zeros) when it is in the diffuse
 * set. separate.c's writing step computes the same bits four pixels at a
 * time (its envelope_specular_v4: keep the two in step). */
int envelope_specular(const double chroma[3], const double weight[3],
                      double thr, double diffuse_l, const double diffuse_b[3],
                      const double v[3], double *ls, double bs[3]);

/* After envelope_pixel on every pixel of a band: diff (light, body R, G,
 * B planes of np pixels, as written) resplit so that the light diffuse
 * is the band's grey level g, the grey crossing of the line through the
 * pixels' diffuse totals (step 6); left as it is when the pixels do not
 * lie on one such line. The total of every pixel is kept. With that
 * line, the grey body colours (all 0) in chroma (R, G, B planes, as
 * envelope_pixel set them) become the line's colour, in colour (the
 * planes written as body_color) too, where enough pixels of the band
 * measured one. Must run before the band's specular (envelope_specular
 * reads the stored diffuse, whose float rounding it changes, and the
 * chroma). */
void envelope_band(float *const diff[4], double *const chroma[3],
                   float *const colour[3], size_t np);

#endif /* OGM_ENVELOPE_H */
