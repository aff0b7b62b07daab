/* test_safety.c - shutdown triggers measured in virtual time: dead-man
 * (host silence), a timer run late, an unexpected limit switch, the e-stop
 * input mid-move; each stops the steps, drops the drivers, closes the
 * shutter and reports its own reason */
#include <string.h>

#include "check.h"
#include "fwtest.h"

static void open_shutter(void)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_set_shutter;
	m.u.set_shutter.open = 1;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	fwt_run_until(sim_now_us() + 50000); /* sense follows in 20 ms */
	CHECK_EQ(sim_pin_get(BOARD_PIN_SHUTTER_SENSE), 1);
}

static uint64_t last_step(void)
{
	uint64_t t = 0;
	for (int i = 0; i < OGM_NAXES; i++)
		if (fwt.ax[i].n && fwt.ax[i].t[fwt.ax[i].n - 1] > t)
			t = fwt.ax[i].t[fwt.ax[i].n - 1];
	return t;
}

/* Start a long move of the camera and the stage, recording steps. */
static void long_move(void)
{
	int32_t pos[OGM_NAXES] = {7000, 15000, 0, 0, 0};
	for (int i = 0; i < OGM_NAXES; i++) {
		fwt.ax[i].record = 1;
		fwt.ax[i].n = 0;
	}
	CHECK_EQ(fwt_move(0x03, pos, NULL), OGM_OK);
}

/* After a shutdown at rig time t: everything safe, nothing moved after. */
static void check_safe(uint64_t t, uint8_t reason)
{
	CHECK_EQ(sim_pin_get(BOARD_PIN_SHUTTER), 0);
	CHECK_EQ(sim_pin_get(BOARD_PIN_ENABLE), 0);
	CHECK_EQ(sim_pin_get(BOARD_PIN_TRIGGER), 0);
	CHECK(fwt.shutter_out_t <= t);
	CHECK(last_step() <= t);
	uint64_t steps = fwt.ax[0].steps + fwt.ax[1].steps;
	fwt_run_until(sim_now_us() + 3000000);
	CHECK_EQ(fwt.ax[0].steps + fwt.ax[1].steps, steps);
	struct ogm_msg_status st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_FAULT);
	CHECK_EQ(st.fault, reason);
	CHECK_EQ(st.homed, 0);
	CHECK_EQ(st.moving, 0);
}

static void test_deadman(void)
{
	fwt_init();
	fwt.heartbeat_us = 100000;
	fwt_configure(0, 500, 1000);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	open_shutter();
	/* heartbeats keep it alive for a long time */
	fwt_run_until(sim_now_us() + 10000000);
	CHECK_EQ(fwt_status().state, OGM_STATE_IDLE);
	/* any good frame counts, not only heartbeats */
	fwt.heartbeat_us = 0;
	for (int i = 0; i < 20; i++) {
		fwt_run_until(sim_now_us() + 400000);
		CHECK_EQ(fwt_status().state, OGM_STATE_IDLE);
	}
	long_move();
	fwt_run_until(sim_now_us() + 300000);
	uint64_t t_last = sim_now_us(); /* the host goes silent now */
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_heartbeat;
	size_t from = fwt_mark();
	fwt_send(&m);
	const struct ogm_msg *f = fwt_wait(OGM_MSG_ID_fault, &from, 2000000);
	CHECK(f != NULL);
	if (!f)
		return;
	CHECK_EQ(f->u.fault.reason, OGM_FAULT_DEADMAN);
	/* exactly the configured 500 ms after the last frame */
	uint64_t t_fault =
	        t_last + (f->u.fault.time_us - sim_ctrl_time_us(t_last));
	CHECK_EQ(t_fault - t_last, 500000);
	/* the shutter output dropped at that instant, steps stopped before */
	CHECK_EQ(fwt.shutter_out_t, t_fault);
	CHECK(last_step() > t_last); /* it was moving when the host died */
	/* the sensed shutter closes after its mechanical 20 ms */
	fwt_run_until(t_fault + 25000);
	CHECK_EQ(sim_pin_get(BOARD_PIN_SHUTTER_SENSE), 0);
	check_safe(t_fault, OGM_FAULT_DEADMAN);
	printf("dead-man: shutdown %llu us after the last frame, shutter "
	       "output low at +%llu us, last step at +%llu us\n",
	       (unsigned long long)(t_fault - t_last),
	       (unsigned long long)(fwt.shutter_out_t - t_last),
	       (unsigned long long)(last_step() - t_last));
}

