/* motion.h - the one active move: planned, started, stopped, done
 *
 * The time profile and the step times are profile.c's; motion owns the
 * one profile in use, hands it to the steppers of the moving axes and
 * notices when they are done.
 */
#ifndef MOTION_H
#define MOTION_H

#include <stdint.h>

#include "ogm_msg.h" // OGM_NAXES

/* The one active move (a host move, a polarizer move or a homing stage). */
void motion_init(void);
/* Start moving the axes in mask to target[] (absolute steps) from the
 * stepper positions, within vmax/amax (steps/s, steps/s^2).
 * switch_mask: axes that stop at once on their home switch (homing).
 * Returns OGM_OK or profile_plan's error; OGM_ERR_BUSY while a move runs. */
int motion_start(uint8_t mask, const int32_t target[OGM_NAXES],
                 const uint32_t vmax[OGM_NAXES], const uint32_t amax[OGM_NAXES],
                 uint8_t switch_mask);
/* Decelerate the active move along its path (a stop cannot leave the
 * path: that would void the collision check). */
void motion_stop(void);
/* 1 while the active move issues steps. */
int motion_active(void);
/* 1 once after the active move's last step (then 0 until the next). */
int motion_take_done(void);
/* Axes of the active or last move; time of its last step. */
uint8_t motion_mask(void);
uint64_t motion_last_step_us(void);

#endif /* MOTION_H */
