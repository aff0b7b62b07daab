/* test_trigger.c - camera trigger gating: never while moving, never before
 * settle_us after the last step (held and fired exactly then), never with
 * the shutter not sensed open; dark frames need it closed; pulse and level
 * timing and the trigger_done timestamps */
#include <string.h>

#include "check.h"
#include "fwtest.h"

#define SETTLE 100000

static int trigger(uint32_t token, uint8_t mode, uint32_t exp, uint8_t dark,
                   struct ogm_msg_result *r)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_trigger;
	m.u.trigger.token = token;
	m.u.trigger.mode = mode;
	m.u.trigger.exposure_us = exp;
	m.u.trigger.dark = dark;
	return fwt_cmd(&m, r);
}

static void shutter(int open)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_set_shutter;
	m.u.set_shutter.open = (uint8_t)open;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
}

static uint64_t last_step(void)
{
	uint64_t t = 0;
	for (int i = 0; i < OGM_NAXES; i++)
		if (fwt.ax[i].n && fwt.ax[i].t[fwt.ax[i].n - 1] > t)
			t = fwt.ax[i].t[fwt.ax[i].n - 1];
	return t;
}

static void test_gating(void)
{
	fwt_init();
	fwt_configure(0, 0, SETTLE);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	for (int i = 0; i < OGM_NAXES; i++)
		fwt.ax[i].record = 1;
	struct ogm_msg_result r;
	/* bad arguments */
	CHECK_EQ(trigger(1, 7, 1000, 0, &r), OGM_ERR_INVAL);
	CHECK_EQ(trigger(1, OGM_TRIG_PULSE, 0, 0, &r), OGM_ERR_RANGE);
	/* shutter closed */
	CHECK_EQ(trigger(1, OGM_TRIG_PULSE, 1000, 0, &r), OGM_ERR_SHUTTER);
	CHECK_EQ(r.detail, 0); /* sensed state */
	/* commanded open but not sensed open yet (20 ms mechanics) */
	shutter(1);
	CHECK_EQ(trigger(1, OGM_TRIG_PULSE, 1000, 0, &r), OGM_ERR_SHUTTER);
	fwt_run_until(sim_now_us() + 30000);
	CHECK_EQ(fwt.triggers, 0);

	/* a move: refused while moving */
	int32_t pos[OGM_NAXES] = {2000, 0, 0, 0, 0};
	size_t from = fwt_mark();
	CHECK_EQ(fwt_move(0x01, pos, NULL), OGM_OK);
	fwt_run_until(sim_now_us() + 100000);
	CHECK_EQ(trigger(2, OGM_TRIG_PULSE, 1000, 0, &r), OGM_ERR_NOT_SETTLED);
	CHECK(fwt_wait(OGM_MSG_ID_move_done, &from, 10e6) != NULL);
	CHECK_EQ(fwt.triggers, 0);
	/* asked right after the last step: held until settle_us later */
	uint64_t t_last = last_step();
	uint64_t t_ask = sim_now_us();
	CHECK(t_ask < t_last + SETTLE);
	from = fwt_mark();
	CHECK_EQ(trigger(3, OGM_TRIG_PULSE, 1000, 0, &r), OGM_OK);
	CHECK_EQ(fwt.triggers, 0); /* accepted, not fired yet */
	/* busy until done: a move, another trigger, homing and opening the
	 * shutter are refused (closing aborts: test_close_aborts) */
	CHECK_EQ(fwt_move(0x01, pos, &r), OGM_ERR_BUSY);
	CHECK_EQ(trigger(4, OGM_TRIG_PULSE, 1000, 0, &r), OGM_ERR_BUSY);
	struct ogm_msg sh;
	memset(&sh, 0, sizeof(sh));
	sh.id = OGM_MSG_ID_set_shutter;
	sh.u.set_shutter.open = 1;
	CHECK_EQ(fwt_cmd(&sh, &r), OGM_ERR_BUSY);
	sh.id = OGM_MSG_ID_home;
	sh.u.home.mask = 1;
	CHECK_EQ(fwt_cmd(&sh, &r), OGM_ERR_BUSY);
	const struct ogm_msg *d = fwt_wait(OGM_MSG_ID_trigger_done, &from, 1e6);
	/* fired exactly settle_us after the last step */
	CHECK_EQ(fwt.triggers, 1);
	CHECK_EQ(fwt.trigger_t[0], t_last + SETTLE);
	CHECK(d != NULL);
	if (d) {
		CHECK_EQ(d->u.trigger_done.token, 3);
		CHECK_EQ(d->u.trigger_done.dark, 0);
		CHECK_EQ(d->u.trigger_done.start_us,
		         sim_ctrl_time_us(fwt.trigger_t[0]));
		CHECK_EQ(d->u.trigger_done.end_us,
		         sim_ctrl_time_us(fwt.trigger_t[1]));
		CHECK_EQ(fwt.trigger_t[1] - fwt.trigger_t[0], 1000);
	}
	/* settled and open: fires at once; level mode holds the exposure */
	fwt_run_until(sim_now_us() + 200000);
	uint64_t t_now = sim_now_us();
	from = fwt_mark();
	CHECK_EQ(trigger(5, OGM_TRIG_LEVEL, 250000, 0, &r), OGM_OK);
	fwt_run_until(t_now); /* its timer is due now */
	CHECK_EQ(fwt.trigger_t[0], t_now);
	d = fwt_wait(OGM_MSG_ID_trigger_done, &from, 1e6);
	CHECK(d && d->u.trigger_done.token == 5);
	CHECK_EQ(fwt.trigger_t[1] - fwt.trigger_t[0], 250000);
	CHECK_EQ(fwt.triggers, 2);

	/* dark frames: refused with the shutter open ... */
	CHECK_EQ(trigger(6, OGM_TRIG_PULSE, 1000, 1, &r), OGM_ERR_SHUTTER);
	CHECK_EQ(r.detail, 1);
	/* ... and while it is still closing */
	shutter(0);
	CHECK_EQ(trigger(6, OGM_TRIG_PULSE, 1000, 1, &r), OGM_ERR_SHUTTER);
	fwt_run_until(sim_now_us() + 30000);
	from = fwt_mark();
	CHECK_EQ(trigger(7, OGM_TRIG_PULSE, 1000, 1, &r), OGM_OK);
	d = fwt_wait(OGM_MSG_ID_trigger_done, &from, 1e6);
	CHECK(d && d->u.trigger_done.dark == 1);
	CHECK_EQ(fwt.triggers, 3);

	/* the shutter closes by itself while a trigger waits for the settle
	 * time: a broken shutter, found when the trigger is due */
	shutter(1);
	fwt_run_until(sim_now_us() + 30000);
	pos[0] = 100;
	from = fwt_mark();
	CHECK_EQ(fwt_move(0x01, pos, NULL), OGM_OK);
	CHECK(fwt_wait(OGM_MSG_ID_move_done, &from, 10e6) != NULL);
	t_last = last_step();
	from = fwt_mark();
	CHECK_EQ(trigger(8, OGM_TRIG_PULSE, 1000, 0, &r), OGM_OK);
	fwt.shutter_broken = 1;
	sim_pin_set(BOARD_PIN_SHUTTER_SENSE, 0);
	const struct ogm_msg *f = fwt_wait(OGM_MSG_ID_fault, &from, 1e6);
	CHECK(f && f->u.fault.reason == OGM_FAULT_SHUTTER);
	if (f)
		CHECK_EQ(f->u.fault.time_us, sim_ctrl_time_us(t_last + SETTLE));
	CHECK_EQ(fwt.triggers, 3);
	CHECK_EQ(fwt_simple(OGM_MSG_ID_clear_fault, NULL), OGM_OK);

	/* latched states */
	CHECK_EQ(fwt_simple(OGM_MSG_ID_estop, NULL), OGM_OK);
	CHECK_EQ(trigger(9, OGM_TRIG_PULSE, 1000, 1, &r), OGM_ERR_ESTOP);
	CHECK_EQ(fwt.triggers, 3);
}

