/* command.c - link, decode, dispatch, result */
#include "command.h"

#include <string.h>

#include "board/clock.h"     // clock_now_us
#include "board/gpio.h"      // gpio_read
#include "board/transport.h" // transport_write
#include "config.h"          // config_set_axis
#include "events.h"          // events_result
#include "fwconfig.h"        // OGM_FW_BUILD_ID
#include "homing.h"          // homing_start
#include "bounds.h"          // bounds_check_move
#include "machine.h"         // machine_state
#include "motion.h"          // motion_start
#include "ogm_err.h"         // OGM_ERR_*
#include "ogm_link.h"        // ogm_link_ctrl
#include "ogm_msg.h"         // struct ogm_msg
#include "safety.h"          // safety_host_alive
#include "shutdown.h"        // shutdown_enter
#include "shutter.h"         // shutter_set
#include "stepper.h"         // stepper_position
#include "trigger.h"         // trigger_request

#define ALL_AXES ((uint8_t)((1u << OGM_NAXES) - 1))
#define NO_AXIS 0xff

static struct ogm_link_ctrl link;
static uint8_t reset_cause;

static void link_write(void *ctx, const uint8_t *buf, size_t len)
{
	(void)ctx;
	transport_write(buf, len);
}

static void reply(const struct ogm_msg *m)
{
	events_push(m);
}

static uint8_t first_bit(uint8_t mask)
{
	for (uint8_t a = 0; a < 8; a++)
		if (mask & (1u << a))
			return a;
	return NO_AXIS;
}

/* Refusal of a motion command by state; OGM_OK when idle. */
static int refuse_state(uint8_t cmd, uint8_t mask)
{
	int err = machine_move_allowed();
	if (err == OGM_ERR_NOT_HOMED) {
		uint8_t un = machine_unhomed();
		uint8_t a = first_bit(un & mask);
		events_result(cmd, err, a != NO_AXIS ? a : first_bit(un), un);
		return err;
	}
	if (err) {
		events_result(cmd, err, NO_AXIS, machine_state());
		return err;
	}
	if (trigger_busy()) {
		events_result(cmd, OGM_ERR_BUSY, NO_AXIS, 0);
		return OGM_ERR_BUSY;
	}
	return OGM_OK;
}

static void bounds_of(uint32_t vmax[OGM_NAXES], uint32_t amax[OGM_NAXES])
{
	for (uint8_t a = 0; a < OGM_NAXES; a++) {
		vmax[a] = config_axis(a)->max_speed;
		amax[a] = config_axis(a)->max_accel;
	}
}

/* Checks and starts a move of mask to target; sends the result. */
static void do_move(uint8_t cmd, uint8_t mask, const int32_t *target)
{
	if (mask & ~ALL_AXES) {
		events_result(cmd, OGM_ERR_AXIS, first_bit(mask & ~ALL_AXES),
		              mask);
		return;
	}
	if (!mask) {
		events_result(cmd, OGM_ERR_INVAL, NO_AXIS, 0);
		return;
	}
	if (refuse_state(cmd, mask))
		return;
	uint8_t axis;
	int32_t detail;
	int err = bounds_check_move(mask, target, &axis, &detail);
	if (err) {
		events_result(cmd, err, axis, detail);
		return;
	}
	uint32_t vmax[OGM_NAXES], amax[OGM_NAXES];
	bounds_of(vmax, amax);
	err = motion_start(mask, target, vmax, amax, 0);
	if (err) {
		events_result(cmd, err, NO_AXIS, 0);
		return;
	}
	machine_set_state(OGM_STATE_MOVING);
	events_result(cmd, OGM_OK, NO_AXIS, 0);
}

