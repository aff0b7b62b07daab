/* test_refusal.c - every refusal path, with its exact error code, axis and
 * detail in the `result`, and no step issued by a refused move */
#include <string.h>

#include "bounds.h"
#include "check.h"
#include "fwtest.h"

#define DEG(d) ((int32_t)((d)*FWT_SPR / 360.0 + 0.5)) /* deg -> steps */

static uint64_t total_steps(void)
{
	uint64_t n = 0;
	for (int i = 0; i < OGM_NAXES; i++)
		n += fwt.ax[i].steps;
	return n;
}

/* Move and wait for it to finish; returns the result. */
static int move_wait(uint8_t mask, const int32_t *pos)
{
	size_t from = fwt_mark();
	int err = fwt_move(mask, pos, NULL);
	if (err == OGM_OK)
		CHECK(fwt_wait(OGM_MSG_ID_move_done, &from, 30e6) != NULL);
	return err;
}

/* A move that must be refused with err/axis/detail, stepping nothing. */
static void refused(uint8_t mask, const int32_t *pos, int err, int axis,
                    int32_t detail, int check_detail)
{
	uint64_t before = total_steps();
	struct ogm_msg_result r;
	CHECK_EQ(fwt_move(mask, pos, &r), err);
	CHECK_EQ(r.cmd, OGM_MSG_ID_move);
	CHECK_EQ(r.axis, axis);
	if (check_detail)
		CHECK_EQ(r.detail, detail);
	fwt_run_until(sim_now_us() + 100000);
	CHECK_EQ(total_steps(), before);
}

static void test_not_homed_and_args(void)
{
	fwt_init();
	int32_t pos[OGM_NAXES] = {100, 0, 0, 0, 0};
	/* nothing configured yet */
	refused(0x01, pos, OGM_ERR_NOT_HOMED, 0xff, 0, 1);
	fwt_configure(0, 0, 0);
	refused(0x04, pos, OGM_ERR_NOT_HOMED, 2, 0x1f, 1);
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_set_polarizer;
	m.u.set_polarizer.angle_mdeg = 45000;
	struct ogm_msg_result r;
	CHECK_EQ(fwt_cmd(&m, &r), OGM_ERR_NOT_HOMED);
	CHECK_EQ(r.axis, OGM_AXIS_POLARIZER);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	/* bad masks */
	refused(0x20, pos, OGM_ERR_AXIS, 5, 0x20, 1);
	refused(0x00, pos, OGM_ERR_INVAL, 0xff, 0, 1);
	/* a disabled axis; reconfiguring unhomes only when it changes */
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_config_axis;
	m.u.config_axis.axis = OGM_AXIS_STAGE;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);          /* flags 0: not fitted */
	CHECK_EQ(fwt_status().state, OGM_STATE_IDLE); /* the rest is homed */
	refused(0x02, pos, OGM_ERR_AXIS, 1, 0, 1);
	/* invalid configurations: exact code, the offending value */
	m.u.config_axis.flags = OGM_AXIS_F_ENABLED;
	m.u.config_axis.steps_per_rev = FWT_SPR;
	m.u.config_axis.min_pos = 10;
	m.u.config_axis.max_pos = 10;
	CHECK_EQ(fwt_cmd(&m, &r), OGM_ERR_RANGE);
	CHECK_EQ(r.detail, 10);
	m.u.config_axis.max_pos = 100;
	m.u.config_axis.max_speed = 60000; /* > FW_MAX_STEP_RATE */
	m.u.config_axis.max_accel = 1000;
	CHECK_EQ(fwt_cmd(&m, &r), OGM_ERR_RANGE);
	CHECK_EQ(r.detail, 60000);
	m.u.config_axis.axis = 7;
	CHECK_EQ(fwt_cmd(&m, &r), OGM_ERR_AXIS);
	/* a controller->host message sent to the controller */
	CHECK_EQ(fwt_simple(OGM_MSG_ID_status, &r), OGM_ERR_UNKNOWN_MSG);
	CHECK_EQ(r.cmd, OGM_MSG_ID_status);
}

