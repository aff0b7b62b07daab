/* commands.h - the `ogm` subcommands
 *
 * Each command has the signature of ogm_cmd_fn: it parses its own options
 * (getopt_long, with a --help that answers the user's questions), returns
 * the process exit status (0 ok, 1 failure, 2 usage error), and prints its
 * own errors. A command in cli/cmd_NAME.c only parses and prints: the work
 * is done by an engine that takes an options struct and reports failure
 * as an enum ogm_err with a message (process/separate.h and the others).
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

/* cmd_rig.c: the rig's small commands. */
int cmd_rig_list(int argc, char **argv);
int cmd_rig_status(int argc, char **argv);
int cmd_rig_home(int argc, char **argv);
int cmd_rig_move(int argc, char **argv);
int cmd_rig_shutter(int argc, char **argv);
int cmd_rig_polarizer(int argc, char **argv);
int cmd_rig_stop(int argc, char **argv);
/* cmd_camera.c: camera bring-up (controls, one frame). */
int cmd_camera(int argc, char **argv);
int cmd_camera_snap(int argc, char **argv);
/* cmd_capture.c: a measurement plan into a dataset. */
int cmd_capture(int argc, char **argv);
/* cmd_merge.c, cmd_normalize.c, cmd_calibrate.c: single-file HDR work. */
int cmd_merge(int argc, char **argv);
int cmd_normalize(int argc, char **argv);
int cmd_calibrate(int argc, char **argv);
/* cmd_remerge.c: a dataset's kept brackets merged again. */
int cmd_remerge(int argc, char **argv);
/* cmd_characterize.c: EMVA 1288 measurement through the rig. */
int cmd_characterize(int argc, char **argv);
/* cmd_verify.c: a dataset against its manifest. */
int cmd_verify(int argc, char **argv);
/* cmd_demo.c: the whole pipeline against the simulated rig. */
int cmd_demo(int argc, char **argv);
/* cmd_separate.c: reflectance images -> the four components. */
int cmd_separate(int argc, char **argv);
/* cmd_evaluate.c: a separation against polarization (and truth). */
int cmd_evaluate(int argc, char **argv);
/* cmd_analyze.c: the paper's Table 2 and Fig. 3, 6, 7. */
int cmd_analyze(int argc, char **argv);
/* cmd_report.c: the self-contained HTML report. */
int cmd_report(int argc, char **argv);

#endif /* OGM_COMMANDS_H */
