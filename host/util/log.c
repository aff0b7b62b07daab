/* log.c - leveled logging to stderr */
#include "util/log.h"

#include <stdarg.h>
#include <stdio.h>

static int level = LOG_INFO;
static char status[256]; /* the status line, when status_on */
static int status_on;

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
	if (status_on)
		fputs("\r\033[K", stderr); /* the message goes above it */
	fprintf(stderr, "ogm: %s", prefix[l]);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
	if (status_on) {
		fputs(status, stderr);
		fflush(stderr);
	}
}

void log_status(const char *line)
{
	if (!line) {
		if (status_on)
			fputc('\n', stderr);
		status_on = 0;
		return;
	}
	snprintf(status, sizeof(status), "%s", line);
	status_on = 1;
	fprintf(stderr, "\r%s\033[K", status);
	fflush(stderr);
}
