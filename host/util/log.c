/* log.c - leveled logging to stderr */
#include "util/log.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "common/text.h" // ogm_text_put_terminal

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
	char *text;

	if (l > level)
		return;
	if (status_on)
		fputs("\r\033[K", stderr); /* the message goes above it */
	fprintf(stderr, "ogm: %s", prefix[l]);
	va_start(ap, fmt);
	if (vasprintf(&text, fmt, ap) >= 0) {
		/* messages carry names from users: encoded for the terminal */
		ogm_text_put_terminal(stderr, text);
		free(text);
	}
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
	ogm_text_terminal(status, sizeof(status), line);
	status_on = 1;
	fprintf(stderr, "\r%s\033[K", status);
	fflush(stderr);
}
