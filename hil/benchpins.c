/* benchpins.c - the plant on real GPIO lines (libgpiod v2)
 *
 * Run in the VM tier on the kernel's gpio-sim (docs/vm.md, checks gpio_*),
 * never on a real board here. Edges are timestamped by the kernel
 * (CLOCK_MONOTONIC), so step timing and direction setup are judged on the
 * edge's time, not on when this loop reads it; the switch outputs follow in
 * user space, later by this process's wake-up latency.
 */
#include <errno.h>
#include <getopt.h>
#include <gpiod.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/text.h" // ogm_text_fprintf
#include "benchpins.h"
#include "faultscript.h"
#include "ogm_err.h"
#include "plant.h"
#include "vcd.h"

static const char *pin_names[BOARD_PIN_COUNT] = {
        [BOARD_PIN_STEP0 + 0] = "step0",
        [BOARD_PIN_STEP0 + 1] = "step1",
        [BOARD_PIN_STEP0 + 2] = "step2",
        [BOARD_PIN_STEP0 + 3] = "step3",
        [BOARD_PIN_STEP0 + 4] = "step4",
        [BOARD_PIN_DIR0 + 0] = "dir0",
        [BOARD_PIN_DIR0 + 1] = "dir1",
        [BOARD_PIN_DIR0 + 2] = "dir2",
        [BOARD_PIN_DIR0 + 3] = "dir3",
        [BOARD_PIN_DIR0 + 4] = "dir4",
        [BOARD_PIN_ENABLE] = "enable",
        [BOARD_PIN_SHUTTER] = "shutter",
        [BOARD_PIN_TRIGGER] = "trigger",
        [BOARD_PIN_LED] = "led",
        [BOARD_PIN_HOME0 + 0] = "home0",
        [BOARD_PIN_HOME0 + 1] = "home1",
        [BOARD_PIN_HOME0 + 2] = "home2",
        [BOARD_PIN_HOME0 + 3] = "home3",
        [BOARD_PIN_HOME0 + 4] = "home4",
        [BOARD_PIN_ESTOP] = "estop",
        [BOARD_PIN_SHUTTER_SENSE] = "shutter_sense",
        [BOARD_PIN_STROBE] = "strobe",
};

int benchpins_pin_by_name(const char *name)
{
	for (int i = 0; i < BOARD_PIN_COUNT; i++)
		if (pin_names[i] && !strcmp(pin_names[i], name))
			return i;
	return -1;
}

