/* main.c - `ogm-sim`, the simulated OGM rig: command dispatch and options */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/text.h" // ogm_text_fprintf
#include "benchpins.h"
#include "camctl.h"  // camctl_option
#include "ogm_err.h" // OGM_ERR_IO
#include "ogm_msg.h" // OGM_PROTO_VERSION
#include "scenario.h"
#include "serve.h"
#include "common/sim_endpoint.h"
#include "truth.h"
#include "common/version.h"

static void usage(FILE *f)
{
	fprintf(f,
	        "Usage: ogm-sim COMMAND [OPTIONS]\n"
	        "The OGM rig without the hardware: the real controller "
	        "firmware (sim port)\nagainst a model of the axes, switches, "
	        "shutter, polarizer and camera.\n\n"
	        "Commands:\n"
	        "  serve      run the rig behind a link socket and an "
	        "endpoint socket\n"
	        "  scenario   run a scripted regression scenario headless\n"
	        "  truth      write exact ground-truth component images\n"
	        "  bench      the plant against a real controller's GPIO "
	        "lines (libgpiod)\n\n"
	        "Options:\n"
	        "  -V, --version  print the version and exit\n"
	        "  -h, --help     this help\n\n"
	        "Run `ogm-sim COMMAND --help` for a command's options; "
	        "docs/hil.md has the details.\n");
}

static const char serve_help[] =
        "Usage: ogm-sim serve --link PATH --socket PATH [OPTIONS]\n"
        "Run the simulated rig. The host connects its controller "
        "transport to the\nlink socket and its clock and camera to the "
        "endpoint socket (docs/hil.md).\n\n"
        "  -l, --link PATH     controller link socket (raw wire bytes)\n"
        "  -s, --socket PATH   sim endpoint socket (clock, camera, "
        "control)\n"
        "  -p, --pty           also offer the link on a pseudo-terminal "
        "(path printed)\n"
        "      --usb-gadget UDC  also present the link as the controller's "
        "USB device\n"
        "                      (configfs + FunctionFS; root; e.g. "
        "dummy_udc.0)\n"
        "      --gige ADDR     also serve the camera as a GigE Vision camera "
        "on ADDR\n"
        "                      (127.0.0.1; through Aravis 0.8; `ogm ... "
        "--camera\n"
        "                      genicam:127.0.0.1`); software trigger only\n"
        "  -S, --sample NAME   sample in front of the camera (default "
        "white)\n"
        "  -W, --width N       sensor width  (default 512)\n"
        "  -H, --height N      sensor height (default 512)\n"
        "      --bits N        ADC bits 12, 14 or 16 (default 14)\n"
        "      --8bit          non-linear 8-bit camera response\n"
        "      --gain E        conversion gain, e-/DN (default: from --bits)\n"
        "      --read-noise E  read noise, e- rms (2.5)\n"
        "      --dark-current E  dark current, e-/s (1)\n"
        "      --black DN      black level, DN (from --bits)\n"
        "      --full-well E   full well, e- (20000)\n"
        "      --prnu F        photo-response non-uniformity, fraction "
        "(0)\n"
        "      --dsnu E        dark-signal non-uniformity, e- rms (0)\n"
        "      --gamma G       exponent of the --8bit response (2.2)\n"
        "      --colour M      camera colour matrix: default, identity or "
        "9 numbers\n"
        "                      (camera RGB from Rec.709, row by row; "
        "docs/hil.md)\n"
        "      --camera-truth FILE  write the camera's parameters as "
        "JSON\n"
        "      --backlash N    every axis lags N steps after a reversal\n"
        "      --bounce US[:N] every home switch bounces N times (3) over "
        "US\n"
        "  -r, --seed N        noise, texture and fault randomness "
        "(default 1)\n"
        "  -R, --realtime      rig time = wall clock (for manual use)\n"
        "  -t, --vcd FILE      write a VCD trace of the controller's "
        "pins\n"
        "      --trigger-log FILE  a CSV line per camera trigger: times, "
        "true axis\n"
        "                      positions, polarizer, sample, analyzer, "
        "exposure\n"
        "  -f, --faults FILE   fault-injection script (docs/hil.md)\n"
        "      --ptpip PORT    also a PTP camera over PTP/IP on "
        "127.0.0.1:PORT (15740 is\n"
        "                      the standard port; takes over the sim "
        "camera's trigger)\n"
        "      --usbip-ptp PORT  the PTP camera over USB instead: a "
        "still-image-class\n"
        "                      device (6/1/1, 1209:4f49) over USB/IP on "
        "127.0.0.1:PORT\n"
        "                      (busid 1-1; attach with vhci_hcd, then "
        "libgphoto2 finds it\n"
        "                      on usb:); not with --ptpip\n"
        "      --ptp-size WxH  its frames in superpixels (default the "
        "sensor size)\n"
        "      --ptp-jpeg      a JPEG-only camera (no RAW)\n"
        "      --ptp-fault KIND:N  busy:N (N captures answered busy), "
        "drop:N (unplugged\n"
        "                      for 3 s at exposure N), corrupt:N (object "
        "N truncated)\n"
        "      --usbip PORT    also the camera as a USB Video Class camera "
        "over USB/IP on\n"
        "                      127.0.0.1:PORT (busid 1-1; attach with "
        "vhci_hcd: `usbip\n"
        "                      attach -r 127.0.0.1 -b 1-1`, 3240 is "
        "USB/IP's port)\n"
        "      --uvc-latency N frames before a new exposure takes effect "
        "(default 2)\n"
        "      --uvc-fault ignore-exposure  accept exposure changes but "
        "never apply them\n"
        "      --uvc-truth FILE  a CSV line per UVC frame: its true "
        "exposure and gain\n"
        "  -v, --verbose       log connections (twice: every message)\n"
        "  -h, --help          this help\n";

