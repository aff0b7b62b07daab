/* path.h - file paths built from a directory and names */
#ifndef OGM_PATH_H
#define OGM_PATH_H

#include <stddef.h>

/* A/B, or A/B/C when c is not NULL, into buf (len bytes). OGM_ERR_INVAL if
 * it does not fit: buf then holds the path cut short, which fails to open
 * with a message naming it, so callers that open it may ignore the
 * result. */
int path_join(char *buf, size_t len, const char *a, const char *b,
              const char *c);

#endif /* OGM_PATH_H */
