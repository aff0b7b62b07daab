/* log.c - leveled logging to stderr */
#include "util/log.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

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

static double mono_s(void)
{
	struct timespec t;

	clock_gettime(CLOCK_MONOTONIC, &t);
	return (double)t.tv_sec + t.tv_nsec / 1e9;
}

void log_progress_start(struct log_progress *p, const char *what, int mode,
                        double every_s)
{
	snprintf(p->what, sizeof p->what, "%s", what);
	p->mode = mode < 0 ? isatty(STDERR_FILENO) : mode > 0 ? 1 : -1;
	if (mode > 0 && !isatty(STDERR_FILENO))
		p->mode = 0;
	p->every_s = every_s > 0 ? every_s : 60;
	p->t0 = mono_s();
	p->last = 0;
	p->shown = 0;
}

/* "ETA 0:01:23, done Fri 01:23" from the rate so far. */
static void eta(char *buf, size_t len, double elapsed, unsigned done,
                unsigned total)
{
	double left = done ? elapsed / done * (total - done) : -1;
	time_t end;
	struct tm tm;
	char at[32];

	if (left < 0) {
		snprintf(buf, len, "ETA --");
		return;
	}
	end = time(NULL) + (time_t)left;
	localtime_r(&end, &tm);
	strftime(at, sizeof at, "%a %H:%M", &tm);
	snprintf(buf, len, "ETA %u:%02u:%02u, done %s", (unsigned)(left / 3600),
	         (unsigned)fmod(left / 60, 60), (unsigned)fmod(left, 60), at);
}

void log_progress_step(void *ctx, unsigned done, unsigned total)
{
	struct log_progress *p = ctx;
	double now = mono_s();
	char e[80], line[256];

	if (p->mode < 0 || now - p->t0 < LOG_PROGRESS_DELAY_S)
		return;
	eta(e, sizeof e, now - p->t0, done, total);
	if (p->mode == 1) {
		int width = 30,
		    k = total ? (int)((double)done * width / total) : width;
		snprintf(line, sizeof line, "[%.*s%*s] %u/%u %s %s", k,
		         "##############################", width - k, "", done,
		         total, p->what, e);
		log_status(line);
		p->shown = 1;
		return;
	}
	if (p->last > 0 && now - p->last < p->every_s && done < total)
		return;
	p->last = now;
	log_info("%u/%u %s, %s", done, total, p->what, e);
}

void log_progress_end(struct log_progress *p)
{
	if (p->shown)
		log_status(NULL);
	p->shown = 0;
}
