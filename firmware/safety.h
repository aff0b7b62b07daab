/* safety.h - shutdown and the conditions that trigger it
 *
 * Klipper-style: any module that finds the machine unsafe calls
 * safety_shutdown(reason, axis, text). It runs every registered handler
 * once (stepper: stop pulses, drivers off; shutter: close; trigger:
 * release), latches the machine in fault (or e-stop), and queues the
 * `fault` event. It may be called from the timer interrupt. Further calls
 * are ignored until safety_clear(): the first reason is the one reported.
 *
 * Conditions watched here: the e-stop input, a home switch closing outside
 * homing (an "unexpected limit"), and host silence longer than the
 * dead-man time. Others call safety_shutdown directly: sched (timer in the
 * past), homing (switch not found / stuck), shutter (timeout), fw (a
 * watchdog reset at boot).
 */
#ifndef SAFETY_H
#define SAFETY_H

#include <stdint.h>

typedef void (*safety_handler_fn)(void);

void safety_init(void);
/* Register a handler run at shutdown, in registration order (at most
 * FW_SHUTDOWN_HANDLERS; called from module init functions). */
void safety_register(safety_handler_fn fn);
/* Shut down: see above. reason is an enum ogm_fault, axis 0xff for none,
 * text at most OGM_FAULT_TEXT_MAX chars. */
void safety_shutdown(uint8_t reason, uint8_t axis, const char *text);
/* 1 once shut down, until safety_clear(). */
int safety_is_shutdown(void);
/* Latched reason, OGM_FAULT_NONE if none. */
uint8_t safety_reason(void);
/* Leave the shutdown latch (clear_fault); the caller checked the e-stop. */
void safety_clear(void);

/* The link saw a good frame: restart the dead-man countdown. */
void safety_host_alive(void);
/* New dead-man time (0: off), from config_safety; restarts the countdown. */
void safety_set_deadman(uint32_t ms);
/* Main loop: sample the e-stop input and the home switches. */
void safety_poll(void);
/* An axis's switch may close now without a fault (homing it, or a
 * continuous axis's index); mask is a bit per axis. */
void safety_set_switch_ignore(uint8_t mask);

#endif /* SAFETY_H */