static void test_shutdown_releases(void)
{
	fwt_init();
	fwt_configure(0, 0, 0);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	shutter(1);
	fwt_run_until(sim_now_us() + 30000);
	CHECK_EQ(trigger(1, OGM_TRIG_LEVEL, 1000000, 0, NULL), OGM_OK);
	fwt_run_until(sim_now_us());
	CHECK_EQ(sim_pin_get(BOARD_PIN_TRIGGER), 1);
	fwt_run_until(sim_now_us() + 10000);
	sim_pin_set(BOARD_PIN_ESTOP, 1);
	CHECK_EQ(sim_pin_get(BOARD_PIN_TRIGGER), 0);
	CHECK_EQ(sim_pin_get(BOARD_PIN_SHUTTER), 0);
}

/* Closing the shutter is never refused: a host stopping safely mid-exposure
 * (ogm capture on Ctrl-C) must get the light off. It releases an asserted
 * trigger at once and cancels a waiting one, neither reports trigger_done,
 * and the controller takes the next trigger normally. */
static void test_close_aborts(void)
{
	struct ogm_msg_result r;
	size_t from;

	fwt_init();
	fwt_configure(0, 0, SETTLE);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	shutter(1);
	fwt_run_until(sim_now_us() + 2 * SETTLE); /* open and settled */
	/* asserted: a 1 s level exposure, closed 10 ms into it */
	from = fwt_mark();
	CHECK_EQ(trigger(1, OGM_TRIG_LEVEL, 1000000, 0, &r), OGM_OK);
	fwt_run_until(sim_now_us() + 10000);
	CHECK_EQ(sim_pin_get(BOARD_PIN_TRIGGER), 1);
	shutter(0);
	CHECK_EQ(sim_pin_get(BOARD_PIN_TRIGGER), 0);
	CHECK_EQ(sim_pin_get(BOARD_PIN_SHUTTER), 0);
	fwt_run_until(sim_now_us() + 2000000);
	CHECK(fwt_wait(OGM_MSG_ID_trigger_done, &from, 1) == NULL);
	CHECK_EQ(fwt.triggers, 1);
	/* waiting for the settle time after a move: cancelled, never fires */
	shutter(1);
	fwt_run_until(sim_now_us() + 30000);
	int32_t pos[OGM_NAXES] = {500, 0, 0, 0, 0};
	from = fwt_mark();
	CHECK_EQ(fwt_move(0x01, pos, NULL), OGM_OK);
	CHECK(fwt_wait(OGM_MSG_ID_move_done, &from, 10e6) != NULL);
	from = fwt_mark();
	CHECK_EQ(trigger(2, OGM_TRIG_PULSE, 1000, 0, &r), OGM_OK);
	shutter(0);
	fwt_run_until(sim_now_us() + 2 * SETTLE);
	CHECK_EQ(fwt.triggers, 1);
	CHECK(fwt_wait(OGM_MSG_ID_trigger_done, &from, 1) == NULL);
	/* and the next trigger works as ever (a dark one: shutter closed) */
	fwt_run_until(sim_now_us() + 30000);
	from = fwt_mark();
	CHECK_EQ(trigger(3, OGM_TRIG_PULSE, 1000, 1, &r), OGM_OK);
	const struct ogm_msg *d = fwt_wait(OGM_MSG_ID_trigger_done, &from, 1e6);
	CHECK(d && d->u.trigger_done.token == 3);
	CHECK_EQ(fwt.triggers, 2);
}

int main(void)
{
	test_gating();
	test_shutdown_releases();
	test_close_aborts();
	return check_report();
}
