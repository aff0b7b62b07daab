/* board/pins.h - logical pin ids of the OGM controller
 *
 * The core names pins only by these ids; each port maps them to its own
 * physical pins (and polarity) in its gpio.c. Levels are logical: 1 means
 * "asserted" for every pin (see board/gpio.h), so an active-low e-stop
 * or an open-collector trigger is the port's business, never the core's.
 */
#ifndef BOARD_PINS_H
#define BOARD_PINS_H

#include "ogm_msg.h" // OGM_NAXES

enum board_pin {
	/* outputs */
	BOARD_PIN_STEP0 = 0, /* step of axis 0; axis a is STEP0 + a */
	BOARD_PIN_DIR0 = BOARD_PIN_STEP0 + OGM_NAXES,  /* 1 = positive */
	BOARD_PIN_ENABLE = BOARD_PIN_DIR0 + OGM_NAXES, /* 1 = drivers on */
	BOARD_PIN_SHUTTER, /* 1 = open the light shutter */
	BOARD_PIN_TRIGGER, /* 1 = camera trigger asserted */
	BOARD_PIN_LED,     /* 1 = status LED lit */
	/* inputs */
	BOARD_PIN_HOME0, /* 1 = home switch of axis 0 closed; HOME0 + a */
	BOARD_PIN_ESTOP = BOARD_PIN_HOME0 + OGM_NAXES, /* 1 = e-stop pressed */
	BOARD_PIN_SHUTTER_SENSE, /* 1 = shutter sensed open */
	BOARD_PIN_STROBE,        /* 1 = camera "exposure active" */
	BOARD_PIN_COUNT
};

#define BOARD_PIN_STEP(axis) ((enum board_pin)(BOARD_PIN_STEP0 + (axis)))
#define BOARD_PIN_DIR(axis) ((enum board_pin)(BOARD_PIN_DIR0 + (axis)))
#define BOARD_PIN_HOME(axis) ((enum board_pin)(BOARD_PIN_HOME0 + (axis)))
/* Pins the core drives (the rest it only reads). */
#define BOARD_PIN_IS_OUTPUT(pin) ((int)(pin) < (int)BOARD_PIN_HOME0)

#endif /* BOARD_PINS_H */
