/* session.h - what a rig command needs: rig config, clock, controller
 *
 * Every command that talks to the rig takes the same options, parsed here:
 *   --rig FILE         rig configuration (rig.h; default $OGM_RIG or the
 *                      built-in OGM rig)
 *   --controller SPEC  transport (transport.h; default $OGM_CONTROLLER,
 *                      the rig file's, else usb)
 *   --sim PATH         ogm-sim's endpoint socket: use the simulator's
 *                      virtual clock (and camera); default $OGM_SIM
 */
#ifndef OGM_SESSION_H
#define OGM_SESSION_H

#include <getopt.h>
#include <stddef.h>

#include "rig/rig.h"

struct session_opts {
	const char *rig_path;
	const char *controller;
	const char *sim_endpoint;
};

struct session {
	struct rig rig;
	struct simlink *sim; /* NULL without --sim */
	struct clock *clk;
	struct ctrl *ctrl; /* NULL when not asked for */
};

/* getopt_long entries for the options above (values 'R', 'C', 'S'). */
#define SESSION_LONGOPTS                                                       \
	{"rig", required_argument, 0, 'R'},                                    \
	        {"controller", required_argument, 0, 'C'},                     \
	{                                                                      \
		"sim", required_argument, 0, 'S'                               \
	}
#define SESSION_HELP                                                           \
	"  --rig FILE         rig configuration (default $OGM_RIG, "           \
	"built-in)\n"                                                          \
	"  --controller SPEC  usb, usb:VID:PID[:SERIAL], "                     \
	"serial:/dev/ttyACM0, "                                                \
	"sim:PATH\n"                                                           \
	"                     (default $OGM_CONTROLLER, the rig file, usb)\n"  \
	"  --sim PATH         ogm-sim endpoint socket: virtual clock and sim " \
	"camera\n"                                                             \
	"                     (default $OGM_SIM)\n"

/* Handle option c of SESSION_LONGOPTS: 1 if it was one, else 0. */
int session_getopt(struct session_opts *o, int c, const char *arg);
/* Load the rig, open the sim endpoint and clock, and (want_ctrl) the
 * controller. The reason of a failure goes into msg (len bytes; may be
 * NULL/0); session_close() in any case. */
int session_open(struct session *s, const struct session_opts *o, int want_ctrl,
                 char *msg, size_t len);
void session_close(struct session *s);

#endif /* OGM_SESSION_H */
