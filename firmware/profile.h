/* profile.h - the shared time profile of a coordinated move, step times
 *
 * A move is a straight line in joint space: every axis i runs
 * x_i(t) = n_i * s(t), with one scalar profile s(t) from 0 to 1 shared by
 * all axes, so they start together, stay proportional (the path the
 * collision check in bounds.c examined) and arrive together. s(t) is a
 * trapezoid (or a triangle for short moves) whose speed and acceleration
 * are the largest that keep every axis within its own max_speed and
 * max_accel: V = min_i vmax_i / n_i, A = min_i amax_i / n_i. Phase
 * durations are rounded up to whole microseconds, which only lowers speed
 * and acceleration.
 *
 * Step k (1..n_i) of axis i is issued at the time where x_i = k, so the
 * final step of every axis is at the same instant (the end of the
 * profile) and the step counts are exact integers. Accel and decel
 * phases solve x = t^2/c with one sqrtf per step (Cortex-M4F FPU); the
 * cruise phase is exact integer arithmetic.
 *
 * Pure math on the caller's struct: no state, no clock, no calls into
 * other modules, so motion (which plans and stops) and stepper (which
 * turns step times into pulses) can both use it.
 */
#ifndef PROFILE_H
#define PROFILE_H

#include <stdint.h>

#include "ogm_msg.h" // OGM_NAXES

struct profile {
	uint64_t start_us;     /* absolute time of s = 0, set by the caller */
	uint32_t ta0, tc0;     /* planned accel and cruise durations, us */
	uint32_t t1, t2, t3;   /* end of accel, cruise, decel (from start) */
	uint32_t n[OGM_NAXES]; /* steps of the planned move, per axis */
	uint32_t count[OGM_NAXES]; /* steps to issue (< n after a stop) */
	float c[OGM_NAXES];        /* 2/a_i, us^2/step: accel x = t^2/c */
	float x1[OGM_NAXES];       /* position at t1, t2, t3 (steps) */
	float x2[OGM_NAXES];
	float xend[OGM_NAXES];
};

/* Plan a move of n[i] steps per axis (0: axis stays) within vmax[i]
 * (steps/s) and amax[i] (steps/s^2). Returns OGM_OK, OGM_ERR_RANGE (too
 * many steps or too long), OGM_ERR_INVAL (a moving axis with a zero
 * limit). All n zero gives a plan of duration 0. start_us is left 0. */
int profile_plan(struct profile *p, const uint32_t n[OGM_NAXES],
                 const uint32_t vmax[OGM_NAXES],
                 const uint32_t amax[OGM_NAXES]);
/* Time of step k (1..count[axis]) in us from start_us. */
uint32_t profile_step_time(const struct profile *p, uint8_t axis, uint32_t k);
/* Decelerate from ts (us from start) at the planned acceleration; every
 * axis's count drops to the last whole step before it stops. No-op if ts
 * is already in the decel phase. */
void profile_stop(struct profile *p, uint32_t ts);

#endif /* PROFILE_H */
