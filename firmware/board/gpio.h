/* board/gpio.h - digital pins, by logical id
 *
 * Contract for every port:
 * - Before fw_init() the port configures every output of board/pins.h to
 *   its safe level (logical 0: no step, drivers off, shutter closed,
 *   trigger released, LED off) and every input as an input.
 * - Levels are logical (1 = asserted, see board/pins.h); the port applies
 *   the polarity of its wiring.
 * - gpio_write/gpio_read are callable from the timer interrupt and from
 *   the main loop, take well under a microsecond, and never block.
 */
#ifndef BOARD_GPIO_H
#define BOARD_GPIO_H

#include "board/pins.h" // enum board_pin

/* Drive an output pin; val is 0 or 1. Ignores input pins. */
void gpio_write(enum board_pin pin, int val);
/* Read a pin's logical level (an output reads back its driven level). */
int gpio_read(enum board_pin pin);

#endif /* BOARD_GPIO_H */
