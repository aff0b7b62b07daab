/* cmd_args.c - option values the file commands share (cmd_args.h) */
#include "cli/cmd_args.h"

#include <errno.h>
#include <stdlib.h>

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
