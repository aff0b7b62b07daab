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

/* The output of a command, one spelling everywhere: -o OUT / --output
 * OUT (opt, NULL when not given) with npos positional arguments, or --
 * the spelling of earlier versions, still accepted with a one-line
 * deprecation note on stderr -- OUT as one positional argument more.
 * NULL for any other count (the caller prints its usage). */
const char *cmd_args_output(const char *cmd, const char *opt, char **args,
                            int nargs, int npos);

/* The one-line note for an old option spelling that is still accepted:
 * "ogm CMD: OLD is deprecated, use NEW". */
void cmd_args_deprecated(const char *cmd, const char *old, const char *new_);

#endif /* OGM_CMD_ARGS_H */