static void test_soft_limits(void)
{
	fwt_init();
	fwt_configure(0, 0, 0);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	int32_t pos[OGM_NAXES] = {0};
	pos[OGM_AXIS_CAMERA] = -1;
	refused(0x01, pos, OGM_ERR_SOFT_LIMIT, 0, 0, 1);
	pos[OGM_AXIS_CAMERA] = FWT_SPR / 4 + 1;
	refused(0x01, pos, OGM_ERR_SOFT_LIMIT, 0, FWT_SPR / 4, 1);
	pos[OGM_AXIS_CAMERA] = 100; /* legal, but az breaks its limit */
	pos[OGM_AXIS_LIGHT_AZ] = -FWT_SPR / 2 - 1;
	refused(0x09, pos, OGM_ERR_SOFT_LIMIT, 3, -FWT_SPR / 2, 1);
	/* the edges themselves are legal */
	pos[OGM_AXIS_CAMERA] = FWT_SPR / 4;
	pos[OGM_AXIS_LIGHT_AZ] = -FWT_SPR / 2;
	CHECK_EQ(move_wait(0x09, pos), OGM_OK);
	/* the continuous polarizer has no soft limits */
	pos[OGM_AXIS_POLARIZER] = 3 * FWT_SPR;
	CHECK_EQ(move_wait(0x10, pos), OGM_OK);
	CHECK_EQ(fwt.ax[OGM_AXIS_POLARIZER].pos, 3 * FWT_SPR);
}

static void test_collision(void)
{
	fwt_init();
	fwt_configure(5000, 0, 0); /* 5 degrees */
	CHECK_EQ(fwt_home_all(), OGM_OK);
	int32_t pos[OGM_NAXES] = {0};
	/* camera at 15 deg, light at (5 deg, 0): 10 deg apart, legal */
	pos[OGM_AXIS_CAMERA] = DEG(15);
	pos[OGM_AXIS_LIGHT_EL] = DEG(5);
	pos[OGM_AXIS_LIGHT_AZ] = 0;
	CHECK_EQ(move_wait(0x0d, pos), OGM_OK);
	/* to (25 deg, 0): also 10 deg from the camera, but the path sweeps
	 * straight through it */
	pos[OGM_AXIS_LIGHT_EL] = DEG(25);
	struct ogm_msg_result r;
	uint64_t before = total_steps();
	CHECK_EQ(fwt_move(0x04, pos, &r), OGM_ERR_COLLISION);
	CHECK_EQ(r.axis, OGM_AXIS_LIGHT_EL);
	CHECK(r.detail >= 4900 && r.detail < 5000); /* where it crossed */
	fwt_run_until(sim_now_us() + 100000);
	CHECK_EQ(total_steps(), before);
	/* ending inside the zone */
	pos[OGM_AXIS_LIGHT_EL] = DEG(12);
	CHECK_EQ(fwt_move(0x04, pos, &r), OGM_ERR_COLLISION);
	CHECK_EQ(r.axis, OGM_AXIS_LIGHT_EL);
	/* detail: where the path first crosses the limit */
	CHECK(r.detail >= 4900 && r.detail < 5000);
	/* the camera arm sweeping through the light is refused too */
	pos[OGM_AXIS_LIGHT_EL] = DEG(5);
	pos[OGM_AXIS_CAMERA] = 0;
	CHECK_EQ(move_wait(0x01, pos), OGM_ERR_COLLISION); /* via 5 deg */
	/* go round: azimuth to 90 deg first, then elevation passes */
	pos[OGM_AXIS_CAMERA] = DEG(15);
	pos[OGM_AXIS_LIGHT_AZ] = DEG(90);
	CHECK_EQ(move_wait(0x08, pos), OGM_OK);
	pos[OGM_AXIS_LIGHT_EL] = DEG(25);
	CHECK_EQ(move_wait(0x04, pos), OGM_OK);
	/* at (15 deg, 90 deg) a sweep of azimuth through 0 hits the camera
	 * although both ends (+-90 deg) are 21 deg away */
	pos[OGM_AXIS_LIGHT_EL] = DEG(15);
	CHECK_EQ(move_wait(0x04, pos), OGM_OK);
	pos[OGM_AXIS_LIGHT_AZ] = DEG(-90);
	before = total_steps();
	CHECK_EQ(fwt_move(0x08, pos, &r), OGM_ERR_COLLISION);
	CHECK_EQ(r.axis, OGM_AXIS_LIGHT_AZ);
	CHECK(r.detail < 5000);
	CHECK_EQ(total_steps(), before);
	/* a combined move that leaves the plane first is fine: elevation
	 * up to 40 deg while the azimuth swings: min angle stays > 5 deg */
	pos[OGM_AXIS_LIGHT_EL] = DEG(40);
	pos[OGM_AXIS_LIGHT_AZ] = DEG(90);
	CHECK_EQ(move_wait(0x0c, pos), OGM_OK);
	/* stage and polarizer moves never meet the rule */
	pos[OGM_AXIS_STAGE] = 5000;
	CHECK_EQ(move_wait(0x02, pos), OGM_OK);
}

