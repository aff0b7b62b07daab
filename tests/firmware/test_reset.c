/* test_reset.c - a controller reset mid-move (power loss) and a watchdog
 * reset (hung main loop) both come back in "homing required" (or fault),
 * never in a guessed position */
#include <string.h>

#include "check.h"
#include "fwtest.h"
#include "board/watchdog.h"

static const struct ogm_msg *identify(void)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_identify;
	m.u.identify.proto_version = OGM_PROTO_VERSION;
	size_t from = fwt_mark();
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	return fwt_wait(OGM_MSG_ID_identify_reply, &from, 0);
}

static void test_power_loss(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	CHECK_EQ(fwt_peer_reset(), 0); /* the first contact is no reboot */
	int32_t pos[OGM_NAXES] = {7000, 15000, 3000, 9000, 20000};
	CHECK_EQ(fwt_move(0x1f, pos, NULL), OGM_OK);
	fwt_run_until(sim_now_us() + 1500000);
	CHECK_EQ(fwt_status().state, OGM_STATE_MOVING);
	CHECK_EQ(fwt_peer_reset(), 0);
	sim_reset();
	/* no link reset on the host side: the answer to the next command
	 * carries the BOOT flag, and the host link sees the reboot itself */
	/* outputs fell with the supply */
	CHECK_EQ(sim_pin_get(BOARD_PIN_ENABLE), 0);
	for (int i = 0; i < OGM_NAXES; i++)
		CHECK_EQ(sim_pin_get(BOARD_PIN_STEP(i)), 0);
	int64_t plant[OGM_NAXES];
	for (int i = 0; i < OGM_NAXES; i++)
		plant[i] = fwt.ax[i].pos;
	struct ogm_msg_status st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_HOMING_REQUIRED);
	CHECK_EQ(st.homed, 0);
	CHECK_EQ(st.moving, 0);
	CHECK_EQ(st.fault, OGM_FAULT_NONE);
	for (int i = 0; i < OGM_NAXES; i++) {
		CHECK_EQ(st.pos[i], 0);    /* no remembered position */
		CHECK(plant[i] != pos[i]); /* and the axes are not there */
	}
	CHECK(st.time_us < 100000); /* the controller clock restarted */
	CHECK_EQ(fwt_peer_reset(), 1);
	CHECK_EQ(fwt_peer_reset(), 0);
	const struct ogm_msg *id = identify();
	CHECK(id && id->u.identify_reply.reset_cause == 0);
	/* the configuration is gone too: nothing moves until reconfigured */
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_get_axis;
	m.u.get_axis.axis = 0;
	size_t from = fwt_mark();
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	const struct ogm_msg *ax = fwt_wait(OGM_MSG_ID_axis_config, &from, 0);
	CHECK(ax && ax->u.axis_config.flags == 0);
	struct ogm_msg_result r;
	CHECK_EQ(fwt_move(0x01, pos, &r), OGM_ERR_NOT_HOMED);
	fwt_run_until(sim_now_us() + 100000);
	for (int i = 0; i < OGM_NAXES; i++)
		CHECK_EQ(fwt.ax[i].pos, plant[i]);
	/* reconfigure and home from wherever the axes stopped */
	fwt_configure(0, 0, 1000);
	CHECK_EQ(fwt_move(0x01, pos, &r), OGM_ERR_NOT_HOMED);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_IDLE);
	for (int i = 0; i < OGM_NAXES; i++)
		CHECK_EQ(fwt.ax[i].pos, st.pos[i]);
	CHECK_EQ(fwt_peer_reset(), 0); /* one reboot, reported once */
}

static void test_watchdog(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	int32_t pos[OGM_NAXES] = {7000, 0, 0, 0, 0};
	CHECK_EQ(fwt_move(0x01, pos, NULL), OGM_OK);
	fwt_run_until(sim_now_us() + 500000);
	uint64_t t_hang = sim_now_us();
	size_t from = fwt_mark();
	sim_hang(1);
	fwt_run_until(t_hang + WATCHDOG_TIMEOUT_MS * 1000 - 1);
	CHECK_EQ(sim_watchdog_resets(), 0);
	/* the step interrupt still ran while the main loop was stuck */
	CHECK(fwt.ax[0].pos > FWT_HOMED(0) + 1000);
	CHECK_EQ(fwt_peer_reset(), 0);
	/* the host keeps reading through the reset: the boot's events carry
	 * the BOOT flag, so their restarted SEQs are not taken for old ones */
	fwt_run_until(t_hang + WATCHDOG_TIMEOUT_MS * 1000);
	CHECK_EQ(sim_watchdog_resets(), 1);
	CHECK_EQ(fwt_peer_reset(), 1);
	CHECK_EQ(sim_resets(), 1);
	CHECK_EQ(sim_pin_get(BOARD_PIN_ENABLE), 0);
	/* the boot's fault event reached the host */
	const struct ogm_msg *f = fwt_wait(OGM_MSG_ID_fault, &from, 0);
	CHECK(f && f->u.fault.reason == OGM_FAULT_WATCHDOG);
	const struct ogm_msg *id = identify();
	CHECK(id && id->u.identify_reply.reset_cause == OGM_FAULT_WATCHDOG);
	/* and the fault latched */
	struct ogm_msg_status st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_FAULT);
	CHECK_EQ(st.fault, OGM_FAULT_WATCHDOG);
	CHECK_EQ(fwt_simple(OGM_MSG_ID_clear_fault, NULL), OGM_OK);
	CHECK_EQ(fwt_status().state, OGM_STATE_HOMING_REQUIRED);
	id = identify();
	CHECK(id && id->u.identify_reply.reset_cause == 0);
	CHECK_EQ(id->u.identify_reply.naxes, OGM_NAXES);
	CHECK_EQ(id->u.identify_reply.dict_hash, ogm_msg_dict_hash());
	/* a main loop that keeps running never trips it, over hours */
	fwt.heartbeat_us = 1000000;
	fwt_run_until(sim_now_us() + 3600ull * 1000000);
	CHECK_EQ(sim_watchdog_resets(), 1);
	CHECK_EQ(fwt_peer_reset(), 0);
}

int main(void)
{
	test_power_loss();
	test_watchdog();
	return check_report();
}
