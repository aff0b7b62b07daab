/* gpio.c - board/gpio.h: the logical pins of board/pins.h on a Black Pill
 *
 * The pin map (docs/stm32f4.md has the same table for the wiring):
 *
 *   axis a     STEP           DIR
 *   0 camera   PB12           PA1
 *   1 stage    PB13           PA2
 *   2 light el PB14           PA3
 *   3 light az PB15           PA4
 *   4 polar.   PA8            PA5
 *
 *   ENABLE PA6 (active low: the drivers' /EN), SHUTTER PB8, TRIGGER PB9,
 *   LED PC13 (the board's blue LED, to 3.3 V: active low)
 *   HOME0..4 PB0 PB1 PB10 PA7 PA15, ESTOP PB3, SHUTTER_SENSE PB4,
 *   STROBE PB5; all inputs pulled up.
 *
 * Switch wiring is normally closed to GND: a pressed e-stop, a reached
 * home switch and a broken wire all read high = asserted, so a cut cable
 * stops the machine instead of hiding a switch. The shutter sensor and
 * the camera strobe are open-collector outputs that pull low when active.
 * PB3/PB4/PA15 leave their JTAG roles; SWD (PA13/PA14) stays usable. PA9,
 * PA10 (USART1), PB6, PB7 (I2C1) and PA0 (the KEY button) are left free.
 */
#include <stdint.h>

#include "board/gpio.h"
#include "board/pins.h"
#include "internal.h" // gpio_init, gpio_force_safe
#include "stm32f4.h"

enum { PA = 0, PB = 1, PC = 2 };

#define ACTIVE_LOW 0x01u /* logical 1 is a low pin level */
#define PULL_UP 0x02u    /* inputs: internal pull-up */

struct pin_map {
	uint8_t port;  /* PA, PB, PC */
	uint8_t pin;   /* 0..15 */
	uint8_t flags; /* ACTIVE_LOW, PULL_UP */
};

static const struct pin_map pin_map[BOARD_PIN_COUNT] = {
        [BOARD_PIN_STEP0 + 0] = {PB, 12, 0},
        [BOARD_PIN_STEP0 + 1] = {PB, 13, 0},
        [BOARD_PIN_STEP0 + 2] = {PB, 14, 0},
        [BOARD_PIN_STEP0 + 3] = {PB, 15, 0},
        [BOARD_PIN_STEP0 + 4] = {PA, 8, 0},
        [BOARD_PIN_DIR0 + 0] = {PA, 1, 0},
        [BOARD_PIN_DIR0 + 1] = {PA, 2, 0},
        [BOARD_PIN_DIR0 + 2] = {PA, 3, 0},
        [BOARD_PIN_DIR0 + 3] = {PA, 4, 0},
        [BOARD_PIN_DIR0 + 4] = {PA, 5, 0},
        [BOARD_PIN_ENABLE] = {PA, 6, ACTIVE_LOW},
        [BOARD_PIN_SHUTTER] = {PB, 8, 0},
        [BOARD_PIN_TRIGGER] = {PB, 9, 0},
        [BOARD_PIN_LED] = {PC, 13, ACTIVE_LOW},
        [BOARD_PIN_HOME0 + 0] = {PB, 0, PULL_UP},
        [BOARD_PIN_HOME0 + 1] = {PB, 1, PULL_UP},
        [BOARD_PIN_HOME0 + 2] = {PB, 10, PULL_UP},
        [BOARD_PIN_HOME0 + 3] = {PA, 7, PULL_UP},
        [BOARD_PIN_HOME0 + 4] = {PA, 15, PULL_UP},
        [BOARD_PIN_ESTOP] = {PB, 3, PULL_UP},
        [BOARD_PIN_SHUTTER_SENSE] = {PB, 4, PULL_UP | ACTIVE_LOW},
        [BOARD_PIN_STROBE] = {PB, 5, PULL_UP | ACTIVE_LOW},
};
_Static_assert(OGM_NAXES == 5, "pin map is for five axes");

/* Level of a logical 0 on an output. */
static uint32_t safe_bsrr(const struct pin_map *m)
{
	uint32_t bit = 1u << m->pin;
	return (m->flags & ACTIVE_LOW) ? bit : bit << 16;
}

/* One BSRR store per port: every output of a port reaches its safe
 * level in the same cycle. */
void gpio_force_safe(void)
{
	uint32_t bsrr[PC + 1] = {0};
	for (int p = 0; p < (int)BOARD_PIN_HOME0; p++)
		bsrr[pin_map[p].port] |= safe_bsrr(&pin_map[p]);
	for (int port = PA; port <= PC; port++)
		if (bsrr[port])
			GPIO_PORT(port)->bsrr = bsrr[port];
}

void gpio_init(void)
{
	RCC->ahb1enr |=
	        RCC_AHB1ENR_GPIOAEN | RCC_AHB1ENR_GPIOBEN | RCC_AHB1ENR_GPIOCEN;
	(void)RCC->ahb1enr; /* clock on before the first port access */

	for (int p = 0; p < BOARD_PIN_COUNT; p++) {
		const struct pin_map *m = &pin_map[p];
		volatile struct gpio_regs *g = GPIO_PORT(m->port);
		unsigned sh = 2u * m->pin;
		if (BOARD_PIN_IS_OUTPUT(p)) {
			/* Level before mode: the pin never glitches to the
			 * unsafe level while it becomes an output. */
			g->bsrr = safe_bsrr(m);
			g->otyper &= ~(1u << m->pin);
			g->ospeedr = (g->ospeedr & ~(3u << sh)) |
			             GPIO_SPEED_HIGH << sh;
			g->pupdr &= ~(3u << sh);
			g->moder = (g->moder & ~(3u << sh)) | GPIO_MODE_OUT
			                                              << sh;
		} else {
			uint32_t pull = (m->flags & PULL_UP) ? GPIO_PULL_UP
			                                     : GPIO_PULL_NONE;
			g->pupdr = (g->pupdr & ~(3u << sh)) | pull << sh;
			g->moder = (g->moder & ~(3u << sh)) | GPIO_MODE_IN
			                                              << sh;
		}
	}
}

void gpio_write(enum board_pin pin, int val)
{
	if ((unsigned)pin >= BOARD_PIN_COUNT || !BOARD_PIN_IS_OUTPUT(pin))
		return;
	const struct pin_map *m = &pin_map[pin];
	uint32_t bit = 1u << m->pin;
	int high = (val != 0) != ((m->flags & ACTIVE_LOW) != 0);
	GPIO_PORT(m->port)->bsrr = high ? bit : bit << 16;
}

int gpio_read(enum board_pin pin)
{
	if ((unsigned)pin >= BOARD_PIN_COUNT)
		return 0;
	const struct pin_map *m = &pin_map[pin];
	volatile struct gpio_regs *g = GPIO_PORT(m->port);
	/* An output reads back what it drives (ODR), not the pin. */
	uint32_t reg = BOARD_PIN_IS_OUTPUT(pin) ? g->odr : g->idr;
	int high = (reg >> m->pin) & 1u;
	return high != ((m->flags & ACTIVE_LOW) != 0);
}