/* Sets the collision angle alone (the axes stay configured and homed). */
static void set_collision(uint32_t mdeg)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_config_safety;
	m.u.config_safety.collision_mdeg = mdeg;
	m.u.config_safety.shutter_timeout_ms = 500;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
}

/* Light and camera pointing the same way (angle 0, as both arms at the
 * zenith after homing), inside the zone: the way out must be accepted,
 * float noise of the angle near 0 must not read as "closer than the
 * start"; a move deeper in or through the camera is still refused. */
static void test_collision_escape(void)
{
	fwt_init();
	fwt_configure(0, 0, 0); /* no rule yet: reach the pose */
	CHECK_EQ(fwt_home_all(), OGM_OK);
	int32_t pos[OGM_NAXES] = {0};
	pos[OGM_AXIS_CAMERA] = FWT_HOMED(OGM_AXIS_CAMERA);
	pos[OGM_AXIS_LIGHT_EL] = FWT_HOMED(OGM_AXIS_CAMERA);
	pos[OGM_AXIS_LIGHT_AZ] = 0; /* same azimuth as the camera */
	CHECK_EQ(move_wait(0x0d, pos), OGM_OK);
	set_collision(5000); /* 5 degrees: now deep inside */
	/* light arm down to theta_i = 30 deg: out of the zone */
	pos[OGM_AXIS_LIGHT_EL] = DEG(30);
	CHECK_EQ(move_wait(0x04, pos), OGM_OK);
	CHECK_EQ(fwt.ax[OGM_AXIS_LIGHT_EL].pos, DEG(30));
	/* back up next to the camera: refused where it crosses 5 deg */
	pos[OGM_AXIS_LIGHT_EL] = DEG(2);
	refused(0x04, pos, OGM_ERR_COLLISION, OGM_AXIS_LIGHT_EL, 0, 0);
	struct ogm_msg_result r;
	CHECK_EQ(fwt_move(0x04, pos, &r), OGM_ERR_COLLISION);
	CHECK(r.detail >= 4999 && r.detail < 5000);
	/* from 1 deg apart inside the zone: farther (2 deg) is accepted,
	 * closer (0.5 deg) refused just under the start angle */
	set_collision(0);
	pos[OGM_AXIS_LIGHT_EL] = pos[OGM_AXIS_CAMERA] + DEG(1);
	CHECK_EQ(move_wait(0x04, pos), OGM_OK);
	set_collision(5000);
	float a0 = bounds_light_camera_deg(pos[0], pos[2], pos[3]);
	pos[OGM_AXIS_LIGHT_EL] = FWT_HOMED(OGM_AXIS_CAMERA) + DEG(0.5);
	CHECK_EQ(fwt_move(0x04, pos, &r), OGM_ERR_COLLISION);
	CHECK_EQ(r.axis, OGM_AXIS_LIGHT_EL);
	int32_t a0m = (int32_t)(a0 * 1000.0f);
	CHECK(r.detail >= a0m - 3 && r.detail <= a0m - 1);
	pos[OGM_AXIS_LIGHT_EL] = FWT_HOMED(OGM_AXIS_CAMERA) + DEG(2);
	CHECK_EQ(move_wait(0x04, pos), OGM_OK);
	/* the camera arm sweeping across the light (2 deg on one side to
	 * 2 deg on the other) passes 0 deg: refused */
	pos[OGM_AXIS_CAMERA] = pos[OGM_AXIS_LIGHT_EL] + DEG(2);
	refused(0x01, pos, OGM_ERR_COLLISION, OGM_AXIS_CAMERA, 0, 0);
}