#define CAMOPT 1000   /* getopt value of every camctl_option() option */
#define CAMTRUTH 1001 /* --camera-truth */
#define CAMOPT_MAX 32
#define UVC_PORT 1002    /* --usbip */
#define UVC_LATENCY 1003 /* --uvc-latency */
#define UVC_FAULT 1004   /* --uvc-fault */
#define UVC_TRUTH 1005   /* --uvc-truth */
#define PTP_USB 1006     /* --usbip-ptp */

static int parse_int(const char *s, long lo, long hi, long *out)
{
	char *end;
	errno = 0;
	long v = strtol(s, &end, 0);
	if (end == s || *end || errno || v < lo || v > hi)
		return -1;
	*out = v;
	return 0;
}

/* The camera's options (camctl_option) after the bit depth's defaults,
 * checked as a whole; the truth file if asked for. 0 or 1 after saying
 * why. */
static int camera_options(struct camctl_params *cam, int n,
                          const char *const *name, const char *const *val,
                          const char *truth)
{
	for (int i = 0; i < n; i++)
		if (camctl_option(cam, name[i], val[i])) {
			ogm_text_fprintf(stderr,
			                 "ogm-sim serve: bad --%s '%s'\n",
			                 name[i], val[i]);
			return 1;
		}
	if (sensor_model_check(&cam->sensor)) {
		ogm_text_fprintf(stderr,
		                 "ogm-sim serve: the camera options make a "
		                 "sensor the simulator cannot run (gain > 0, "
		                 "black below the ADC's maximum, prnu < 0.2, "
		                 "all >= 0)\n");
		return 1;
	}
	if (!truth)
		return 0;
	FILE *f = fopen(truth, "w");
	int err = f ? simcam_write_truth(f, &cam->sensor, &cam->optics,
	                                 cam->max_width, cam->max_height)
	            : OGM_ERR_IO;
	if (f && fclose(f))
		err = OGM_ERR_IO;
	if (err) {
		ogm_text_fprintf(stderr, "ogm-sim serve: cannot write %s\n",
		                 truth);
		return 1;
	}
	return 0;
}

/* "WxH" with both in 1..SIM_ENDPOINT_FRAME_DIM_MAX. */
static int parse_size(const char *s, uint32_t *w, uint32_t *h)
{
	char a[16];
	const char *x = strchr(s, 'x');
	long vw, vh;

	if (!x || (size_t)(x - s) >= sizeof(a))
		return -1;
	memcpy(a, s, (size_t)(x - s));
	a[x - s] = 0;
	if (parse_int(a, 1, SIM_ENDPOINT_FRAME_DIM_MAX, &vw) ||
	    parse_int(x + 1, 1, SIM_ENDPOINT_FRAME_DIM_MAX, &vh))
		return -1;
	*w = (uint32_t)vw;
	*h = (uint32_t)vh;
	return 0;
}

/* The --usbip / --uvc-* options; 1 (with a message) when bad. */
static int uvc_option(struct serve_opts *o, int c, const char *arg)
{
	long v;

	if (c == UVC_TRUTH) {
		o->uvc.truth = arg;
	} else if (c == UVC_FAULT) {
		if (strcmp(arg, "ignore-exposure")) {
			fprintf(stderr,
			        "ogm-sim serve: unknown --uvc-fault '%s' (the "
			        "one fault is ignore-exposure)\n",
			        arg);
			return 1;
		}
		o->uvc.ignore_exposure = 1;
	} else if (parse_int(arg, c == UVC_PORT ? 1 : 0,
	                     c == UVC_PORT ? 65535 : 100, &v)) {
		ogm_text_fprintf(stderr, "ogm-sim serve: bad --%s '%s' (%s)\n",
		                 c == UVC_PORT ? "usbip" : "uvc-latency", arg,
		                 c == UVC_PORT ? "a TCP port 1..65535"
		                               : "frames 0..100");
		return 1;
	} else if (c == UVC_PORT) {
		o->usbip = 1;
		o->uvc.port = (int)v;
	} else {
		o->uvc.latency = (unsigned)v;
	}
	return 0;
}

