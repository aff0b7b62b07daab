/* test_faultscript.c - the fault language: every action parses to the
 * right fields, every malformed line is refused with its line number and a
 * precise reason, loading is all-or-nothing, and the schedule starts and
 * ends faults at the right rig times (absolute, relative, on a command). */
#include <string.h>

#include "../protocol/check.h"
#include "faultscript.h"
#include "ogm_err.h"
#include "ogm_msg.h"

static void test_parse(void)
{
	struct faultscript_fault f;
	char err[200];
	CHECK_EQ(faultscript_parse_line("  # only a comment", 1, &f, err,
	                                sizeof(err)),
	         0);
	CHECK_EQ(faultscript_parse_line("", 1, &f, err, sizeof(err)), 0);

	CHECK_EQ(faultscript_parse_line("at 1.5s link corrupt 0.01 rx for 2s",
	                                3, &f, err, sizeof(err)),
	         1);
	CHECK_EQ(f.when, FAULTSCRIPT_AT);
	CHECK_EQ(f.t_us, 1500000);
	CHECK_EQ(f.action, FAULTSCRIPT_LINK_CORRUPT);
	CHECK(f.prob == 0.01);
	CHECK_EQ(f.dir, FAULTSCRIPT_RX);
	CHECK_EQ(f.dur_us, 2000000);
	CHECK_EQ(f.line, 3);

	CHECK_EQ(faultscript_parse_line("link loss 0.5", 1, &f, err,
	                                sizeof(err)),
	         1);
	CHECK_EQ(f.when, FAULTSCRIPT_AFTER);
	CHECK_EQ(f.t_us, 0);
	CHECK_EQ(f.dir, FAULTSCRIPT_RX | FAULTSCRIPT_TX);
	CHECK_EQ(f.dur_us, 0);

	CHECK_EQ(faultscript_parse_line("on cmd move 3 +250ms reset", 1, &f,
	                                err, sizeof(err)),
	         1);
	CHECK_EQ(f.when, FAULTSCRIPT_ON_CMD);
	CHECK_EQ(f.cmd, OGM_MSG_ID_move);
	CHECK_EQ(f.count, 3);
	CHECK_EQ(f.t_us, 250000);
	CHECK_EQ(f.action, FAULTSCRIPT_RESET);

	CHECK_EQ(faultscript_parse_line("at +2min switch light_el stuck closed",
	                                1, &f, err, sizeof(err)),
	         1);
	CHECK_EQ(f.when, FAULTSCRIPT_AFTER);
	CHECK_EQ(f.t_us, 120000000ull);
	CHECK_EQ(f.axis, 2);
	CHECK_EQ(f.level, 1);

	CHECK_EQ(faultscript_parse_line("switch 0 bounce 2ms 5", 1, &f, err,
	                                sizeof(err)),
	         1);
	CHECK_EQ(f.action, FAULTSCRIPT_SWITCH_BOUNCE);
	CHECK_EQ(f.arg_us, 2000);
	CHECK_EQ(f.n, 5);

	CHECK_EQ(faultscript_parse_line("camera late 300ms 2", 1, &f, err,
	                                sizeof(err)),
	         1);
	CHECK_EQ(f.action, FAULTSCRIPT_CAMERA_LATE);
	CHECK_EQ(f.arg_us, 300000);
	CHECK_EQ(f.n, 2);

	CHECK_EQ(faultscript_parse_line("link drop", 1, &f, err, sizeof(err)),
	         1);
	CHECK_EQ(f.dur_us, 1000000); /* default: 1 s unplugged */
	CHECK_EQ(faultscript_parse_line("stall polarizer for 10us", 1, &f, err,
	                                sizeof(err)),
	         1);
	CHECK_EQ(f.axis, 4);
	CHECK_EQ(f.dur_us, 10);
	CHECK_EQ(faultscript_parse_line("host silent for 1h", 1, &f, err,
	                                sizeof(err)),
	         1);
	CHECK_EQ(f.dur_us, 3600000000ull);
}

/* Each bad line: exact error code and the reason's key words. */
static void bad(const char *line, const char *want)
{
	struct faultscript_fault f;
	char err[200] = "";
	int r = faultscript_parse_line(line, 7, &f, err, sizeof(err));
	CHECK_EQ(r, OGM_ERR_PARSE);
	if (!strstr(err, want) || strncmp(err, "line 7: ", 8)) {
		fprintf(stderr, "'%s' -> '%s', expected '%s'\n", line, err,
		        want);
		check_failures++;
	}
}