static void test_states(void)
{
	fwt_init();
	fwt_configure(0, 0, 0);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	int32_t pos[OGM_NAXES] = {4000, 0, 0, 0, 0};
	struct ogm_msg_result r;
	/* moving: a second move is refused, and so is homing/config */
	size_t from = fwt_mark();
	CHECK_EQ(fwt_move(0x01, pos, NULL), OGM_OK);
	CHECK_EQ(fwt_status().state, OGM_STATE_MOVING);
	pos[0] = 100;
	CHECK_EQ(fwt_move(0x01, pos, &r), OGM_ERR_BUSY);
	CHECK_EQ(r.detail, OGM_STATE_MOVING);
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_home;
	m.u.home.mask = 1;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_ERR_BUSY);
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_config_axis;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_ERR_BUSY);
	CHECK(fwt_wait(OGM_MSG_ID_move_done, &from, 10e6) != NULL);
	/* homing: moves refused */
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_home;
	m.u.home.mask = 1;
	from = fwt_mark();
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	CHECK_EQ(fwt_move(0x02, pos, &r), OGM_ERR_BUSY);
	CHECK_EQ(r.detail, OGM_STATE_HOMING);
	CHECK(fwt_wait(OGM_MSG_ID_homed, &from, 20e6) != NULL);
	CHECK_EQ(fwt_status().state, OGM_STATE_IDLE);

	/* e-stop command: latched, every motion refused with ESTOP */
	from = fwt_mark();
	CHECK_EQ(fwt_simple(OGM_MSG_ID_estop, NULL), OGM_OK);
	const struct ogm_msg *f = fwt_wait(OGM_MSG_ID_fault, &from, 0);
	CHECK(f && f->u.fault.reason == OGM_FAULT_ESTOP_CMD);
	CHECK_EQ(fwt_status().state, OGM_STATE_ESTOP);
	refused(0x01, pos, OGM_ERR_ESTOP, 0xff, OGM_STATE_ESTOP, 1);
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_home;
	m.u.home.mask = 1;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_ERR_ESTOP);
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_set_shutter;
	m.u.set_shutter.open = 1;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_ERR_ESTOP);
	/* clear: homing required, not idle, and the old homing is gone */
	CHECK_EQ(fwt_simple(OGM_MSG_ID_clear_fault, NULL), OGM_OK);
	struct ogm_msg_status st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_HOMING_REQUIRED);
	CHECK_EQ(st.homed, 0);
	refused(0x01, pos, OGM_ERR_NOT_HOMED, 0, 0x1f, 1);
	CHECK_EQ(fwt_home_all(), OGM_OK);

	/* e-stop input: same latch; clear refused while it is held */
	from = fwt_mark();
	sim_pin_set(BOARD_PIN_ESTOP, 1);
	f = fwt_wait(OGM_MSG_ID_fault, &from, 10000);
	CHECK(f && f->u.fault.reason == OGM_FAULT_ESTOP);
	refused(0x01, pos, OGM_ERR_ESTOP, 0xff, OGM_STATE_ESTOP, 1);
	CHECK_EQ(fwt_simple(OGM_MSG_ID_clear_fault, NULL), OGM_ERR_ESTOP);
	CHECK_EQ(fwt_status().state, OGM_STATE_ESTOP);
	sim_pin_set(BOARD_PIN_ESTOP, 0);
	CHECK_EQ(fwt_simple(OGM_MSG_ID_clear_fault, NULL), OGM_OK);
	CHECK_EQ(fwt_home_all(), OGM_OK);

	/* any other fault: FAULT. A shutter that never opens times out. */
	fwt.shutter_broken = 1;
	from = fwt_mark();
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_set_shutter;
	m.u.set_shutter.open = 1;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	uint64_t t_open = sim_now_us();
	f = fwt_wait(OGM_MSG_ID_fault, &from, 2e6);
	CHECK(f && f->u.fault.reason == OGM_FAULT_SHUTTER);
	if (f) /* the configured 500 ms */
		CHECK_EQ(sim_ctrl_time_us(t_open) + 500000, f->u.fault.time_us);
	CHECK_EQ(sim_pin_get(BOARD_PIN_SHUTTER), 0);
	refused(0x01, pos, OGM_ERR_FAULT, 0xff, OGM_STATE_FAULT, 1);
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_home;
	m.u.home.mask = 1;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_ERR_FAULT);
	st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_FAULT);
	CHECK_EQ(st.fault, OGM_FAULT_SHUTTER);
	/* a second fault does not replace the first reason */
	sim_pin_set(BOARD_PIN_ESTOP, 1);
	fwt_run_until(sim_now_us() + 1000);
	CHECK_EQ(fwt_status().fault, OGM_FAULT_SHUTTER);
	sim_pin_set(BOARD_PIN_ESTOP, 0);
	CHECK_EQ(fwt_simple(OGM_MSG_ID_clear_fault, NULL), OGM_OK);
	CHECK_EQ(fwt_status().state, OGM_STATE_HOMING_REQUIRED);
}