int benchpins_parse_wiring(const char *text, struct benchpins_wiring *w,
                           char *err, size_t errlen)
{
	int line = 0, nstep = 0;
	memset(w, 0, sizeof(*w));
	snprintf(w->chip, sizeof(w->chip), "/dev/gpiochip0");
	for (int i = 0; i < BOARD_PIN_COUNT; i++)
		w->offset[i] = -1;
	for (const char *p = text; *p;) {
		const char *nl = strchr(p, '\n');
		size_t len = nl ? (size_t)(nl - p) : strlen(p);
		char buf[256], *tok[4], *save = NULL;
		int n = 0;
		line++;
		if (len >= sizeof(buf)) {
			snprintf(err, errlen, "line %d: too long", line);
			return OGM_ERR_PARSE;
		}
		memcpy(buf, p, len);
		buf[len] = 0;
		p += len + (nl ? 1 : 0);
		char *hash = strchr(buf, '#');
		if (hash)
			*hash = 0;
		for (char *t = strtok_r(buf, " \t\r", &save); t && n < 4;
		     t = strtok_r(NULL, " \t\r", &save))
			tok[n++] = t;
		if (!n)
			continue;
		if (n == 4) {
			snprintf(err, errlen, "line %d: too many words", line);
			return OGM_ERR_PARSE;
		}
		if (!strcmp(tok[0], "chip")) {
			if (n != 2 || strlen(tok[1]) >= sizeof(w->chip)) {
				snprintf(err, errlen,
				         "line %d: expected 'chip PATH'", line);
				return OGM_ERR_PARSE;
			}
			snprintf(w->chip, sizeof(w->chip), "%s", tok[1]);
			continue;
		}
		int pin = benchpins_pin_by_name(tok[0]);
		if (pin < 0) {
			snprintf(
			        err, errlen,
			        "line %d: unknown pin '%s' (step0..4, dir0..4, "
			        "enable, shutter, trigger, led, home0..4, "
			        "estop, shutter_sense, strobe)",
			        line, tok[0]);
			return OGM_ERR_PARSE;
		}
		char *end;
		long off = n >= 2 ? strtol(tok[1], &end, 10) : -1;
		if (n < 2 || *end || off < 0 || off > 1023) {
			snprintf(err, errlen,
			         "line %d: %s needs a line offset 0..1023",
			         line, tok[0]);
			return OGM_ERR_PARSE;
		}
		if (n == 3 && strcmp(tok[2], "active_low")) {
			snprintf(err, errlen,
			         "line %d: expected 'active_low', got '%s'",
			         line, tok[2]);
			return OGM_ERR_PARSE;
		}
		if (w->offset[pin] >= 0) {
			snprintf(err, errlen, "line %d: %s wired twice", line,
			         tok[0]);
			return OGM_ERR_PARSE;
		}
		for (int i = 0; i < BOARD_PIN_COUNT; i++)
			if (w->offset[i] == off) {
				snprintf(err, errlen,
				         "line %d: line %ld already used by %s",
				         line, off, pin_names[i]);
				return OGM_ERR_PARSE;
			}
		w->offset[pin] = (int)off;
		w->active_low[pin] = n == 3;
		nstep += pin < BOARD_PIN_DIR0;
	}
	if (!nstep) {
		snprintf(err, errlen, "no step pin wired: nothing to simulate");
		return OGM_ERR_PARSE;
	}
	return OGM_OK;
}

/* --- running on the GPIO chip ------------------------------------------ */

static volatile sig_atomic_t stop_flag;

static void on_signal(int sig)
{
	(void)sig;
	stop_flag = 1;
}

struct bench {
	struct benchpins_wiring w;
	struct gpiod_chip *chip;
	struct gpiod_line_request *in, *out;
	struct plant *plant;
	struct vcd *vcd;
	int vcd_id[BOARD_PIN_COUNT];
	int pin_of_offset[1024];
	uint64_t t0_ns;
	unsigned long errors;
};

static uint64_t mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static void drive(void *ctx, enum board_pin pin, int level, uint64_t t_us)
{
	struct bench *b = ctx;
	if (b->vcd)
		vcd_change(b->vcd, b->vcd_id[pin], level, t_us);
	if (!b->out || b->w.offset[pin] < 0)
		return;
	if (gpiod_line_request_set_value(b->out, (unsigned)b->w.offset[pin],
	                                 level ? GPIOD_LINE_VALUE_ACTIVE
	                                       : GPIOD_LINE_VALUE_INACTIVE))
		b->errors++;
}

