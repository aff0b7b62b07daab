/* errmsg.c - the message that goes with a returned error code (see
 * errmsg.h) */
#include <stdarg.h>
#include <stdio.h>

#include "common/errmsg.h"
#include "ogm_err.h" // ogm_errname

int ogm_errmsg_set(char *buf, size_t len, int err, const char *fmt, ...)
{
	va_list ap;

	if (buf && len) {
		va_start(ap, fmt);
		vsnprintf(buf, len, fmt, ap);
		va_end(ap);
	}
	return err;
}

int ogm_errmsg_status(const char *cmd, int err, const char *msg)
{
	if (!err)
		return 0;
	fprintf(stderr, "ogm %s: %s [%s]\n", cmd, msg, ogm_errname(err));
	return 1;
}
