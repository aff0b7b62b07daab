/* cmd_args.h - option values the file commands share */
#ifndef OGM_CMD_ARGS_H
#define OGM_CMD_ARGS_H

#include <stdio.h>

/* "a,b,c" -> up to max doubles in v; returns the count, or -1 for
 * anything else (an empty item, trailing text, more than max). */
int cmd_args_list(const char *s, double *v, int max);

/* A number option's value: the whole of arg one finite number in
 * [lo, hi], else "ogm CMD: bad OPT 'ARG': want a number from LO to HI"
 * on stderr and -1. OPT as the user spells it ("--margin"). */
int cmd_args_number(const char *cmd, const char *opt, const char *arg,
                    double lo, double hi, double *v);

/* The same for a whole number ("2.5", "2abc" and "0x10" are refused). */
int cmd_args_int(const char *cmd, const char *opt, const char *arg, long lo,
                 long hi, int *v);

/* The options the file commands share, wherever a command's getopt
 * table has them: -o/--output, -j/--threads, --force, --no-verify,
 * --no-progress and -h/--help, as 'o', 'j', 'f', 'V', 'q', 'h'. */
struct cmd_args_common {
	const char *out; /* NULL: not given */
	int threads;     /* 1..64; 0: not given */
	int overwrite;
	int no_verify;
	int quiet;
};

/* getopt_long's ch and optarg when the command's own options did not
 * take them: CMD_ARGS_NEXT when taken into c, else the command's exit
 * status -- 0 after usage(stdout) for help, 2 after the message for a
 * bad value or after usage(stderr) for an unknown option. */
#define CMD_ARGS_NEXT (-1)
int cmd_args_common(const char *cmd, int ch, const char *arg,
                    struct cmd_args_common *c, void (*usage)(FILE *));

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
 * user and may hold control sequences; ogm_text_fprintf() for lines on
 * stdout). Messages of library calls that return an error code go through
 * ogm_errmsg_status() instead. */
void cmd_args_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

#endif /* OGM_CMD_ARGS_H */
