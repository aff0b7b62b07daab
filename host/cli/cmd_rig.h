/* cmd_rig.h - the interactive rig commands of `ogm` (cmd_rig.c)
 *
 * list, status, home, move, shutter, polarizer; the moves themselves are
 * link/rigmove.h's.
 */
#ifndef OGM_CMD_RIG_H
#define OGM_CMD_RIG_H

int cmd_rig_list(int argc, char **argv);
int cmd_rig_status(int argc, char **argv);
int cmd_rig_home(int argc, char **argv);
int cmd_rig_move(int argc, char **argv);
int cmd_rig_shutter(int argc, char **argv);
int cmd_rig_polarizer(int argc, char **argv);

#endif /* OGM_CMD_RIG_H */
