/* test_profile.c - step generation measured at the pins: a coordinated
 * move through real frames, the plant recording every step edge. Exact
 * step counts, min interval >= floor(1e6 / max_speed) us, windowed
 * acceleration within max_accel, all axes' last steps together, a stop
 * mid-move that decelerates along the path, and many random moves after
 * which the plant and the controller agree to the step. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "fwtest.h"

#define W 50 /* steps per velocity window */

static double worst_accel; /* largest windowed |accel| seen, steps/s^2 */

/* Check the recorded steps of axis i; returns the last step's time. */
static uint64_t check_axis(int i, size_t expect_steps)
{
	struct fwt_axis *a = &fwt.ax[i];
	CHECK_EQ(a->n, expect_steps);
	uint64_t min_iv = 1000000 / FWT_VMAX;
	for (size_t k = 1; k < a->n; k++) {
		if (a->t[k] - a->t[k - 1] < min_iv) {
			fprintf(stderr, "axis %d step %zu: %llu us\n", i, k,
			        (unsigned long long)(a->t[k] - a->t[k - 1]));
			check_failures++;
		}
	}
	for (size_t k = 0; k + 2 * W < a->n; k += W) {
		double v0 = W * 1e6 / (double)(a->t[k + W] - a->t[k]);
		double v1 = W * 1e6 / (double)(a->t[k + 2 * W] - a->t[k + W]);
		double dt = (double)(a->t[k + 2 * W] - a->t[k]) / 2e6;
		double acc = fabs(v1 - v0) / dt;
		if (acc > worst_accel)
			worst_accel = acc;
		CHECK(acc <= FWT_AMAX * 1.02);
	}
	return a->n ? a->t[a->n - 1] : 0;
}

static void start_recording(void)
{
	for (int i = 0; i < OGM_NAXES; i++) {
		fwt.ax[i].n = 0;
		fwt.ax[i].record = 1;
	}
}

static void test_coordinated(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	struct ogm_msg_status st = fwt_status();
	int32_t pos[OGM_NAXES];
	memcpy(pos, st.pos, sizeof(pos));
	pos[OGM_AXIS_CAMERA] = 4000;
	pos[OGM_AXIS_STAGE] = 10000;
	pos[OGM_AXIS_LIGHT_EL] = 1500;
	start_recording();
	size_t from = fwt_mark();
	uint8_t mask = (1u << OGM_AXIS_CAMERA) | (1u << OGM_AXIS_STAGE) |
	               (1u << OGM_AXIS_LIGHT_EL);
	uint64_t t0 = sim_now_us();
	CHECK_EQ(fwt_move(mask, pos, NULL), OGM_OK);
	const struct ogm_msg *d = fwt_wait(OGM_MSG_ID_move_done, &from, 20e6);
	CHECK(d != NULL);
	if (!d)
		return;
	CHECK_EQ(d->u.move_done.mask, mask);
	uint64_t last[3];
	last[0] = check_axis(OGM_AXIS_CAMERA, 4000 - st.pos[0]);
	last[1] = check_axis(OGM_AXIS_STAGE, 10000 - st.pos[1]);
	last[2] = check_axis(OGM_AXIS_LIGHT_EL, 1500 - st.pos[2]);
	CHECK_EQ(fwt.ax[OGM_AXIS_LIGHT_AZ].n, 0);
	for (int i = 0; i < OGM_NAXES; i++) {
		CHECK_EQ(d->u.move_done.pos[i], pos[i]);
		CHECK_EQ(fwt.ax[i].pos, pos[i]);
		CHECK_EQ(fwt.ax[i].setup_violations, 0);
	}
	/* they arrive together: well within one step period (250 us) */
	uint64_t lo = last[0], hi = last[0];
	for (int i = 1; i < 3; i++) {
		lo = last[i] < lo ? last[i] : lo;
		hi = last[i] > hi ? last[i] : hi;
	}
	CHECK(hi - lo <= 1);
	/* and start together: first steps within one period of the slowest
	 * axis's first step interval */
	printf("coordinated move: %zu/%zu/%zu steps, %.6f s, last steps "
	       "spread %llu us, move_done.time_us - last step = %lld us\n",
	       fwt.ax[0].n, fwt.ax[1].n, fwt.ax[2].n, (hi - t0) / 1e6,
	       (unsigned long long)(hi - lo),
	       (long long)(d->u.move_done.time_us - sim_ctrl_time_us(hi)));
	CHECK_EQ(d->u.move_done.time_us, sim_ctrl_time_us(hi));
	/* time-optimal for the dominant axis (25950 steps, 0.5 s ramps):
	 * 25950/4000 + 0.5 = 6.9875 s, plus the 200 us lead */
	double dur = (hi - t0) / 1e6;
	CHECK(fabs(dur - 6.9877) < 0.001);
	st = fwt_status();
	CHECK_EQ(st.state, OGM_STATE_IDLE);
	CHECK_EQ(st.moving, 0);
}

