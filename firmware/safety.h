/* safety.h - the watched conditions that shut the machine down
 *
 * The e-stop input, a home switch closing outside homing (an "unexpected
 * limit"), and host silence longer than the dead-man time. Each calls
 * shutdown_enter() (shutdown.h), which does the rest; the other modules
 * that detect a fault of their own call it directly.
 */
#ifndef SAFETY_H
#define SAFETY_H

#include <stdint.h>

void safety_init(void);
/* After shutdown_clear(): every switch must be seen open again before its
 * closing counts, and the dead-man countdown restarts. */
void safety_rearm(void);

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