/* Request the wired lines of one direction; NULL with none wired. */
static struct gpiod_line_request *request(struct bench *b, int output)
{
	struct gpiod_line_settings *s = gpiod_line_settings_new();
	struct gpiod_line_config *lc = gpiod_line_config_new();
	struct gpiod_request_config *rc = gpiod_request_config_new();
	struct gpiod_line_request *req = NULL;
	int any = 0;
	if (!s || !lc || !rc)
		goto out;
	gpiod_request_config_set_consumer(rc, "ogm-sim bench");
	if (!output)
		gpiod_request_config_set_event_buffer_size(rc, 4096);
	for (int pin = 0; pin < BOARD_PIN_COUNT; pin++) {
		unsigned off;
		if (b->w.offset[pin] < 0 || BOARD_PIN_IS_OUTPUT(pin) == output)
			continue; /* controller outputs are our inputs */
		off = (unsigned)b->w.offset[pin];
		gpiod_line_settings_reset(s);
		gpiod_line_settings_set_active_low(s, b->w.active_low[pin]);
		if (output) {
			gpiod_line_settings_set_direction(
			        s, GPIOD_LINE_DIRECTION_OUTPUT);
			gpiod_line_settings_set_output_value(
			        s, plant_input(b->plant, pin)
			                   ? GPIOD_LINE_VALUE_ACTIVE
			                   : GPIOD_LINE_VALUE_INACTIVE);
		} else {
			gpiod_line_settings_set_direction(
			        s, GPIOD_LINE_DIRECTION_INPUT);
			gpiod_line_settings_set_edge_detection(
			        s, GPIOD_LINE_EDGE_BOTH);
			gpiod_line_settings_set_event_clock(
			        s, GPIOD_LINE_CLOCK_MONOTONIC);
		}
		if (gpiod_line_config_add_line_settings(lc, &off, 1, s))
			goto out;
		any = 1;
	}
	if (any)
		req = gpiod_chip_request_lines(b->chip, rc, lc);
	if (any && !req)
		ogm_text_fprintf(stderr,
		                 "ogm-sim bench: requesting the %s lines: %s\n",
		                 output ? "output" : "input", strerror(errno));
out:
	gpiod_request_config_free(rc);
	gpiod_line_config_free(lc);
	gpiod_line_settings_free(s);
	return req;
}

/* Every wired line must exist on the chip and be free: otherwise the
 * kernel refuses the whole request (EINVAL, EBUSY) naming neither the pin
 * nor the line. */
static int check_lines(struct bench *b, const char *wiring)
{
	struct gpiod_chip_info *ci = gpiod_chip_get_info(b->chip);
	if (!ci) {
		ogm_text_fprintf(stderr, "ogm-sim bench: %s: %s\n", b->w.chip,
		                 strerror(errno));
		return -1;
	}
	size_t n = gpiod_chip_info_get_num_lines(ci);
	int bad = 0;
	for (int pin = 0; pin < BOARD_PIN_COUNT; pin++) {
		int off = b->w.offset[pin];
		if (off < 0)
			continue;
		if ((size_t)off >= n) {
			fprintf(stderr,
			        "ogm-sim bench: %s: %s is wired to line %d, "
			        "but %s (%s) has only %zu lines (0..%zu); "
			        "`gpioinfo -c %s` lists them\n",
			        wiring, pin_names[pin], off, b->w.chip,
			        gpiod_chip_info_get_label(ci), n, n ? n - 1 : 0,
			        b->w.chip);
			bad = 1;
			continue;
		}
		struct gpiod_line_info *li =
		        gpiod_chip_get_line_info(b->chip, (unsigned)off);
		if (li && gpiod_line_info_is_used(li)) {
			const char *who = gpiod_line_info_get_consumer(li);
			fprintf(stderr,
			        "ogm-sim bench: %s: %s is wired to line %d of "
			        "%s, which %s holds already\n",
			        wiring, pin_names[pin], off, b->w.chip,
			        who && *who ? who : "another user");
			bad = 1;
		}
		gpiod_line_info_free(li);
	}
	gpiod_chip_info_free(ci);
	return bad ? -1 : 0;
}

/* The controller's outputs as they are when the bench starts: a controller
 * powered up first already drives ENABLE (and maybe DIR) high, and only
 * changes arrive as edge events. */
static int initial_levels(struct bench *b)
{
	for (int pin = 0; pin < BOARD_PIN_COUNT; pin++) {
		if (b->w.offset[pin] < 0 || !BOARD_PIN_IS_OUTPUT(pin))
			continue;
		int v = gpiod_line_request_get_value(
		        b->in, (unsigned)b->w.offset[pin]);
		if (v < 0)
			return -1;
		if (b->vcd)
			vcd_change(b->vcd, b->vcd_id[pin], v, 0);
		if (v == GPIOD_LINE_VALUE_ACTIVE)
			plant_output(b->plant, (enum board_pin)pin, 1, 0);
	}
	return 0;
}

