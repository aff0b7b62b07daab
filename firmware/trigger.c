/* trigger.c - camera trigger gating and timing */
#include "trigger.h"

#include <string.h>

#include "board/clock.h" // clock_now_us
#include "board/gpio.h"  // gpio_write
#include "board/irq.h"   // irq_save
#include "config.h"      // config_safety
#include "events.h"      // events_result
#include "fwconfig.h"    // FW_MAX_EXPOSURE_US
#include "homing.h"      // homing_active
#include "machine.h"     // machine_state
#include "motion.h"      // motion_active
#include "ogm_err.h"     // OGM_ERR_*
#include "ogm_msg.h"     // struct ogm_msg_trigger
#include "sched.h"       // sched_add
#include "shutdown.h"    // shutdown_register
#include "shutter.h"     // shutter_sensed_open
#include "stepper.h"     // stepper_last_step_us

enum { TR_IDLE, TR_WAIT, TR_ON };

static uint8_t phase;
static struct ogm_msg_trigger req;
static uint64_t start_us;
static struct sched_timer timer;
static uint8_t done_pending; /* the ISR released it: send trigger_done */
static uint64_t end_us;

static int shutter_ok(uint8_t dark)
{
	if (dark)
		return !shutter_sensed_open() && !shutter_commanded_open();
	return shutter_sensed_open() && shutter_commanded_open();
}

static uint8_t trigger_event(struct sched_timer *t)
{
	uint64_t now = t->when;
	if (phase == TR_WAIT) {
		if (!shutter_ok(req.dark)) {
			/* set_shutter is refused while a trigger waits, so the
			 * blade moved by itself: a broken shutter */
			phase = TR_IDLE;
			shutdown_enter(OGM_FAULT_SHUTTER, 0xff,
			               "shutter moved before trigger");
			return SCHED_DONE;
		}
		gpio_write(BOARD_PIN_TRIGGER, 1);
		phase = TR_ON;
		start_us = now;
		t->when = now + req.exposure_us;
		return SCHED_RESCHEDULE;
	}
	if (phase == TR_ON) {
		gpio_write(BOARD_PIN_TRIGGER, 0);
		end_us = now;
		phase = TR_IDLE;
		done_pending = 1;
	}
	return SCHED_DONE;
}

static void trigger_shutdown(void)
{
	gpio_write(BOARD_PIN_TRIGGER, 0);
	phase = TR_IDLE;
	done_pending = 0;
}

void trigger_init(void)
{
	phase = TR_IDLE;
	memset(&req, 0, sizeof(req));
	memset(&timer, 0, sizeof(timer));
	timer.func = trigger_event;
	done_pending = 0;
	gpio_write(BOARD_PIN_TRIGGER, 0);
	shutdown_register(trigger_shutdown);
}

void trigger_abort(void)
{
	irqstatus_t f = irq_save();
	if (phase != TR_IDLE) {
		sched_del(&timer);
		gpio_write(BOARD_PIN_TRIGGER, 0);
		phase = TR_IDLE;
	}
	irq_restore(f);
}

int trigger_busy(void)
{
	return phase != TR_IDLE || done_pending;
}

/* Why t cannot be accepted now (OGM_OK if it can); *detail for the result. */
static int check(const struct ogm_msg_trigger *t, int32_t *detail)
{
	uint8_t st = machine_state();
	*detail = 0;
	if (st == OGM_STATE_FAULT)
		return OGM_ERR_FAULT;
	if (st == OGM_STATE_ESTOP)
		return OGM_ERR_ESTOP;
	if (trigger_busy())
		return OGM_ERR_BUSY;
	if (t->mode != OGM_TRIG_PULSE && t->mode != OGM_TRIG_LEVEL) {
		*detail = t->mode;
		return OGM_ERR_INVAL;
	}
	if (t->dark > 1) {
		*detail = t->dark;
		return OGM_ERR_INVAL;
	}
	if (t->exposure_us == 0 || t->exposure_us > FW_MAX_EXPOSURE_US) {
		*detail = (int32_t)t->exposure_us;
		return OGM_ERR_RANGE;
	}
	if (st == OGM_STATE_MOVING || st == OGM_STATE_HOMING ||
	    motion_active() || homing_active())
		return OGM_ERR_NOT_SETTLED;
	if (!shutter_ok(t->dark)) {
		*detail = shutter_sensed_open();
		return OGM_ERR_SHUTTER;
	}
	return OGM_OK;
}

void trigger_request(const struct ogm_msg_trigger *t)
{
	int32_t detail;
	int err = check(t, &detail);
	if (err == OGM_OK) {
		uint64_t now = clock_now_us();
		uint64_t last = stepper_last_step_us();
		uint64_t settled = last ? last + config_safety()->settle_us : 0;
		req = *t;
		phase = TR_WAIT;
		timer.when = settled > now ? settled : now;
		sched_add(&timer);
	}
	events_result(OGM_MSG_ID_trigger, err, 0xff, detail);
}

void trigger_poll(void)
{
	if (!done_pending)
		return;
	done_pending = 0;
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_trigger_done;
	m.u.trigger_done.token = req.token;
	m.u.trigger_done.start_us = start_us;
	m.u.trigger_done.end_us = end_us;
	m.u.trigger_done.dark = req.dark;
	events_push(&m);
}
