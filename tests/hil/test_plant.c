/* test_plant.c - the plant alone, driven by synthetic pin edges: step
 * counting, direction setup time, stalls by rate and by acceleration, hard
 * stops, backlash, drivers off, switches and their bounce, the shutter. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../protocol/check.h"
#include "plant.h"

/* Input changes the plant drove, for assertions. */
struct log {
	int n;
	int pin[256];
	int level[256];
	uint64_t t[256];
};

static void on_input(void *ctx, enum board_pin pin, int level, uint64_t t)
{
	struct log *l = ctx;
	if (l->n < 256) {
		l->pin[l->n] = pin;
		l->level[l->n] = level;
		l->t[l->n] = t;
		l->n++;
	}
}

static struct plant *mk(struct plant_params *p, struct log *l)
{
	memset(l, 0, sizeof(*l));
	return plant_new(p, on_input, l);
}

/* One step pulse on axis a at t (2 us high). */
static void pulse(struct plant *p, int a, uint64_t t)
{
	plant_output(p, BOARD_PIN_STEP(a), 1, t);
	plant_output(p, BOARD_PIN_STEP(a), 0, t + 2);
}

/* n steps with a constant-acceleration ramp from rest at accel (steps/s^2)
 * up to vmax, then constant speed; step k at sqrt(2k/a) as a trapezoid
 * generator computes it, rounded to the microsecond. Returns the end. */
static uint64_t ramp(struct plant *p, int a, uint64_t t0, int n, double accel,
                     double vmax)
{
	double kv = vmax * vmax / (2 * accel); /* steps to reach vmax */
	double tv = vmax / accel;
	uint64_t t = t0;
	for (int k = 1; k <= n; k++) {
		double s =
		        k <= kv ? sqrt(2.0 * k / accel) : tv + (k - kv) / vmax;
		t = t0 + (uint64_t)llround(s * 1e6);
		pulse(p, a, t);
	}
	return t;
}

static void test_count(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp);
	struct plant *p = mk(&pp, &l);
	struct plant_axis_stats st;
	int32_t x0 = plant_pos(p, 0);
	plant_output(p, BOARD_PIN_ENABLE, 1, 0);
	plant_output(p, BOARD_PIN_DIR(0), 1, 10);
	/* at exactly the pull-in rate: always followed */
	for (int i = 0; i < 100; i++)
		pulse(p, 0, 100 + 2500 * (uint64_t)i);
	CHECK_EQ(plant_pos(p, 0), x0 + 100);
	plant_output(p, BOARD_PIN_DIR(0), 0, 300000);
	for (int i = 0; i < 30; i++)
		pulse(p, 0, 300010 + 2500 * (uint64_t)i);
	CHECK_EQ(plant_pos(p, 0), x0 + 70);
	plant_axis_stats(p, 0, &st);
	CHECK_EQ(st.step_edges, 130);
	CHECK_EQ(st.lost, 0);
	CHECK_EQ(st.stalls, 0);
	CHECK_EQ(st.setup_violations, 0);
	/* other axes untouched */
	CHECK_EQ(plant_pos(p, 1), pp.axis[1].initial_pos);
	plant_free(p);
}

static void test_dir_setup(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp);
	pp.axis[0].dir_setup_us = 5;
	struct plant *p = mk(&pp, &l);
	struct plant_axis_stats st;
	int32_t x0 = plant_pos(p, 0);
	plant_output(p, BOARD_PIN_ENABLE, 1, 0);
	/* DIR rises 4 us before the step: the driver still sees "negative" */
	plant_output(p, BOARD_PIN_DIR(0), 1, 1000);
	pulse(p, 0, 1004);
	CHECK_EQ(plant_pos(p, 0), x0 - 1);
	/* 5 us later it is stable */
	pulse(p, 0, 1004 + 5000);
	CHECK_EQ(plant_pos(p, 0), x0);
	plant_axis_stats(p, 0, &st);
	CHECK_EQ(st.setup_violations, 1);
	plant_free(p);
}

