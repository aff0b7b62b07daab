/* homing.c - fast approach, back off, slow approach, offset */
#include "homing.h"

#include <string.h>

#include "board/gpio.h" // gpio_read
#include "config.h"     // config_axis
#include "events.h"     // events_push
#include "machine.h"    // machine_set_homed
#include "motion.h"     // motion_start
#include "ogm_err.h"    // OGM_OK
#include "ogm_msg.h"    // OGM_FAULT_HOME_*
#include "safety.h"     // safety_set_switch_ignore
#include "shutdown.h"   // shutdown_enter
#include "stepper.h"    // stepper_position

enum stage {
	ST_IDLE,
	ST_CLEAR,   /* backing off a switch closed at the start */
	ST_FAST,    /* fast approach */
	ST_BACKOFF, /* back off after the fast approach */
	ST_SLOW,    /* slow approach */
	ST_RELEASE, /* leave the switch */
};

static uint8_t todo;   /* axes still to home */
static uint8_t mask0;  /* axes asked for */
static uint8_t axis;   /* axis being homed */
static uint8_t stage;  /* enum stage */
static uint8_t active; /* homing in progress */

static int switch_closed(uint8_t a)
{
	return gpio_read(BOARD_PIN_HOME(a));
}

/* Move axis a by delta steps at speed v (steps/s), optionally stopping
 * on the switch. */
static int go(uint8_t a, int64_t delta, uint32_t v, int on_switch)
{
	const struct ogm_msg_config_axis *c = config_axis(a);
	int32_t target[OGM_NAXES] = {0};
	uint32_t vmax[OGM_NAXES] = {0}, amax[OGM_NAXES] = {0};
	target[a] = (int32_t)(stepper_position(a) + delta);
	vmax[a] = v;
	amax[a] = c->max_accel;
	return motion_start((uint8_t)(1u << a), target, vmax, amax,
	                    on_switch ? (uint8_t)(1u << a) : 0);
}

static void fail(uint8_t reason, const char *text)
{
	active = 0;
	stage = ST_IDLE;
	safety_set_switch_ignore(0);
	shutdown_enter(reason, axis, text);
}

/* Begin stage st of the current axis. */
static void begin(uint8_t st)
{
	const struct ogm_msg_config_axis *c = config_axis(axis);
	int8_t d = c->home_dir;
	int err = OGM_OK;
	stage = st;
	switch (st) {
	case ST_CLEAR:
		err = go(axis, -(int64_t)d * c->home_backoff, c->home_slow, 0);
		break;
	case ST_FAST:
		err = go(axis, (int64_t)d * c->home_travel, c->home_fast, 1);
		break;
	case ST_BACKOFF:
		err = go(axis, -(int64_t)d * c->home_backoff, c->home_fast, 0);
		break;
	case ST_SLOW:
		err = go(axis, (int64_t)d * 2 * c->home_backoff, c->home_slow,
		         1);
		break;
	case ST_RELEASE:
		err = go(axis, -(int64_t)d * c->home_backoff, c->home_slow, 0);
		break;
	default:
		break;
	}
	if (err)
		fail(OGM_FAULT_INTERNAL, "homing move refused");
}

static void finish_all(void)
{
	active = 0;
	stage = ST_IDLE;
	safety_set_switch_ignore(0);
	machine_update_homed();
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_homed;
	m.u.homed.mask = mask0;
	for (uint8_t i = 0; i < OGM_NAXES; i++)
		m.u.homed.pos[i] = stepper_position(i);
	events_push(&m);
}

/* Pick the next axis in todo and start it; finish when none is left. */
static void next_axis(void)
{
	while (todo) {
		uint8_t a = 0;
		while (!(todo & (1u << a)))
			a++;
		todo &= (uint8_t) ~(1u << a);
		axis = a;
		const struct ogm_msg_config_axis *c = config_axis(a);
		if (!c->home_dir) {
			stepper_set_position(a, c->home_offset);
			machine_set_homed(machine_homed() | (uint8_t)(1u << a));
			continue;
		}
		safety_set_switch_ignore((uint8_t)(1u << a));
		begin(switch_closed(a) ? ST_CLEAR : ST_FAST);
		return;
	}
	finish_all();
}

void homing_init(void)
{
	todo = mask0 = axis = 0;
	stage = ST_IDLE;
	active = 0;
}

int homing_start(uint8_t mask)
{
	todo = mask0 = mask;
	active = 1;
	/* the axes being homed lose their homed bit until they are done */
	machine_set_homed(machine_homed() & (uint8_t)~mask);
	next_axis();
	return OGM_OK;
}

void homing_poll(void)
{
	if (!active || stage == ST_IDLE || !motion_take_done())
		return;
	const struct ogm_msg_config_axis *c = config_axis(axis);
	switch (stage) {
	case ST_CLEAR:
		if (switch_closed(axis))
			fail(OGM_FAULT_HOME_STUCK, "home switch stuck closed");
		else
			begin(ST_FAST);
		break;
	case ST_FAST:
		if (!stepper_hit_switch(axis))
			fail(OGM_FAULT_HOME_NOT_FOUND, "home switch not found");
		else
			begin(ST_BACKOFF);
		break;
	case ST_BACKOFF:
		if (switch_closed(axis))
			fail(OGM_FAULT_HOME_STUCK, "home switch stuck closed");
		else
			begin(ST_SLOW);
		break;
	case ST_SLOW:
		if (!stepper_hit_switch(axis)) {
			fail(OGM_FAULT_HOME_NOT_FOUND, "home switch lost");
		} else {
			stepper_set_position(axis, c->home_offset);
			begin(ST_RELEASE);
		}
		break;
	case ST_RELEASE:
		if (switch_closed(axis)) {
			fail(OGM_FAULT_HOME_STUCK, "home switch stuck closed");
		} else {
			machine_set_homed(machine_homed() |
			                  (uint8_t)(1u << axis));
			next_axis();
		}
		break;
	default:
		break;
	}
}

void homing_abort(void)
{
	if (!active)
		return;
	motion_stop();
	todo = 0;
	stage = ST_IDLE;
	active = 0;
	safety_set_switch_ignore(0);
}

int homing_active(void)
{
	return active;
}
