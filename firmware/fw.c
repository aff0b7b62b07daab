/* fw.c - core init, main loop pass, timer interrupt */
#include "fw.h"

#include "board/irq.h"       // irq_save
#include "board/transport.h" // transport_read
#include "board/watchdog.h"  // watchdog_kick
#include "command.h"         // command_rx
#include "config.h"          // config_init
#include "events.h"          // events_flush
#include "homing.h"          // homing_poll
#include "machine.h"         // machine_init
#include "motion.h"          // motion_init
#include "ogm_msg.h"         // OGM_FAULT_WATCHDOG
#include "safety.h"          // safety_poll
#include "sched.h"           // sched_dispatch
#include "shutdown.h"        // shutdown_init
#include "shutter.h"         // shutter_init
#include "stepper.h"         // stepper_init
#include "trigger.h"         // trigger_init

void fw_init(void)
{
	irqstatus_t f = irq_save();
	machine_init();
	config_init();
	shutdown_init(); /* before the modules that register handlers */
	safety_init();
	sched_init(); /* its handler runs first: see sched_init */
	events_init();
	stepper_init();
	motion_init();
	homing_init();
	shutter_init();
	trigger_init();
	command_init();
	irq_restore(f);
	/* nothing is known about the axes after a reset: never guess */
	machine_set_state(OGM_STATE_HOMING_REQUIRED);
	if (watchdog_caused_reset()) {
		command_set_reset_cause(OGM_FAULT_WATCHDOG);
		shutdown_enter(OGM_FAULT_WATCHDOG, 0xff, "watchdog reset");
	}
}

void fw_poll(void)
{
	uint8_t buf[64];
	size_t n;
	watchdog_kick();
	while ((n = transport_read(buf, sizeof(buf))) > 0)
		command_rx(buf, n);
	safety_poll();
	homing_poll();
	command_poll();
	trigger_poll();
	events_flush();
}

void fw_timer_isr(void)
{
	sched_dispatch();
}
