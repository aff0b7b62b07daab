/* log.c - leveled logging to stderr */
#include "log.h"

#include <stdarg.h>
#include <stdio.h>

static int level = LOG_INFO;

void log_set_level(int l)
{
	level = l < LOG_ERROR ? LOG_ERROR : l > LOG_TRACE ? LOG_TRACE : l;
}

int log_get_level(void)
{
	return level;
}

void log_msg(int l, const char *fmt, ...)
{
	static const char *const prefix[] = {"error: ", "warning: ", "", "",
	                                     ""};
	va_list ap;

	if (l > level)
		return;
	fprintf(stderr, "ogm: %s", prefix[l]);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
}