static void test_stall_rate(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp);
	struct plant *p = mk(&pp, &l);
	struct plant_axis_stats st;
	int a = 3; /* light azimuth, linear, room to run */
	plant_output(p, BOARD_PIN_ENABLE, 1, 0);
	plant_output(p, BOARD_PIN_DIR(a), 1, 0);
	int32_t x0 = plant_pos(p, a);
	/* legal: 8000 steps/s^2 up to 5000 steps/s */
	uint64_t t = ramp(p, a, 1000, 4000, 8000, 5000);
	plant_axis_stats(p, a, &st);
	CHECK_EQ(st.stalls, 0);
	CHECK_EQ(plant_pos(p, a), x0 + 4000);
	/* illegal: the same ramp up to 7000 steps/s (pull-out is 6000) */
	x0 = plant_pos(p, a);
	ramp(p, a, t + 100000, 6000, 8000, 7000);
	plant_axis_stats(p, a, &st);
	CHECK_EQ(st.stalls, 1);
	CHECK(st.lost > 0);
	/* what was not turned was lost, exactly */
	CHECK_EQ(plant_pos(p, a) - x0 + st.lost, 6000);
	/* the stall began where the rate first passed 6000 steps/s:
	 * k = v^2 / 2a = 2250 steps into the ramp (+-2 for rounding) */
	CHECK(plant_pos(p, a) - x0 >= 2248 && plant_pos(p, a) - x0 <= 2252);
	plant_free(p);
}

static void test_stall_accel(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp);
	struct plant *p = mk(&pp, &l);
	struct plant_axis_stats st;
	int a = 3;
	plant_output(p, BOARD_PIN_ENABLE, 1, 0);
	plant_output(p, BOARD_PIN_DIR(a), 1, 0);
	/* 16000 steps/s^2 is within the 20000 limit */
	uint64_t t = ramp(p, a, 1000, 3000, 16000, 5000);
	plant_axis_stats(p, a, &st);
	CHECK_EQ(st.stalls, 0);
	CHECK_EQ(st.lost, 0);
	/* 30000 steps/s^2 is not, though the rate stays legal */
	int32_t x0 = plant_pos(p, a);
	ramp(p, a, t + 100000, 3000, 30000, 5000);
	plant_axis_stats(p, a, &st);
	CHECK_EQ(st.stalls, 1);
	CHECK(st.lost > 2000);
	CHECK_EQ(plant_pos(p, a) - x0 + st.lost, 3000);
	/* an instant start at 3000 steps/s stalls at the second step */
	plant_output(p, BOARD_PIN_DIR(a), 0, 10000000);
	x0 = plant_pos(p, a);
	int64_t lost0 = st.lost;
	for (int i = 0; i < 100; i++)
		pulse(p, a, 10000100 + 333 * (uint64_t)i);
	plant_axis_stats(p, a, &st);
	CHECK_EQ(st.stalls, 2);
	CHECK_EQ(plant_pos(p, a), x0 - 1);
	CHECK_EQ(st.lost - lost0, -99);
	/* and pulls in again once the steps slow to the pull-in rate */
	pulse(p, a, 10100000);
	CHECK_EQ(plant_pos(p, a), x0 - 2);
	plant_free(p);
}

static void test_hard_stop_and_enable(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp);
	pp.axis[0].initial_pos = pp.axis[0].hard_min + 10;
	struct plant *p = mk(&pp, &l);
	struct plant_axis_stats st;
	plant_output(p, BOARD_PIN_DIR(0), 0, 0);
	/* drivers off: nothing turns */
	for (int i = 0; i < 5; i++)
		pulse(p, 0, 100 + 2500 * (uint64_t)i);
	CHECK_EQ(plant_pos(p, 0), pp.axis[0].hard_min + 10);
	plant_axis_stats(p, 0, &st);
	CHECK_EQ(st.disabled_steps, 5);
	CHECK_EQ(st.lost, -5);
	plant_output(p, BOARD_PIN_ENABLE, 1, 100000);
	for (int i = 0; i < 25; i++)
		pulse(p, 0, 200000 + 2500 * (uint64_t)i);
	CHECK_EQ(plant_pos(p, 0), pp.axis[0].hard_min);
	plant_axis_stats(p, 0, &st);
	CHECK_EQ(st.lost, -5 - 15);
	plant_free(p);
}

