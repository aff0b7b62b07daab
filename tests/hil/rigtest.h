/* rigtest.h - shared set-up of the HIL rig tests: a fresh simulated rig
 * with the real firmware, an in-process host on the real protocol, the
 * default configuration sent and (optionally) every axis homed. */
#ifndef HIL_RIGTEST_H
#define HIL_RIGTEST_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../protocol/check.h"
#include "ogm_err.h"
#include "simhost.h"
#include "simrig.h"

#define S_US 1000000ull

struct rigtest {
	struct simrig *rig;
	struct simhost *host;
};

/* opts may be NULL (defaults, 32 x 32 camera). */
static inline void rigtest_up(struct rigtest *t, struct simrig_opts *opts,
                              int home)
{
	struct simrig_opts o;
	char err[200];
	if (!opts) {
		simrig_opts_default(&o);
		o.cam.max_width = o.cam.max_height = 32;
		opts = &o;
	}
	if (simrig_new(opts, &t->rig, err, sizeof(err))) {
		fprintf(stderr, "simrig_new: %s\n", err);
		exit(1);
	}
	t->host = simhost_new(t->rig);
	CHECK_EQ(simhost_configure(t->host), OGM_OK);
	if (home) {
		struct ogm_msg m = {.id = OGM_MSG_ID_home}, ev;
		m.u.home.mask = 0x1f;
		CHECK_EQ(simhost_command(t->host, &m, S_US, NULL), OGM_OK);
		CHECK_EQ(simhost_wait_id(t->host, OGM_MSG_ID_homed, 120 * S_US,
		                         &ev),
		         OGM_OK);
	}
}

static inline void rigtest_down(struct rigtest *t)
{
	simhost_free(t->host);
	simrig_free(t->rig);
}

/* Coordinated move; returns the result's err; *done gets move_done. */
static inline int rigtest_move(struct rigtest *t, uint8_t mask,
                               const int32_t pos[OGM_NAXES],
                               struct ogm_msg_move_done *done)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_move}, ev;
	m.u.move.mask = mask;
	memcpy(m.u.move.pos, pos, sizeof(m.u.move.pos));
	int e = simhost_command(t->host, &m, S_US, NULL);
	if (e)
		return e;
	e = simhost_wait_id(t->host, OGM_MSG_ID_move_done, 60 * S_US, &ev);
	if (!e && done)
		*done = ev.u.move_done;
	return e;
}

static inline struct ogm_msg_status rigtest_status(struct rigtest *t)
{
	struct ogm_msg_status st;
	memset(&st, 0, sizeof(st));
	CHECK_EQ(simhost_status(t->host, &st), OGM_OK);
	return st;
}

#endif /* HIL_RIGTEST_H */
