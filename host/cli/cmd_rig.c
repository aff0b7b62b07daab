/* cmd_rig.c - `ogm list|status|home|move|shutter|polarizer`: the
 * interactive rig commands
 *
 * Each a thin command-line layer over ctrl.h and rigmove.h, with the
 * common options of session.h; this file parses and prints.
 */
#include "cli/cmd_args.h"
#include "cli/commands.h"
#include "common/text.h" // ogm_text_fprintf

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"  // camera_list
#include "cli/cmd_camera.h" // cmd_camera_info_json, _print
#include "link/ctrl.h"
#include "link/rigmove.h" // rigmove_home_all, rigmove_axes
#include "link/session.h"
#include "link/transport.h" // transport_list
#include "util/log.h"
#include "ogm_err.h"
#include "ogm_usb.h"

/* Parse the common options plus --help; returns optind, -1 to exit 0,
 * -2 for a usage error. */
static int parse_common(int argc, char **argv, struct session_opts *o,
                        const char *usage, int *flag, const char *flagname)
{
	struct option opts[] = {SESSION_LONGOPTS,
	                        {"help", no_argument, 0, 'h'},
	                        {flagname, no_argument, 0, 'F'},
	                        {0, 0, 0, 0}};
	int c;

	if (!flagname)
		opts[4] = opts[5]; /* no extra flag: end the table there */
	optind = 0;
	while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		if (session_getopt(o, c, optarg))
			continue;
		if (c == 'F' && flag) {
			*flag = 1;
			continue;
		}
		if (c == 'h') {
			printf("%s" SESSION_HELP, usage);
			return -1;
		}
		fprintf(stderr, "%s", usage);
		return -2;
	}
	return optind;
}

static void print_found(void *ctx, const struct transport_found *f)
{
	(void)ctx;
	ogm_text_fprintf(stdout, "  %-40s %s\n", f->spec, f->detail);
}

static void add_found(void *ctx, const struct transport_found *f)
{
	json_t *o = json_object();

	json_object_set_new(o, "spec", cmd_camera_jstr(f->spec));
	json_object_set_new(o, "detail", cmd_camera_jstr(f->detail));
	json_array_append_new(ctx, o);
}

static int list_json(void)
{
	struct camera_info cams[32];
	size_t ncam = 0;
	json_t *doc = json_object(), *ctl = json_array(), *ca = json_array();

	transport_list(OGM_USB_VID, OGM_USB_PID, add_found, ctl);
	if (camera_list(cams, 32, &ncam) != OGM_OK)
		ncam = 0;
	for (size_t i = 0; i < ncam && i < 32; i++)
		json_array_append_new(ca, cmd_camera_info_json(&cams[i]));
	json_object_set_new(doc, "controllers", ctl);
	json_object_set_new(doc, "cameras", ca);
	json_dumpf(doc, stdout, JSON_INDENT(2) | JSON_ENSURE_ASCII);
	putchar('\n');
	json_decref(doc);
	return 0;
}

int cmd_rig_list(int argc, char **argv)
{
	static const char usage[] =
	        "Usage: ogm list [--json]\n"
	        "List rig controllers (USB %04x:%04x via libusb, serial "
	        "/dev/ttyACM*) and cameras\n(V4L2, libcamera, GigE Vision / "
	        "USB3 Vision through Aravis) with their URI,\nmodel, serial, "
	        "pixel formats and sizes, exposure and gain ranges and "
	        "trigger.\n"
	        "  --json   machine-readable output\n";
	static struct option opts[] = {{"help", no_argument, 0, 'h'},
	                               {"json", no_argument, 0, 'j'},
	                               {0, 0, 0, 0}};
	struct camera_info cams[32];
	size_t ncam = 0;
	int c, n, json = 0;

	optind = 0;
	while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		if (c == 'j') {
			json = 1;
			continue;
		}
		fprintf(c == 'h' ? stdout : stderr, usage, OGM_USB_VID,
		        OGM_USB_PID);
		return c == 'h' ? 0 : 2;
	}
	if (json)
		return list_json();
	printf("Controllers:\n");
	n = transport_list(OGM_USB_VID, OGM_USB_PID, print_found, NULL);
	if (n < 0)
		printf("  (USB could not be enumerated: %s)\n",
		       ogm_strerror(n));
	else if (n == 0)
		printf("  none found (USB %04x:%04x, /dev/ttyACM*)\n",
		       OGM_USB_VID, OGM_USB_PID);
	printf("Cameras:\n");
	fflush(stdout); /* the backends log to stderr while listing */
	if (camera_list(cams, 32, &ncam) != OGM_OK || ncam == 0)
		printf("  none found\n");
	for (size_t i = 0; i < ncam && i < 32; i++)
		cmd_camera_info_print(stdout, &cams[i]);
	return 0;
}

