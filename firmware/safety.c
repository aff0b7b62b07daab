/* safety.c - e-stop input, unexpected limit switch, dead-man */
#include "safety.h"

#include <string.h>

#include "board/clock.h" // clock_now_us
#include "board/gpio.h"  // gpio_read
#include "board/irq.h"   // irq_save
#include "config.h"      // config_axis
#include "events.h"      // events_push
#include "ogm_msg.h"     // struct ogm_msg
#include "sched.h"       // sched_mod
#include "shutdown.h"    // shutdown_enter
#include "stepper.h"     // stepper_position

static uint32_t deadman_ms;
static struct sched_timer deadman_timer;
static uint8_t switch_ignore; /* axes whose switch closing is expected */
static uint8_t switch_armed;  /* axes whose switch was seen open */

static uint8_t deadman_event(struct sched_timer *t)
{
	(void)t;
	shutdown_enter(OGM_FAULT_DEADMAN, 0xff, "host silent");
	return SCHED_DONE;
}

void safety_init(void)
{
	deadman_ms = 0;
	memset(&deadman_timer, 0, sizeof(deadman_timer));
	deadman_timer.func = deadman_event;
	switch_ignore = 0;
	switch_armed = 0;
}

void safety_rearm(void)
{
	irqstatus_t f = irq_save();
	switch_armed = 0;
	irq_restore(f);
	safety_host_alive();
}

void safety_host_alive(void)
{
	if (shutdown_latched() || !deadman_ms) {
		sched_del(&deadman_timer);
		return;
	}
	sched_mod(&deadman_timer, clock_now_us() + (uint64_t)deadman_ms * 1000);
}

void safety_set_deadman(uint32_t ms)
{
	deadman_ms = ms;
	safety_host_alive();
}

void safety_set_switch_ignore(uint8_t mask)
{
	irqstatus_t f = irq_save();
	switch_ignore = mask;
	switch_armed &= (uint8_t)~mask;
	irq_restore(f);
}

void safety_poll(void)
{
	if (gpio_read(BOARD_PIN_ESTOP)) {
		shutdown_enter(OGM_FAULT_ESTOP, 0xff, "e-stop input");
		return;
	}
	for (uint8_t a = 0; a < OGM_NAXES; a++) {
		const struct ogm_msg_config_axis *c = config_axis(a);
		uint8_t bit = (uint8_t)(1u << a);
		if (!(c->flags & OGM_AXIS_F_ENABLED) || !c->home_dir ||
		    (c->flags & OGM_AXIS_F_CONTINUOUS) || (switch_ignore & bit))
			continue;
		if (!gpio_read(BOARD_PIN_HOME(a))) {
			switch_armed |= bit; /* seen open: closing is a fault */
			continue;
		}
		if (!(switch_armed & bit) || shutdown_latched())
			continue;
		struct ogm_msg m;
		memset(&m, 0, sizeof(m));
		m.id = OGM_MSG_ID_limit_hit;
		m.u.limit_hit.axis = a;
		for (uint8_t i = 0; i < OGM_NAXES; i++)
			m.u.limit_hit.pos[i] = stepper_position(i);
		events_push(&m);
		shutdown_enter(OGM_FAULT_LIMIT, a, "unexpected limit switch");
		return;
	}
}
