/* readpool.h - decode a list of EXR files in parallel, deliver them in order
 *
 * The streaming passes of `ogm separate` and `ogm evaluate` consume one
 * image at a time in a fixed order (so their floating-point accumulation is
 * reproducible) while the next ones are being decoded by worker threads.
 * At most `depth` decoded images wait at any time, so memory is bounded by
 * depth x image size, independent of the number of files.
 *
 * Errors: readpool_new and readpool_next return OGM_OK or a negative enum
 * ogm_err and leave the reason in the caller's `msg, len` (NULL/0: none).
 */
#ifndef OGM_READPOOL_H
#define OGM_READPOOL_H

#include <stddef.h>

struct ogm_digest;
struct ogm_exr;
struct readpool;

/* Starts decoding paths[0..n-1] (the array and strings must outlive the
 * pool) with THREADS workers (<= 0: one per CPU, at most 8) keeping at most
 * DEPTH (<= 0: 2 x threads) images ahead. With y1 > y0 >= 0 only the rows
 * [y0, y1) are decoded (ogm_exr_read_rows); with y1 < 0 whole images.
 * CHECKS (NULL, or per path a common/digest.h check or NULL) are fed as
 * the files are decoded; for whole images they are also finished, so an
 * image is delivered only if its file matched (else its OGM_ERR_CRC). For
 * rows, the caller finishes them after its last band. */
int readpool_new(const char *const *paths, struct ogm_digest *const *checks,
                 int n, int y0, int y1, int threads, int depth,
                 struct readpool **out, char *msg, size_t len);
/* The next image in path order (caller frees it with ogm_exr_free), or the
 * decode error of that file with its message in MSG. After an error or
 * the last image further calls return OGM_ERR_STATE. */
int readpool_next(struct readpool *p, struct ogm_exr **img, char *msg,
                  size_t len);
/* Stops the workers (also mid-way), frees undelivered images; NULL ok. */
void readpool_free(struct readpool *p);

/* The worker count a pool would use for THREADS (see above). */
int readpool_threads(int threads);

#endif /* OGM_READPOOL_H */