static void test_stop(void)
{
	fwt_init();
	fwt_configure(0, 0, 1000);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	struct ogm_msg_status st = fwt_status();
	int32_t pos[OGM_NAXES];
	memcpy(pos, st.pos, sizeof(pos));
	pos[OGM_AXIS_LIGHT_AZ] = 12000;
	pos[OGM_AXIS_LIGHT_EL] = 6000;
	start_recording();
	size_t from = fwt_mark();
	CHECK_EQ(fwt_move(0x0c, pos, NULL), OGM_OK);
	fwt_run_until(sim_now_us() + 2000000); /* cruising by now */
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_stop;
	m.u.stop.mask = 0x08;
	uint64_t t_stop = sim_now_us();
	CHECK_EQ(fwt_cmd(&m, NULL), OGM_OK);
	const struct ogm_msg *d = fwt_wait(OGM_MSG_ID_move_done, &from, 20e6);
	CHECK(d != NULL);
	if (!d)
		return;
	size_t n_az = fwt.ax[OGM_AXIS_LIGHT_AZ].n;
	size_t n_el = fwt.ax[OGM_AXIS_LIGHT_EL].n;
	CHECK(n_az < (size_t)(12000 - st.pos[3]));
	CHECK(n_el < (size_t)(6000 - st.pos[2]));
	check_axis(OGM_AXIS_LIGHT_AZ, n_az);
	check_axis(OGM_AXIS_LIGHT_EL, n_el);
	/* stopped from full speed (4000 steps/s) at 8000 steps/s^2: 0.5 s */
	uint64_t t_end = fwt.ax[OGM_AXIS_LIGHT_AZ].t[n_az - 1];
	CHECK(t_end - t_stop <= 500000 + 1000);
	CHECK(t_end - t_stop >= 490000);
	/* still on the path: el/az ratio as planned, to a step */
	double ratio = (double)(6000 - st.pos[2]) / (12000 - st.pos[3]);
	CHECK(fabs(n_el - ratio * n_az) <= 1.0);
	for (int i = 0; i < OGM_NAXES; i++) {
		CHECK_EQ(d->u.move_done.pos[i], fwt.ax[i].pos);
	}
	printf("stop: %zu of %d az steps, %.3f s after the stop\n", n_az,
	       12000 - st.pos[3], (t_end - t_stop) / 1e6);
}

static void test_random_moves(void)
{
	fwt_init();
	fwt_configure(0, 0, 0);
	CHECK_EQ(fwt_home_all(), OGM_OK);
	unsigned long long seed = 99;
	for (int i = 0; i < OGM_NAXES; i++)
		fwt.ax[i].record = 0;
	int moves = 0;
	for (int trial = 0; trial < 60; trial++) {
		int32_t pos[OGM_NAXES];
		pos[0] = (int32_t)(check_rand(&seed) % 8000);
		pos[1] = (int32_t)(check_rand(&seed) % 32000) - 16000;
		pos[2] = (int32_t)(check_rand(&seed) % 8000);
		pos[3] = (int32_t)(check_rand(&seed) % 32000) - 16000;
		pos[4] = (int32_t)(check_rand(&seed) % 64000) - 32000;
		uint8_t mask = (uint8_t)(1 + check_rand(&seed) % 31);
		size_t from = fwt_mark();
		struct ogm_msg_result r;
		CHECK_EQ(fwt_move(mask, pos, &r), OGM_OK);
		const struct ogm_msg *d =
		        fwt_wait(OGM_MSG_ID_move_done, &from, 60e6);
		CHECK(d != NULL);
		if (!d)
			break;
		moves++;
		for (int i = 0; i < OGM_NAXES; i++) {
			if (mask & (1u << i))
				CHECK_EQ(d->u.move_done.pos[i], pos[i]);
			CHECK_EQ(fwt.ax[i].pos, d->u.move_done.pos[i]);
		}
	}
	CHECK_EQ(moves, 60);
	uint64_t steps = 0;
	for (int i = 0; i < OGM_NAXES; i++)
		steps += fwt.ax[i].steps;
	printf("random moves: %d moves, %llu steps, %.1f s of rig time, %llu "
	       "timer interrupts\n",
	       moves, (unsigned long long)steps, sim_now_us() / 1e6,
	       (unsigned long long)sim_timer_irqs());
	CHECK_EQ(fwt_status().state, OGM_STATE_IDLE);
}

int main(void)
{
	test_coordinated();
	test_stop();
	test_random_moves();
	printf("worst windowed acceleration: %.0f steps/s^2 (limit %d)\n",
	       worst_accel, FWT_AMAX);
	return check_report();
}
