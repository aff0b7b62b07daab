/* shutter.c - light shutter with a sensed-state deadline */
#include "shutter.h"

#include <string.h>

#include "board/clock.h" // clock_now_us
#include "board/gpio.h"  // gpio_write
#include "config.h"      // config_safety
#include "ogm_msg.h"     // OGM_FAULT_SHUTTER
#include "sched.h"       // sched_mod
#include "shutdown.h"    // shutdown_enter

static uint8_t cmd_open;
static struct sched_timer deadline;

static uint8_t deadline_event(struct sched_timer *t)
{
	(void)t;
	if (shutter_sensed_open() != cmd_open)
		shutdown_enter(OGM_FAULT_SHUTTER, 0xff,
		               cmd_open ? "shutter did not open"
		                        : "shutter did not close");
	return SCHED_DONE;
}

static void shutter_shutdown(void)
{
	cmd_open = 0;
	gpio_write(BOARD_PIN_SHUTTER, 0);
}

void shutter_init(void)
{
	cmd_open = 0;
	memset(&deadline, 0, sizeof(deadline));
	deadline.func = deadline_event;
	gpio_write(BOARD_PIN_SHUTTER, 0);
	shutdown_register(shutter_shutdown);
}

void shutter_set(int open)
{
	cmd_open = open ? 1 : 0;
	gpio_write(BOARD_PIN_SHUTTER, cmd_open);
	sched_mod(&deadline,
	          clock_now_us() +
	                  (uint64_t)config_safety()->shutter_timeout_ms * 1000);
}

int shutter_commanded_open(void)
{
	return cmd_open;
}

int shutter_sensed_open(void)
{
	return gpio_read(BOARD_PIN_SHUTTER_SENSE);
}
