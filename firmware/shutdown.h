/* shutdown.h - the shutdown latch, its handlers and the fault event
 *
 * Klipper-style: any module that finds the machine unsafe calls
 * shutdown_enter(reason, axis, text). It runs every registered handler
 * once (sched: drop every timer; stepper: stop pulses, drivers off;
 * shutter: close; trigger: release), latches the machine in fault (or
 * e-stop), and queues the `fault` event. It may be called from the timer
 * interrupt. Further calls are ignored until shutdown_clear(): the first
 * reason is the one reported.
 *
 * Callers: safety (e-stop input, unexpected limit, dead-man), sched (timer
 * in the past), homing (switch not found / stuck), shutter (timeout),
 * trigger (shutter moved by itself), command (estop), fw (a watchdog reset
 * at boot). shutdown itself calls only machine (the latch) and events:
 * what the modules above it must do at shutdown is a handler they
 * register, so no call goes back up to them.
 */
#ifndef SHUTDOWN_H
#define SHUTDOWN_H

#include <stdint.h>

typedef void (*shutdown_handler_fn)(void);

void shutdown_init(void);
/* Register a handler run at shutdown, in registration order (at most
 * FW_SHUTDOWN_HANDLERS; called from module init functions). */
void shutdown_register(shutdown_handler_fn fn);
/* Shut down: see above. reason is an enum ogm_fault, axis 0xff for none,
 * text at most OGM_FAULT_TEXT_MAX chars. */
void shutdown_enter(uint8_t reason, uint8_t axis, const char *text);
/* 1 once shut down, until shutdown_clear(). */
int shutdown_latched(void);
/* Latched reason, OGM_FAULT_NONE if none. */
uint8_t shutdown_reason(void);
/* Leave the shutdown latch (clear_fault); the caller checked the e-stop. */
void shutdown_clear(void);

#endif /* SHUTDOWN_H */
