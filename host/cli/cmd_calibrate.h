/* cmd_calibrate.h - `ogm calibrate` (cmd_calibrate.c) */
#ifndef OGM_CMD_CALIBRATE_H
#define OGM_CMD_CALIBRATE_H

/* `ogm calibrate`: an 8-bit camera's response curve from a bracket. */
int cmd_calibrate(int argc, char **argv);

#endif /* OGM_CMD_CALIBRATE_H */
