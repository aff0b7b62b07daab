/* session.c - rig config + clock + controller for the rig commands */
#include "link/session.h"

#include <stdlib.h>
#include <string.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "link/clock.h"
#include "link/ctrl.h"
#include "util/log.h"
#include "ogm_err.h"
#include "link/simlink.h"

int session_getopt(struct session_opts *o, int c, const char *arg)
{
	switch (c) {
	case 'R':
		o->rig_path = arg;
		return 1;
	case 'C':
		o->controller = arg;
		return 1;
	case 'S':
		o->sim_endpoint = arg;
		return 1;
	default:
		return 0;
	}
}

int session_open(struct session *s, const struct session_opts *o, int want_ctrl,
                 char *msg, size_t len)
{
	const char *sim = o->sim_endpoint ? o->sim_endpoint : getenv("OGM_SIM");
	const char *spec =
	        o->controller ? o->controller : getenv("OGM_CONTROLLER");
	int err;

	memset(s, 0, sizeof *s);
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	err = rig_load_default(&s->rig, o->rig_path);
	if (err)
		/* the loader logged where in the file */
		return ogm_errmsg_set(msg, len, err,
		                      "cannot load the rig configuration: %s",
		                      ogm_strerror(err));
	if (sim && *sim) {
		char why[256];
		err = simlink_open(sim, &s->sim, why, sizeof why);
		if (err)
			return ogm_errmsg_set(
			        msg, len, err,
			        "cannot connect to the simulator: "
			        "%s%s",
			        why,
			        err == OGM_ERR_NODEV ? " (is `ogm-sim serve` "
			                               "running?)"
			                             : "");
		s->clk = clock_new_sim(s->sim);
	} else {
		s->clk = clock_new_real();
	}
	if (!s->clk)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "out of memory for the clock");
	if (!spec || !*spec)
		spec = s->rig.controller[0] ? s->rig.controller : "usb";
	if (!strncmp(spec, "sim:", 4) && !s->sim)
		log_warn("controller %s without --sim: the simulator's clock "
		         "only runs in its --realtime mode",
		         spec);
	if (want_ctrl)
		err = ctrl_open(spec, &s->rig, s->clk, &s->ctrl, msg, len);
	return err;
}

void session_close(struct session *s)
{
	ctrl_free(s->ctrl);
	clock_free(s->clk);
	simlink_free(s->sim);
	memset(s, 0, sizeof *s);
}