static void test_errors(void)
{
	bad("explode", "unknown action 'explode'");
	bad("at 5 reset", "time '5' needs a unit");
	bad("at 5parsec reset", "bad time unit 'parsec'");
	bad("at -1s reset", "bad time '-1s'");
	bad("at 2s", "missing action");
	bad("link corrupt 1.5", "bad probability '1.5'");
	bad("link corrupt", "missing probability");
	bad("link wobble 0.1", "unknown link fault 'wobble'");
	bad("stall 7", "bad axis '7'");
	bad("switch 1 stuck 2", "bad switch level '2'");
	bad("switch 1 bounce 0us", "bounce time must be");
	bad("reset for 2s", "'reset' is instant");
	bad("stall 1 for 0s", "'for' needs a duration above 0");
	bad("on cmd fly reset", "unknown host command 'fly'");
	bad("on cmd status reset", "unknown host command 'status'");
	bad("on move reset", "expected 'cmd' after 'on'");
	bad("estop now", "unexpected 'now'");
	bad("camera blink", "expected 'camera drop'");
}

struct rec {
	int n;
	int on[16];
	int action[16];
	uint64_t t[16];
};

static void apply(void *ctx, const struct faultscript_fault *f, int on,
                  uint64_t t)
{
	struct rec *r = ctx;
	if (r->n < 16) {
		r->on[r->n] = on;
		r->action[r->n] = f->action;
		r->t[r->n] = t;
		r->n++;
	}
}

static void test_schedule(void)
{
	struct rec r = {0};
	char err[200];
	struct faultscript *fs = faultscript_new(apply, &r);
	CHECK(fs);
	/* loaded at rig time 10 s */
	CHECK_EQ(faultscript_load(fs,
	                          "# a script\n"
	                          "at 12s stall 1 for 500ms\n"
	                          "at +1s estop\n"
	                          "on cmd move 2 +50ms reset\n",
	                          10000000, err, sizeof(err)),
	         OGM_OK);
	CHECK_EQ(faultscript_pending(fs), 3);
	CHECK_EQ(faultscript_next_us(fs), 11000000);
	faultscript_advance(fs, 11999999);
	CHECK_EQ(r.n, 1);
	CHECK_EQ(r.action[0], FAULTSCRIPT_ESTOP);
	CHECK_EQ(r.t[0], 11000000);
	faultscript_advance(fs, 13000000);
	CHECK_EQ(r.n, 3);
	CHECK_EQ(r.action[1], FAULTSCRIPT_STALL);
	CHECK_EQ(r.on[1], 1);
	CHECK_EQ(r.t[1], 12000000);
	CHECK_EQ(r.on[2], 0);
	CHECK_EQ(r.t[2], 12500000);
	/* the first move does not trigger it, the second does, 50 ms on */
	faultscript_command(fs, OGM_MSG_ID_move, 14000000);
	faultscript_command(fs, OGM_MSG_ID_home, 14500000);
	CHECK_EQ(faultscript_next_us(fs), UINT64_MAX);
	faultscript_command(fs, OGM_MSG_ID_move, 15000000);
	CHECK_EQ(faultscript_next_us(fs), 15050000);
	faultscript_advance(fs, 16000000);
	CHECK_EQ(r.n, 4);
	CHECK_EQ(r.action[3], FAULTSCRIPT_RESET);
	CHECK_EQ(r.t[3], 15050000);
	/* a fault without "for" is done once started (its effect lasts) */
	CHECK_EQ(faultscript_pending(fs), 0);
	/* all or nothing: a bad line 3 loads nothing */
	CHECK_EQ(faultscript_load(fs, "reset\nreset\nbogus\n", 0, err,
	                          sizeof(err)),
	         OGM_ERR_PARSE);
	CHECK(strstr(err, "line 3: unknown action 'bogus'") != NULL);
	CHECK(faultscript_get(fs, 3) == NULL);
	faultscript_free(fs);
}

int main(int argc, char **argv)
{
	if (argc < 2 || !strcmp(argv[1], "parse"))
		test_parse();
	if (argc < 2 || !strcmp(argv[1], "errors"))
		test_errors();
	if (argc < 2 || !strcmp(argv[1], "schedule"))
		test_schedule();
	return check_report();
}
