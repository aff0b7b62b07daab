/* homing.h - homing axes against their switches
 *
 * Per axis, one after the other in axis order:
 *   0. switch already closed: back off home_backoff steps (slow);
 *      still closed -> fault OGM_FAULT_HOME_STUCK
 *   1. fast approach towards home_dir at home_fast, at most home_travel
 *      steps, stopping on the step that closes the switch;
 *      travel used up -> fault OGM_FAULT_HOME_NOT_FOUND
 *   2. back off home_backoff at home_fast; switch still closed ->
 *      OGM_FAULT_HOME_STUCK
 *   3. slow approach at home_slow, at most 2 * home_backoff steps;
 *      not found -> OGM_FAULT_HOME_NOT_FOUND. The closing step's position
 *      is defined as home_offset.
 *   4. back off home_backoff at home_slow so the switch is open again (a
 *      switch that closes later is an unexpected limit); still closed ->
 *      OGM_FAULT_HOME_STUCK. The axis is homed at
 *      home_offset - home_dir * home_backoff.
 * An axis with home_dir 0 has no switch: its current position is defined
 * as home_offset (the operator set it up by hand).
 * Ramps use the axis's max_accel. The `homed` event follows at the end.
 */
#ifndef HOMING_H
#define HOMING_H

#include <stdint.h>

void homing_init(void);
/* Start homing the axes in mask (state checks done by the caller). */
int homing_start(uint8_t mask);
/* Main loop: advance the sequence when a stage's move has finished. */
void homing_poll(void);
/* Abort (stop command): axes not yet homed stay unhomed. */
void homing_abort(void);
/* 1 while homing. */
int homing_active(void);

#endif /* HOMING_H */
