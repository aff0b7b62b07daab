/* errmsg.h - the message that goes with a returned error code
 *
 * Library code returns an `enum ogm_err` and leaves the reason as text in
 * the caller's buffer: the `char *msg, size_t len` every failing function
 * takes last (ogm_exr_read, manifest_read, separate_run, ...). There is no
 * last-error state; the text is written with this. */
#ifndef OGM_ERRMSG_H
#define OGM_ERRMSG_H

#include <stddef.h>

/* Formats the message into buf (len bytes; nothing is written when buf is
 * NULL or len is 0, a long message is cut) and returns err, so a failure
 * is one statement: `return ogm_errmsg_set(msg, len, OGM_ERR_IO, ...)`. */
int ogm_errmsg_set(char *buf, size_t len, int err, const char *fmt, ...)
        __attribute__((format(printf, 4, 5)));

/* A command's exit status for the result of its run: 0 for OGM_OK, else 1
 * after printing "ogm CMD: MSG [ERRNAME]" to stderr (commands.h). */
int ogm_errmsg_status(const char *cmd, int err, const char *msg);

#endif /* OGM_ERRMSG_H */
