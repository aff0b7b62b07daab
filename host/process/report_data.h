/* report_data.h - the data files of the HTML report: arrays and JSON as
 * small script files
 *
 * Browsers refuse fetch()/XMLHttpRequest from a page opened as file://, so
 * the report cannot read binary files next to it at view time. Each data
 * file is instead a script `ogmData("KEY", VALUE);` that the page loads with
 * a <script src> (allowed by the CSP as 'self'); VALUE is a JSON value or,
 * for arrays, {"dtype": "f32"|"f16", "n": N, "b64": "..."}: the
 * little-endian IEEE float32/float16 array in base64. The page decodes
 * them into Float32Arrays.
 */
#ifndef OGM_REPORT_DATA_H
#define OGM_REPORT_DATA_H

#include <stddef.h>

#include <jansson.h>

enum report_data_dtype { REPORT_DATA_F32, REPORT_DATA_F16 };

/* Writes PATH as `ogmData(KEY, {array of N floats})`. */
int report_data_floats(const char *path, const char *key, const float *v,
                       size_t n, enum report_data_dtype t, char *msg,
                       size_t len);
/* Writes PATH as `ogmData(KEY, JSON)` (j is not consumed). */
int report_data_json(const char *path, const char *key, const json_t *j,
                     char *msg, size_t len);

#endif /* OGM_REPORT_DATA_H */
