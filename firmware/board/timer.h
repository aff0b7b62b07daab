/* board/timer.h - the one hardware timer the scheduler (sched.c) runs on
 *
 * All timed work of the core (step pulses, trigger pulses, the dead-man
 * and shutter deadlines) is a sched timer; sched keeps them sorted and
 * programs this single one-shot compare with the earliest. The port's
 * timer interrupt calls fw_timer_isr() (fw.h), which re-arms it.
 *
 * Times are absolute microseconds of board/clock.h.
 */
#ifndef BOARD_TIMER_H
#define BOARD_TIMER_H

#include <stdint.h>

/* Make the port call fw_timer_isr() once at time when_us (clock_now_us()
 * >= when_us by then). Replaces any earlier arming. If when_us is already
 * past, the interrupt fires as soon as possible. Called with IRQs
 * disabled or from the timer interrupt itself. */
void timer_arm(uint64_t when_us);
/* Cancel the pending interrupt, if any. */
void timer_disarm(void);

#endif /* BOARD_TIMER_H */
