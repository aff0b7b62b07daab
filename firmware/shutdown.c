/* shutdown.c - shutdown latch, handlers, the fault event */
#include "shutdown.h"

#include <string.h>

#include "board/clock.h" // clock_now_us
#include "board/irq.h"   // irq_save
#include "events.h"      // events_push
#include "fwconfig.h"    // FW_SHUTDOWN_HANDLERS
#include "machine.h"     // machine_latch
#include "ogm_msg.h"     // struct ogm_msg

static shutdown_handler_fn handlers[FW_SHUTDOWN_HANDLERS];
static uint8_t nhandlers;
static uint8_t shut;   /* latched */
static uint8_t reason; /* enum ogm_fault */

void shutdown_init(void)
{
	nhandlers = 0;
	shut = 0;
	reason = OGM_FAULT_NONE;
}

void shutdown_register(shutdown_handler_fn fn)
{
	if (nhandlers < FW_SHUTDOWN_HANDLERS)
		handlers[nhandlers++] = fn;
}

void shutdown_enter(uint8_t why, uint8_t axis, const char *text)
{
	irqstatus_t f = irq_save();
	if (shut) {
		irq_restore(f);
		return;
	}
	shut = 1;
	reason = why;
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

int shutdown_latched(void)
{
	return shut;
}

uint8_t shutdown_reason(void)
{
	return reason;
}

void shutdown_clear(void)
{
	irqstatus_t f = irq_save();
	shut = 0;
	reason = OGM_FAULT_NONE;
	irq_restore(f);
}
