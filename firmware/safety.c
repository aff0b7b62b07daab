/* safety.c - shutdown latch, handlers, e-stop, limits, dead-man */
#include "safety.h"

#include <string.h>

#include "board/clock.h" // clock_now_us
#include "board/gpio.h"  // gpio_read
#include "board/irq.h"   // irq_save
#include "config.h"      // config_axis
#include "events.h"      // events_push
#include "fwconfig.h"    // FW_SHUTDOWN_HANDLERS
#include "machine.h"     // machine_latch
#include "ogm_msg.h"     // struct ogm_msg
#include "sched.h"       // sched_clear
#include "stepper.h"     // stepper_position

static safety_handler_fn handlers[FW_SHUTDOWN_HANDLERS];
static uint8_t nhandlers;
static uint8_t shut;   /* latched */
static uint8_t reason; /* enum ogm_fault */
static uint32_t deadman_ms;
static struct sched_timer deadman_timer;
static uint8_t switch_ignore; /* axes whose switch closing is expected */
static uint8_t switch_armed;  /* axes whose switch was seen open */

static uint8_t deadman_event(struct sched_timer *t)
{
	(void)t;
	safety_shutdown(OGM_FAULT_DEADMAN, 0xff, "host silent");
	return SCHED_DONE;
}

void safety_init(void)
{
	nhandlers = 0;
	shut = 0;
	reason = OGM_FAULT_NONE;
	deadman_ms = 0;
	memset(&deadman_timer, 0, sizeof(deadman_timer));
	deadman_timer.func = deadman_event;
	switch_ignore = 0;
	switch_armed = 0;
}

void safety_register(safety_handler_fn fn)
{
	if (nhandlers < FW_SHUTDOWN_HANDLERS)
		handlers[nhandlers++] = fn;
}

void safety_shutdown(uint8_t why, uint8_t axis, const char *text)
{
	irqstatus_t f = irq_save();
	if (shut) {
		irq_restore(f);
		return;
	}
	shut = 1;
	reason = why;
	/* Every timer goes, the dead-man's included: nothing left to time. */
	sched_clear();
	for (uint8_t i = 0; i < nhandlers; i++)
		handlers[i]();
	machine_latch(why);
	irq_restore(f);

	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_fault;
	m.u.fault.reason = why;
	m.u.fault.axis = axis;
	m.u.fault.time_us = clock_now_us();
	size_t n = strlen(text);
	if (n > OGM_FAULT_TEXT_MAX)
		n = OGM_FAULT_TEXT_MAX;
	memcpy(m.u.fault.text, text, n);
	events_push(&m);
}

int safety_is_shutdown(void)
{
	return shut;
}

uint8_t safety_reason(void)
{
	return reason;
}

void safety_clear(void)
{
	irqstatus_t f = irq_save();
	shut = 0;
	reason = OGM_FAULT_NONE;
	switch_armed = 0;
	irq_restore(f);
	safety_host_alive();
}

void safety_host_alive(void)
{
	if (shut || !deadman_ms) {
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
		safety_shutdown(OGM_FAULT_ESTOP, 0xff, "e-stop input");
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
		if (!(switch_armed & bit) || shut)
			continue;
		struct ogm_msg m;
		memset(&m, 0, sizeof(m));
		m.id = OGM_MSG_ID_limit_hit;
		m.u.limit_hit.axis = a;
		for (uint8_t i = 0; i < OGM_NAXES; i++)
			m.u.limit_hit.pos[i] = stepper_position(i);
		events_push(&m);
		safety_shutdown(OGM_FAULT_LIMIT, a, "unexpected limit switch");
		return;
	}
}
