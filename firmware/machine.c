/* machine.c - state, homed axes, the fault latch */
#include "machine.h"

#include "board/gpio.h" // gpio_write (status LED)
#include "board/irq.h"  // irq_save
#include "config.h"     // config_axis
#include "ogm_err.h"    // OGM_ERR_*
#include "ogm_msg.h"    // enum ogm_state

static uint8_t state;
static uint8_t homed;

void machine_init(void)
{
	state = OGM_STATE_BOOT;
	homed = 0;
}

uint8_t machine_state(void)
{
	return state;
}

void machine_set_state(uint8_t s)
{
	irqstatus_t f = irq_save();
	/* the latch wins over anything the main loop decided meanwhile */
	if (state != OGM_STATE_FAULT && state != OGM_STATE_ESTOP)
		state = s;
	irq_restore(f);
	/* LED: lit when ready (idle/moving), off otherwise */
	gpio_write(BOARD_PIN_LED,
	           state == OGM_STATE_IDLE || state == OGM_STATE_MOVING);
}

uint8_t machine_homed(void)
{
	return homed;
}

void machine_set_homed(uint8_t mask)
{
	homed = mask;
}

uint8_t machine_unhomed(void)
{
	uint8_t m = 0;
	for (uint8_t a = 0; a < OGM_NAXES; a++)
		if ((config_axis(a)->flags & OGM_AXIS_F_ENABLED) &&
		    !(homed & (1u << a)))
			m |= (uint8_t)(1u << a);
	return m;
}

void machine_update_homed(void)
{
	if (state != OGM_STATE_HOMING_REQUIRED && state != OGM_STATE_HOMING &&
	    state != OGM_STATE_IDLE && state != OGM_STATE_BOOT)
		return;
	uint8_t enabled = 0;
	for (uint8_t a = 0; a < OGM_NAXES; a++)
		if (config_axis(a)->flags & OGM_AXIS_F_ENABLED)
			enabled |= (uint8_t)(1u << a);
	machine_set_state(enabled && !machine_unhomed()
	                          ? OGM_STATE_IDLE
	                          : OGM_STATE_HOMING_REQUIRED);
}

void machine_latch(uint8_t reason)
{
	irqstatus_t f = irq_save();
	state = (reason == OGM_FAULT_ESTOP || reason == OGM_FAULT_ESTOP_CMD)
	                ? OGM_STATE_ESTOP
	                : OGM_STATE_FAULT;
	homed = 0; /* positions are no longer trusted */
	irq_restore(f);
	gpio_write(BOARD_PIN_LED, 0);
}

void machine_clear(void)
{
	irqstatus_t f = irq_save();
	state = OGM_STATE_HOMING_REQUIRED;
	homed = 0;
	irq_restore(f);
}

int machine_move_allowed(void)
{
	switch (state) {
	case OGM_STATE_IDLE:
		return OGM_OK;
	case OGM_STATE_HOMING_REQUIRED:
		return OGM_ERR_NOT_HOMED;
	case OGM_STATE_HOMING:
	case OGM_STATE_MOVING:
		return OGM_ERR_BUSY;
	case OGM_STATE_FAULT:
		return OGM_ERR_FAULT;
	case OGM_STATE_ESTOP:
		return OGM_ERR_ESTOP;
	default:
		return OGM_ERR_STATE;
	}
}
