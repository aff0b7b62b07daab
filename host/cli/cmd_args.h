/* cmd_args.h - option values the file commands share */
#ifndef OGM_CMD_ARGS_H
#define OGM_CMD_ARGS_H

/* "a,b,c" -> up to max doubles in v; returns the count, or -1 for
 * anything else (an empty item, trailing text, more than max). */
int cmd_args_list(const char *s, double *v, int max);

#endif /* OGM_CMD_ARGS_H */
