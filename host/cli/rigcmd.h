/* rigcmd.h - the interactive rig commands of `ogm`
 *
 * list, status, home, move, shutter, polarizer: each a thin command-line
 * layer over ctrl.h, with the common options of session.h.
 */
#ifndef OGM_RIGCMD_H
#define OGM_RIGCMD_H

#include <stdint.h>

struct session;

/* Home every enabled axis, then put the camera arm at the rig's camera
 * position. OGM_OK or the controller's/link's error (logged). */
int rigcmd_home_all(struct session *s);
/* Move to (theta_i, phi_i, stage) with the camera at the rig's position:
 * checks limits and the collision rule along the path before sending,
 * then waits for move_done. */
int rigcmd_goto(struct session *s, double theta_i, double phi_i,
                double stage_deg);

int cmd_list(int argc, char **argv);
int cmd_status(int argc, char **argv);
int cmd_home(int argc, char **argv);
int cmd_move(int argc, char **argv);
int cmd_shutter(int argc, char **argv);
int cmd_polarizer(int argc, char **argv);

#endif /* OGM_RIGCMD_H */