static void status_print(struct session *s, const struct ogm_msg_status *st)
{
	const struct ctrl_info *in = ctrl_get_info(s->ctrl);
	struct ogm_link_stats ls;

	ogm_text_fprintf(
	        stdout,
	        "controller  %s\nfirmware    %s (build %08x, protocol %u)\n",
	        ctrl_describe(s->ctrl), in->fw_version, (unsigned)in->build_id,
	        in->proto_version);
	printf("state       %s", ogm_state_name(st->state));
	if (st->fault)
		printf(" (fault: %s)", ogm_fault_name(st->fault));
	printf("\n");
	for (int i = 0; i < OGM_NAXES; i++)
		printf("axis %d %-10s %9.3f deg %8d steps%s%s%s\n", i,
		       s->rig.axis[i].name,
		       rig_steps_to_deg(&s->rig, i, st->pos[i]),
		       (int)st->pos[i],
		       st->homed & (1u << i) ? "" : "  not homed",
		       st->moving & (1u << i) ? "  moving" : "",
		       st->switches & (1u << i) ? "  switch closed" : "");
	printf("shutter     %s (commanded %s)\n",
	       st->inputs & OGM_IN_SHUTTER_OPEN ? "open" : "closed",
	       st->inputs & OGM_IN_SHUTTER_CMD ? "open" : "closed");
	printf("polarizer   %.3f deg\n", st->polarizer_mdeg / 1000.0);
	printf("e-stop      %s\n",
	       st->inputs & OGM_IN_ESTOP ? "ASSERTED" : "released");
	printf("time        %.6f s (controller)\n", st->time_us / 1e6);
	ctrl_get_stats(s->ctrl, &ls);
	printf("link        %u sent, %u retransmits, %u CRC errors\n",
	       ls.tx_frames, ls.retransmits, ls.frame.crc_errors);
}

/* The same as JSON: names and numbers, no layout. */
static void status_json(struct session *s, const struct ogm_msg_status *st)
{
	const struct ctrl_info *in = ctrl_get_info(s->ctrl);
	struct ogm_link_stats ls;
	json_t *axes = json_array();

	for (int i = 0; i < OGM_NAXES; i++)
		json_array_append_new(
		        axes,
		        json_pack("{s:i, s:o, s:f, s:i, s:b, s:b, s:b}", "axis",
		                  i, "name",
		                  cmd_camera_jstr(s->rig.axis[i].name), "deg",
		                  rig_steps_to_deg(&s->rig, i, st->pos[i]),
		                  "steps", (int)st->pos[i], "homed",
		                  !!(st->homed & (1u << i)), "moving",
		                  !!(st->moving & (1u << i)), "switch",
		                  !!(st->switches & (1u << i))));
	ctrl_get_stats(s->ctrl, &ls);
	json_t *doc = json_pack(
	        "{s:o, s:{s:o, s:i, s:i}, s:s, s:s?, s:o, s:{s:b, s:b}, s:f, "
	        "s:b, s:f, s:{s:i, s:i, s:i}}",
	        "controller", cmd_camera_jstr(ctrl_describe(s->ctrl)),
	        "firmware", "version", cmd_camera_jstr(in->fw_version), "build",
	        (int)in->build_id, "protocol", (int)in->proto_version, "state",
	        ogm_state_name(st->state), "fault",
	        st->fault ? ogm_fault_name(st->fault) : NULL, "axes", axes,
	        "shutter", "open", !!(st->inputs & OGM_IN_SHUTTER_OPEN),
	        "commanded_open", !!(st->inputs & OGM_IN_SHUTTER_CMD),
	        "polarizer_deg", st->polarizer_mdeg / 1000.0, "estop",
	        !!(st->inputs & OGM_IN_ESTOP), "time_s", st->time_us / 1e6,
	        "link", "sent", (int)ls.tx_frames, "retransmits",
	        (int)ls.retransmits, "crc_errors", (int)ls.frame.crc_errors);
	json_dumpf(doc, stdout, JSON_INDENT(2) | JSON_ENSURE_ASCII);
	putchar('\n');
	json_decref(doc);
}

