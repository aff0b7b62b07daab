/* rigmove.h - moving the rig with the host's own checks
 *
 * Over an open session (session.h): homing every enabled axis and parking
 * the camera arm, and moves in degrees that are checked against the rig's
 * limits and the light/camera collision rule along the path before
 * anything is sent, so a bad target is refused on the host with a reason
 * instead of by the controller. Used by the rig commands and the capture.
 *
 * Each returns OGM_OK or the enum ogm_err of the refusal or of the
 * controller; on error msg (len bytes, may be NULL) holds the reason, or
 * "" when the controller link has logged it already (ctrl.h).
 */
#ifndef OGM_RIGMOVE_H
#define OGM_RIGMOVE_H

#include <stddef.h>
#include <stdint.h>

#include "ogm_msg.h" // OGM_NAXES

struct session;

/* Home every enabled axis, then put the camera arm at the rig's camera
 * position and the other axes at their home_deg. A controller still busy
 * from a killed run is stopped and homed again (twice at most). */
int rigmove_home_all(struct session *s, char *msg, size_t len);

/* Move the axes in mask (bit i = axis i) to deg[i] after the host's
 * checks; the current position comes from a status query. wait: until
 * move_done. OGM_ERR_AXIS (axis not enabled), the rig's limit and
 * collision errors, the controller's refusal. */
int rigmove_axes(struct session *s, uint8_t mask, const double deg[OGM_NAXES],
                 int wait, char *msg, size_t len);

#endif /* OGM_RIGMOVE_H */
