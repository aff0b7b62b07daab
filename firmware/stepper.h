/* stepper.h - step/dir pulse generation, one sched timer per axis
 *
 * The step times come from the move's profile (profile.h); each axis's timer
 * raises STEP at the step's time and lowers it FW_STEP_PULSE_US later,
 * then computes the next step. All of it runs in the timer interrupt.
 * Positions count issued steps, so they are exact by construction.
 */
#ifndef STEPPER_H
#define STEPPER_H

#include <stdint.h>

struct profile;

void stepper_init(void);
/* Commanded position (steps issued), IRQ-safe. */
int32_t stepper_position(uint8_t axis);
/* Define the current position (homing); axis must be idle. */
void stepper_set_position(uint8_t axis, int32_t pos);
/* Start issuing plan->count[axis] steps in direction dir (+1/-1).
 * stop_on_switch: stop right after the step that finds the home switch
 * closed. min_iv_us: no two steps closer than this (the 1 us timer
 * resolution must never add speed). Call with IRQs disabled. */
void stepper_start(uint8_t axis, const struct profile *plan, int dir,
                   int stop_on_switch, uint32_t min_iv_us);
/* The plan's count/timing for axis changed (profile_stop): recompute
 * the pending step. IRQs disabled. */
void stepper_replan(uint8_t axis);
/* Bit per axis still issuing steps. */
uint8_t stepper_active_mask(void);
/* 1 if the last move of axis stopped on its switch. */
int stepper_hit_switch(uint8_t axis);
/* Time of the most recent step of any axis (0 if none since init). */
uint64_t stepper_last_step_us(void);
/* Drivers on/off (BOARD_PIN_ENABLE). */
void stepper_enable(int on);

#endif /* STEPPER_H */
