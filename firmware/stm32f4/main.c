/* main.c - STM32F4 port entry: hardware init in fw.h's order, then the
 * core's main loop */
#include "board/gpio.h" // gpio_write
#include "fw.h"         // fw_init, fw_poll
#include "internal.h"

/* No crystal or no PLL lock: without an exact clock neither step timing
 * nor USB can work. Outputs stay safe and the LED flickers fast (5 Hz,
 * timed by busy loops on the 16 MHz HSI) so the board says why it is
 * dead. No watchdog runs yet, so this does not reset-loop. */
static void __attribute__((noreturn)) clock_failed(void)
{
	gpio_init();
	for (int on = 1;; on = !on) {
		gpio_write(BOARD_PIN_LED, on);
		for (volatile unsigned i = 0; i < 16000000u / 10 / 4; i++)
			;
	}
}

int main(void)
{
	if (rcc_init())
		clock_failed();
	gpio_init();     /* outputs at their safe level before anything else */
	watchdog_init(); /* latches the reset cause, then starts the IWDG */
	tim5_init();     /* clock_now_us() and timer_arm() */
	usb_init();      /* the transport; enumeration runs in its ISR */
	fw_init();
	for (;;)
		fw_poll();
}
