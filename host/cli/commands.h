/* commands.h - the `ogm` subcommands
 *
 * Each command lives in the module named after what it does and has the
 * signature of ogm_cmd_fn: it parses its own options (getopt_long, with a
 * --help that answers the user's questions), returns the process exit
 * status (0 ok, 1 failure, 2 usage error), and prints its own errors.
 * main.c's table is the only list of commands.
 */
#ifndef OGM_COMMANDS_H
#define OGM_COMMANDS_H

typedef int (*ogm_cmd_fn)(int argc, char **argv);

struct ogm_command {
	const char *name;
	ogm_cmd_fn run;
	const char *summary; /* one line for `ogm --help` */
};

#endif /* OGM_COMMANDS_H */
