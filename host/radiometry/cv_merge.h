/* cv_merge.h - OpenCV's MergeDebevec behind a C interface
 *
 * The comparison for tests and benchmarks (issues 5 and 7), never the
 * rig's merge: MergeDebevec takes 8-bit images only, weights by a
 * triangle of the code value and does not mask saturation. The adapter
 * gives it its best case on a linear bracket: each frame dark-subtracted
 * (as hdr_merge() does), scaled so the white level maps to 255, rounded,
 * with a linear camera response; the result is scaled back to DN/s.
 */
#ifndef OGM_CV_MERGE_H
#define OGM_CV_MERGE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#include "radiometry/hdr.h" // struct hdr_frame, struct hdr_params

/* Same arguments and output units as hdr_merge() (no mask). channels 1
 * or 3. OGM_ERR_INVAL for bad arguments, OGM_ERR_NOMEM, OGM_ERR_FORMAT
 * if OpenCV throws (msg, len bytes, may be NULL, has its message). */
int cv_merge_debevec(const struct hdr_params *p, const struct hdr_frame *frames,
                     size_t n, uint32_t width, uint32_t height,
                     uint32_t channels, float *radiance, char *msg, size_t len);

#ifdef __cplusplus
}
#endif

#endif /* OGM_CV_MERGE_H */