static void test_backlash(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp);
	pp.axis[1].backlash = 10;
	struct plant *p = mk(&pp, &l);
	int32_t x0 = plant_pos(p, 1);
	uint64_t t = 0;
	plant_output(p, BOARD_PIN_ENABLE, 1, t);
	plant_output(p, BOARD_PIN_DIR(1), 1, t);
	/* the first 10 steps take up the dead band */
	for (int i = 0; i < 100; i++)
		pulse(p, 1, t += 2500);
	CHECK_EQ(plant_pos(p, 1), x0 + 90);
	CHECK_EQ(plant_motor_pos(p, 1), x0 + 100);
	plant_output(p, BOARD_PIN_DIR(1), 0, t += 1000);
	for (int i = 0; i < 30; i++)
		pulse(p, 1, t += 2500);
	CHECK_EQ(plant_pos(p, 1), x0 + 70);
	CHECK_EQ(plant_motor_pos(p, 1), x0 + 70);
	plant_free(p);
}

static void test_switch(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp);
	pp.axis[0].initial_pos = pp.axis[0].switch_edge + 3; /* -86 */
	struct plant *p = mk(&pp, &l);
	uint64_t t = 0;
	plant_output(p, BOARD_PIN_ENABLE, 1, 0);
	plant_output(p, BOARD_PIN_DIR(0), 0, 0);
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(0)), 0);
	pulse(p, 0, t += 2500);
	pulse(p, 0, t += 2500);
	CHECK_EQ(l.n, 0);
	pulse(p, 0, t += 2500); /* reaches the edge, -89: closes */
	CHECK_EQ(plant_pos(p, 0), -89);
	CHECK_EQ(l.n, 1);
	CHECK_EQ(l.pin[0], BOARD_PIN_HOME(0));
	CHECK_EQ(l.level[0], 1);
	CHECK_EQ(l.t[0], t);
	/* bounce: 3 bounces over 600 us on opening */
	plant_set_bounce(p, 0, 600, 3);
	plant_output(p, BOARD_PIN_DIR(0), 1, t += 100);
	pulse(p, 0, t += 2500); /* -88: opens */
	uint64_t t_open = t;
	CHECK_EQ(l.n, 2);
	CHECK_EQ(l.level[1], 0);
	CHECK_EQ(plant_next_event_us(p), t_open + 100);
	plant_advance_to(p, t_open + 10000);
	CHECK_EQ(l.n, 8); /* 1 + 6 toggles */
	for (int i = 2; i < 8; i++) {
		CHECK_EQ(l.level[i], (i + 1) % 2);
		CHECK_EQ(l.t[i], t_open + 100 * (uint64_t)(i - 1));
	}
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(0)), 0);
	CHECK_EQ(plant_next_event_us(p), UINT64_MAX);
	/* stuck closed: held whatever the position */
	plant_set_switch_stuck(p, 0, 1, t_open + 20000);
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(0)), 1);
	plant_set_switch_stuck(p, 0, -1, t_open + 30000);
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(0)), 0);
	plant_free(p);
}

