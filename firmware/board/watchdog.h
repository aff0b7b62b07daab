/* board/watchdog.h - the hardware watchdog
 *
 * The port starts the watchdog before fw_init() with a timeout of
 * WATCHDOG_TIMEOUT_MS or less (STM32F4: the independent watchdog, IWDG);
 * fw_poll() kicks it on every pass of the main loop, so a hung main loop
 * resets the controller. After such a reset the core reports
 * OGM_FAULT_WATCHDOG in identify_reply.reset_cause and latches the fault.
 */
#ifndef BOARD_WATCHDOG_H
#define BOARD_WATCHDOG_H

#define WATCHDOG_TIMEOUT_MS 250 /* upper bound every port guarantees */

/* Restart the watchdog countdown. */
void watchdog_kick(void);
/* 1 if the last reset was caused by the watchdog, else 0. */
int watchdog_caused_reset(void);

#endif /* BOARD_WATCHDOG_H */