static void apply_fault(void *ctx, const struct faultscript_fault *f, int on,
                        uint64_t t)
{
	struct bench *b = ctx;
	switch (f->action) {
	case FAULTSCRIPT_STALL:
		plant_set_stall(b->plant, f->axis, on);
		break;
	case FAULTSCRIPT_SWITCH_STUCK:
		plant_set_switch_stuck(b->plant, f->axis, on ? f->level : -1,
		                       t);
		break;
	case FAULTSCRIPT_SWITCH_BOUNCE:
		plant_set_bounce(b->plant, f->axis,
		                 on ? (uint32_t)f->arg_us : 0, on ? f->n : 0);
		break;
	case FAULTSCRIPT_SHUTTER_JAM:
		plant_set_shutter_jam(b->plant, on, t);
		break;
	case FAULTSCRIPT_ESTOP:
		plant_set_estop(b->plant, on, t);
		break;
	default: /* refused when loading */
		break;
	}
}

/* Faults a bench can inject: the plant's only (the link and the
 * controller's power are real here). */
static int bench_fault_ok(const struct faultscript *fs, char *err,
                          size_t errlen)
{
	const struct faultscript_fault *f;
	for (unsigned i = 0; (f = faultscript_get(fs, i)); i++)
		switch (f->action) {
		case FAULTSCRIPT_STALL:
		case FAULTSCRIPT_SWITCH_STUCK:
		case FAULTSCRIPT_SWITCH_BOUNCE:
		case FAULTSCRIPT_SHUTTER_JAM:
		case FAULTSCRIPT_ESTOP:
			if (f->when == FAULTSCRIPT_ON_CMD) {
				snprintf(err, errlen,
				         "line %d: 'on cmd' needs the link, "
				         "which the bench does not see",
				         f->line);
				return OGM_ERR_NOT_SUPPORTED;
			}
			break;
		default:
			snprintf(err, errlen,
			         "line %d: '%s' is not a plant fault; on the "
			         "bench only stall, switch, shutter and estop",
			         f->line, faultscript_action_name(f->action));
			return OGM_ERR_NOT_SUPPORTED;
		}
	return OGM_OK;
}

static void summary(struct bench *b)
{
	for (int a = 0; a < PLANT_NAXES; a++) {
		struct plant_axis_stats st;
		if (b->w.offset[BOARD_PIN_STEP(a)] < 0)
			continue;
		plant_axis_stats(b->plant, a, &st);
		printf("axis %d: pos %d, %llu steps, lost %lld, %llu stalls, "
		       "%llu dir-setup violations, %llu with drivers off\n",
		       a, plant_pos(b->plant, a),
		       (unsigned long long)st.step_edges, (long long)st.lost,
		       (unsigned long long)st.stalls,
		       (unsigned long long)st.setup_violations,
		       (unsigned long long)st.disabled_steps);
	}
	if (b->errors)
		printf("%lu GPIO write errors\n", b->errors);
}

/* Hand every queued edge to the plant at its kernel timestamp. The number
 * read, or -1 when the request failed (the chip went away). */
static int take_events(struct bench *b, struct gpiod_edge_event_buffer *ev)
{
	int n = gpiod_line_request_read_edge_events(b->in, ev, 1024);
	for (int i = 0; i < n; i++) {
		struct gpiod_edge_event *e =
		        gpiod_edge_event_buffer_get_event(ev, (unsigned)i);
		unsigned off = gpiod_edge_event_get_line_offset(e);
		uint64_t ts = gpiod_edge_event_get_timestamp_ns(e);
		int level = gpiod_edge_event_get_event_type(e) ==
		            GPIOD_EDGE_EVENT_RISING_EDGE;
		int pin = off < 1024 ? b->pin_of_offset[off] : -1;
		if (pin < 0)
			continue;
		uint64_t t = ts > b->t0_ns ? (ts - b->t0_ns) / 1000 : 0;
		plant_advance_to(b->plant, t);
		if (b->vcd)
			vcd_change(b->vcd, b->vcd_id[pin], level, t);
		plant_output(b->plant, (enum board_pin)pin, level, t);
	}
	return n;
}

