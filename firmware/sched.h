/* sched.h - software timers on the one hardware timer (board/timer.h)
 *
 * Klipper-style: a timer is a caller-owned struct with an absolute time
 * and a function; the function runs from the timer interrupt and either
 * finishes (SCHED_DONE) or sets t->when to its next time and asks to run
 * again (SCHED_RESCHEDULE). A timer that runs more than
 * FW_SCHED_MAX_LATE_US after its time, or is added that far in the past,
 * shuts the machine down (OGM_FAULT_TIMER_PAST): step timing can no longer
 * be trusted.
 */
#ifndef SCHED_H
#define SCHED_H

#include <stdint.h>

struct sched_timer;
typedef uint8_t (*sched_fn)(struct sched_timer *t);

enum { SCHED_DONE = 0, SCHED_RESCHEDULE = 1 };

struct sched_timer {
	uint64_t when;            /* absolute clock_now_us() time */
	sched_fn func;            /* runs in the timer interrupt */
	struct sched_timer *next; /* sched's list; owned by sched */
	uint8_t queued;           /* 1 while in the list */
};

void sched_init(void);
/* Queue t at t->when (t must not be queued). IRQ-safe. */
void sched_add(struct sched_timer *t);
/* Remove t if queued; no-op otherwise. IRQ-safe. */
void sched_del(struct sched_timer *t);
/* Move t to a new time (del + add). IRQ-safe. */
void sched_mod(struct sched_timer *t, uint64_t when);
/* Timer interrupt body: run every due timer, re-arm the hardware timer. */
void sched_dispatch(void);
/* Drop every timer (the shutdown handler registered by sched_init). A
 * timer function running right now that asks to be rescheduled is dropped
 * too. */
void sched_clear(void);
/* Time of the earliest queued timer, or UINT64_MAX. */
uint64_t sched_next(void);

#endif /* SCHED_H */