static void do_identify(const struct ogm_msg_identify *c)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_identify_reply;
	m.u.identify_reply.proto_version = OGM_PROTO_VERSION;
	m.u.identify_reply.dict_hash = ogm_msg_dict_hash();
	m.u.identify_reply.build_id = OGM_FW_BUILD_ID;
	m.u.identify_reply.naxes = OGM_NAXES;
	m.u.identify_reply.reset_cause = reset_cause;
	strncpy(m.u.identify_reply.fw_version, OGM_FW_VERSION,
	        OGM_FW_VERSION_MAX);
	reply(&m);
	events_result(OGM_MSG_ID_identify,
	              c->proto_version == OGM_PROTO_VERSION ? OGM_OK
	                                                    : OGM_ERR_VERSION,
	              NO_AXIS, OGM_PROTO_VERSION);
}

static void do_get_axis(const struct ogm_msg_get_axis *c)
{
	if (c->axis >= OGM_NAXES) {
		events_result(OGM_MSG_ID_get_axis, OGM_ERR_AXIS, c->axis, 0);
		return;
	}
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_axis_config;
	memcpy(&m.u.axis_config, config_axis(c->axis), sizeof(m.u.axis_config));
	reply(&m);
	events_result(OGM_MSG_ID_get_axis, OGM_OK, c->axis, 0);
}

static void do_config_axis(const struct ogm_msg_config_axis *c)
{
	uint8_t st = machine_state();
	if (st == OGM_STATE_MOVING || st == OGM_STATE_HOMING ||
	    motion_active()) {
		events_result(OGM_MSG_ID_config_axis, OGM_ERR_BUSY, c->axis, 0);
		return;
	}
	int32_t detail;
	int changed;
	int err = config_set_axis(c, &detail, &changed);
	if (err) {
		events_result(OGM_MSG_ID_config_axis, err, c->axis, detail);
		return;
	}
	if (changed) {
		/* geometry or switch changed: the old position means nothing */
		machine_set_homed(machine_homed() & (uint8_t) ~(1u << c->axis));
		machine_update_homed();
	}
	events_result(OGM_MSG_ID_config_axis, OGM_OK, c->axis, 0);
}

static void do_config_safety(const struct ogm_msg_config_safety *c)
{
	int32_t detail;
	int err = config_set_safety(c, &detail);
	if (!err)
		safety_set_deadman(c->deadman_ms);
	events_result(OGM_MSG_ID_config_safety, err, NO_AXIS, detail);
}

static void do_home(const struct ogm_msg_home *c)
{
	const uint8_t cmd = OGM_MSG_ID_home;
	uint8_t st = machine_state();
	if (c->mask & ~ALL_AXES) {
		events_result(cmd, OGM_ERR_AXIS, first_bit(c->mask & ~ALL_AXES),
		              c->mask);
		return;
	}
	if (!c->mask) {
		events_result(cmd, OGM_ERR_INVAL, NO_AXIS, 0);
		return;
	}
	if (st == OGM_STATE_FAULT) {
		events_result(cmd, OGM_ERR_FAULT, NO_AXIS, st);
		return;
	}
	if (st == OGM_STATE_ESTOP) {
		events_result(cmd, OGM_ERR_ESTOP, NO_AXIS, st);
		return;
	}
	if (st == OGM_STATE_HOMING || st == OGM_STATE_MOVING ||
	    motion_active() || trigger_busy()) {
		events_result(cmd, OGM_ERR_BUSY, NO_AXIS, st);
		return;
	}
	if (st != OGM_STATE_IDLE && st != OGM_STATE_HOMING_REQUIRED) {
		events_result(cmd, OGM_ERR_STATE, NO_AXIS, st);
		return;
	}
	for (uint8_t a = 0; a < OGM_NAXES; a++)
		if ((c->mask & (1u << a)) &&
		    !(config_axis(a)->flags & OGM_AXIS_F_ENABLED)) {
			events_result(cmd, OGM_ERR_AXIS, a, 0);
			return;
		}
	machine_set_state(OGM_STATE_HOMING);
	homing_start(c->mask);
	events_result(cmd, OGM_OK, NO_AXIS, 0);
}