static void test_timer_late(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	open_shutter();
	long_move();
	fwt_run_until(sim_now_us() + 500000);
	size_t from = fwt_mark();
	/* the next timer interrupt is held off for 2 ms */
	sim_delay_next_timer(2000);
	const struct ogm_msg *f = fwt_wait(OGM_MSG_ID_fault, &from, 100000);
	CHECK(f != NULL);
	if (!f)
		return;
	CHECK_EQ(f->u.fault.reason, OGM_FAULT_TIMER_PAST);
	check_safe(sim_now_us(), OGM_FAULT_TIMER_PAST);
	/* an interrupt late by less than FW_SCHED_MAX_LATE_US is tolerated */
	CHECK_EQ(fwt_simple(OGM_MSG_ID_clear_fault, NULL), OGM_OK);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	long_move();
	fwt_run_until(sim_now_us() + 500000);
	sim_delay_next_timer(300);
	fwt_run_until(sim_now_us() + 100000);
	CHECK_EQ(fwt_status().state, OGM_STATE_MOVING);
}

static void test_unexpected_limit(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	open_shutter();
	long_move();
	fwt_run_until(sim_now_us() + 500000);
	size_t from = fwt_mark();
	/* the stage's switch closes in the middle of its travel */
	fwt.ax[OGM_AXIS_STAGE].stuck = 1;
	sim_pin_set(BOARD_PIN_HOME(OGM_AXIS_STAGE), 1);
	uint64_t t_hit = sim_now_us();
	size_t f2 = from;
	const struct ogm_msg *l = fwt_wait(OGM_MSG_ID_limit_hit, &f2, 1000);
	CHECK(l != NULL);
	if (l) {
		CHECK_EQ(l->u.limit_hit.axis, OGM_AXIS_STAGE);
		CHECK_EQ(l->u.limit_hit.pos[OGM_AXIS_STAGE],
		         fwt.ax[OGM_AXIS_STAGE].pos);
	}
	const struct ogm_msg *f = fwt_wait(OGM_MSG_ID_fault, &from, 1000);
	CHECK(f != NULL);
	if (!f)
		return;
	CHECK_EQ(f->u.fault.reason, OGM_FAULT_LIMIT);
	CHECK_EQ(f->u.fault.axis, OGM_AXIS_STAGE);
	CHECK_EQ(f->u.fault.time_us, sim_ctrl_time_us(t_hit));
	check_safe(t_hit, OGM_FAULT_LIMIT);
}

static void test_estop_input(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	open_shutter();
	long_move();
	fwt_run_until(sim_now_us() + 700000);
	size_t from = fwt_mark();
	sim_pin_set(BOARD_PIN_ESTOP, 1);
	uint64_t t = sim_now_us();
	const struct ogm_msg *f = fwt_wait(OGM_MSG_ID_fault, &from, 1000);
	CHECK(f && f->u.fault.reason == OGM_FAULT_ESTOP);
	CHECK_EQ(sim_pin_get(BOARD_PIN_SHUTTER), 0);
	CHECK_EQ(sim_pin_get(BOARD_PIN_ENABLE), 0);
	CHECK(last_step() <= t);
	struct ogm_msg_status st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_ESTOP);
	CHECK(st.inputs & OGM_IN_ESTOP);
	CHECK(!(st.inputs & OGM_IN_SHUTTER_CMD));
}

int main(void)
{
	test_deadman();
	test_timer_late();
	test_unexpected_limit();
	test_estop_input();
	return check_report();
}
