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

/* A command's error line on stderr, printf-style, without the newline:
 * the whole text terminal-encoded (paths and option values come from the
 * user and may hold control sequences). Messages of library calls that
 * return an error code go through ogm_errmsg_status() instead. */
void cmd_args_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* printf to stdout, the whole text terminal-encoded (newlines and tabs
 * kept): for lines that hold paths, or names a device reports. */
void cmd_args_out(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

#endif /* OGM_CMD_ARGS_H */
