/* bringup.c - a first-power-on image for a new board, without the core
 *
 * Stands in for the core's three entry points (fw.h) to test the port
 * alone: the LED toggles every 500 ms from the TIM5 compare (a clock tree
 * error shows as a wrong blink rate), and every byte received on the bulk
 * OUT endpoint is sent back on bulk IN (enumeration and both data paths).
 * The watchdog is kicked from the loop as the core would. Built as
 * ogm-fw-stm32f4-bringup.elf; never part of the rig firmware.
 */
#include <stddef.h>
#include <stdint.h>

#include "board/clock.h"     // clock_now_us
#include "board/gpio.h"      // gpio_write
#include "board/timer.h"     // timer_arm
#include "board/transport.h" // transport_read, transport_write
#include "board/watchdog.h"  // watchdog_kick
#include "fw.h"

#define BLINK_US 500000u

static uint64_t next_blink;
static int led;

void fw_init(void)
{
	next_blink = clock_now_us() + BLINK_US;
	timer_arm(next_blink);
}

void fw_timer_isr(void)
{
	led = !led;
	gpio_write(BOARD_PIN_LED, led);
	next_blink += BLINK_US;
	timer_arm(next_blink);
}

void fw_poll(void)
{
	static uint8_t buf[64];
	static size_t have, sent;

	watchdog_kick();
	if (sent == have) {
		have = transport_read(buf, sizeof(buf));
		sent = 0;
	}
	if (sent < have)
		sent += transport_write(buf + sent, have - sent);
}
