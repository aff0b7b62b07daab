/* path.c - file paths built from a directory and names (see path.h) */
#include <stdio.h>

#include "ogm_err.h"
#include "util/path.h"

int path_join(char *buf, size_t len, const char *a, const char *b,
              const char *c)
{
	int n = c ? snprintf(buf, len, "%s/%s/%s", a, b, c)
	          : snprintf(buf, len, "%s/%s", a, b);
	if (n < 0 || (size_t)n >= len) {
		if (len)
			buf[len - 1] = 0;
		return OGM_ERR_INVAL;
	}
	return OGM_OK;
}
