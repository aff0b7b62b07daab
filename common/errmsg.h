/* errmsg.h - the message that goes with a returned error code
 *
 * Host modules return an `enum ogm_err` and leave the reason as text,
 * either in the caller's buffer (the `msg, len` of separate_run and
 * the other commands) or in a module's own last-error buffer (the
 * ogm_exr_errmsg() kind). Both record it the same way, with this. */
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