static int run(struct bench *b, struct faultscript *fs)
{
	struct gpiod_edge_event_buffer *ev = gpiod_edge_event_buffer_new(1024);
	int rc = 0;
	if (!ev)
		return 1;
	int fd = gpiod_line_request_get_fd(b->in);
	while (!stop_flag) {
		uint64_t now_us = (mono_ns() - b->t0_ns) / 1000;
		plant_advance_to(b->plant, now_us);
		faultscript_advance(fs, now_us);
		uint64_t next = plant_next_event_us(b->plant);
		uint64_t fn = faultscript_next_us(fs);
		if (fn < next)
			next = fn;
		int timeout = 200;
		if (next != UINT64_MAX)
			timeout = next <= now_us ? 0
			          : next - now_us > 200000
			                  ? 200
			                  : (int)((next - now_us + 999) / 1000);
		struct pollfd pf = {fd, POLLIN, 0};
		int k = poll(&pf, 1, timeout);
		if (k < 0 && errno != EINTR) {
			perror("ogm-sim bench: poll");
			rc = 1;
			break;
		}
		if (k <= 0)
			continue;
		int hup = pf.revents & (POLLERR | POLLHUP | POLLNVAL);
		if (hup || take_events(b, ev) < 0) {
			fprintf(stderr,
			        "ogm-sim bench: %s: reading the input lines "
			        "failed (%s): was the chip removed?\n",
			        b->w.chip, hup ? "hang-up" : strerror(errno));
			rc = 1;
			break;
		}
	}
	/* Edges that came before the signal still count in the summary. */
	struct pollfd pf = {fd, POLLIN, 0};
	while (!rc && poll(&pf, 1, 0) > 0 && pf.revents == POLLIN &&
	       take_events(b, ev) > 0)
		;
	gpiod_edge_event_buffer_free(ev);
	return rc;
}

static const char bench_help[] =
        "Usage: ogm-sim bench --wiring FILE [OPTIONS]\n"
        "Run the plant model against a real controller wired to this "
        "board's GPIO\nlines (libgpiod v2; docs/hil.md \"Bench HIL\"). "
        "Ctrl-C stops and prints\nthe per-axis counts.\n\n"
        "  -w, --wiring FILE   pin assignment (see docs/hil.md)\n"
        "  -t, --vcd FILE      VCD trace of every wired pin\n"
        "  -f, --faults FILE   plant faults (stall, switch, shutter, "
        "estop)\n"
        "  -h, --help          this help\n\n"
        "The wiring file: 'chip /dev/gpiochipN', then one 'PIN OFFSET "
        "[active_low]'\nper line; PIN is step0..4, dir0..4, enable, "
        "shutter, trigger, led (the\ncontroller's outputs, read here) or "
        "home0..4, estop, shutter_sense, strobe\n(driven here). `gpioinfo "
        "-c CHIP` lists the chip's lines and, while the\nbench runs, shows "
        "them held by \"ogm-sim bench\".\n";

