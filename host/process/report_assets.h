/* report_assets.h - the report page's script and style sheet, compiled in
 *
 * The sources are host/process/report/report.js and report.css; the build
 * turns them into byte arrays (cmake/embed.cmake) so `ogm report` needs no
 * file beside the binary. Not NUL-terminated: use the _len.
 */
#ifndef OGM_REPORT_ASSETS_H
#define OGM_REPORT_ASSETS_H

#include <stddef.h>

extern const unsigned char report_assets_report_js[];
extern const size_t report_assets_report_js_len;
extern const unsigned char report_assets_report_css[];
extern const size_t report_assets_report_css_len;

#endif /* OGM_REPORT_ASSETS_H */
