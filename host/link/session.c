/* session.c - rig config + clock + controller for the rig commands */
#include "link/session.h"

#include <stdlib.h>
#include <string.h>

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

int session_open(struct session *s, const struct session_opts *o, int want_ctrl)
{
	const char *sim = o->sim_endpoint ? o->sim_endpoint : getenv("OGM_SIM");
	const char *spec =
	        o->controller ? o->controller : getenv("OGM_CONTROLLER");
	int err;

	memset(s, 0, sizeof *s);
	err = rig_load_default(&s->rig, o->rig_path);
	if (err)
		return err;
	if (sim && *sim) {
		err = simlink_open(sim, &s->sim);
		if (err) {
			log_error("cannot connect to the simulator endpoint "
			          "%s: %s (is `ogm-sim serve` running?)",
			          sim, ogm_strerror(err));
			return err;
		}
		s->clk = clock_new_sim(s->sim);
	} else {
		s->clk = clock_new_real();
	}
	if (!s->clk)
		return OGM_ERR_NOMEM;
	if (!spec || !*spec)
		spec = s->rig.controller[0] ? s->rig.controller : "usb";
	if (!strncmp(spec, "sim:", 4) && !s->sim)
		log_warn("controller %s without --sim: the simulator's clock "
		         "only runs in its --realtime mode",
		         spec);
	if (want_ctrl)
		err = ctrl_open(spec, &s->rig, s->clk, &s->ctrl);
	return err;
}

void session_close(struct session *s)
{
	ctrl_free(s->ctrl);
	clock_free(s->clk);
	simlink_free(s->sim);
	memset(s, 0, sizeof *s);
}
