/* test_bench.c - the bench HIL wiring file (the GPIO part itself cannot
 * run here: no GPIO chip; see docs/hil.md "Bench HIL"). */
#include <string.h>

#include "../protocol/check.h"
#include "benchpins.h"
#include "ogm_err.h"

static void bad(const char *text, const char *want)
{
	struct benchpins_wiring w;
	char err[300] = "";
	CHECK_EQ(benchpins_parse_wiring(text, &w, err, sizeof(err)),
	         OGM_ERR_PARSE);
	if (!strstr(err, want)) {
		fprintf(stderr, "got '%s', expected '%s'\n", err, want);
		check_failures++;
	}
}

int main(void)
{
	struct benchpins_wiring w;
	char err[300];
	CHECK_EQ(benchpins_parse_wiring("# rig bench, Pi header\n"
	                                "chip /dev/gpiochip4\n"
	                                "step0 17\n"
	                                "dir0 27   # BCM numbering\n"
	                                "enable 22\n"
	                                "home0 5 active_low\n"
	                                "shutter_sense 6\n",
	                                &w, err, sizeof(err)),
	         OGM_OK);
	CHECK(!strcmp(w.chip, "/dev/gpiochip4"));
	CHECK_EQ(w.offset[BOARD_PIN_STEP(0)], 17);
	CHECK_EQ(w.offset[BOARD_PIN_DIR(0)], 27);
	CHECK_EQ(w.offset[BOARD_PIN_ENABLE], 22);
	CHECK_EQ(w.offset[BOARD_PIN_HOME(0)], 5);
	CHECK_EQ(w.active_low[BOARD_PIN_HOME(0)], 1);
	CHECK_EQ(w.active_low[BOARD_PIN_STEP(0)], 0);
	CHECK_EQ(w.offset[BOARD_PIN_SHUTTER_SENSE], 6);
	CHECK_EQ(w.offset[BOARD_PIN_STEP(1)], -1);
	CHECK_EQ(benchpins_pin_by_name("strobe"), BOARD_PIN_STROBE);
	CHECK_EQ(benchpins_pin_by_name("step5"), -1);
	bad("step0 17\nmotor 3\n", "line 2: unknown pin 'motor'");
	bad("step0 x\n", "line 1: step0 needs a line offset");
	bad("step0 17\ndir0 17\n", "line 2: line 17 already used by step0");
	bad("step0 17\nstep0 18\n", "line 2: step0 wired twice");
	bad("step0 17 inverted\n", "line 1: expected 'active_low'");
	bad("home0 5\n", "no step pin wired");
	bad("chip\nstep0 1\n", "line 1: expected 'chip PATH'");
	return check_report();
}
