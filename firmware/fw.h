/* fw.h - the core's entry points, called by every port
 *
 * A port's main() does, in order:
 *   1. its own hardware init: clocks, GPIO (all outputs at their safe
 *      level, see board/gpio.h), the step timer, the transport, and the
 *      watchdog (board/watchdog.h);
 *   2. fw_init();
 *   3. for (;;) fw_poll();
 * and its step-timer interrupt handler calls fw_timer_isr().
 *
 * The core keeps all its state in static storage and fw_init() resets all
 * of it, so the sim port can "power-cycle" the core by calling fw_init()
 * again without reloading the program.
 */
#ifndef FW_H
#define FW_H

/* Reset every core module; leaves the machine in "homing required" (or
 * in "fault" after a watchdog reset). Call with interrupts enabled or
 * disabled; it arms no timer except the dead-man's when configured. */
void fw_init(void);
/* One pass of the main loop: kick the watchdog, read the transport and
 * execute commands, sample the inputs (e-stop, switches, shutter sense),
 * send queued events. Never blocks. */
void fw_poll(void);
/* The step timer's interrupt: runs every sched timer that is due and
 * re-arms board/timer.h for the next one. */
void fw_timer_isr(void);

#endif /* FW_H */
