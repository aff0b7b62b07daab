/* board/clock.h - the controller's time base
 *
 * A monotonic microsecond counter that starts near 0 at reset and never
 * wraps in practice (64 bits). Every timestamp on the wire (status,
 * move_done, trigger_done, fault, clock) is this clock.
 */
#ifndef BOARD_CLOCK_H
#define BOARD_CLOCK_H

#include <stdint.h>

/* Microseconds since reset; safe from interrupts and the main loop. */
uint64_t clock_now_us(void);

#endif /* BOARD_CLOCK_H */