static void do_stop(const struct ogm_msg_stop *c)
{
	uint8_t st = machine_state();
	if (st == OGM_STATE_MOVING && (c->mask & motion_mask()))
		motion_stop();
	else if (st == OGM_STATE_HOMING && c->mask) {
		homing_abort();
		machine_set_state(OGM_STATE_HOMING_REQUIRED);
	}
	events_result(OGM_MSG_ID_stop, OGM_OK, NO_AXIS, 0);
}

static void do_clear_fault(void)
{
	uint8_t st = machine_state();
	if (st == OGM_STATE_FAULT || st == OGM_STATE_ESTOP) {
		if (gpio_read(BOARD_PIN_ESTOP)) {
			events_result(OGM_MSG_ID_clear_fault, OGM_ERR_ESTOP,
			              NO_AXIS, 0);
			return;
		}
		machine_clear();
		shutdown_clear();
		safety_rearm();
		reset_cause = 0;
	}
	events_result(OGM_MSG_ID_clear_fault, OGM_OK, NO_AXIS, 0);
}

static void do_get_status(void)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_status;
	struct ogm_msg_status *s = &m.u.status;
	s->state = machine_state();
	s->fault = shutdown_reason();
	s->homed = machine_homed();
	s->moving = stepper_active_mask();
	for (uint8_t a = 0; a < OGM_NAXES; a++) {
		if (gpio_read(BOARD_PIN_HOME(a)))
			s->switches |= (uint8_t)(1u << a);
		s->pos[a] = stepper_position(a);
	}
	s->inputs = (gpio_read(BOARD_PIN_ESTOP) ? OGM_IN_ESTOP : 0) |
	            (shutter_sensed_open() ? OGM_IN_SHUTTER_OPEN : 0) |
	            (shutter_commanded_open() ? OGM_IN_SHUTTER_CMD : 0) |
	            (gpio_read(BOARD_PIN_TRIGGER) ? OGM_IN_TRIGGER : 0) |
	            (gpio_read(BOARD_PIN_STROBE) ? OGM_IN_STROBE : 0);
	s->polarizer_mdeg =
	        (int32_t)(config_steps_to_deg(OGM_AXIS_POLARIZER,
	                                      s->pos[OGM_AXIS_POLARIZER]) *
	                  1000.0f);
	s->time_us = clock_now_us();
	reply(&m);
	events_result(OGM_MSG_ID_get_status, OGM_OK, NO_AXIS, 0);
}

static void do_set_shutter(const struct ogm_msg_set_shutter *c)
{
	uint8_t st = machine_state();
	if (c->open > 1) {
		events_result(OGM_MSG_ID_set_shutter, OGM_ERR_INVAL, NO_AXIS,
		              c->open);
		return;
	}
	if (c->open && st == OGM_STATE_FAULT) {
		events_result(OGM_MSG_ID_set_shutter, OGM_ERR_FAULT, NO_AXIS,
		              st);
		return;
	}
	if (c->open && st == OGM_STATE_ESTOP) {
		events_result(OGM_MSG_ID_set_shutter, OGM_ERR_ESTOP, NO_AXIS,
		              st);
		return;
	}
	if (c->open && trigger_busy()) {
		events_result(OGM_MSG_ID_set_shutter, OGM_ERR_BUSY, NO_AXIS, 0);
		return;
	}
	if (!c->open)
		trigger_abort(); /* closing is always allowed: a safe stop */
	shutter_set(c->open);
	events_result(OGM_MSG_ID_set_shutter, OGM_OK, NO_AXIS, 0);
}