int cmd_rig_status(int argc, char **argv)
{
	struct session_opts o = {0};
	struct session s;
	struct ogm_msg_status st;
	char msg[512];
	int json = 0;
	int r = parse_common(argc, argv, &o,
	                     "Usage: ogm status [OPTIONS]\n"
	                     "Show the controller's state, positions and "
	                     "inputs.\n"
	                     "  --json               machine-readable output\n",
	                     &json, "json");
	int err;

	if (r < 0)
		return r == -1 ? 0 : 2;
	err = session_open(&s, &o, 1, msg, sizeof msg);
	if (!err && (err = ctrl_status(s.ctrl, &st)))
		snprintf(msg, sizeof msg, "%s", ctrl_errmsg(s.ctrl));
	if (err) {
		log_error("status: %s", msg);
		session_close(&s);
		return 1;
	}
	if (json)
		status_json(&s, &st);
	else
		status_print(&s, &st);
	session_close(&s);
	return 0;
}

int cmd_rig_home(int argc, char **argv)
{
	struct session_opts o = {0};
	struct session s;
	int r = parse_common(argc, argv, &o,
	                     "Usage: ogm home [OPTIONS]\n"
	                     "Home every axis on its switch, then put the "
	                     "camera arm at its measuring position.\n",
	                     NULL, NULL);
	char msg[256];
	int err;

	if (r < 0)
		return r == -1 ? 0 : 2;
	err = session_open(&s, &o, 1, msg, sizeof msg);
	if (err)
		log_error("%s", msg);
	if (!err) {
		err = rigmove_home_all(&s, msg, sizeof msg);
		if (err && msg[0])
			log_error("%s", msg);
	}
	session_close(&s);
	if (!err)
		printf("homed\n");
	return err ? 1 : 0;
}

int cmd_rig_move(int argc, char **argv)
{
	static const char usage[] =
	        "Usage: ogm move [OPTIONS] AXIS=DEG...\n"
	        "Move axes (camera, stage, light_el, light_az, polarizer, or "
	        "theta_c, rotation, theta_i, phi_i) to absolute angles in "
	        "degrees;\nthe axes arrive together. Refused before anything "
	        "moves if outside the limits or colliding.\n"
	        "  --no-wait          return once the controller accepted\n";
	struct session_opts o = {0};
	struct session s;
	double deg[OGM_NAXES] = {0};
	uint8_t mask = 0;
	int no_wait = 0;
	int r = parse_common(argc, argv, &o, usage, &no_wait, "no-wait");
	char msg[256];
	int err;

	if (r < 0)
		return r == -1 ? 0 : 2;
	if (r >= argc) {
		fprintf(stderr, "%s", usage);
		return 2;
	}
	for (int i = r; i < argc; i++) {
		char name[32], *end;
		const char *eq = strchr(argv[i], '=');
		int ax;
		if (!eq || (size_t)(eq - argv[i]) >= sizeof name) {
			cmd_args_error("ogm move: '%s' is not AXIS=DEG",
			               argv[i]);
			return 2;
		}
		memcpy(name, argv[i], (size_t)(eq - argv[i]));
		name[eq - argv[i]] = 0;
		ax = rig_axis_index(name);
		double v = strtod(eq + 1, &end);
		if (ax < 0 || *end || end == eq + 1 || !isfinite(v)) {
			cmd_args_error("ogm move: '%s': unknown axis or bad "
			               "angle",
			               argv[i]);
			return 2;
		}
		deg[ax] = v;
		mask |= (uint8_t)(1u << ax);
	}
	err = session_open(&s, &o, 1, msg, sizeof msg);
	if (err)
		log_error("%s", msg);
	if (!err) {
		err = rigmove_axes(&s, mask, deg, !no_wait, msg, sizeof msg);
		if (err && msg[0])
			log_error("%s", msg);
	}
	session_close(&s);
	return err ? 1 : 0;
}