static void test_index_flag(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp);
	pp.axis[1].initial_pos = 2; /* just above the flag (edge 0) */
	struct plant *p = mk(&pp, &l);
	uint64_t t = 0;
	plant_output(p, BOARD_PIN_ENABLE, 1, 0);
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(1)), 0);
	pulse(p, 1, t += 2500); /* 1 */
	pulse(p, 1, t += 2500); /* 0: closed (flag is (-width, 0]) */
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(1)), 1);
	/* going up it opens at once; the flag's other side is a turn away */
	plant_output(p, BOARD_PIN_DIR(1), 1, t += 10);
	int spr = pp.axis[1].steps_per_rev, w = pp.axis[1].switch_width;
	pulse(p, 1, t += 2500);
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(1)), 0);
	for (int i = 1; i < spr - w; i++)
		pulse(p, 1, t += 2500);
	CHECK_EQ(plant_pos(p, 1), spr - w);
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(1)), 0);
	pulse(p, 1, t += 2500);
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(1)), 1);
	for (int i = spr - w + 1; i < spr; i++)
		pulse(p, 1, t += 2500);
	CHECK_EQ(plant_pos(p, 1), spr);
	CHECK_EQ(plant_input(p, BOARD_PIN_HOME(1)), 1);
	plant_free(p);
}

static void test_shutter(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp); /* opens in 20 ms, closes in 15 ms */
	struct plant *p = mk(&pp, &l);
	plant_output(p, BOARD_PIN_SHUTTER, 1, 1000);
	CHECK_EQ(plant_next_event_us(p), 21000);
	plant_advance_to(p, 20999);
	CHECK_EQ(plant_input(p, BOARD_PIN_SHUTTER_SENSE), 0);
	plant_advance_to(p, 21000);
	CHECK_EQ(plant_input(p, BOARD_PIN_SHUTTER_SENSE), 1);
	CHECK_EQ(l.n, 1);
	CHECK_EQ(l.t[0], 21000);
	/* integral: 10 ms of ramp (half open) + 20 ms fully open */
	CHECK(fabs(plant_shutter_integral(p, 41000) - 30000) < 1e-6);
	plant_output(p, BOARD_PIN_SHUTTER, 0, 41000);
	CHECK_EQ(plant_input(p, BOARD_PIN_SHUTTER_SENSE),
	         0); /* leaves at once */
	CHECK(fabs(plant_shutter_integral(p, 100000) - 37500) < 1e-6);
	CHECK(plant_shutter_open(p) == 0);
	/* jammed: never opens, the sense stays low */
	plant_set_shutter_jam(p, 1, 100000);
	plant_output(p, BOARD_PIN_SHUTTER, 1, 100000);
	CHECK_EQ(plant_next_event_us(p), UINT64_MAX);
	plant_advance_to(p, 1000000);
	CHECK_EQ(plant_input(p, BOARD_PIN_SHUTTER_SENSE), 0);
	CHECK(fabs(plant_shutter_integral(p, 1000000) - 37500) < 1e-6);
	/* e-stop input */
	plant_set_estop(p, 1, 1000000);
	CHECK_EQ(plant_input(p, BOARD_PIN_ESTOP), 1);
	CHECK_EQ(l.pin[l.n - 1], BOARD_PIN_ESTOP);
	plant_free(p);
}

static void test_polarizer(void)
{
	struct plant_params pp;
	struct log l;
	plant_params_default(&pp);
	pp.axis[4].initial_pos = -800; /* -90 deg of 3200 steps/rev */
	struct plant *p = mk(&pp, &l);
	CHECK_EQ(plant_polarizer_mdeg(p), 270000);
	plant_free(p);
}

int main(int argc, char **argv)
{
	static const struct {
		const char *name;
		void (*fn)(void);
	} tests[] = {{"count", test_count},
	             {"dir_setup", test_dir_setup},
	             {"stall_rate", test_stall_rate},
	             {"stall_accel", test_stall_accel},
	             {"hard_stop", test_hard_stop_and_enable},
	             {"backlash", test_backlash},
	             {"switch", test_switch},
	             {"index_flag", test_index_flag},
	             {"shutter", test_shutter},
	             {"polarizer", test_polarizer}};
	int ran = 0;
	for (size_t i = 0; i < sizeof(tests) / sizeof(tests[0]); i++)
		if (argc < 2 || !strcmp(argv[1], tests[i].name)) {
			tests[i].fn();
			ran++;
		}
	if (!ran) {
		fprintf(stderr, "unknown test '%s'\n", argv[1]);
		return 2;
	}
	return check_report();
}