static void do_set_polarizer(const struct ogm_msg_set_polarizer *c)
{
	const uint8_t ax = OGM_AXIS_POLARIZER;
	if (!(config_axis(ax)->flags & OGM_AXIS_F_ENABLED)) {
		events_result(OGM_MSG_ID_set_polarizer, OGM_ERR_AXIS, ax, 0);
		return;
	}
	int32_t target[OGM_NAXES] = {0};
	target[ax] = config_mdeg_to_steps(ax, c->angle_mdeg);
	do_move(OGM_MSG_ID_set_polarizer, (uint8_t)(1u << ax), target);
}

static void do_clock_sync(const struct ogm_msg_clock_sync *c)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_clock;
	m.u.clock.host_us = c->host_us;
	m.u.clock.ctrl_us = clock_now_us();
	reply(&m);
	events_result(OGM_MSG_ID_clock_sync, OGM_OK, NO_AXIS, 0);
}

static void dispatch(const struct ogm_msg *m)
{
	switch (m->id) {
	case OGM_MSG_ID_identify:
		do_identify(&m->u.identify);
		break;
	case OGM_MSG_ID_get_axis:
		do_get_axis(&m->u.get_axis);
		break;
	case OGM_MSG_ID_config_axis:
		do_config_axis(&m->u.config_axis);
		break;
	case OGM_MSG_ID_config_safety:
		do_config_safety(&m->u.config_safety);
		break;
	case OGM_MSG_ID_home:
		do_home(&m->u.home);
		break;
	case OGM_MSG_ID_move:
		do_move(OGM_MSG_ID_move, m->u.move.mask, m->u.move.pos);
		break;
	case OGM_MSG_ID_stop:
		do_stop(&m->u.stop);
		break;
	case OGM_MSG_ID_estop:
		shutdown_enter(OGM_FAULT_ESTOP_CMD, NO_AXIS, "estop command");
		events_result(OGM_MSG_ID_estop, OGM_OK, NO_AXIS, 0);
		break;
	case OGM_MSG_ID_clear_fault:
		do_clear_fault();
		break;
	case OGM_MSG_ID_get_status:
		do_get_status();
		break;
	case OGM_MSG_ID_set_shutter:
		do_set_shutter(&m->u.set_shutter);
		break;
	case OGM_MSG_ID_set_polarizer:
		do_set_polarizer(&m->u.set_polarizer);
		break;
	case OGM_MSG_ID_trigger:
		trigger_request(&m->u.trigger);
		break;
	case OGM_MSG_ID_heartbeat:
		events_result(OGM_MSG_ID_heartbeat, OGM_OK, NO_AXIS, 0);
		break;
	case OGM_MSG_ID_clock_sync:
		do_clock_sync(&m->u.clock_sync);
		break;
	default:
		/* a controller->host message sent to us */
		events_result(m->id, OGM_ERR_UNKNOWN_MSG, NO_AXIS, 0);
		break;
	}
}

static void deliver(void *ctx, const uint8_t *payload, size_t len)
{
	(void)ctx;
	struct ogm_msg m;
	int err = ogm_msg_decode(&m, payload, len);
	if (err) {
		events_result(len ? payload[0] : 0, err, NO_AXIS, (int32_t)len);
	} else {
		dispatch(&m);
	}
	events_flush(); /* make room before the next command */
}

void command_init(void)
{
	ogm_link_ctrl_init(&link, link_write, 0);
	events_set_link(&link);
	reset_cause = 0;
}

void command_set_reset_cause(uint8_t cause)
{
	reset_cause = cause;
}

void command_rx(const uint8_t *buf, size_t n)
{
	if (ogm_link_ctrl_rx(&link, buf, n, deliver, 0))
		safety_host_alive();
}

void command_poll(void)
{
	if (machine_state() != OGM_STATE_MOVING || !motion_take_done())
		return;
	machine_set_state(OGM_STATE_IDLE);
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_move_done;
	m.u.move_done.mask = motion_mask();
	for (uint8_t a = 0; a < OGM_NAXES; a++)
		m.u.move_done.pos[a] = stepper_position(a);
	m.u.move_done.time_us = motion_last_step_us();
	events_push(&m);
}