/* Every host->controller message gets exactly one result, after its data
 * event if it has one, and results come in command order. */
static void test_one_result_each(void)
{
	fwt_init();
	fwt_configure(0, 0, 0);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	size_t start = fwt_mark();
	int sent = 0;
	for (int id = 0; id < 256; id++) {
		if (ogm_msg_dir(id) != OGM_H2C)
			continue;
		struct ogm_msg m;
		memset(&m, 0, sizeof(m));
		m.id = (uint8_t)id;
		size_t from = fwt_mark();
		fwt_send(&m);
		sent++;
		fwt_run_until(sim_now_us() + 1000);
		int results = 0;
		size_t data_at = 0, result_at = 0;
		for (size_t i = from; i < fwt.nev; i++) {
			if (fwt.ev[i].id == OGM_MSG_ID_result) {
				CHECK_EQ(fwt.ev[i].u.result.cmd, id);
				results++;
				result_at = i;
			} else if (fwt.ev[i].id == OGM_MSG_ID_identify_reply ||
			           fwt.ev[i].id == OGM_MSG_ID_axis_config ||
			           fwt.ev[i].id == OGM_MSG_ID_status ||
			           fwt.ev[i].id == OGM_MSG_ID_clock) {
				data_at = i + 1;
			}
		}
		CHECK_EQ(results, 1);
		if (id == OGM_MSG_ID_identify || id == OGM_MSG_ID_get_axis ||
		    id == OGM_MSG_ID_get_status || id == OGM_MSG_ID_clock_sync)
			CHECK(data_at && data_at - 1 < result_at);
		else
			CHECK_EQ(data_at, 0);
	}
	CHECK_EQ(sent, 15);
	/* nothing late: still one result per command a while later */
	fwt_run_until(sim_now_us() + 5000000);
	int results = 0;
	for (size_t i = start; i < fwt.nev; i++)
		results += fwt.ev[i].id == OGM_MSG_ID_result;
	CHECK_EQ(results, sent);
}

int main(void)
{
	test_one_result_each();
	test_not_homed_and_args();
	test_soft_limits();
	test_collision();
	test_collision_escape();
	test_states();
	return check_report();
}