int benchpins_main(int argc, char **argv)
{
	static const struct option lo[] = {
	        {"wiring", required_argument, 0, 'w'},
	        {"vcd", required_argument, 0, 't'},
	        {"faults", required_argument, 0, 'f'},
	        {"help", no_argument, 0, 'h'},
	        {0, 0, 0, 0}};
	const char *wiring = NULL, *vcd = NULL, *faults = NULL;
	char err[300];
	int c, rc = 1;
	optind = 1;
	while ((c = getopt_long(argc, argv, "w:t:f:h", lo, NULL)) != -1) {
		if (c == 'w')
			wiring = optarg;
		else if (c == 't')
			vcd = optarg;
		else if (c == 'f')
			faults = optarg;
		else if (c == 'h') {
			fputs(bench_help, stdout);
			return 0;
		} else {
			fputs(bench_help, stderr);
			return 2;
		}
	}
	if (!wiring) {
		fputs(bench_help, stderr);
		return 2;
	}
	FILE *f = fopen(wiring, "r");
	if (!f) {
		ogm_text_fprintf(stderr, "ogm-sim bench: %s: %s\n", wiring,
		                 strerror(errno));
		return 2;
	}
	char text[16384];
	size_t n = fread(text, 1, sizeof(text) - 1, f);
	fclose(f);
	text[n] = 0;
	struct bench *b = calloc(1, sizeof(*b));
	struct faultscript *fs = NULL;
	if (!b)
		return 1;
	if (benchpins_parse_wiring(text, &b->w, err, sizeof(err))) {
		ogm_text_fprintf(stderr, "ogm-sim bench: %s: %s\n", wiring,
		                 err);
		free(b);
		return 2;
	}
	memset(b->pin_of_offset, 0xff, sizeof(b->pin_of_offset));
	for (int pin = 0; pin < BOARD_PIN_COUNT; pin++)
		if (b->w.offset[pin] >= 0)
			b->pin_of_offset[b->w.offset[pin]] = pin;
	struct plant_params pp;
	plant_params_default(&pp);
	b->plant = plant_new(&pp, drive, b);
	fs = faultscript_new(apply_fault, b);
	if (!b->plant || !fs)
		goto out;
	if (faults && (faultscript_load_file(fs, faults, 0, err, sizeof(err)) ||
	               bench_fault_ok(fs, err, sizeof(err)))) {
		ogm_text_fprintf(stderr, "ogm-sim bench: %s\n", err);
		rc = 2;
		goto out;
	}
	if (vcd) {
		b->vcd = vcd_open(vcd);
		if (!b->vcd) {
			ogm_text_fprintf(stderr, "ogm-sim bench: %s: %s\n", vcd,
			                 strerror(errno));
			goto out;
		}
		for (int pin = 0; pin < BOARD_PIN_COUNT; pin++)
			b->vcd_id[pin] =
			        b->w.offset[pin] >= 0
			                ? vcd_add_signal(
			                          b->vcd, pin_names[pin],
			                          BOARD_PIN_IS_OUTPUT(pin)
			                                  ? 0
			                                  : plant_input(
			                                            b->plant,
			                                            pin))
			                : -1;
	}
	b->chip = gpiod_chip_open(b->w.chip);
	if (!b->chip) {
		ogm_text_fprintf(stderr, "ogm-sim bench: %s: %s\n", b->w.chip,
		                 strerror(errno));
		goto out;
	}
	if (check_lines(b, wiring)) {
		rc = 2;
		goto out;
	}
	b->out = request(b, 1);
	b->in = request(b, 0);
	if (!b->in) {
		ogm_text_fprintf(stderr,
		                 "ogm-sim bench: no input lines requested\n");
		goto out;
	}
	struct sigaction sa;
	memset(&sa, 0, sizeof(sa));
	sa.sa_handler = on_signal;
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	b->t0_ns = mono_ns();
	if (initial_levels(b)) {
		ogm_text_fprintf(stderr,
		                 "ogm-sim bench: reading the input lines: %s\n",
		                 strerror(errno));
		goto out;
	}
	ogm_text_fprintf(stderr, "ogm-sim bench: running on %s; Ctrl-C stops\n",
	                 b->w.chip);
	rc = run(b, fs);
	summary(b);
out:
	if (b->in)
		gpiod_line_request_release(b->in);
	if (b->out)
		gpiod_line_request_release(b->out);
	if (b->chip)
		gpiod_chip_close(b->chip);
	if (vcd_close(b->vcd))
		rc = 1;
	plant_free(b->plant);
	faultscript_free(fs);
	free(b);
	return rc;
}
