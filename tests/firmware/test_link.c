/* test_link.c - the core behind a lossy link: host frames lost or
 * duplicated on the wire are resent by the host's link layer and executed
 * exactly once by the controller (a trigger fires once per command) */
#include <string.h>

#include "check.h"
#include "fwtest.h"

int main(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_set_shutter;
	m.u.set_shutter.open = 1;
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	fwt_run_until(sim_now_us() + 50000);

	fwt.drop_every = 3; /* a third of the host's writes are lost */
	fwt.dup_every = 4;  /* and a quarter arrive twice */
	uint32_t w0 = fwt.writes;
	size_t from = fwt_mark();
	for (uint32_t tok = 1; tok <= 12; tok++) {
		memset(&m, 0, sizeof(m));
		m.id = OGM_MSG_ID_trigger;
		m.u.trigger.token = tok;
		m.u.trigger.mode = OGM_TRIG_PULSE;
		m.u.trigger.exposure_us = 500;
		CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
		size_t f = fwt_mark();
		const struct ogm_msg *d =
		        fwt_wait(OGM_MSG_ID_trigger_done, &f, 2000000);
		CHECK(d && d->u.trigger_done.token == tok);
		int32_t pos[OGM_NAXES] = {0};
		pos[OGM_AXIS_STAGE] = (int32_t)(tok * 500);
		f = fwt_mark();
		CHECK_EQ(fwt_move(1u << OGM_AXIS_STAGE, pos, NULL), OGM_OK);
		d = fwt_wait(OGM_MSG_ID_move_done, &f, 10000000);
		CHECK(d && d->u.move_done.pos[OGM_AXIS_STAGE] == pos[1]);
		CHECK_EQ(fwt.ax[OGM_AXIS_STAGE].pos, pos[OGM_AXIS_STAGE]);
	}
	/* exactly one pulse and one trigger_done per command */
	CHECK_EQ(fwt.triggers, 12);
	int done = 0, results = 0;
	for (size_t i = from; i < fwt.nev; i++) {
		done += fwt.ev[i].id == OGM_MSG_ID_trigger_done;
		results += fwt.ev[i].id == OGM_MSG_ID_result;
	}
	CHECK_EQ(done, 12);
	CHECK_EQ(results, 24); /* 12 triggers + 12 moves, none twice */
	/* the wire really was lossy: more writes than commands */
	CHECK(fwt.writes - w0 > 24);
	printf("lossy link: 24 commands took %u writes\n", fwt.writes - w0);
	return check_report();
}