static int cmd_serve(int argc, char **argv)
{
	static const struct option lo[] = {
	        {"link", required_argument, 0, 'l'},
	        {"socket", required_argument, 0, 's'},
	        {"pty", no_argument, 0, 'p'},
	        {"usb-gadget", required_argument, 0, 'U'},
	        {"gige", required_argument, 0, 'G'},
	        {"sample", required_argument, 0, 'S'},
	        {"width", required_argument, 0, 'W'},
	        {"height", required_argument, 0, 'H'},
	        {"bits", required_argument, 0, 'b'},
	        {"8bit", no_argument, 0, '8'},
	        {"gain", required_argument, 0, CAMOPT},
	        {"read-noise", required_argument, 0, CAMOPT},
	        {"dark-current", required_argument, 0, CAMOPT},
	        {"black", required_argument, 0, CAMOPT},
	        {"full-well", required_argument, 0, CAMOPT},
	        {"prnu", required_argument, 0, CAMOPT},
	        {"dsnu", required_argument, 0, CAMOPT},
	        {"gamma", required_argument, 0, CAMOPT},
	        {"colour", required_argument, 0, CAMOPT},
	        {"camera-truth", required_argument, 0, CAMTRUTH},
	        {"backlash", required_argument, 0, 'B'},
	        {"bounce", required_argument, 0, 'O'},
	        {"seed", required_argument, 0, 'r'},
	        {"realtime", no_argument, 0, 'R'},
	        {"vcd", required_argument, 0, 't'},
	        {"trigger-log", required_argument, 0, 'L'},
	        {"faults", required_argument, 0, 'f'},
	        {"ptpip", required_argument, 0, 'P'},
	        {"usbip-ptp", required_argument, 0, PTP_USB},
	        {"ptp-size", required_argument, 0, 'Z'},
	        {"ptp-jpeg", no_argument, 0, 'J'},
	        {"ptp-fault", required_argument, 0, 'F'},
	        {"usbip", required_argument, 0, UVC_PORT},
	        {"uvc-latency", required_argument, 0, UVC_LATENCY},
	        {"uvc-fault", required_argument, 0, UVC_FAULT},
	        {"uvc-truth", required_argument, 0, UVC_TRUTH},
	        {"verbose", no_argument, 0, 'v'},
	        {"help", no_argument, 0, 'h'},
	        {0, 0, 0, 0}};
	struct serve_opts o;
	long v;
	int c, li, bits = 14, eight = 0, ncam = 0;
	const char *camname[CAMOPT_MAX], *camval[CAMOPT_MAX], *truth = NULL;
	memset(&o, 0, sizeof(o));
	simrig_opts_default(&o.rig);
	o.uvc.latency = 2;
	optind = 1;
	while ((c = getopt_long(argc, argv, "l:s:pS:W:H:r:Rt:f:vh", lo, &li)) !=
	       -1) {
		switch (c) {
		case CAMOPT:
			if (ncam == CAMOPT_MAX) {
				ogm_text_fprintf(stderr,
				                 "ogm-sim serve: too many "
				                 "camera options\n");
				return 2;
			}
			camname[ncam] = lo[li].name;
			camval[ncam++] = optarg;
			break;
		case CAMTRUTH:
			truth = optarg;
			break;
		case 'l':
			o.link_path = optarg;
			break;
		case 's':
			o.socket_path = optarg;
			break;
		case 'p':
			o.pty = 1;
			break;
		case 'U':
			o.usb_udc = optarg;
			break;
		case 'G':
			o.gige = optarg;
			break;
		case 'S':
			o.rig.sample = optarg;
			break;
		case 'W':
		case 'H':
			if (parse_int(optarg, 1, SIM_ENDPOINT_FRAME_DIM_MAX,
			              &v)) {
				fprintf(stderr,
				        "ogm-sim serve: bad size '%s' "
				        "(1..%d)\n",
				        optarg, SIM_ENDPOINT_FRAME_DIM_MAX);
				return 2;
			}
			if (c == 'W')
				o.rig.cam.max_width = (int)v;
			else
				o.rig.cam.max_height = (int)v;
			break;
		case 'b':
			if (parse_int(optarg, 12, 16, &v) ||
			    (v != 12 && v != 14 && v != 16)) {
				ogm_text_fprintf(stderr,
				                 "ogm-sim serve: --bits is 12, "
				                 "14 or 16\n");
				return 2;
			}
			bits = (int)v;
			break;
		case '8':
			eight = 1;
			break;
		case 'B':
		case 'O':
			if (simrig_plant_option(&o.rig.plant, c == 'B',
			                        optarg)) {
				fprintf(stderr,
				        "ogm-sim serve: bad --%s '%s' (%s)\n",
				        c == 'B' ? "backlash" : "bounce",
				        optarg,
				        c == 'B' ? "steps 0..1000"
				                 : "US[:COUNT], 1..1000000 us, "
				                   "1..100");
				return 2;
			}
			break;
		case 'r':
			if (parse_int(optarg, 0, 0x7fffffffL, &v)) {
				fprintf(stderr,
				        "ogm-sim serve: bad seed '%s'\n",
				        optarg);
				return 2;
			}
			o.rig.seed = (uint64_t)v;
			o.rig.cam.seed = (uint64_t)v;
			break;
		case 'R':
			o.rig.realtime = 1;
			break;
		case 't':
			o.rig.vcd = optarg;
			break;
		case 'L':
			o.rig.trigger_log = optarg;
			break;
		case 'f':
			o.faults = optarg;
			break;
		case 'P':
		case PTP_USB:
			if (parse_int(optarg, 1, 65535, &v)) {
				fprintf(stderr,
				        "ogm-sim serve: bad --%s port "
				        "'%s' (1..65535)\n",
				        c == 'P' ? "ptpip" : "usbip-ptp",
				        optarg);
				return 2;
			}
			if (o.ptpip && o.ptp.usb != (c == PTP_USB)) {
				fprintf(stderr,
				        "ogm-sim serve: --ptpip and "
				        "--usbip-ptp: the PTP camera has "
				        "one cable, choose one\n");
				return 2;
			}
			o.ptpip = 1;
			o.ptp.usb = c == PTP_USB;
			o.ptp.port = (int)v;
			break;
		case 'Z':
			if (parse_size(optarg, &o.ptp.width, &o.ptp.height)) {
				fprintf(stderr,
				        "ogm-sim serve: bad --ptp-size '%s' "
				        "(WxH, 1..%d)\n",
				        optarg, SIM_ENDPOINT_FRAME_DIM_MAX);
				return 2;
			}
			break;
		case 'J':
			o.ptp.jpeg_only = 1;
			break;
		case 'F':
			if (ptpcam_fault_option(&o.ptp, optarg)) {
				fprintf(stderr,
				        "ogm-sim serve: bad --ptp-fault '%s' "
				        "(busy:N, drop:N or corrupt:N)\n",
				        optarg);
				return 2;
			}
			break;
		case UVC_PORT:
		case UVC_LATENCY:
		case UVC_FAULT:
		case UVC_TRUTH:
			if (uvc_option(&o, c, optarg))
				return 2;
			break;
		case 'v':
			o.verbose++;
			break;
		case 'h':
			fputs(serve_help, stdout);
			return 0;
		default:
			fputs(serve_help, stderr);
			return 2;
		}
	}
	if (optind < argc) {
		ogm_text_fprintf(stderr,
		                 "ogm-sim serve: unexpected argument '%s'\n",
		                 argv[optind]);
		return 2;
	}
	sensor_model_default(&o.rig.cam.sensor, bits);
	o.rig.cam.sensor.response_8bit = eight;
	if (camera_options(&o.rig.cam, ncam, camname, camval, truth))
		return 2;
	return serve_run(&o);
}

int main(int argc, char **argv)
{
	if (argc < 2) {
		usage(stderr);
		return 2;
	}
	const char *cmd = argv[1];
	if (!strcmp(cmd, "-h") || !strcmp(cmd, "--help")) {
		usage(stdout);
		return 0;
	}
	if (!strcmp(cmd, "-V") || !strcmp(cmd, "--version")) {
		printf("ogm-sim %s (protocol %d, endpoint %d, build %s)\n",
		       OGM_VERSION, OGM_PROTO_VERSION, SIM_ENDPOINT_VERSION,
		       OGM_VERSION_BUILD);
		return 0;
	}
	if (!strcmp(cmd, "serve"))
		return cmd_serve(argc - 1, argv + 1);
	if (!strcmp(cmd, "scenario"))
		return scenario_main(argc - 1, argv + 1);
	if (!strcmp(cmd, "bench"))
		return benchpins_main(argc - 1, argv + 1);
	if (!strcmp(cmd, "truth"))
		return truth_main(argc - 1, argv + 1);
	ogm_text_fprintf(stderr, "ogm-sim: unknown command '%s'\n", cmd);
	usage(stderr);
	return 2;
}
