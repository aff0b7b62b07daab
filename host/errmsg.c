/* errmsg.c - the message that goes with a returned error code (see
 * errmsg.h) */
#include <stdarg.h>
#include <stdio.h>

#include "errmsg.h"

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