int cmd_rig_shutter(int argc, char **argv)
{
	static const char usage[] = "Usage: ogm shutter [OPTIONS] open|close\n"
	                            "Open or close the light shutter.\n";
	struct session_opts o = {0};
	struct session s;
	int r = parse_common(argc, argv, &o, usage, NULL, NULL), open, err;
	char msg[512];

	if (r < 0)
		return r == -1 ? 0 : 2;
	if (r != argc - 1 ||
	    (strcmp(argv[r], "open") && strcmp(argv[r], "close"))) {
		fprintf(stderr, "%s", usage);
		return 2;
	}
	open = !strcmp(argv[r], "open");
	err = session_open(&s, &o, 1, msg, sizeof msg);
	if (!err && (err = ctrl_shutter(s.ctrl, open)))
		snprintf(msg, sizeof msg, "%s", ctrl_errmsg(s.ctrl));
	if (err)
		log_error("shutter: %s", msg);
	session_close(&s);
	return err ? 1 : 0;
}

int cmd_rig_stop(int argc, char **argv)
{
	static const char usage[] =
	        "Usage: ogm stop [OPTIONS]\n"
	        "Emergency stop in software: the controller stops every axis "
	        "at "
	        "once\n(no deceleration), switches the drivers off, closes the "
	        "shutter and\nlatches the e-stop state. Homing afterwards "
	        "(`ogm home`) clears it;\na capture continues with `ogm "
	        "capture "
	        "--resume DIR`.\n";
	struct session_opts o = {0};
	struct session s;
	int r = parse_common(argc, argv, &o, usage, NULL, NULL), err;
	char msg[512];

	if (r < 0)
		return r == -1 ? 0 : 2;
	if (r != argc) {
		fprintf(stderr, "%s", usage);
		return 2;
	}
	err = session_open(&s, &o, 1, msg, sizeof msg);
	if (!err && (err = ctrl_estop(s.ctrl)))
		snprintf(msg, sizeof msg, "%s", ctrl_errmsg(s.ctrl));
	if (err)
		log_error("stop: %s", msg);
	else
		printf("stopped: axes stopped, drivers off, shutter closed\n");
	session_close(&s);
	return err ? 1 : 0;
}

int cmd_rig_polarizer(int argc, char **argv)
{
	static const char usage[] =
	        "Usage: ogm polarizer [OPTIONS] DEG\n"
	        "Rotate the light's polarizer to an angle in degrees.\n";
	struct session_opts o = {0};
	struct session s;
	int r = parse_common(argc, argv, &o, usage, NULL, NULL), err;
	char msg[512];
	char *end;
	double v;

	if (r < 0)
		return r == -1 ? 0 : 2;
	if (r != argc - 1) {
		fprintf(stderr, "%s", usage);
		return 2;
	}
	v = strtod(argv[r], &end);
	if (*end || end == argv[r] || !isfinite(v) || fabs(v) > 360) {
		cmd_args_error("ogm polarizer: '%s' is not an angle "
		               "(-360..360)",
		               argv[r]);
		return 2;
	}
	err = session_open(&s, &o, 1, msg, sizeof msg);
	if (!err && (err = ctrl_polarizer(s.ctrl, (int32_t)lround(v * 1000))))
		snprintf(msg, sizeof msg, "%s", ctrl_errmsg(s.ctrl));
	if (err)
		log_error("polarizer: %s", msg);
	session_close(&s);
	return err ? 1 : 0;
}
