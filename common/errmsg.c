/* errmsg.c - the message that goes with a returned error code (see
 * errmsg.h) */
#include <stdarg.h>
#include <stdio.h>

#include "common/errmsg.h"
#include "common/text.h" // ogm_text_put_terminal
#include "ogm_err.h"     // ogm_errname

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
	fprintf(stderr, "ogm %s: ", cmd);
	ogm_text_put_terminal(stderr, msg); /* names from users: encoded */
	fprintf(stderr, " [%s]\n", ogm_errname(err));
	return 1;
}
