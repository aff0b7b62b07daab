/* scenario.h - `ogm-sim scenario FILE`: scripted regression runs, headless
 *
 * A scenario drives the simulated rig through the real protocol stack
 * (simhost.h: framing, sequencing, retransmission, the rig's link faults)
 * and asserts what must come back. One step per line; '#' starts a
 * comment. docs/hil.md "Scenarios" is the reference:
 *
 *   config                          send the default rig configuration
 *   command NAME [F=V ...] [-> ERR] send, wait for its result, assert err
 *                                   (default OGM_OK)
 *   send NAME [F=V ...]             send without waiting
 *   expect NAME [F=V ...] [within TIME]   wait for a matching event
 *   reject NAME [within TIME]       assert no such event comes
 *   status [F=V ...]                get_status and match its fields
 *   identify [F=V ...]              reconnect, identify and match
 *   wait TIME                       run rig time
 *   fault LINE                      one fault-script line (faultscript.h)
 *   sample NAME / analyzer in|out MDEG
 *   arm SEQ EXPOSURE_US [pulse|level]   arm the camera
 *   frame [F=V ...] [within TIME]   wait for a FRAME, match its metadata
 *                                   (seq, exposure_us, width, height,
 *                                   frame_no)
 *   noframe [within TIME]           assert no FRAME comes
 *   linkstats KEY OP VALUE          the host link's counters (retransmits,
 *                                   timeouts, naks, event_gaps,
 *                                   crc_errors, discarded, rx_frames)
 *   plant KEY [AXIS] OP VALUE       assert the rig's ground truth: pos,
 *                                   motor_pos, lost, edges (per axis),
 *                                   switches, estop, resets, frames,
 *                                   dropped, shutter_ppm, polarizer_mdeg
 *                                   (OP is == != < <= > >=)
 *   heartbeat MS                    heartbeat period (0 off)
 *
 * F=V matches a message field by its ogm_msg.h name; V is an integer,
 * a symbolic name (OGM_ERR_..., OGM_STATE_..., OGM_FAULT_..., a message
 * name for result.cmd), or for arrays a comma list with * for "any".
 */
#ifndef HIL_SCENARIO_H
#define HIL_SCENARIO_H

#include <stddef.h>
#include <stdio.h>

#include "simrig.h"

/* Run a scenario text on rig (a fresh simrig). Returns OGM_OK or the first
 * failure's code, with "FILE:LINE: ..." in err. Progress goes to log (may
 * be NULL). */
int scenario_run(struct simrig *rig, const char *name, const char *text,
                 FILE *log, char *err, size_t errlen);

/* `ogm-sim scenario [OPTIONS] FILE` (argv[0] = "scenario"). */
int scenario_main(int argc, char **argv);

#endif /* HIL_SCENARIO_H */
