/* test_homing.c - homing sequences against the plant's switches, and the
 * switch-not-found and stuck-switch faults with their reason codes */
#include <string.h>

#include "check.h"
#include "fwtest.h"

static const struct ogm_msg *last_fault(size_t *from)
{
	return fwt_wait(OGM_MSG_ID_fault, from, 60000000);
}

static void test_home_ok(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	struct ogm_msg_status st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_HOMING_REQUIRED);
	CHECK_EQ(st.homed, 0);
	/* the polarizer starts on its index: homing must back off first */
	fwt.ax[OGM_AXIS_POLARIZER].pos = FWT_HOME_OFFSET;
	sim_pin_set(BOARD_PIN_HOME(OGM_AXIS_POLARIZER), 1);
	size_t from = fwt_mark();
	CHECK_EQ(fwt_home_all(), OGM_OK);
	const struct ogm_msg *h = fwt_wait(OGM_MSG_ID_homed, &from, 0);
	(void)h;
	st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_IDLE);
	CHECK_EQ(st.homed, 0x1f);
	CHECK_EQ(st.fault, OGM_FAULT_NONE);
	CHECK_EQ(st.switches, 0); /* every switch released at the end */
	for (int a = 0; a < OGM_NAXES; a++) {
		/* switch edge defined as home_offset, then backed off */
		CHECK_EQ(st.pos[a], FWT_HOMED(a));
		/* the plant agrees to the step: controller and physical
		 * positions coincide because the edge is at home_offset */
		CHECK_EQ(fwt.ax[a].pos, st.pos[a]);
		CHECK_EQ(fwt.ax[a].setup_violations, 0);
	}
	/* homed event carries the same positions */
	size_t f2 = 0;
	const struct ogm_msg *hm = fwt_wait(OGM_MSG_ID_homed, &f2, 0);
	CHECK(hm != NULL);
	if (hm) {
		CHECK_EQ(hm->u.homed.mask, 0x1f);
		for (int a = 0; a < OGM_NAXES; a++)
			CHECK_EQ(hm->u.homed.pos[a], FWT_HOMED(a));
	}
	/* homing again from a moved position lands at the same place */
	int32_t pos[OGM_NAXES] = {3000, 2000, 1000, -4000, 5000};
	CHECK_EQ(fwt_move(0x1f, pos, NULL), OGM_OK);
	from = fwt_mark();
	CHECK(fwt_wait(OGM_MSG_ID_move_done, &from, 10000000) != NULL);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	st = fwt_status();
	for (int a = 0; a < OGM_NAXES; a++) {
		CHECK_EQ(st.pos[a], FWT_HOMED(a));
		CHECK_EQ(fwt.ax[a].pos, st.pos[a]);
	}
}

static void test_not_found(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	fwt.ax[OGM_AXIS_LIGHT_EL].stuck = 0; /* never closes */
	sim_pin_set(BOARD_PIN_HOME(OGM_AXIS_LIGHT_EL), 0);
	int64_t start = fwt.ax[OGM_AXIS_LIGHT_EL].pos;
	size_t from = fwt_mark();
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_home;
	m.u.home.mask = 1u << OGM_AXIS_LIGHT_EL;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	const struct ogm_msg *f = last_fault(&from);
	CHECK(f != NULL);
	if (f) {
		CHECK_EQ(f->u.fault.reason, OGM_FAULT_HOME_NOT_FOUND);
		CHECK_EQ(f->u.fault.axis, OGM_AXIS_LIGHT_EL);
	}
	/* it searched exactly home_travel steps, then gave up */
	CHECK_EQ(start - fwt.ax[OGM_AXIS_LIGHT_EL].pos, 40000);
	struct ogm_msg_status st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_FAULT);
	CHECK_EQ(st.fault, OGM_FAULT_HOME_NOT_FOUND);
	CHECK_EQ(sim_pin_get(BOARD_PIN_ENABLE), 0);
	/* latched: homing refused until clear_fault */
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_ERR_FAULT);
	CHECK_EQ(fwt_simple(OGM_MSG_ID_clear_fault, NULL), OGM_OK);
	st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_HOMING_REQUIRED);
	CHECK_EQ(st.fault, OGM_FAULT_NONE);
}

static void test_stuck(void)
{
	fwt_init();
	/* closed, whatever the position, from power-on: not a limit hit */
	fwt.ax[OGM_AXIS_CAMERA].stuck = 1;
	sim_pin_set(BOARD_PIN_HOME(OGM_AXIS_CAMERA), 1);
	fwt_configure(0, 0, 1000);
	int64_t start = fwt.ax[OGM_AXIS_CAMERA].pos;
	size_t from = fwt_mark();
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_home;
	m.u.home.mask = 1u << OGM_AXIS_CAMERA;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	const struct ogm_msg *f = last_fault(&from);
	CHECK(f != NULL);
	if (f) {
		CHECK_EQ(f->u.fault.reason, OGM_FAULT_HOME_STUCK);
		CHECK_EQ(f->u.fault.axis, OGM_AXIS_CAMERA);
	}
	/* it backed off once (away from the switch) and stopped */
	CHECK_EQ(fwt.ax[OGM_AXIS_CAMERA].pos - start, FWT_BACKOFF);
	CHECK_EQ(fwt_status().fault, OGM_FAULT_HOME_STUCK);

	/* stuck after the fast approach: closes normally, never reopens */
	fwt_init();
	fwt_configure(0, 0, 1000);
	from = fwt_mark();
	m.u.home.mask = 1u << OGM_AXIS_STAGE;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	/* run until the switch first closes, then make it stick */
	while (!sim_pin_get(BOARD_PIN_HOME(OGM_AXIS_STAGE)))
		fwt_run_until(sim_now_us() + 1000);
	fwt.ax[OGM_AXIS_STAGE].stuck = 1;
	f = last_fault(&from);
	CHECK(f != NULL);
	if (f) {
		CHECK_EQ(f->u.fault.reason, OGM_FAULT_HOME_STUCK);
		CHECK_EQ(f->u.fault.axis, OGM_AXIS_STAGE);
	}
	/* the switch closed at the edge, then the back-off ran */
	CHECK_EQ(fwt.ax[OGM_AXIS_STAGE].pos, FWT_HOMED(OGM_AXIS_STAGE));
}

int main(void)
{
	test_home_ok();
	test_not_found();
	test_stuck();
	return check_report();
}
