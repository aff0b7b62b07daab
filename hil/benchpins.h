/* benchpins.h - `ogm-sim bench`: the plant against a REAL controller's pins
 *
 * A Linux board (e.g. a Raspberry Pi) wired to the controller's step, dir,
 * enable, shutter and trigger outputs and to its switch, e-stop and
 * shutter-sense inputs runs the same plant model (plant.h) as the
 * simulator: the controller's outputs arrive as kernel-timestamped edge
 * events through libgpiod v2, the plant's switch states go back out as
 * GPIO levels. So a lab can regression-test firmware on the real board
 * before it drives real motors. docs/hil.md "Bench HIL" says how to wire
 * and run it. The VM tier runs it on the kernel's gpio-sim (docs/vm.md);
 * no real board is attached here.
 *
 * The wiring file (one assignment per line, '#' comments):
 *
 *   chip /dev/gpiochip0            the GPIO chip (default /dev/gpiochip0)
 *   step0 17                       controller pin name, line offset
 *   home0 5 active_low             optional polarity
 *
 * Pin names: step0..4, dir0..4, enable, shutter, trigger, led (controller
 * outputs, read here) and home0..4, estop, shutter_sense, strobe
 * (controller inputs, driven here).
 */
#ifndef HIL_BENCHPINS_H
#define HIL_BENCHPINS_H

#include <stddef.h>

#include "board/pins.h" // enum board_pin, BOARD_PIN_COUNT

struct benchpins_wiring {
	char chip[128];
	int offset[BOARD_PIN_COUNT];     /* -1: not wired */
	int active_low[BOARD_PIN_COUNT]; /* 1: inverted */
};

/* Parse a wiring text. OGM_OK, or OGM_ERR_PARSE with "line N: ..." in err
 * (unknown pin, bad offset, a pin or offset given twice, no step pin). */
int benchpins_parse_wiring(const char *text, struct benchpins_wiring *w,
                           char *err, size_t errlen);
/* Logical pin by wiring name ("step0", "shutter_sense"), or -1. */
int benchpins_pin_by_name(const char *name);

/* `ogm-sim bench` (argv[0] = "bench"). */
int benchpins_main(int argc, char **argv);

#endif /* HIL_BENCHPINS_H */
