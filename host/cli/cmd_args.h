/* cmd_args.h - option values the file commands share */
#ifndef OGM_CMD_ARGS_H
#define OGM_CMD_ARGS_H

/* "a,b,c" -> up to max doubles in v; returns the count, or -1 for
 * anything else (an empty item, trailing text, more than max). */
int cmd_args_list(const char *s, double *v, int max);

/* A camera region of interest's size, the one spelling of every command
 * that takes --roi: "N" (N x N) or "WxH", each in [lo, hi]. Returns 0, or
 * -1 for anything else ("16abc", "0", "64x", ...). */
int cmd_args_size(const char *s, unsigned lo, unsigned hi, unsigned *w,
                  unsigned *h);

#endif /* OGM_CMD_ARGS_H */
