/* cmd_args.c - option values the file commands share (cmd_args.h) */
#include "cli/cmd_args.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/number.h" // ogm_number_parse
#include "common/text.h"   // ogm_text_put_terminal

int cmd_args_list(const char *s, double *v, int max)
{
	int n = 0;
	char *end;

	while (*s && n < max) {
		errno = 0;
		v[n] = strtod(s, &end);
		if (end == s || errno || !isfinite(v[n]) ||
		    strspn(s, "0123456789+-.eE") != (size_t)(end - s))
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

int cmd_args_number(const char *cmd, const char *opt, const char *arg,
                    double lo, double hi, double *v)
{
	if (ogm_number_parse(arg, v) || *v < lo || *v > hi) {
		cmd_args_error(
		        "ogm %s: bad %s '%s': want a number from %g to %g", cmd,
		        opt, arg, lo, hi);
		return -1;
	}
	return 0;
}

int cmd_args_int(const char *cmd, const char *opt, const char *arg, long lo,
                 long hi, int *v)
{
	double x;

	if (ogm_number_parse(arg, &x) || x != floor(x) || x < (double)lo ||
	    x > (double)hi) {
		cmd_args_error("ogm %s: bad %s '%s': want a whole number from "
		               "%ld to %ld",
		               cmd, opt, arg, lo, hi);
		return -1;
	}
	*v = (int)x;
	return 0;
}

int cmd_args_common(const char *cmd, int ch, const char *arg,
                    struct cmd_args_common *c, void (*usage)(FILE *))
{
	switch (ch) {
	case 'o':
		c->out = arg;
		return CMD_ARGS_NEXT;
	case 'j':
		return cmd_args_int(cmd, "--threads", arg, 1, 64, &c->threads)
		               ? 2
		               : CMD_ARGS_NEXT;
	case 'f':
		c->overwrite = 1;
		return CMD_ARGS_NEXT;
	case 'V':
		c->no_verify = 1;
		return CMD_ARGS_NEXT;
	case 'q':
		c->quiet = 1;
		return CMD_ARGS_NEXT;
	case 'h':
		usage(stdout);
		return 0;
	}
	usage(stderr);
	return 2;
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

void cmd_args_error(const char *fmt, ...)
{
	char text[4096];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(text, sizeof text, fmt, ap);
	va_end(ap);
	ogm_text_put_terminal(stderr, text);
	fputc('\n', stderr);
}
