/* cmd_args.c - option values the file commands share (cmd_args.h) */
#include "cli/cmd_args.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "common/text.h" // ogm_text_put_terminal

int cmd_args_list(const char *s, double *v, int max)
{
	int n = 0;
	char *end;

	while (*s && n < max) {
		errno = 0;
		v[n] = strtod(s, &end);
		if (end == s || errno)
			return -1;
		n++;
		if (*end == ',')
			end++;
		else if (*end)
			return -1;
		s = end;
	}
	return *s ? -1 : n;
}

/* One decimal number in [lo, hi] at *s, advancing it; -1 if none. */
static int number(const char **s, unsigned lo, unsigned hi, unsigned *v)
{
	char *end;
	unsigned long x;

	if (**s < '0' || **s > '9')
		return -1;
	errno = 0;
	x = strtoul(*s, &end, 10);
	if (errno || x < lo || x > hi)
		return -1;
	*v = (unsigned)x;
	*s = end;
	return 0;
}

int cmd_args_size(const char *s, unsigned lo, unsigned hi, unsigned *w,
                  unsigned *h)
{
	if (number(&s, lo, hi, w))
		return -1;
	if (!*s) {
		*h = *w;
		return 0;
	}
	if (*s++ != 'x' || number(&s, lo, hi, h) || *s)
		return -1;
	return 0;
}

const char *cmd_args_output(const char *cmd, const char *opt, char **args,
                            int nargs, int npos)
{
	if (opt)
		return nargs == npos ? opt : NULL;
	if (nargs != npos + 1)
		return NULL;
	cmd_args_error(
	        "ogm %s: OUT as the last argument is deprecated, use -o OUT",
	        cmd);
	return args[npos];
}

void cmd_args_deprecated(const char *cmd, const char *old, const char *new_)
{
	cmd_args_error("ogm %s: %s is deprecated, use %s", cmd, old, new_);
}

/* fmt and ap formatted, then encoded onto f (a longer text is cut) */
static void put_encoded(FILE *f, const char *fmt, va_list ap)
{
	char text[4096];

	vsnprintf(text, sizeof text, fmt, ap);
	ogm_text_put_terminal(f, text);
}

void cmd_args_error(const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	put_encoded(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
}

void cmd_args_out(const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	put_encoded(stdout, fmt, ap);
	va_end(ap);
}
