/* trigger.h - the camera trigger, gated on settled axes and the shutter
 *
 * A trigger fires only when
 *   - no axis moves and none is homing (else OGM_ERR_NOT_SETTLED at once),
 *   - settle_us have passed since the last step (a trigger asked earlier is
 *     held and fires exactly at last step + settle_us),
 *   - the shutter is commanded and sensed open, or for a dark frame
 *     (dark = 1) commanded and sensed closed (else OGM_ERR_SHUTTER).
 * The `result` comes at once (accepted or refused, so results stay in
 * command order); `trigger_done` follows when the pulse or level ends,
 * with the controller times of assertion and release. Pulse mode holds
 * the output for exposure_us as the pulse length; level mode for the
 * exposure. While a trigger waits or is asserted, moves, homing and
 * opening the shutter are refused (OGM_ERR_BUSY), so the shutter cannot
 * change under it; if it is nevertheless sensed in the wrong state when
 * the trigger is due, the shutter is broken: shutdown OGM_FAULT_SHUTTER.
 * Closing the shutter is never refused (it is how a host stops safely):
 * it aborts a waiting or asserted trigger first, without trigger_done.
 * Shutdown releases the trigger (no trigger_done: the fault event tells).
 */
#ifndef TRIGGER_H
#define TRIGGER_H

#include <stdint.h>

struct ogm_msg_trigger;

void trigger_init(void);
/* Handle the trigger command: sends its result now (refusal) or later. */
void trigger_request(const struct ogm_msg_trigger *t);
/* Main loop: send the results and trigger_done the interrupt produced. */
void trigger_poll(void);
/* 1 while a trigger is pending or asserted (moves are refused). */
int trigger_busy(void);
/* Release a waiting or asserted trigger now, no trigger_done (a completed
 * one still reports). For a shutter close; IRQ-safe. */
void trigger_abort(void);

#endif /* TRIGGER_H */
