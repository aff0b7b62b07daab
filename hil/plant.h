/* plant.h - the physical rig the controller drives: motors, switches,
 * shutter, e-stop
 *
 * The plant sees only the controller's output pins (step, dir, enable,
 * shutter) as timestamped edges, exactly what a logic analyser on the real
 * board would see, and drives the controller's inputs (home switches,
 * shutter sense, e-stop) through a callback. It knows nothing of the
 * firmware's state, so it is the same model for the simulator port
 * (simrig.c) and for a real controller on the bench (benchpins.c).
 *
 * Motor model, per axis (all positions in motor steps, 0 = 0 degrees):
 * - A step is a rising STEP edge; it moves one step in the direction the
 *   DIR pin had dir_setup_us before the edge (a DIR change closer to the
 *   edge than that is not yet seen by the driver: the step goes the old
 *   way and is counted in setup_violations). Steps while ENABLE is low
 *   are ignored (drivers off) and counted.
 * - Below start_rate (pull-in rate) the motor follows any step train.
 *   Above it the motor stalls when the step rate exceeds max_rate
 *   (pull-out) or the acceleration exceeds max_accel. Acceleration is
 *   estimated from the mean rates over two consecutive windows of
 *   accel_window_us, so microsecond rounding of step times (which a rotor's
 *   inertia smooths too) does not count. A reversal faster than start_rate
 *   stalls. A stalled motor does not turn: every further step is lost
 *   (counted, signed, in lost) until the step rate falls to start_rate or
 *   below, when it pulls in again at the position where it stalled.
 * - Linear axes end at hard stops: steps beyond them are lost likewise.
 * - Backlash: the axis lags the motor by up to backlash steps after a
 *   reversal (a dead band), so pos = motor position within the dead band.
 * - A forced stall (fault injection) loses every step while active.
 *
 * Home switch: linear axis: closed while pos <= switch_edge (switch_dir
 * -1) or pos >= switch_edge (+1). Continuous axis: an index flag of
 * switch_width steps ending at switch_edge on the side switch_dir points
 * to: closed while (switch_edge - pos) mod steps_per_rev < switch_width
 * (switch_dir -1, approached going negative) or (pos - switch_edge) mod
 * steps_per_rev < switch_width (+1). Each change
 * of the physical contact bounces: the input toggles bounce_count extra
 * times back and forth, evenly spaced over bounce_us, ending at the new
 * level. Faults can hold an input stuck at 0 or 1.
 *
 * Shutter: the blade opens in open_us and closes in close_us (linear
 * travel); the sense input is 1 only while fully open. A "fails to open"
 * fault keeps the blade closed. open_integral() gives the exact integral of
 * the open fraction, so the camera can average it over an exposure.
 *
 * Time is rig time in microseconds; calls must come in time order.
 */
#ifndef HIL_PLANT_H
#define HIL_PLANT_H

#include <stdint.h>

#include "board/pins.h" // enum board_pin, OGM_NAXES

#define PLANT_NAXES OGM_NAXES

/* Physical parameters of one axis. */
struct plant_axis_params {
	int fitted;            /* 0: no motor; steps counted, nothing moves */
	int continuous;        /* rotation axis: no hard stops, index flag */
	int32_t steps_per_rev; /* motor steps per 360 degrees */
	int32_t hard_min;      /* linear: lowest reachable position */
	int32_t hard_max;      /* linear: highest reachable position */
	int32_t switch_edge;   /* see the switch model above */
	int8_t switch_dir;     /* linear: -1 closed below edge, +1 above */
	int32_t switch_width;  /* continuous: flag width (steps) */
	uint32_t bounce_us;    /* contact bounce duration, 0 none */
	uint32_t bounce_count; /* extra back-and-forth toggles per change */
	double start_rate;     /* pull-in rate (steps/s): always followed */
	double max_rate;       /* pull-out rate (steps/s) */
	double max_accel;      /* steps/s^2 before the rotor loses sync */
	uint32_t accel_window_us; /* acceleration estimate window */
	int32_t backlash;         /* dead band after a reversal (steps), >= 0 */
	uint32_t dir_setup_us;    /* DIR must be stable this long before STEP */
	int32_t initial_pos;      /* position at power-on */
};

struct plant_params {
	struct plant_axis_params axis[PLANT_NAXES];
	uint32_t shutter_open_us;  /* blade travel time, closed -> open */
	uint32_t shutter_close_us; /* open -> closed */
};

/* Per-axis counters (ground truth for tests). */
struct plant_axis_stats {
	uint64_t step_edges; /* rising STEP edges seen */
	int64_t lost;        /* steps not turned (stall, hard stop), signed */
	uint64_t stalls;     /* times the motor lost sync */
	uint64_t setup_violations; /* steps with DIR changed too recently */
	uint64_t disabled_steps;   /* steps with the drivers off */
	uint64_t switch_edges;     /* input edges driven on the home switch */
};

/* Called when the plant changes one of the controller's inputs. */
typedef void (*plant_input_fn)(void *ctx, enum board_pin pin, int level,
                               uint64_t t_us);

struct plant;

/* The OGM rig's defaults, matching the host's default rig config
 * (host/rig/rig.c) and docs/hil.md "Rig defaults". */
void plant_params_default(struct plant_params *p);

/* NULL on out of memory. input (may be NULL) gets every input change,
 * including the initial levels at the first plant_advance_to(). */
struct plant *plant_new(const struct plant_params *p, plant_input_fn input,
                        void *ctx);
void plant_free(struct plant *p);

/* An output pin of the controller changed at t_us. */
void plant_output(struct plant *p, enum board_pin pin, int level,
                  uint64_t t_us);
/* Time of the next scheduled input change (bounce, shutter end of travel),
 * or UINT64_MAX. */
uint64_t plant_next_event_us(const struct plant *p);
/* Apply every scheduled change up to and including t_us. */
void plant_advance_to(struct plant *p, uint64_t t_us);

/* Drive every input with its current level again (after the controller
 * was powered up or reset, when it has not seen them yet). */
void plant_sync_inputs(struct plant *p, uint64_t t_us);

/* Current level of an input the plant drives (HOME*, SHUTTER_SENSE,
 * ESTOP), as last reported through the callback. */
int plant_input(const struct plant *p, enum board_pin pin);

/* Axis position (after backlash) and motor position, steps. */
int32_t plant_pos(const struct plant *p, int axis);
int32_t plant_motor_pos(const struct plant *p, int axis);
void plant_axis_stats(const struct plant *p, int axis,
                      struct plant_axis_stats *s);
/* Polarizer angle from axis 4, millidegrees in [0, 360000). */
int32_t plant_polarizer_mdeg(const struct plant *p);

/* Shutter open fraction now (0..1), and the integral of the open fraction
 * in microseconds from rig time 0 up to t_us (t_us >= the last event). */
double plant_shutter_open(const struct plant *p);
double plant_shutter_integral(struct plant *p, uint64_t t_us);

/* Fault hooks (fault.c). stuck: -1 released, 0 or 1 held at that level. */
void plant_set_stall(struct plant *p, int axis, int on);
void plant_set_switch_stuck(struct plant *p, int axis, int stuck,
                            uint64_t t_us);
void plant_set_bounce(struct plant *p, int axis, uint32_t bounce_us,
                      uint32_t count);
void plant_set_shutter_jam(struct plant *p, int jammed, uint64_t t_us);
void plant_set_estop(struct plant *p, int pressed, uint64_t t_us);

#endif /* HIL_PLANT_H */
